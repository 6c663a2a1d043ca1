"""An offline, rule-based task parser grounded in the scene's objects (paper Eq. vlm_parse).

It stands in for the paper's VLM: the same :class:`~photohoi_bench.core.types.TaskSpec` output
``tau = (a, o_int, o_goal, r)`` plus ``O_task``, but computed from the instruction text and the
recovered scene only (no photo). The grammar it understands::

    [free-form preamble ,]  VERB  OBJECT-PHRASE  [RELATION  GOAL-PHRASE]  [, filler]
    VERB OBJECT-PHRASE and VERB it RELATION GOAL-PHRASE      ("grab the cup and put it on ...")
    RELATION GOAL-PHRASE ,  VERB  OBJECT-PHRASE              ("onto the tray, put the can")
    [I'd like | I want | I need]  OBJECT-PHRASE  RELATION  GOAL-PHRASE          (no verb: place)
    OBJECT-PHRASE  [should] go(es) | belongs | needs to be  RELATION  GOAL-PHRASE  (no verb: place)
    [any clause ,]  OBJECT-PHRASE  RELATION  GOAL-PHRASE  [, clause]   ("tidy up: sponge in the bin")

- **Actions** (:data:`ACTION_VERBS`): place / put / move / set / drop / stick / pop / toss / ...
  -> ``place``; pick up / lift / grab / raise / take -> ``pick_up`` (relation ``lifted``, no goal,
  unless a relation follows, which makes it a ``place``); fetch / retrieve, and bring / get with
  no relation -> ``pick_up``; push / slide / shove / nudge / drag -> ``push``. Each verb also
  matches its -s and -ing forms ("would you mind placing ..."); an imperative (base form)
  anywhere wins over an inflected one ("I'm setting the table, lay ..."). A verb after "don't" /
  "not" / "never" (:data:`NEGATIONS`) is never obeyed.
- **Relations** (:data:`RELATION_PHRASES`, longest phrase wins): on / onto / on top of / across
  -> on; in / into / inside -> in; next to / beside / by / near -> next_to; (to the) left of,
  (to the) right of, in front of / before / ahead of, behind / beyond -> the camera-frame
  relations; a possessive side ("to the plate's left") -> left_of the plate. A bare "to" takes the goal's placement relation
  (``in`` for a cavity, ``on`` for a plate/tray) or ``next_to``. A goal phrase ends at a
  trailing clause ("... the bowl so I can wash it", "... for me": :data:`PHRASE_END`).
- **Object phrases** resolve to scene instances through the lexicon of
  :mod:`photohoi_bench.parse.lexicon`, grounded in the scene: the head noun matches a library
  name (id, display name, synonym), else an everyday or neighbouring kind's name ("the cup" for
  the only mug, "the trash can" for the bin), a category word ("my fruit"), or nothing but
  attributes ("the yellow one"); a weaker name counts only where no stronger one fits. Plurals
  fold to the singular; a long name one letter off reads at :data:`TYPO_FACTOR`. Modifiers
  filter: a colour word (the instance's ``color`` or an attribute value), a size word ("bigger",
  "smallest": volume x scale^3), a position word in the camera frame ("left" = smallest image
  x, "front"/"nearest" = smallest camera depth, "middle" = median image x). Unknown modifiers
  ("ripe", "coffee") are ignored unless they form a name with the head. Words after the head
  are dropped except colour/size/position words, which qualify it ("the block at the back",
  "the can on the right behind the bowl", "the mug for me").
- A clause that is only a noun phrase ("put my fruit on the plate, the yellow one") narrows an
  ambiguous reference, or names what a pronoun ("it") stands for; a self-correction after the
  command ("onto the... no wait, next to the block", :data:`CORRECTION_MARKERS`) replaces what it
  corrects.
- **Scoring.** Every reading (a verb command, else each verbless clause) is grounded for every
  candidate referent; its score is the product of its structure's score (:data:`VERB_READING`,
  :data:`VERBLESS_REQUEST`, :data:`VERBLESS_BARE`) and its references' name strengths
  (:mod:`~photohoi_bench.parse.lexicon`). :meth:`RuleBasedParser.analyse` returns the best as a
  :class:`~photohoi_bench.parse.contract.ParseResult` with a confidence, an explanation and the
  readings within :data:`ALTERNATIVE_RATIO` of it; a tie is ambiguous.
- An unknown reference, or a tie, raises :class:`~photohoi_bench.core.errors.ParseError` from
  :meth:`~RuleBasedParser.parse`, listing the candidates.
"""

from __future__ import annotations

import functools
import logging
import re
from dataclasses import dataclass, field, replace

import numpy as np

from photohoi_bench.core.colors import NAMED_COLORS
from photohoi_bench.core.errors import ParseError
from photohoi_bench.core.types import GOAL_FREE_RELATIONS, Scene, SceneObject, TaskSpec
from photohoi_bench.parse.contract import ParseResult, Reading, TaskParser
from photohoi_bench.parse.lexicon import GENERIC, GENERIC_HEADS, NEAR, NameMatch, kind_names, library_names, name_match

logger = logging.getLogger(__name__)

__all__ = ["RuleBasedParser", "ACTION_VERBS", "RELATION_PHRASES", "tokenize", "VERB_READING", "VERBLESS_REQUEST",
           "VERBLESS_BARE", "ALTERNATIVE_RATIO"]

# ---------------------------------------------------------------------------------------------
# Lexicon
# ---------------------------------------------------------------------------------------------
#: base-form verb token sequences -> action (a "pick" verb needs "up" somewhere after it)
_BASE_VERBS: dict[tuple[str, ...], str] = {
    **{(v,): "place" for v in ("put", "place", "move", "set", "position", "bring", "transfer", "drop", "lay",
                               "carry", "relocate", "stash", "stow", "store", "deposit", "stand", "get",
                               "stick", "pop", "toss", "throw", "chuck", "stack", "leave", "rest", "hide", "tuck", "plop",
                               "park")},
    ("pick", "up"): "pick_up",
    ("pick",): "pick_up",
    ("hold", "up"): "pick_up",
    ("lift", "up"): "pick_up",
    **{(v,): "pick_up" for v in ("lift", "grab", "raise", "take", "grasp", "hoist", "elevate", "fetch", "retrieve")},
    **{(v,): "push" for v in ("push", "slide", "shove", "nudge", "drag", "scoot", "shift")},
}


