"""The CLI's shared vocabulary: one meaning per flag in every command (docs/cli.md).

- ``--backend``: the physics backend (``replay``, ``synthesize``, ``evaluate-grasp``);
  photo recovery's is ``--recovery-backend`` (``recover``, ``synthesize``).
- ``--record`` / ``--no-record``: whether to write rerun recordings (``run``, ``replay``,
  ``plan``, ``synthesize``).
- ``--db``: the results store; ``--json``: one JSON document on stdout; ``--out``: where outputs go.

A renamed flag stays accepted as a deprecated alias (:class:`DeprecatedAlias`): it works and
logs a warning naming the new flag.
"""

from __future__ import annotations

import argparse
import logging

logger = logging.getLogger("photohoi_bench.cli")

__all__ = ["JSON_HELP", "DB_HELP", "DeprecatedAlias", "add_deprecated_alias"]

#: the help text of every command's --json flag
JSON_HELP = "print one JSON document on stdout (its keys: docs/cli.md)"
#: the help text of --db in the commands that only read the store
DB_HELP = "results store, an SQLite file (default %(default)s; read only: never created by this command)"


class DeprecatedAlias(argparse.Action):
    """Stores like the new flag's action and warns on stderr that the old name is deprecated."""

    def __init__(self, option_strings, dest, new_flag: str, const=None, nargs=None, **kwargs):
        self.new_flag = new_flag
        self._store_const = nargs == 0
        super().__init__(option_strings, dest, nargs=nargs, const=const, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        import sys

        sys.stderr.write(f"warning: {option_string} is deprecated: use {self.new_flag}\n")
        setattr(namespace, self.dest, self.const if self._store_const else values)


def add_deprecated_alias(parser: argparse.ArgumentParser, old: str, new: str, dest: str, *, flag: bool = False) -> None:
    """Accept ``old`` as ``new`` (same ``dest``); ``flag``: a store_true switch."""
    kwargs = {"nargs": 0, "const": True} if flag else {}
    parser.add_argument(old, dest=dest, action=DeprecatedAlias, new_flag=new, default=argparse.SUPPRESS,
                        help=f"deprecated alias of {new}", **kwargs)
