"""Why a decoded path misses the expert's: the first divergence, judged on its task segment.

The paper's E3 ("another valid neighbour at the divergence, yet a success") lumps together a
longer detour and an equally short path that only orders its turns differently. For a success
that diverges at step t inside segment k (start or waypoint k-1 -> waypoint k, arrivals counted in
task order as `metrics.visits_waypoints` does), compare the two paths from the last shared cell to
their arrival at waypoint k:
  longer / shorter                 more / fewer steps than the expert on that segment;
  equal_length_more_turns          as short, with more changes of direction (the expert keeps the
                                   fewest turns among shortest paths: pathformer.expert);
  equal_length_same_turns          as short and as straight: only the move-priority tie-break
                                   differs;
  equal_length_fewer_turns         cannot happen against an exact expert (counted as a check).
Turns include the move that arrived at the last shared cell (the heading both paths carry).
Other outcomes: exact (no divergence), failed (not a success), other (a success whose divergence
is after the expert's last waypoint arrival, e.g. it ends early; kept for completeness).
"""
from __future__ import annotations

import json
from collections import Counter
from typing import Sequence

from .corpus import load_scenes, load_trajectories
from .metrics import _cells, score_trajectory

KINDS = ("exact", "failed", "longer", "shorter", "equal_length_more_turns",
         "equal_length_same_turns", "equal_length_fewer_turns", "other")


def _arrivals(path: list, waypoints: list) -> list[int]:
    """Index in `path` at which each waypoint is reached, in task order (-1 = never)."""
    out, k = [], 0
    for i, c in enumerate(path):
        if k < len(waypoints) and c == waypoints[k]:
            out.append(i)
            k += 1
    return out + [-1] * (len(waypoints) - len(out))


def _turns(cells: list) -> int:
    moves = [tuple(b - a for a, b in zip(u, v)) for u, v in zip(cells, cells[1:])]
    return sum(1 for x, y in zip(moves, moves[1:]) if x != y)


def classify_miss(start: Sequence[int], waypoints: Sequence[Sequence[int]], pred, gt,
                  success: bool) -> str:
    """One of KINDS for a decoded path `pred` against the expert's `gt` (start excluded)."""
    p, g = _cells(pred), _cells(gt)
    if p == g:
        return "exact"
    if not success:
        return "failed"
    wps = [tuple(int(v) for v in w) for w in waypoints]
    t = 0
    while t < min(len(p), len(g)) and p[t] == g[t]:
        t += 1
    ga, pa = _arrivals(g, wps), _arrivals(p, wps)
    k = next((i for i, a in enumerate(ga) if a >= t), None)
    if k is None or pa[k] < t:
        return "other"
    head = [tuple(start)] + g[:t]          # shared cells, start included
    lead = head[-2:]                        # last shared cell and the one before (the heading)
    seg_g, seg_p = lead + g[t:ga[k] + 1], lead + p[t:pa[k] + 1]
    if len(seg_p) != len(seg_g):
        return "longer" if len(seg_p) > len(seg_g) else "shorter"
    tg, tp = _turns(seg_g), _turns(seg_p)
    if tp > tg:
        return "equal_length_more_turns"
    return "equal_length_same_turns" if tp == tg else "equal_length_fewer_turns"


def _read_predictions(predictions, known, corpus):
    """The records of a predictions.jsonl, each of which must name a trajectory id in `known`."""
    with open(predictions) as f:
        for line in f:
            if not line.strip():
                continue
            d = json.loads(line)
            if not isinstance(d, dict) or "id" not in d or not isinstance(d.get("pred"), list):
                raise ValueError(f"{predictions}: a line without an id and a pred list: {line.strip()[:80]}")
            if d["id"] not in known:
                raise ValueError(f"{predictions}: trajectory id {d['id']} is not in corpus {corpus}")
            yield d


def miss_profile(corpus, predictions) -> dict:
    """Counts of KINDS over a `pathformer eval` predictions.jsonl of trajectories of `corpus`."""
    recs = {r["id"]: r for r in load_trajectories(corpus, "all")}
    free, _ = load_scenes(corpus)
    counts: Counter = Counter()
    n = 0
    for d in _read_predictions(predictions, recs, corpus):
        r = recs[d["id"]]
        wps = [w["cell"] for w in r["waypoints"]]
        s = score_trajectory(r["start"], wps, d["pred"], r["path"], free[r["scene"]])
        counts[classify_miss(r["start"], wps, d["pred"], r["path"], s["success"])] += 1
        n += 1
    return {"n": n, "predictions": str(predictions), **{k: counts.get(k, 0) for k in KINDS}}