def _inflections(verb: str) -> set[str]:
    """The base form, 3rd person ("puts", "pushes") and -ing form ("putting", "placing") of ``verb``."""
    forms = {verb, verb + ("es" if verb.endswith(("sh", "ch", "s", "x")) else "s")}
    if verb.endswith("e") and not verb.endswith("ee"):
        forms.add(verb[:-1] + "ing")
    elif len(verb) <= 4 and re.fullmatch(r"[^aeiou]*[aeiou][bdgkmnprt]", verb):
        forms.add(verb + verb[-1] + "ing")  # put -> putting, drop -> dropping
    else:
        forms.add(verb + "ing")
    return forms


#: verb token sequences (every inflection of the first word) -> action
ACTION_VERBS: dict[tuple[str, ...], str] = {
    (form,) + key[1:]: action for key, action in _BASE_VERBS.items() for form in _inflections(key[0])
}
#: placement verbs that mean "pick up" where no relation follows ("bring me the mug")
FETCH_VERBS = frozenset({"bring", "get"})
#: with no action verb, "I'd like / I want / I need THE X REL THE Y" asks for a placement
DESIRE_WORDS = frozenset({"like", "want", "need", "prefer", "love", "wanna"})
#: words between the object phrase and the relation of a verbless request ("the cup should go on",
#: "needs to be put in", "ought to go before"): a run of these after the object phrase is dropped
#: ("left" is not one: it opens "left of")
AUX_WORDS = frozenset({"should", "must", "ought", "needs", "need", "has", "have", "could", "would", "will", "shall",
                       "might", "may", "go", "goes", "going", "belong", "belongs", "sit", "sits", "stay", "stays", "be",
                       "get", "gets", "end", "ends", "up", "live", "lives", "wants", "want", "put", "placed", "moved",
                       "set", "kept", "stored", "stacked", "returned", "also", "really", "probably"})
#: the words that may open that run (not "up", "set", ... which also start object phrases)
AUX_START = frozenset({"should", "must", "ought", "needs", "need", "has", "have", "could", "would", "will", "shall",
                       "might", "may", "go", "goes", "belong", "belongs", "wants"})
#: a copula right before the relation makes a statement ("the banana is on the plate"), not a request
COPULAS = frozenset({"is", "are", "was", "were", "'s", "sits", "lies", "stands"})
#: a clause opening with these is a question or a statement about the scene, not a request
QUESTION_OPENERS = frozenset({"is", "are", "was", "were", "does", "do", "did", "has", "have", "where", "what", "which",
                              "why", "how", "who"})
#: a verb right after one of these (in the same clause) is negated: it says what not to do
NEGATIONS = frozenset({"don't", "dont", "do't", "not", "never", "nor"})
#: markers of a self-correction ("onto the... no wait, next to the block"; "on the plate, I mean the tray")
CORRECTION_MARKERS: tuple[tuple[str, ...], ...] = (("no", "wait"), ("or", "rather"), ("make", "that"), ("i", "mean"),
                                                   ("wait",), ("sorry",), ("actually",), ("rather",), ("oops",), ("no",))
#: words that open a clause and are not part of its object phrase
CLAUSE_OPENERS = frozenset({"please", "ok", "okay", "now", "so", "and", "hey", "then", "also", "right", "alright"})
#: words that end an object or goal phrase (a trailing reason or clause: "... so I can wash it")
PHRASE_END = frozenset({"so", "because", "cause", "since", "as", "while", "until", "when", "if", "for", "then",
                        "thanks", "thank", "cheers"})
#: side words after a possessive goal ("to the plate's left") -> relation
POSSESSIVE_SIDES: dict[str, str] = {"left": "left_of", "right": "right_of", "front": "in_front_of", "back": "behind"}

_LR = {"left": "left_of", "right": "right_of"}
#: relation token sequences -> relation (matched longest first)
RELATION_PHRASES: dict[tuple[str, ...], str] = {
    ("on", "top", "of"): "on", ("on", "to"): "on", ("onto",): "on", ("upon",): "on", ("atop",): "on", ("on",): "on",
    ("over", "onto"): "on",
    ("into",): "in", ("inside", "of"): "in", ("inside",): "in", ("within",): "in", ("in",): "in",
    ("next", "to"): "next_to", ("beside",): "next_to", ("besides",): "next_to", ("alongside",): "next_to",
    ("by",): "next_to", ("near",): "next_to", ("close", "to"): "next_to", ("adjacent", "to"): "next_to",
    ("right", "by"): "next_to", ("right", "next", "to"): "next_to", ("by", "the", "side", "of"): "next_to",
    ("in", "front", "of"): "in_front_of", ("in", "the", "front", "of"): "in_front_of",
    ("to", "the", "front", "of"): "in_front_of", ("at", "the", "front", "of"): "in_front_of",
    ("behind",): "behind", ("in", "back", "of"): "behind", ("at", "the", "back", "of"): "behind",
    ("to", "the", "back", "of"): "behind", ("in", "the", "back", "of"): "behind", ("back", "behind"): "behind",
    ("in", "behind"): "behind", ("across",): "on", ("over", "on"): "on",
    ("before",): "in_front_of", ("ahead", "of"): "in_front_of", ("beyond",): "behind",
}
for _side, _rel in _LR.items():
    for _pre in ((), ("to", "the"), ("on", "the"), ("at", "the"), ("over", "to", "the"), ("just", "to", "the")):
        for _mid in ((_side, "of"), (_side, "side", "of"), (_side, "hand", "side", "of")):
            RELATION_PHRASES[_pre + _mid] = _rel
#: "to" / "over to" without a relation word: the goal's placement relation (see module doc)
GENERIC_TO = {("to",), ("over", "to"), ("towards",), ("toward",)}

_MAX_PHRASE = max(len(p) for p in list(RELATION_PHRASES) + list(ACTION_VERBS))

