"""The parser's object lexicon: every word a person may use for an object, with how strongly it names it.

Built from the object library (ids, display names, synonyms, categories) plus a small English
table of everyday words that the library does not list (:data:`EVERYDAY_NAMES`), and resolved
against the objects actually present in the scene (scene-grounded resolution): a weaker name
counts only where no stronger one names something in the scene.

Name strengths (:class:`NameMatch` ``strength``; a reading's score is the product over its parts):

- :data:`EXACT` - the library id, display name or a library synonym ("mug", "coffee mug").
- :data:`NEAR` - a word people use for this kind that the library does not list, or that names a
  neighbouring kind ("the cup" for a mug, "the trash can" for a bin, "the pen" for a marker,
  "box" as the head of "cereal box" / "storage box").
- :data:`CATEGORY` - a category word ("my fruit", "the utensil", "the drink", "the toy").
- :data:`GENERIC` - "one", "thing", "object": any object, only with a colour/size/position word.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

#: strength of a library name (id, display name, synonym)
EXACT = 1.0
#: strength of an everyday word or a neighbouring kind's name (EVERYDAY_NAMES, NEIGHBOUR_KINDS)
NEAR = 0.7
#: strength of a category word (CATEGORY_WORDS)
CATEGORY = 0.6
#: strength of a generic head ("the yellow one"); needs a colour, size or position word
GENERIC = 0.5

#: everyday words for library kinds that the library's synonyms do not list (English usage;
#: several name more than one kind: "box", "dish", "container" - the scene decides)
EVERYDAY_NAMES: dict[str, tuple[str, ...]] = {
    "mug": ("teacup", "tea cup", "coffee cup"),
    "cup": ("glass", "beaker", "drinking glass", "paper cup"),
    "bowl": ("dish", "basin", "salad bowl", "mixing bowl"),
    "plate": ("saucer", "platter", "side plate", "dish"),
    "tray": ("platter", "serving board", "board", "tea tray"),
    "bin": ("trash can", "trash", "trash bin", "trashcan", "garbage can", "garbage bin", "garbage", "rubbish bin",
            "rubbish", "waste bin", "wastebasket", "waste basket", "wastepaper basket", "dustbin", "bucket", "pail",
            "crate", "hamper", "box", "tote"),
    "bottle": ("flask", "water", "thermos", "drink bottle"),
    "can": ("tin", "tin can", "soda", "pop can", "coke", "cola", "soda tin"),
    "jar": ("pot", "jam", "honey jar", "pickle jar"),
    "cereal_box": ("box", "packet", "carton", "cereal packet", "pack"),
    "banana": (),
    "apple": (),
    "orange": ("tangerine", "mandarin", "clementine", "satsuma"),
    "knife": ("blade", "butter knife", "steak knife"),
    "spoon": ("teaspoon", "ladle", "scoop"),
    "spatula": ("scraper", "fish slice", "flipper spatula"),
    "sponge": ("scrubber", "scourer", "sponge pad", "scrub pad"),
    "remote": ("controller", "zapper", "remote controller"),
    "block": ("brick", "lego", "toy cube", "building brick"),
    "marker": ("pen", "sharpie", "highlighter", "felt tip", "marker pen", "texta"),
}

#: kinds whose library names people use for each other (a mug called "the cup" and back)
NEIGHBOUR_KINDS: dict[str, tuple[str, ...]] = {"mug": ("cup",), "cup": ("mug",)}

#: category words -> the library categories, or the library kinds, they cover
CATEGORY_WORDS: dict[str, frozenset[str]] = {
    **{w: frozenset({"food"}) for w in ("fruit", "food", "snack", "produce")},
    **{w: frozenset({"utensil"}) for w in ("utensil", "cutlery", "silverware", "flatware", "implement")},
    **{w: frozenset({"toy"}) for w in ("toy", "plaything")},
    **{w: frozenset({"tool"}) for w in ("tool", "stationery")},
    **{w: frozenset({"bottle", "can"}) for w in ("drink", "beverage")},
    **{w: frozenset({"plate", "bowl", "mug", "cup", "tray"}) for w in ("crockery", "dishware", "tableware")},
    **{w: frozenset({"receptacle"}) for w in ("receptacle", "holder", "vessel")},
}

#: heads that name any object; they need a colour, size or position word ("the yellow one")
GENERIC_HEADS = frozenset({"one", "ones", "thing", "things", "object", "objects", "item", "items", "stuff", "piece"})


@dataclass(frozen=True)
class NameMatch:
    """How a name refers to a library kind: its strength and why (for the parse's explanation)."""

    strength: float
    reason: str


def _norm(name: str) -> str:
    """Lower case, single spaces, hyphens and underscores as spaces (as the tokenizer splits them)."""
    return " ".join(name.lower().replace("-", " ").replace("_", " ").split())


@functools.lru_cache(maxsize=256)
def kind_names(object_id: str) -> dict[str, NameMatch]:
    """Every name of library kind (or user mesh) ``object_id``: normalised name -> NameMatch."""
    from photohoi_bench.objects import get_object

    model = get_object(object_id)
    names: dict[str, NameMatch] = {}

    def add(name: str, strength: float, reason: str) -> None:
        n = _norm(name)
        if n and (n not in names or names[n].strength < strength):
            names[n] = NameMatch(strength, reason)

    exact = [object_id, model.display_name, *model.synonyms]
    for n in exact:
        add(n, EXACT, "its name" if _norm(n) in (_norm(object_id), _norm(model.display_name)) else "one of its library synonyms")
    # the head noun of a multi-word name: "storage box" -> "box", "felt-tip pen" -> "pen"
    for n in exact:
        words = _norm(n).split()
        if "of" in words:  # "box of cereal" -> "box"
            words = words[: words.index("of")]
        if len(words) > 1:
            add(words[-1], NEAR, f"the head noun of its name {n!r}")
    names.setdefault(object_id.lower(), NameMatch(EXACT, "its id"))  # "cereal_box" as typed
    base = object_id.split(":", 1)[0] if ":" in object_id else object_id
    for n in EVERYDAY_NAMES.get(base, ()):
        add(n, NEAR, f"an everyday word for a {model.display_name}")
    for other in NEIGHBOUR_KINDS.get(base, ()):
        om = get_object(other)
        for n in (other, om.display_name, *om.synonyms):
            add(n, NEAR, f"a {om.display_name}'s name, often used for a {model.display_name}")
    return names


@functools.lru_cache(maxsize=256)
def kind_categories(object_id: str) -> frozenset[str]:
    """The category words that cover ``object_id`` (by library category, kind, or receptacle)."""
    from photohoi_bench.objects import get_object

    model = get_object(object_id)
    tags = {model.category, object_id}
    if model.receptacle:
        tags.add("receptacle")
    return frozenset(w for w, covered in CATEGORY_WORDS.items() if covered & tags)


@functools.lru_cache(maxsize=1)
def library_names() -> frozenset[str]:
    """Every name any library kind answers to (at any strength), for finding the head of a phrase."""
    from photohoi_bench.objects import OBJECT_IDS

    out: set[str] = set(CATEGORY_WORDS) | set(GENERIC_HEADS)
    for oid in OBJECT_IDS:
        out.update(kind_names(oid))
    return frozenset(out)


def name_match(object_id: str, name: str) -> NameMatch | None:
    """How strongly ``name`` (normalised) names kind ``object_id``; None if it does not."""
    hit = kind_names(object_id).get(name)
    if hit is not None:
        return hit
    if name in CATEGORY_WORDS and name in kind_categories(object_id):
        return NameMatch(CATEGORY, "a category word that covers it")
    return None
