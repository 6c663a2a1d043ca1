"""An offline, rule-based task parser grounded in the scene's objects (paper Eq. vlm_parse).

It stands in for the paper's VLM: the same :class:`~photohoi_bench.core.types.TaskSpec` output
``tau = (a, o_int, o_goal, r)`` plus ``O_task``, but computed from the instruction text and the
recovered scene only (no photo). The grammar it understands::

    [free-form preamble ,]  VERB  OBJECT-PHRASE  [RELATION  GOAL-PHRASE]  [, filler]
    VERB OBJECT-PHRASE and VERB it RELATION GOAL-PHRASE      ("grab the cup and put it on ...")
    RELATION GOAL-PHRASE ,  VERB  OBJECT-PHRASE              ("onto the tray, put the can")
    [I'd like | I want | I need]  OBJECT-PHRASE  RELATION  GOAL-PHRASE          (no verb: place)
    OBJECT-PHRASE  [should] go(es) | belongs  RELATION  GOAL-PHRASE              (no verb: place)

- **Actions** (:data:`ACTION_VERBS`): place / put / move / set / drop / stick / pop / toss / ...
  -> ``place``; pick up / lift / grab / raise / take -> ``pick_up`` (relation ``lifted``, no goal,
  unless a relation follows, which makes it a ``place``); push / slide / shove / nudge / drag ->
  ``push``. Each verb also matches its -s and -ing forms ("would you mind placing ..."); an
  imperative (base form) anywhere wins over an inflected one ("I'm setting the table, lay ...").
- **Relations** (:data:`RELATION_PHRASES`, longest phrase wins): on / onto / on top of / across
  -> on; in / into / inside -> in; next to / beside / by / near -> next_to; (to the) left of,
  (to the) right of, in front of, behind -> the camera-frame relations; a possessive side
  ("to the plate's left") -> left_of the plate. A bare "to" takes the goal's placement relation
  (``in`` for a cavity, ``on`` for a plate/tray) or ``next_to``. A goal phrase ends at a
  trailing clause ("... the bowl so I can wash it", "... for me": :data:`PHRASE_END`).
- **Object phrases** resolve to scene instances: the head noun matches an object's id, display
  name or synonym (plurals folded to the singular), or a category word ("fruit"); modifiers
  filter: a colour word (the instance's ``color`` or an attribute value), a size word ("bigger",
  "smallest": volume x scale^3), a position word in the camera frame ("left" = smallest image
  x, "front"/"nearest" = smallest camera depth, "middle" = median image x). Unknown modifiers
  ("ripe", "coffee") are ignored unless they form a name with the head. Words after the head
  are dropped except colour/size/position words, which qualify it ("the block at the back",
  "the can on the right behind the bowl", "the mug for me").
- An unknown or ambiguous reference raises :class:`~photohoi_bench.core.errors.ParseError`
  listing the candidates.
"""

from __future__ import annotations

import functools
import logging
import re
from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.colors import NAMED_COLORS
from photohoi_bench.core.errors import ParseError
from photohoi_bench.core.types import GOAL_FREE_RELATIONS, Scene, SceneObject, TaskSpec
from photohoi_bench.parse.contract import TaskParser

logger = logging.getLogger(__name__)

__all__ = ["RuleBasedParser", "ACTION_VERBS", "RELATION_PHRASES", "tokenize"]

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
    **{(v,): "pick_up" for v in ("lift", "grab", "raise", "take", "grasp", "hoist", "elevate")},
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
#: with no action verb, "I'd like / I want / I need THE X REL THE Y" asks for a placement
DESIRE_WORDS = frozenset({"like", "want", "need", "prefer", "love", "wanna"})
#: "THE X goes / should go / belongs REL THE Y": the object phrase comes before the verb
GO_VERBS = frozenset({"go", "goes", "belong", "belongs"})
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
#: category words that name several library kinds
CATEGORY_WORDS: dict[str, str] = {"fruit": "food", "food": "food", "utensil": "utensil", "cutlery": "utensil",
                                  "silverware": "utensil", "toy": "toy"}
#: words dropped from object phrases
FILLER = frozenset(
    "the a an that this these those my your our his her their some one ones of please kindly carefully gently "
    "slowly quickly now then over down up back again there here object thing item just also so it away 's".split()
)
_IRREGULAR_PLURALS = {"knives": "knife", "boxes": "box", "dishes": "dish", "tomatoes": "tomato", "mice": "mouse",
                      "cereal boxes": "cereal box", "loaves": "loaf"}
_PRONOUNS = frozenset({"it", "them", "that", "this"})


def tokenize(text: str) -> list[str]:
    """Lower-case word tokens; punctuation becomes the token ``","`` (a clause break)."""
    text = text.lower().replace("\u2019", "'")
    text = re.sub(r"\b(i'm|i am|i'd|i would|i'll|let's|it's)\b", " ", text)
    text = re.sub(r"(?<=[a-z])'s\b", " 's", text)  # possessive: a token of its own
    text = re.sub(r"[.,;:!?()\"]", " , ", text)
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
def _object_names(object_id: str) -> frozenset[str]:
    """Every name (lower case, spaces) of a library id or user mesh."""
    from photohoi_bench.objects import get_object

    model = get_object(object_id)
    names = {object_id.lower(), object_id.replace("_", " ").lower(), model.display_name.lower()}
    names.update(s.lower() for s in model.synonyms)
    return frozenset(" ".join(n.replace("-", " ").split()) for n in names)  # as tokenize splits "felt-tip"