COLOR_WORDS: dict[str, str] = {c: c for c in NAMED_COLORS} | {"gray": "grey", "golden": "yellow", "violet": "purple"}
SIZE_WORDS: dict[str, str] = {
    **{w: "max" for w in ("big", "bigger", "biggest", "large", "larger", "largest", "huge", "tall", "taller", "tallest", "great", "greater")},
    **{w: "min" for w in ("small", "smaller", "smallest", "little", "tiny", "littler", "mini", "short", "shorter", "shortest")},
}
#: camera-frame position words: (quantity, extreme); image_x grows to the right, depth away
POSITION_WORDS: dict[str, tuple[str, str]] = {
    **{w: ("image_x", "min") for w in ("left", "leftmost", "left-hand", "lefthand")},
    **{w: ("image_x", "max") for w in ("right", "rightmost", "right-hand", "righthand")},
    **{w: ("depth", "min") for w in ("front", "nearest", "nearer", "closest", "closer", "near", "frontmost")},
    **{w: ("depth", "max") for w in ("back", "far", "farther", "farthest", "further", "furthest", "rear", "backmost")},
    **{w: ("image_x", "median") for w in ("middle", "center", "centre", "central", "centermost", "centremost")},
}
#: words dropped from object phrases
FILLER = frozenset(
    "the a an that this these those my your our his her their some one ones of please kindly carefully gently "
    "slowly quickly now then over down up back again there here object thing item just also so it away 's".split()
) | GENERIC_HEADS
_IRREGULAR_PLURALS = {"knives": "knife", "boxes": "box", "dishes": "dish", "tomatoes": "tomato", "mice": "mouse",
                      "cereal boxes": "cereal box", "loaves": "loaf"}
_PRONOUNS = frozenset({"it", "them", "that", "this"})


def tokenize(text: str) -> list[str]:
    """Lower-case word tokens; punctuation becomes the token ``","`` (a clause break)."""
    text = text.lower().replace("\u2019", "'")
    text = re.sub(r"\b(i'm|i am|i'd|i would|i'll|let's|it's)\b", " ", text)
    text = re.sub(r"(?<=[a-z])'s\b", " 's", text)  # possessive: a token of its own
    text = re.sub(r"[.,;:!?()\"]", " , ", text)
    text = re.sub(r"(^|\s)[-\u2013\u2014]+(?=\s|$)", " , ", text)  # a spaced dash is a clause break
    text = text.replace("-", " ")
    return [t for t in re.split(r"\s+", text) if t]


def _singular(word: str) -> str:
    if word in _IRREGULAR_PLURALS:
        return _IRREGULAR_PLURALS[word]
    if word.endswith("ies") and len(word) > 4:
        return word[:-3] + "y"
    if word.endswith(("ches", "shes", "xes", "sses")):
        return word[:-2]
    if word.endswith("s") and not word.endswith("ss") and len(word) > 3:
        return word[:-1]
    return word


@functools.lru_cache(maxsize=256)
def _canonical_volume_and_centre(object_id: str, params_key: tuple) -> tuple[float, tuple[float, float, float]]:
    from photohoi_bench.objects import build_object

    geo = build_object(object_id, dict(params_key))
    return geo.volume_m3, tuple(float(c) for c in geo.mesh.bounds.mean(axis=0))


def object_size(obj: SceneObject) -> float:
    """Size used by "bigger"/"smaller": canonical volume x scale^3 (m^3)."""
    vol, _ = _canonical_volume_and_centre(obj.object_id, tuple(sorted(obj.params.items())))
    return vol * obj.pose.scale**3


def object_centre(obj: SceneObject) -> np.ndarray:
    """(3,) world centre of the object's bounding box (canonical bbox centre, transformed)."""
    _, centre = _canonical_volume_and_centre(obj.object_id, tuple(sorted(obj.params.items())))
    return obj.pose.apply(np.asarray(centre)[None])[0]


def _describe(obj: SceneObject) -> str:
    extra = f", {obj.color}" if obj.color else ""
    return f"{obj.instance_id} ({obj.object_id}{extra})"


def _match_phrase(tokens: list[str], i: int, table) -> tuple[tuple[str, ...], int] | None:
    """The longest key of ``table`` that starts at tokens[i]: (key, length)."""
    for n in range(min(_MAX_PHRASE, len(tokens) - i), 0, -1):
        key = tuple(tokens[i : i + n])
        if key in table:
            return key, n
    return None


def _phrase(tokens: list[str]) -> list[str]:
    """An object or goal phrase without a trailing clause ("the bowl so I can wash it" -> "the bowl")."""
    for k, t in enumerate(tokens):
        if t in PHRASE_END and k > 0:
            return tokens[:k]
    return tokens


@functools.lru_cache(maxsize=1)
def _known_words() -> frozenset[str]:
    """Every word of the parser's own vocabulary (verbs, relations, modifiers, function words)."""
    words = {w for key in list(ACTION_VERBS) + list(RELATION_PHRASES) for w in key}
    words |= FILLER | AUX_WORDS | DESIRE_WORDS | CLAUSE_OPENERS | QUESTION_OPENERS | PHRASE_END | NEGATIONS | COPULAS
    return frozenset(words | set(COLOR_WORDS) | set(SIZE_WORDS) | set(POSITION_WORDS))


def _negated(tokens: list[str], i: int) -> bool:
    """True where a negation precedes tokens[i] within two words of the same clause ("don't put", "never ever lift")."""
    for t in reversed(tokens[max(0, i - 2) : i]):
        if t == ",":
            return False
        if t in NEGATIONS:
            return True
    return False


def _damerau1(a: str, b: str) -> bool:
    """True where ``a`` and ``b`` differ by exactly one substitution, insertion, deletion or swap of neighbours."""
    if a == b or abs(len(a) - len(b)) > 1:
        return False
    if len(a) == len(b):
        diff = [k for k in range(len(a)) if a[k] != b[k]]
        return len(diff) == 1 or (len(diff) == 2 and diff[1] == diff[0] + 1 and a[diff[0]] == b[diff[1]] and a[diff[1]] == b[diff[0]])
    short, long_ = (a, b) if len(a) < len(b) else (b, a)
    return any(long_[:k] + long_[k + 1 :] == short for k in range(len(long_)))


