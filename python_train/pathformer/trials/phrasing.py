"""Instructions as people write them, generated for a scene: the styles of the held-out rows of
tests/data/phrasings.tsv (synonyms, colour / side / size / anchor / ordinal qualifiers, several
sentence forms, politeness, title case), filled in with the scene's objects.

The generator knows which object it means (the twin's truth) and only says something that names
exactly that object with a clear margin: a qualifier is used only when it separates the target
from every other object of its class by well over the grounding's own margin (20 mm, volume
ratio 1.15), so a refusal or a wrong pick is the system's, not the sentence's.
"""
from __future__ import annotations

import numpy as np

# Words people use for each class (docs/language.md lists what the parser maps onto a class).
NOUNS = {
    "smartphone": ("phone", "smartphone", "mobile", "cell phone", "mobile phone"),
    "cup": ("cup", "mug", "coffee mug"),
    "can": ("can", "tin", "soda can"),
    "cube": ("cube", "block"),
    "box": ("box", "carton"),
    "book": ("book", "notebook"),
    "bottle": ("bottle", "water bottle"),
    "kettle": ("kettle",),
    "cereal": ("cereal box",),
    "board": ("cutting board", "board"),
}
BINS = ("container", "bin", "box", "tray", "basket")
# "box" after in / into / to names the container (docs/language.md): an anchor ("next to the box")
# or a bin beside a box target is never called that.
ANCHOR_NOUNS = {k: tuple(w for w in v if w != "box") for k, v in NOUNS.items()}
SIDE_MARGIN_M = 0.05        # a side / nearest / ordinal qualifier: the target beats the next by this
ANCHOR_MARGIN_M = 0.05      # "the cup nearest the bottle": nearest by this much
SIZE_RATIO = 1.4            # "the smallest cube": volume ratio over the next
ORDINALS = {1: "first", 2: "second", 3: "third", 4: "fourth"}
# Relations of a table placement and the base-frame direction they point to from the anchor, with
# the speaker standing behind the arm facing +x (GroundingConfig's default): left = +y, front = -x.
RELATIONS = {"next to": None, "beside": None, "left of": (0.0, 1.0), "right of": (0.0, -1.0),
             "in front of": (-1.0, 0.0), "behind": (1.0, 0.0)}


def _xy(o) -> np.ndarray:
    return np.asarray(o["centre_m"][:2], float)


def _volume(o) -> float:
    s = o["size_m"]
    return float(np.pi * s[0] ** 2 * s[1]) if o["shape"] == "cylinder" else float(s[0] * s[1] * s[2])


def _margin_extreme(values: list[float], i: int, largest: bool) -> float:
    """How far values[i] leads every other value (negative: it does not lead)."""
    others = [v for k, v in enumerate(values) if k != i]
    if not others:
        return np.inf
    return values[i] - max(others) if largest else min(others) - values[i]