@functools.lru_cache(maxsize=256)
def _object_category(object_id: str) -> str:
    from photohoi_bench.objects import get_object

    return get_object(object_id).category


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


@dataclass(frozen=True)
class _Command:
    action: str
    object_tokens: list[str]
    relation: str | None  # None: no relation phrase; "to": generic
    goal_tokens: list[str]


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
        """Eq. vlm_parse, offline: (O_task, tau) from the instruction and the scene objects."""
        cmd = self._split(instruction)
        interaction = self._resolve(cmd.object_tokens, scene, exclude=None, role="object to move", text=instruction)
        relation, goal = cmd.relation, None
        action = cmd.action
        if relation is None:
            if action != "pick_up":
                raise ParseError(f"{instruction!r}: no target relation (on, in, next to, left of, ...) after {action!r}")
            relation = "lifted"
        else:
            if not cmd.goal_tokens:
                raise ParseError(f"{instruction!r}: the relation has no goal object")
            goal = self._resolve(cmd.goal_tokens, scene, exclude=interaction.instance_id, role="goal", text=instruction)
            if relation == "to":
                relation = self._generic_relation(goal)
            if action == "pick_up":
                action = "place"
        task_objects = [interaction.instance_id] + ([goal.instance_id] if goal is not None else [])
        if self.include_obstacles and goal is not None:
            task_objects += self._obstacles(scene, interaction, goal)
        spec = TaskSpec(
            action=action,
            interaction_object=interaction.instance_id,
            relation=relation,
            goal_object=None if relation in GOAL_FREE_RELATIONS else goal.instance_id,
            task_objects=tuple(task_objects),
        )
        logger.debug("parsed %r -> %s", instruction, spec)
        return spec

    # -- sentence structure -----------------------------------------------------------------
    def _find_verb(self, tokens: list[str], start: int = 0) -> tuple[int, str, int] | None:
        """The first command verb: an imperative (base form) if there is one, else an inflected form
        ("would you mind placing ..."), so that "I'm setting the table, lay the knife ..." finds "lay"."""
        for table in (_BASE_VERBS, ACTION_VERBS):
            for i in range(start, len(tokens)):
                m = _match_phrase(tokens, i, table)
                if m is not None:
                    return i, table[m[0]], m[1]
        return None

    def _split(self, text: str) -> _Command:
        tokens = tokenize(text)
        found = self._find_verb(tokens)
        if found is None:
            cmd = self._verbless(tokens)
            if cmd is None:
                raise ParseError(f"{text!r}: no action verb (expected one of put/place/move/pick up/lift/push/...)")
            return cmd
        i, action, n = found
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
        cmd = self._command(action, rest)
        if cmd.relation is None:
            # "Onto the tray, put the can": a relation phrase fronted before the verb
            fronted = self._fronted_goal(tokens[:i])
            if fronted is not None:
                return _Command(action, cmd.object_tokens, *fronted)
        return cmd

    def _command(self, action: str, rest: list[str]) -> _Command:
        """Split ``OBJECT-PHRASE [RELATION GOAL-PHRASE]`` (the tokens after the verb)."""
        # a clause break after the command ends it ("..., please"); leading breaks are dropped
        while rest and rest[0] == ",":
            rest = rest[1:]
        if "," in rest:
            rest = rest[: rest.index(",")]
        for j in range(len(rest)):
            if j == 0:
                continue  # the object phrase comes first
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
            return _Command(cmd.action, cmd.object_tokens, POSSESSIVE_SIDES[side[0]], goal[:k])
        return cmd

    def _fronted_goal(self, preamble: list[str]) -> tuple[str, list[str]] | None:
        """``RELATION GOAL-PHRASE ,`` opening the sentence (before the verb): (relation, goal tokens)."""
        words = list(preamble)
        while words and (words[0] in ("please", "ok", "okay", "now", "so", "and", "hey") or words[0] == ","):
            words = words[1:]
        m = _match_phrase(words, 0, RELATION_PHRASES) if words else None
        if m is None:
            return None
        goal = words[m[1] :]
        if "," in goal:
            goal = goal[: goal.index(",")]
        return (RELATION_PHRASES[m[0]], goal) if goal else None

    def _verbless(self, tokens: list[str]) -> _Command | None:
        """Requests without an action verb, read as ``place``: "I'd like the cup on the tray",
        "the block goes on the tray" / "the spoon should go in the mug"."""
        for k, t in enumerate(tokens):
            if t in GO_VERBS:
                start = max((j + 1 for j in range(k) if tokens[j] == ","), default=0)
                cmd = self._command("place", tokens[start:k] + tokens[k + 1 :])
                # "goes" must be followed by the relation: the object phrase is what precedes it
                if cmd.relation is not None and len(cmd.object_tokens) >= k - start:
                    return cmd
            if t in DESIRE_WORDS:
                cmd = self._command("place", tokens[k + 1 :])
                if cmd.relation is not None:
                    return cmd
        return None

    @staticmethod
    def _generic_relation(goal: SceneObject) -> str:
        from photohoi_bench.objects import get_object

        model = get_object(goal.object_id)
        if model.receptacle and model.placement_relations:
            return model.placement_relations[0]
        return "next_to"

    # -- grounding -----------------------------------------------------------------------------
    def _resolve(self, tokens: list[str], scene: Scene, *, exclude: str | None, role: str, text: str) -> SceneObject:
        # "back" is filler ("put the cup back on ...") except after "the" ("the back mug", "at the back")
        words = [t for k, t in enumerate(tokens) if t != "," and (t not in FILLER or (t in POSITION_WORDS and k > 0 and tokens[k - 1] == "the"))]
        pool = [o for o in scene.objects if o.instance_id != exclude]
        phrase = " ".join(tokens).strip(" ,")
        if not words:
            raise ParseError(f"{text!r}: no {role} named", candidates=tuple(o.instance_id for o in pool))
        head_len, matched = self._match_head(words, pool)
        if head_len == 0:
            # a head noun followed by other words ("the mug for me", "the block at the back"):
            # the trailing colour/size/position words still qualify the head, the rest is dropped
            for end in range(len(words) - 1, 0, -1):
                n, hits = self._match_head(words[:end], pool)
                if n:
                    trailing = [w for w in words[end:] if w in COLOR_WORDS or w in SIZE_WORDS or w in POSITION_WORDS]
                    words = words[: end - n] + trailing + words[end - n : end]
                    head_len, matched = n, hits
                    break
        modifiers = words[: len(words) - head_len]
        if head_len == 0:
            matched = list(pool)
            if not any(w in COLOR_WORDS or w in SIZE_WORDS or w in POSITION_WORDS for w in modifiers):
                names = sorted({n for o in pool for n in (o.object_id.replace("_", " "),)})
                raise ParseError(
                    f"{text!r}: unknown {role} {phrase!r}; the scene has: {', '.join(_describe(o) for o in pool)}"
                    f" (names: {', '.join(names)})",
                    candidates=tuple(o.instance_id for o in pool),
                )
        if not matched:
            raise ParseError(
                f"{text!r}: no {role} matching {phrase!r} in the scene; the scene has: {', '.join(_describe(o) for o in pool)}",
                candidates=tuple(o.instance_id for o in pool),
            )
        candidates = list(matched)
        extremes: list[tuple[str, str]] = []
        for w in modifiers:
            if w in COLOR_WORDS:
                colour = COLOR_WORDS[w]
                kept = [o for o in candidates if o.color == colour or colour in {v.lower() for v in o.attributes.values()}]
                if not kept:
                    raise ParseError(
                        f"{text!r}: no {w} {phrase.split()[-1]} for the {role}; candidates: {', '.join(_describe(o) for o in candidates)}",
                        candidates=tuple(o.instance_id for o in candidates),
                    )
                candidates = kept
            elif w in SIZE_WORDS:
                extremes.append(("size", SIZE_WORDS[w]))
            elif w in POSITION_WORDS:
                extremes.append(POSITION_WORDS[w])
            elif any(w == v.lower() for o in candidates for v in o.attributes.values()):
                candidates = [o for o in candidates if w in {v.lower() for v in o.attributes.values()}]
            else:
                logger.debug("%r: ignoring modifier %r", text, w)
        for quantity, extreme in extremes:
            if len(candidates) > 1:
                candidates = [self._extreme(candidates, scene, quantity, extreme)]
        if len(candidates) > 1:
            raise ParseError(
                f"{text!r}: the {role} {phrase!r} is ambiguous: {', '.join(_describe(o) for o in candidates)}"
                " (say which: a colour, 'bigger'/'smaller', or 'left'/'right'/'front'/'back')",
                candidates=tuple(o.instance_id for o in candidates),
            )
        return candidates[0]

    @staticmethod
    def _match_head(words: list[str], pool: list[SceneObject]) -> tuple[int, list[SceneObject]]:
        """The longest suffix of ``words`` naming objects (not starting with a modifier word)."""
        for n in range(len(words), 0, -1):
            suffix = words[len(words) - n :]
            if n > 1 and (suffix[0] in COLOR_WORDS or suffix[0] in SIZE_WORDS or suffix[0] in POSITION_WORDS):
                continue
            for form in dict.fromkeys((" ".join(suffix), " ".join(suffix[:-1] + [_singular(suffix[-1])]))):
                hits = [o for o in pool if form in _object_names(o.object_id)]
                if not hits and n == 1 and form in CATEGORY_WORDS:
                    hits = [o for o in pool if _object_category(o.object_id) == CATEGORY_WORDS[form]]
                if hits:
                    return n, hits
        return 0, []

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