def _clauses(tokens: list[str]) -> list[list[str]]:
    """``tokens`` split at clause breaks (","), empty clauses dropped."""
    out, cur = [], []
    for t in tokens:
        if t == ",":
            if cur:
                out.append(cur)
            cur = []
        else:
            cur.append(t)
    if cur:
        out.append(cur)
    return out


#: score of a reading with a command verb
VERB_READING = 1.0
#: score of a verbless request: "X should go / goes / belongs REL Y", "I'd like X REL Y"
VERBLESS_REQUEST = 0.9
#: score of a bare verbless clause "X REL Y" ("sponge in the trash can")
VERBLESS_BARE = 0.85
#: factor on a name of a kind absent from the scene read by its head noun ("the garbage can" -> a can)
HEAD_FALLBACK = NEAR
#: readings scoring at least this fraction of the best are listed as alternatives (and lower its confidence)
ALTERNATIVE_RATIO = 0.8
#: factor on a reading whose relation, goal or object was replaced by a self-correction
CORRECTED = 0.9
#: factor on a name matched with one typo (one letter wrong, missing, extra or two swapped)
TYPO_FACTOR = 0.7
#: names shorter than this are never matched with a typo ("fork" is not "cork")
TYPO_MIN_LEN = 5
#: relative score margin within which two readings tie
TIE_TOLERANCE = 1e-6
#: at most this many alternatives are listed
MAX_ALTERNATIVES = 6


@dataclass(frozen=True)
class _Command:
    """One structural reading: action, object phrase, relation (None: none; "to": generic), goal phrase."""

    action: str
    object_tokens: list[str]
    relation: str | None
    goal_tokens: list[str]
    structure: float = VERB_READING
    how: str = ""
    verb: str = ""
    #: the other clauses of the sentence (may narrow a reference or name a pronoun)
    extras: tuple[tuple[str, ...], ...] = ()


@dataclass(frozen=True)
class _Candidate:
    """A scene object a phrase may mean: its score (name strength x factors) and why."""

    obj: SceneObject
    score: float
    reason: str


@dataclass(frozen=True)
class _Option:
    reading: Reading
    object_phrase: str
    goal_phrase: str
    key: tuple = field(default=())