def target_phrases(objects: list[dict], colours: list[str], t: int) -> list[tuple[str, str]]:
    """Every way to name object t uniquely: (kind, phrase with {n} for the noun). kind is "plain",
    "colour", "side", "size", "anchor" or "ordinal"."""
    tgt = objects[t]
    same = [k for k, o in enumerate(objects) if o["label"] == tgt["label"]]
    out: list[tuple[str, str]] = []
    if len(same) == 1:
        out.append(("plain", "the {n}"))
        out.append(("colour", f"the {colours[t]} {{n}}"))
        return out
    if sum(colours[k] == colours[t] for k in same) == 1:
        out.append(("colour", f"the {colours[t]} {{n}}"))
    xy = {k: _xy(objects[k]) for k in same}
    i = same.index(t)
    sides = {"the left {n}": ([xy[k][1] for k in same], True), "the right {n}": ([xy[k][1] for k in same], False),
             "the front {n}": ([xy[k][0] for k in same], False),
             "the nearest {n}": ([float(np.hypot(*xy[k])) for k in same], False),
             "the farthest {n}": ([float(np.hypot(*xy[k])) for k in same], True)}
    for phrase, (vals, largest) in sides.items():
        if _margin_extreme(vals, i, largest) >= SIDE_MARGIN_M:
            out.append(("side", phrase))
    vols = [_volume(objects[k]) for k in same]
    if max(v for k, v in enumerate(vols) if k != i) * SIZE_RATIO <= vols[i]:
        out.append(("size", "the biggest {n}"))
    if min(v for k, v in enumerate(vols) if k != i) >= SIZE_RATIO * vols[i]:
        out.append(("size", "the smallest {n}"))
    for a, anc in enumerate(objects):
        if anc["label"] == tgt["label"] or anc["label"] not in NOUNS or \
                sum(o["label"] == anc["label"] for o in objects) != 1:
            continue
        d = [float(np.linalg.norm(xy[k] - _xy(anc))) for k in same]
        word = ANCHOR_NOUNS[anc["label"]][0]
        if _margin_extreme(d, i, False) >= ANCHOR_MARGIN_M:
            out.append(("anchor", f"the {{n}} nearest the {word}"))
            out.append(("anchor", f"the {{n}} closest to the {word}"))
        if _margin_extreme(d, i, True) >= ANCHOR_MARGIN_M:
            out.append(("anchor", f"the {{n}} farthest from the {word}"))
    if 3 <= len(same) <= 4:
        for side, key, ascending in (("left", 1, False), ("right", 1, True)):
            order = sorted(same, key=lambda k: xy[k][key], reverse=not ascending)
            gaps = np.abs(np.diff([xy[k][key] for k in order]))
            if gaps.min() >= SIDE_MARGIN_M:
                r = order.index(t) + 1
                if 1 < r < len(order):
                    out.append(("ordinal", f"the {ORDINALS[r]} {{n}} from the {side}"))
                elif r == len(order):
                    out.append(("ordinal", f"the last {{n}} from the {side}"))
    return out


def _title(s: str) -> str:
    return " ".join(w[:1].upper() + w[1:] for w in s.split())


def instruction(rng: np.random.Generator, objects: list[dict], colours: list[str], t: int,
                dest: dict) -> tuple[str, str] | None:
    """One instruction picking objects[t] and placing it at dest ({"kind": "container"} |
    {"kind": "table"} | {"kind": "relation", "relation": ..., "anchor": index}), or None when t
    cannot be named uniquely. Returns (text, qualifier kind)."""
    phrases = target_phrases(objects, colours, t)
    if not phrases:
        return None
    kind, ph = phrases[int(rng.integers(len(phrases)))]
    label = objects[t]["label"]
    o = ph.format(n=NOUNS[label][int(rng.integers(len(NOUNS[label])))])
    if dest["kind"] == "container":
        bins = [w for w in BINS if not (w == "box" and label == "box")]
        b = bins[int(rng.integers(len(bins)))]
        forms = [f"put {o} in the {b}", f"pick up {o} and drop it in the {b}", f"take {o} and put it in the {b}",
                 f"move {o} into the {b}", f"please put {o} in the {b}", f"pick up {o}, then put it in the {b}",
                 f"could you put {o} into the {b}", f"pick {o} then put it in the {b}"]
        if kind == "plain":
            forms.append(f"pickup {label} > place in container")   # the paper's form
    elif dest["kind"] == "table":
        forms = [f"put {o} on the table", f"pick up {o} and place it on the table", f"move {o} to the table"]
    else:
        anc = objects[dest["anchor"]]["label"]
        a = "the " + ANCHOR_NOUNS[anc][int(rng.integers(len(ANCHOR_NOUNS[anc])))]
        rel = dest["relation"]
        where = {"next to": f"next to {a}", "beside": f"beside {a}", "left of": f"to the left of {a}",
                 "right of": f"to the right of {a}", "in front of": f"in front of {a}", "behind": f"behind {a}"}[rel]
        forms = [f"place {o} {where}", f"put {o} {where}", f"move {o} {where}", f"take {o} and place it {where}",
                 f"pick {o} then put it {where}"]
    text = forms[int(rng.integers(len(forms)))]
    if rng.random() < 0.05:
        text = _title(text)
    return text, kind
