"""The paper's metrics, one implementation used by every evaluator (Python and, via files, C++).

Per trajectory, with prediction P = p^_1..p^_T^ and ground truth G = p*_1..p*_T* (start excluded):
  stepwise  = (1 / max(T^, T*)) * sum_{t <= min(T^, T*)} [p^_t == p*_t]     (1.0 when both are empty)
  precision = |set(P) & set(G)| / |set(P)|,  recall = |set(P) & set(G)| / |set(G)|,  F1 = 2PR / (P + R)
              (an empty set gives 0 for the ratio it divides)
  valid     = legal w.r.t. the decoder's masks (the paper's Valid Path Percent): every step, from the
              start on, is unit-adjacent, every cell is inside the lattice box and, when the scene's
              free mask is given, every cell is free (in Omega and clear of the inflated obstacles)
  collision_free = every cell is a free cell of the scene (the free-space part of valid alone)
  success   = valid and visits the waypoints in order and ends on the final one
  length_ratio = T^ / T* over successes
Averages are macro (over trajectories). Error profile of the first divergence (paper's E1-E3):
  E1 truncation: P is a strict prefix of G;  E2 swap: P exchanges two consecutive moves of G at the
  divergence;  E3 nudge: another valid neighbour is taken at the divergence, yet the path succeeds.
"""
from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from .lattice import DEFAULT_SPEC, LatticeSpec

Cell = tuple[int, int, int]


def _cells(path) -> list[Cell]:
    return [tuple(int(v) for v in c) for c in path]  # type: ignore[misc]


def stepwise_accuracy(pred, gt) -> float:
    p, g = _cells(pred), _cells(gt)
    denom = max(len(p), len(g))
    if denom == 0:
        return 1.0
    return sum(1 for a, b in zip(p, g) if a == b) / denom


def precision_recall_f1(pred, gt) -> tuple[float, float, float]:
    sp, sg = set(_cells(pred)), set(_cells(gt))
    inter = len(sp & sg)
    prec = inter / len(sp) if sp else 0.0
    rec = inter / len(sg) if sg else 0.0
    f1 = 2 * prec * rec / (prec + rec) if prec + rec > 0 else 0.0
    return prec, rec, f1


def is_valid(start, pred, free: np.ndarray | None = None, spec: LatticeSpec = DEFAULT_SPEC) -> bool:
    """Every move unit-adjacent, every cell in the lattice box and (free given) a free cell."""
    if not is_collision_free(pred, free, spec):
        return False
    prev = tuple(start)
    for c in _cells(pred):
        if not spec.in_bounds(c):
            return False
        if sum(abs(a - b) for a, b in zip(prev, c)) != 1:
            return False
        prev = c
    return True


def is_collision_free(pred, free: np.ndarray | None, spec: LatticeSpec = DEFAULT_SPEC) -> bool:
    if free is None:
        return True
    for c in _cells(pred):
        if not spec.in_bounds(c) or not free[spec.index(c)]:
            return False
    return True


def visits_waypoints(pred, waypoints: Sequence[Sequence[int]]) -> bool:
    """Waypoints visited in order (as a subsequence) and the path ends on the last one."""
    p = _cells(pred)
    wps = [tuple(int(v) for v in w) for w in waypoints]
    if not wps:
        return not p
    if not p or p[-1] != wps[-1]:
        return False
    k = 0
    for c in p:
        if k < len(wps) and c == wps[k]:
            k += 1
    return k == len(wps)


def error_type(start, pred, gt, success: bool) -> str:
    """Category of the first divergence: none | E1 | E2 | E3 | other."""
    p, g = _cells(pred), _cells(gt)
    if p == g:
        return "none"
    t = 0
    while t < min(len(p), len(g)) and p[t] == g[t]:
        t += 1
    if t == len(p) and len(p) < len(g):
        return "E1"
    if t < len(p) and t + 1 < len(g) and t + 1 < len(p):
        prev = tuple(start) if t == 0 else p[t - 1]
        gm0 = tuple(b - a for a, b in zip(prev, g[t]))
        gm1 = tuple(b - a for a, b in zip(g[t], g[t + 1]))
        pm0 = tuple(b - a for a, b in zip(prev, p[t]))
        pm1 = tuple(b - a for a, b in zip(p[t], p[t + 1]))
        if pm0 == gm1 and pm1 == gm0 and p[t + 1] == g[t + 1]:
            return "E2"
    return "E3" if success else "other"


def score_trajectory(start, waypoints, pred, gt, free=None, spec: LatticeSpec = DEFAULT_SPEC) -> dict:
    acc = stepwise_accuracy(pred, gt)
    prec, rec, f1 = precision_recall_f1(pred, gt)
    valid = is_valid(start, pred, free, spec)
    cfree = is_collision_free(pred, free, spec)
    success = valid and visits_waypoints(pred, waypoints)
    return {"stepwise": acc, "precision": prec, "recall": rec, "f1": f1, "valid": valid,
            "collision_free": cfree, "success": success,
            "length_ratio": (len(pred) / len(gt)) if (success and len(gt)) else None,
            "error": error_type(start, pred, gt, success)}


def aggregate(scores: Iterable[dict]) -> dict:
    scores = list(scores)
    n = len(scores)
    if n == 0:
        return {"n": 0}
    mean = lambda k: float(np.mean([float(s[k]) for s in scores]))  # noqa: E731
    ratios = [s["length_ratio"] for s in scores if s["length_ratio"] is not None]
    errors = {k: sum(1 for s in scores if s["error"] == k) for k in ("E1", "E2", "E3", "other")}
    return {"n": n, "stepwise_accuracy": mean("stepwise"), "precision": mean("precision"),
            "recall": mean("recall"), "f1": mean("f1"), "valid_rate": mean("valid"),
            "collision_free_rate": mean("collision_free"), "success_rate": mean("success"),
            "length_ratio": float(np.mean(ratios)) if ratios else None,
            "exact_match_rate": float(np.mean([s["error"] == "none" for s in scores])),
            "errors": errors}
