"""Baseline planners evaluated beside the model in the same run and table.

- expert: the corpus's own planner (exact shortest paths; the optimum, metrics = 1 by definition)
- masked greedy heuristic: at each step the legal (free, in-bounds) neighbour that most reduces the
  Manhattan distance to the current waypoint, ties by move priority, never revisiting a cell of the
  current segment; it stops when stuck or at T_max. It sees exactly the mask the model sees.
"""
from __future__ import annotations

import numpy as np

from .lattice import DEFAULT_SPEC, MOVES, LatticeSpec, manhattan


def greedy_heuristic(free: np.ndarray, start, waypoints, t_max: int = 256,
                     spec: LatticeSpec = DEFAULT_SPEC) -> list[list[int]]:
    cur = tuple(start)
    path: list[list[int]] = []
    for wp in waypoints:
        goal = tuple(wp["cell"] if isinstance(wp, dict) else wp)
        seen = {cur}
        while cur != goal and len(path) < t_max:
            best, best_d = None, None
            for m in MOVES:
                v = (cur[0] + m[0], cur[1] + m[1], cur[2] + m[2])
                if v in seen or not spec.in_bounds(v) or not free[spec.index(v)]:
                    continue
                d = manhattan(v, goal)
                if best_d is None or d < best_d:
                    best, best_d = v, d
            if best is None:
                return path
            path.append(list(best))
            seen.add(best)
            cur = best
        if cur != goal:
            return path
    return path