class RuleBasedParser(TaskParser):
    """The offline parser (registry id ``rules-v1``); see the module docstring for the grammar.

    Args:
        include_obstacles: add to ``task_objects`` every other object whose centre lies within
            :data:`OBSTACLE_CORRIDOR_M` of the straight xy segment from the interaction object to
            the goal (the objects that may obstruct the motion). Off by default, so that
            ``task_objects`` is (interaction, goal) as in the scene files.
    """

    name = "rules-v1"
    #: half-width of the corridor (m) whose objects count as obstacles (include_obstacles)
    OBSTACLE_CORRIDOR_M = 0.12

    def __init__(self, *, include_obstacles: bool = False) -> None:
        self.include_obstacles = include_obstacles

    # -- public ---------------------------------------------------------------------------
    def parse(self, instruction: str, scene: Scene, image: np.ndarray | None = None) -> TaskSpec:
        """Eq. vlm_parse, offline: (O_task, tau) from the instruction and the scene objects.

        The best reading of :meth:`analyse`; a tie between readings raises ParseError naming them.
        """
        result = self.analyse(instruction, scene, image)
        if result.task is None:
            top = result.alternatives[0].score
            ties = [a.task for a in result.alternatives if a.score >= top * (1 - TIE_TOLERANCE)]
            varying = [o for role in ("interaction_object", "goal_object")
                       if len({getattr(t, role) for t in ties}) > 1 for o in (getattr(t, role) for t in ties)]
            raise ParseError(result.explanation, candidates=tuple(dict.fromkeys(o for o in varying if o)))
        logger.debug("parsed %r -> %s (confidence %.2f)", instruction, result.task, result.confidence)
        return result.task

    def analyse(self, instruction: str, scene: Scene, image: np.ndarray | None = None) -> ParseResult:
        """Every reading of ``instruction`` grounded in ``scene``, scored: the best, why, and its rivals.

        Readings with a command verb come first; the verbless readings (each clause "X REL Y")
        are tried only where no verb reading grounds. Raises ParseError where nothing grounds
        (no action, an unknown object, a colour no candidate has).
        """
        tokens = tokenize(instruction)
        errors: list[ParseError] = []
        for commands in (self._verb_commands(tokens), self._verbless_commands(tokens)):
            options: list[_Option] = []
            for cmd in commands:
                try:
                    options += self._options(cmd, scene, instruction)
                except ParseError as err:
                    errors.append(err)
            if options:
                return self._decide(options, instruction, scene)
        if errors:
            raise errors[0]
        negated = next((i for i in range(len(tokens)) if _match_phrase(tokens, i, ACTION_VERBS) and _negated(tokens, i)), None)
        if negated is not None:
            raise ParseError(f"{instruction!r}: the command {' '.join(tokens[max(0, negated - 2) : negated + 1])!r} is negated:"
                             " it says what not to do; say what to do instead")
        raise ParseError(f"{instruction!r}: no action verb (expected one of put/place/move/pick up/lift/push/...)"
                         " and no 'X on/in/next to Y' request")

    # -- sentence structure -----------------------------------------------------------------
    def _find_verb(self, tokens: list[str], start: int = 0) -> tuple[int, str, int] | None:
        """The first command verb: an imperative (base form) if there is one, else an inflected form
        ("would you mind placing ..."), so that "I'm setting the table, lay the knife ..." finds "lay"."""
        for table in (_BASE_VERBS, ACTION_VERBS):
            for i in range(start, len(tokens)):
                m = _match_phrase(tokens, i, table)
                if m is not None and not _negated(tokens, i):
                    return i, table[m[0]], m[1]
        return None

    def _verb_commands(self, tokens: list[str]) -> list[_Command]:
        """The reading around the first command verb (none if the sentence has no verb)."""
        found = self._find_verb(tokens)
        if found is None:
            return []
        i, action, n = found
        verb = " ".join(tokens[i : i + n])
        rest = tokens[i + n :]
        # "grab the cup and put it on the plate": the second verb carries the relation
        if "and" in rest:
            k = rest.index("and")
            second = self._find_verb(rest, k + 1)
            if second is not None and second[0] <= k + 2:
                tail = rest[second[0] + second[2] :]
                if tail and tail[0] in _PRONOUNS:
                    tail = tail[1:]
                rest = rest[:k] + tail
                if second[1] != "pick_up":
                    action = second[1]
        lead = rest
        while lead and lead[0] == ",":
            lead = lead[1:]
        before = [tuple(c) for c in _clauses(tokens[:i])]
        after = [tuple(c) for c in _clauses(lead[lead.index(",") :])] if "," in lead else []
        cmd = self._command(action, rest)
        if cmd is None:
            return []
        cmd = replace(cmd, how=f"the command verb {verb!r}", verb=tokens[i], extras=tuple(after))
        cmd = self._corrected(cmd)
        cmd = replace(cmd, extras=tuple(before) + cmd.extras)
        if cmd.relation is None:
            # "Onto the tray, put the can": a relation phrase fronted before the verb
            fronted = self._fronted_goal(tokens[:i])
            if fronted is not None:
                cmd = replace(cmd, relation=fronted[0], goal_tokens=fronted[1], how=cmd.how + " after a fronted goal",
                              extras=tuple(c for c in cmd.extras if list(c) != fronted[2]))
        return [cmd]

    def _corrected(self, cmd: _Command) -> _Command:
        """Apply a self-correction among the clauses after the command (``cmd.extras`` here): "onto the...
        no wait, next to the block" replaces the relation and goal; "on the plate, I mean the tray" the goal."""
        extras = [list(c) for c in cmd.extras]
        for k, clause in enumerate(extras):
            marker = next((m for m in CORRECTION_MARKERS if tuple(clause[: len(m)]) == m), None)
            if marker is None:
                continue
            content, used = clause[len(marker) :], [k]
            if not content and k + 1 < len(extras):
                content, used = extras[k + 1], [k, k + 1]
            if not content:
                continue
            rest = [c for j, c in enumerate(cmd.extras) if j not in used]
            m = _match_phrase(content, 0, RELATION_PHRASES)
            how = f"{cmd.how}, corrected by {' '.join(content)!r}"
            if m is not None and content[m[1] :]:
                return replace(cmd, relation=RELATION_PHRASES[m[0]], goal_tokens=_phrase(content[m[1] :]), how=how,
                               structure=cmd.structure * CORRECTED, extras=tuple(rest))
            if m is None and cmd.relation is not None:
                return replace(cmd, goal_tokens=_phrase(content), how=how, structure=cmd.structure * CORRECTED, extras=tuple(rest))
            if m is None:
                return replace(cmd, object_tokens=_phrase(content), how=how, structure=cmd.structure * CORRECTED, extras=tuple(rest))
        return cmd

    def _command(self, action: str, rest: list[str]) -> _Command | None:
        """Split ``OBJECT-PHRASE [RELATION GOAL-PHRASE]`` (the tokens after the verb); None where
        the tokens open with a relation (no object phrase: "... get into the bin")."""
        # a clause break after the command ends it ("..., please"); leading breaks are dropped
        while rest and rest[0] == ",":
            rest = rest[1:]
        if "," in rest:
            rest = rest[: rest.index(",")]
        if rest and rest[0] not in ("left", "right", "front", "back") and _match_phrase(rest, 0, RELATION_PHRASES):
            return None
        for j in range(1, len(rest)):
            m = _match_phrase(rest, j, RELATION_PHRASES)
            if m is not None:
                if self._is_postnominal_position(rest, j + m[1]):
                    continue  # "the can on the right behind the bowl": part of the object phrase
                return self._with_possessive_side(_Command(action, rest[:j], RELATION_PHRASES[m[0]], _phrase(rest[j + m[1] :])))
            for generic in sorted(GENERIC_TO, key=len, reverse=True):
                if tuple(rest[j : j + len(generic)]) == generic:
                    return self._with_possessive_side(_Command(action, rest[:j], "to", _phrase(rest[j + len(generic) :])))
        return _Command(action, _phrase(rest), None, [])

    @staticmethod
    def _is_postnominal_position(tokens: list[str], k: int) -> bool:
        """True where tokens[k:] is ``[the] POSITION [side|end|one]`` and then another relation."""
        j = k + (k < len(tokens) and tokens[k] == "the")
        if j >= len(tokens) or tokens[j] not in POSITION_WORDS:
            return False
        j += 1
        while j < len(tokens) and tokens[j] in ("side", "end", "one", "hand"):
            j += 1
        return any(_match_phrase(tokens, t, RELATION_PHRASES) for t in range(j, len(tokens)))

    @staticmethod
    def _with_possessive_side(cmd: _Command) -> _Command:
        """``to/on/at the plate's left [side]`` -> left_of the plate (the side names the relation)."""
        goal = cmd.goal_tokens
        if "'s" not in goal:
            return cmd
        k = goal.index("'s")
        side = [t for t in goal[k + 1 :] if t not in ("side", "hand", "of", "it")]
        if len(side) == 1 and side[0] in POSSESSIVE_SIDES and cmd.relation in ("to", "on", "next_to"):
            return replace(cmd, relation=POSSESSIVE_SIDES[side[0]], goal_tokens=goal[:k])
        return cmd

    def _fronted_goal(self, preamble: list[str]) -> tuple[str, list[str], list[str]] | None:
        """``RELATION GOAL-PHRASE ,`` opening the sentence (before the verb): (relation, goal tokens, clause)."""
        words = list(preamble)
        while words and (words[0] in CLAUSE_OPENERS or words[0] == ","):
            words = words[1:]
        m = _match_phrase(words, 0, RELATION_PHRASES) if words else None
        if m is None:
            return None
        clause = words[: words.index(",")] if "," in words else words
        goal = clause[m[1] :]
        return (RELATION_PHRASES[m[0]], goal, clause) if goal else None

    def _verbless_commands(self, tokens: list[str]) -> list[_Command]:
        """Requests without an action verb, read as ``place``, one per clause that has the form
        ``[I'd like] OBJECT-PHRASE [should go | goes | belongs | needs to be ...] RELATION GOAL-PHRASE``."""
        clauses = _clauses(tokens)
        out = []
        for ci, clause in enumerate(clauses):
            words = list(clause)
            while words and words[0] in CLAUSE_OPENERS:
                words = words[1:]
            if words and words[0] in QUESTION_OPENERS:
                continue  # "is the banana on the plate?" asks, it does not request
            if any(t in NEGATIONS for t in words):
                continue  # "not the mug on the plate" says what not to do
            verb = self._find_verb(words)
            if verb is not None and self._command(verb[1], words[verb[0] + verb[2] :]) is not None:
                continue  # a command verb with an object: the verb reading has read this clause
            structure, how = VERBLESS_BARE, "no action verb: the clause 'X <relation> Y' read as a placement"
            desire = next((k for k, t in enumerate(words[:3]) if t in DESIRE_WORDS), None)
            if desire is not None:
                words = words[desire + 1 :]
                structure, how = VERBLESS_REQUEST, "no action verb: a wish 'I'd like X <relation> Y' read as a placement"
            words, aux = self._strip_aux(words)
            if aux:
                structure, how = VERBLESS_REQUEST, f"no action verb: 'X {aux} <relation> Y' read as a placement"
            cmd = self._command("place", words)
            if cmd is None or cmd.relation is None or not cmd.object_tokens or cmd.object_tokens[-1] in COPULAS:
                continue
            extras = tuple(tuple(c) for k, c in enumerate(clauses) if k != ci)
            out.append(replace(cmd, structure=structure, how=how, extras=extras))
        return out

    @staticmethod
    def _strip_aux(words: list[str]) -> tuple[list[str], str]:
        """Drop the first run of auxiliary words after the object phrase ("should go", "needs to be
        put"): (words without it, the run as text, "" if none)."""
        for k in range(1, len(words)):
            opens = words[k] in AUX_START or (words[k] in COPULAS and k + 1 < len(words) and words[k + 1] == "to")
            if not opens:
                continue
            j = k + 1
            while j < len(words) and (words[j] in AUX_WORDS or (words[j] == "to" and j + 1 < len(words) and words[j + 1] in AUX_WORDS)):
                j += 1
            return words[:k] + words[j:], " ".join(words[k:j])
        return words, ""

    @staticmethod
    def _generic_relation(goal: SceneObject) -> str:
        from photohoi_bench.objects import get_object

        model = get_object(goal.object_id)
        if model.receptacle and model.placement_relations:
            return model.placement_relations[0]
        return "next_to"

    # -- scoring -------------------------------------------------------------------------------
    def _options(self, cmd: _Command, scene: Scene, text: str) -> list[_Option]:
        """Every grounded reading of ``cmd``: one per (interaction, goal) candidate pair."""
        everything = list(scene.objects)
        role = "object to move"
        inter = self._refine(self._ground(cmd.object_tokens, everything, role=role, text=text, scene=scene), cmd.extras, everything, role, text, scene)
        object_phrase = " ".join(cmd.object_tokens).strip(" ,")
        action, relation = cmd.action, cmd.relation
        if relation is None:
            if action != "pick_up" and cmd.verb not in FETCH_VERBS:
                raise ParseError(f"{text!r}: no target relation (on, in, next to, left of, ...) after {action!r}")
            how = cmd.how if action == "pick_up" else f"{cmd.how} with no relation: a fetch, read as pick up"
            return [self._option("pick_up", "lifted", c, None, cmd.structure, how, object_phrase, "") for c in inter]
        if not cmd.goal_tokens:
            raise ParseError(f"{text!r}: the relation has no goal object")
        goal_phrase = " ".join(cmd.goal_tokens).strip(" ,")
        out, first_error = [], None
        for c in inter:
            pool = [o for o in scene.objects if o.instance_id != c.obj.instance_id]
            try:
                goals = self._refine(self._ground(cmd.goal_tokens, pool, role="goal", text=text, scene=scene), cmd.extras, pool, "goal", text, scene)
            except ParseError as err:
                first_error = first_error or err
                continue
            for g in goals:
                rel = self._generic_relation(g.obj) if relation == "to" else relation
                out.append(self._option("place" if action == "pick_up" else action, rel, c, g, cmd.structure, cmd.how,
                                        object_phrase, goal_phrase))
        if not out and first_error is not None:
            raise first_error
        return out

    def _option(self, action: str, relation: str, inter: _Candidate, goal: _Candidate | None, structure: float, how: str,
                object_phrase: str, goal_phrase: str) -> _Option:
        goal_id = None if goal is None or relation in GOAL_FREE_RELATIONS else goal.obj.instance_id
        task = TaskSpec(action=action, interaction_object=inter.obj.instance_id, relation=relation, goal_object=goal_id,
                        task_objects=(inter.obj.instance_id,) + ((goal_id,) if goal_id else ()))
        score = structure * inter.score * (goal.score if goal is not None else 1.0)
        parts = [how, inter.reason] + ([goal.reason] if goal is not None else [])
        text = f"{action} {inter.obj.instance_id} {relation}" + (f" {goal_id}" if goal_id else "")
        reading = Reading(task, score, f"{text}: " + "; ".join(parts))
        return _Option(reading, object_phrase, goal_phrase, (action, task.interaction_object, relation, goal_id))

    def _decide(self, options: list[_Option], text: str, scene: Scene) -> ParseResult:
        best_of: dict[tuple, _Option] = {}
        for o in options:
            if o.key not in best_of or o.reading.score > best_of[o.key].reading.score:
                best_of[o.key] = o
        ranked = sorted(best_of.values(), key=lambda o: (-o.reading.score, o.key))
        best = ranked[0]
        top = best.reading.score
        ties = [o for o in ranked if o.reading.score >= top * (1 - TIE_TOLERANCE)]
        rivals = [o for o in ranked[1:] if o.reading.score >= ALTERNATIVE_RATIO * top]
        runner_up = rivals[0].reading.score if rivals else 0.0
        # the best score, halved at a tie and shrunk as the runner-up approaches it
        confidence = top * (1.0 - runner_up / (2.0 * top))
        if len(ties) > 1:
            alternatives = tuple(o.reading for o in ties) + tuple(o.reading for o in rivals[len(ties) - 1 :][:MAX_ALTERNATIVES])
            return ParseResult(None, confidence, self._ambiguity(ties, text), alternatives, self.name)
        task = best.reading.task
        if self.include_obstacles and task.goal_object is not None:
            objs = {o.instance_id: o for o in scene.objects}
            obstacles = self._obstacles(scene, objs[task.interaction_object], objs[task.goal_object])
            task = replace(task, task_objects=task.task_objects + tuple(obstacles))
        return ParseResult(task, confidence, best.reading.explanation, tuple(o.reading for o in rivals[:MAX_ALTERNATIVES]),
                           self.name)

    @staticmethod
    def _ambiguity(ties: list[_Option], text: str) -> str:
        """The ParseError message of a tie: which phrase is ambiguous and between what."""
        parts = []
        for role, attr, phrase in (("object to move", "interaction_object", ties[0].object_phrase),
                                   ("goal", "goal_object", ties[0].goal_phrase)):
            ids = list(dict.fromkeys(getattr(o.reading.task, attr) for o in ties))
            if len(ids) > 1:
                parts.append(f"the {role} {phrase!r} is ambiguous: {', '.join(ids)}")
        detail = "; ".join(parts) or f"{len(ties)} readings tie"
        return f"{text!r}: {detail} (say which: a colour, 'bigger'/'smaller', or 'left'/'right'/'front'/'back')"

    # -- grounding -----------------------------------------------------------------------------
    def _refine(self, cands: list[_Candidate], extras: tuple[tuple[str, ...], ...], pool: list[SceneObject], role: str,
                text: str, scene: Scene) -> list[_Candidate]:
        """Narrow a tie, or fill in a pronoun, with the sentence's other clauses that are noun phrases
        ("put my fruit on the plate, the yellow one"; "my fruit, the yellow one: put it on the plate")."""
        def top_of(cs: list[_Candidate]) -> list[_Candidate]:
            return [c for c in cs if c.score >= cs[0].score * (1 - TIE_TOLERANCE)] if cs else []

        top = top_of(cands)
        if cands and len(top) == 1:
            return cands
        current = top if cands else None  # None: a pronoun, nothing named yet
        used = []
        for clause in extras:
            within = [c.obj for c in current] if current else pool
            phrase = self._noun_phrase(list(clause), pronoun=current is None)
            if not phrase:
                continue
            try:
                hits = top_of(self._ground(phrase, within, role=role, text=text, scene=scene))
            except ParseError:
                continue
            if not hits or (current and len(hits) >= len(current)):
                continue  # names nothing here, or narrows nothing
            used.append(" ".join(clause))
            if current is None:
                current = [replace(h, reason="the pronoun -> " + h.reason.split(" -> ", 1)[1]) for h in hits]
            else:
                ids = {h.obj.instance_id for h in hits}
                current = [c for c in current if c.obj.instance_id in ids]
            if len(current) == 1:
                break
        if current is None:
            raise ParseError(f"{text!r}: no {role} named (a pronoun with nothing it stands for)",
                             candidates=tuple(o.instance_id for o in pool))
        if not used:
            return cands
        if cands:
            note = ", narrowed by " + " and ".join(repr(u) for u in used)
        else:
            note = f", named by {used[0]!r}" + (", narrowed by " + " and ".join(repr(u) for u in used[1:]) if used[1:] else "")
        return [replace(c, reason=c.reason + note) for c in current]

    def _noun_phrase(self, clause: list[str], *, pronoun: bool) -> list[str]:
        """The noun phrase another clause offers: the clause itself if it has no verb and no relation
        ("the yellow one"); for a pronoun, also a command's object ("don't put the banana on the plate,
        put it next to the mug"); else nothing."""
        found = next((i for i in range(len(clause)) if _match_phrase(clause, i, ACTION_VERBS)), None)
        if found is not None:
            if not pronoun:
                return []
            n = _match_phrase(clause, found, ACTION_VERBS)[1]
            cmd = self._command("place", clause[found + n :])
            return cmd.object_tokens if cmd is not None else []
        if any(_match_phrase(clause, i, RELATION_PHRASES) for i in range(len(clause))):
            return []
        if any(tuple(clause[: len(m)]) == m for m in CORRECTION_MARKERS):
            return []
        return clause

    def _ground(self, tokens: list[str], pool: list[SceneObject], *, role: str, text: str, scene: Scene) -> list[_Candidate]:
        """The scene objects ``tokens`` may mean, best first ([] for a bare pronoun); ParseError if none."""
        # "back" is filler ("put the cup back on ...") except after "the" ("the back mug", "at the back")
        words = [t for k, t in enumerate(tokens) if t != "," and (t not in FILLER or (t in POSITION_WORDS and k > 0 and tokens[k - 1] == "the"))]
        phrase = " ".join(tokens).strip(" ,")
        if not words:
            if any(t in _PRONOUNS for t in tokens):
                return []
            raise ParseError(f"{text!r}: no {role} named", candidates=tuple(o.instance_id for o in pool))
        head_len, matched, form, factor, note = self._match_head(words, pool)
        if head_len == 0:
            # a head noun followed by other words ("the mug for me", "the block at the back"):
            # the trailing colour/size/position words still qualify the head, the rest is dropped
            for end in range(len(words) - 1, 0, -1):
                n, hits, f, fac, nt = self._match_head(words[:end], pool)
                if n:
                    trailing = [w for w in words[end:] if w in COLOR_WORDS or w in SIZE_WORDS or w in POSITION_WORDS]
                    words = words[: end - n] + trailing + words[end - n : end]
                    head_len, matched, form, factor, note = n, hits, f, fac, nt
                    break
        if head_len == 0:
            typo = self._typo_head(words, pool)
            if typo is not None:
                k, hits, form = typo
                words = words[:k] + [w for w in words[k + 1 :] if w in COLOR_WORDS or w in SIZE_WORDS or w in POSITION_WORDS] + [words[k]]
                head_len, matched, factor = 1, hits, TYPO_FACTOR
                note = f"{words[-1]!r} read as {form!r}, one letter off"
        modifiers = words[: len(words) - head_len]
        if head_len == 0:
            if not any(w in COLOR_WORDS or w in SIZE_WORDS or w in POSITION_WORDS for w in modifiers):
                names = sorted({o.object_id.replace("_", " ") for o in pool})
                raise ParseError(
                    f"{text!r}: unknown {role} {phrase!r}; the scene has: {', '.join(_describe(o) for o in pool)}"
                    f" (names: {', '.join(names)})",
                    candidates=tuple(o.instance_id for o in pool),
                )
            matched = [(o, NameMatch(GENERIC, "no name, only its attributes")) for o in pool]
        if not matched:
            raise ParseError(
                f"{text!r}: no {role} matching {phrase!r} in the scene; the scene has: {', '.join(_describe(o) for o in pool)}",
                candidates=tuple(o.instance_id for o in pool),
            )
        cands = [(o, m.strength * factor, [f"{form!r} is {m.reason}" if form else m.reason] + ([note] if note else []))
                 for o, m in matched]
        extremes: list[tuple[str, str, str]] = []
        ignored = []
        for w in modifiers:
            if w in COLOR_WORDS:
                colour = COLOR_WORDS[w]
                kept = [c for c in cands if c[0].color == colour or colour in {v.lower() for v in c[0].attributes.values()}]
                if not kept:
                    raise ParseError(
                        f"{text!r}: no {w} {phrase.split()[-1]} for the {role}; candidates: {', '.join(_describe(c[0]) for c in cands)}",
                        candidates=tuple(c[0].instance_id for c in cands),
                    )
                cands = [(o, s, r + [f"{w}"]) for o, s, r in kept]
            elif w in SIZE_WORDS:
                extremes.append(("size", SIZE_WORDS[w], w))
            elif w in POSITION_WORDS:
                extremes.append((*POSITION_WORDS[w], w))
            elif any(w == v.lower() for c in cands for v in c[0].attributes.values()):
                cands = [(o, s, r + [w]) for o, s, r in cands if w in {v.lower() for v in o.attributes.values()}]
            else:
                ignored.append(w)
        if extremes:
            # size and position compare the kind that was named: the strongest name's candidates
            best = max(s for _, s, _ in cands)
            cands = [c for c in cands if c[1] >= best * (1 - TIE_TOLERANCE)]
            for quantity, extreme, w in extremes:
                if len(cands) > 1:
                    pick = self._extreme([c[0] for c in cands], scene, quantity, extreme)
                    cands = [(o, s, r + [f"the {w} of {len(cands)}"]) for o, s, r in cands if o is pick]
        out = []
        for o, s, r in sorted(cands, key=lambda c: -c[1]):
            why = r[0] + (f" ({', '.join(r[1:])})" if len(r) > 1 else "")
            if ignored:
                why += f"; ignored {' '.join(ignored)!r}"
            out.append(_Candidate(o, s, f"{phrase!r} -> {_describe(o)}: {why}"))
        return out

    @staticmethod
    def _typo_head(words: list[str], pool: list[SceneObject]) -> tuple[int, list[tuple[SceneObject, NameMatch]], str] | None:
        """The last word that is one letter off a one-word name of a ``pool`` object: (its index, hits, the name)."""
        for k in range(len(words) - 1, -1, -1):
            w = words[k]
            if len(w) < TYPO_MIN_LEN or w in _known_words():
                continue  # the parser's own words are never typos ("place" is not "plate")
            for form in dict.fromkeys((w, _singular(w))):
                names = {n for o in pool for n in kind_names(o.object_id) if " " not in n and len(n) >= TYPO_MIN_LEN and _damerau1(form, n)}
                for name in sorted(names):
                    hits = [(o, m) for o in pool if (m := name_match(o.object_id, name)) is not None]
                    if hits:
                        return k, hits, name
        return None

    @staticmethod
    def _match_head(words: list[str], pool: list[SceneObject]) -> tuple[int, list[tuple[SceneObject, NameMatch]], str, float, str]:
        """The longest suffix of ``words`` naming objects of ``pool`` (not starting with a modifier word):
        (length, [(object, match)], the name, a score factor, a note). A longer name of a kind that is
        not in the scene ("the garbage can" with no bin) falls back to a shorter one at HEAD_FALLBACK."""
        known = library_names()
        factor, note = 1.0, ""
        for n in range(len(words), 0, -1):
            suffix = words[len(words) - n :]
            if n > 1 and (suffix[0] in COLOR_WORDS or suffix[0] in SIZE_WORDS or suffix[0] in POSITION_WORDS):
                continue
            for form in dict.fromkeys((" ".join(suffix), " ".join(suffix[:-1] + [_singular(suffix[-1])]))):
                hits = [(o, m) for o in pool if (m := name_match(o.object_id, form)) is not None]
                if hits:
                    return n, hits, form, factor, note
                if n > 1 and form in known and not note:
                    factor, note = HEAD_FALLBACK, f"{form!r} names nothing in the scene, read by its last word"
        return 0, [], "", 1.0, ""

    @staticmethod
    def _extreme(candidates: list[SceneObject], scene: Scene, quantity: str, extreme: str) -> SceneObject:
        if quantity == "size":
            values = np.array([object_size(o) for o in candidates])
        else:
            centres = np.array([object_centre(o) for o in candidates])
            if quantity == "image_x":
                values = scene.camera.project(centres)[:, 0]
            else:
                values = scene.camera.world_to_camera(centres)[:, 2]
        if extreme == "median":
            if len(candidates) % 2 == 0:
                raise ParseError(
                    f"no middle one of {len(candidates)}: {', '.join(_describe(o) for o in candidates)}",
                    candidates=tuple(o.instance_id for o in candidates),
                )
            return candidates[int(np.argsort(values)[len(values) // 2])]
        return candidates[int(np.argmin(values) if extreme == "min" else np.argmax(values))]

    def _obstacles(self, scene: Scene, interaction: SceneObject, goal: SceneObject) -> list[str]:
        a, b = interaction.pose.translation[:2], goal.pose.translation[:2]
        ab = b - a
        out = []
        for o in scene.objects:
            if o.instance_id in (interaction.instance_id, goal.instance_id):
                continue
            p = o.pose.translation[:2]
            s = float(np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0))
            if np.linalg.norm(a + s * ab - p) <= self.OBSTACLE_CORRIDOR_M:
                out.append(o.instance_id)
        return out
