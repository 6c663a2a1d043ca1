"""parse stage: instruction (+ photo) -> TaskSpec (paper Eq. vlm_parse).

>>> from photohoi_bench.parse import parse_instruction
>>> parse_instruction("I am hungry, put the banana on the plate", scene)
TaskSpec(action='place', interaction_object='banana-1', relation='on', goal_object='plate-1', ...)
"""

from photohoi_bench.parse.contract import (
    DEFAULT_PARSER,
    PARSERS,
    UNSURE_BELOW,
    ParseResult,
    Reading,
    TaskParser,
    analyse_instruction,
    get_parser,
    parse_instruction,
)

__all__ = ["DEFAULT_PARSER", "PARSERS", "UNSURE_BELOW", "ParseResult", "Reading", "TaskParser", "analyse_instruction",
           "get_parser", "parse_instruction", "RuleBasedParser"]


def __getattr__(name):
    if name == "RuleBasedParser":
        from photohoi_bench.parse.rules import RuleBasedParser

        return RuleBasedParser
    raise AttributeError(name)
