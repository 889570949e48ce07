"""The expert planner: deterministic shortest 6-connected paths on the free cells.

Between two cells the expert returns, among all shortest paths, one with the fewest direction
changes; remaining ties are broken step by step by the fixed move priority of `lattice.MOVES`
(+z rise, +x, -x, +y, -y, -z descend). So paths rise before they travel, travel x before y, and
descend last, and the result is a pure function of (free mask, start, goal).

Algorithm (numba, O(cells) per segment):
  1. BFS from the goal over free cells until the start's layer is complete -> dist_to_goal.
  2. The shortest-path DAG from the start: u -> v when v = u + move and dist[v] = dist[u] - 1.
  3. Backward DP on that DAG: turns[u, h] = fewest direction changes from u to the goal when the
     move that arrived at u had heading h.
  4. Forward greedy: from the start take the move minimising (turn now + turns[v, m]), ties by priority.
"""
from __future__ import annotations

from typing import Sequence

import numba
import numpy as np

from .lattice import DEFAULT_SPEC, LatticeSpec

_INF16 = 30000


@numba.njit(cache=True)
def _neighbour(f, m, sx, sy, sz):
    """Flat index of f moved by MOVES[m], or -1 when it leaves the lattice box."""
    k = f % sz
    j = (f // sz) % sy
    i = f // (sz * sy)
    if m == 0:
        return f + 1 if k + 1 < sz else -1
    if m == 1:
        return f + sy * sz if i + 1 < sx else -1
    if m == 2:
        return f - sy * sz if i > 0 else -1
    if m == 3:
        return f + sz if j + 1 < sy else -1
    if m == 4:
        return f - sz if j > 0 else -1
    return f - 1 if k > 0 else -1


@numba.njit(cache=True)
def _bfs_to(free, start, goal, sx, sy, sz, dist, queue):
    """dist[c] = steps from c to goal (BFS from goal), stopping once start's layer is done."""
    n = free.shape[0]
    for c in range(n):
        dist[c] = -1
    head = 0
    tail = 0
    dist[goal] = 0
    queue[tail] = goal
    tail += 1
    limit = -1
    while head < tail:
        u = queue[head]
        head += 1
        du = dist[u]
        if limit >= 0 and du >= limit:
            break
        for m in range(6):
            v = _neighbour(u, m, sx, sy, sz)
            if v >= 0 and free[v] and dist[v] < 0:
                dist[v] = du + 1
                queue[tail] = v
                tail += 1
                if v == start:
                    limit = du + 1
    return dist[start]


@numba.njit(cache=True)
def _plan(free, start, goal, sx, sy, sz, dist, queue, turns, order, mark, h0):
    if start == goal:
        return np.empty(0, dtype=np.int64)
    if not free[start] or not free[goal]:
        return np.full(1, -1, dtype=np.int64)
    length = _bfs_to(free, start, goal, sx, sy, sz, dist, queue)
    if length < 0:
        return np.full(1, -1, dtype=np.int64)
    # Corridor: cells on some shortest path, in BFS order from the start.
    head = 0
    tail = 0
    order[tail] = start
    tail += 1
    mark[start] = True
    while head < tail:
        u = order[head]
        head += 1
        for m in range(6):
            v = _neighbour(u, m, sx, sy, sz)
            if v >= 0 and free[v] and dist[v] == dist[u] - 1 and not mark[v]:
                mark[v] = True
                order[tail] = v
                tail += 1
    # Backward DP over the corridor (goal side first).
    for idx in range(tail - 1, -1, -1):
        u = order[idx]
        if u == goal:
            for h in range(6):
                turns[u, h] = 0
            continue
        for h in range(6):
            best = _INF16
            for m in range(6):
                v = _neighbour(u, m, sx, sy, sz)
                if v >= 0 and free[v] and dist[v] == dist[u] - 1:
                    c = turns[v, m] + (1 if m != h else 0)
                    if c < best:
                        best = c
            turns[u, h] = best
    # Forward greedy with priority tie-break.
    path = np.empty(length, dtype=np.int64)
    u = start
    h = h0
    for t in range(length):
        best = _INF16
        best_m = -1
        best_v = -1
        for m in range(6):
            v = _neighbour(u, m, sx, sy, sz)
            if v >= 0 and free[v] and dist[v] == dist[u] - 1:
                c = turns[v, m] + (1 if (h >= 0 and m != h) else 0)
                if c < best:
                    best = c
                    best_m = m
                    best_v = v
        path[t] = best_v
        u = best_v
        h = best_m
    for idx in range(tail):
        mark[order[idx]] = False
    return path


class Expert:
    """Reusable expert for one lattice; buffers are allocated once per instance."""

    def __init__(self, spec: LatticeSpec = DEFAULT_SPEC):
        self.spec = spec
        n = spec.num_cells
        self._dist = np.empty(n, dtype=np.int32)
        self._queue = np.empty(n, dtype=np.int64)
        self._turns = np.empty((n, 6), dtype=np.int16)
        self._order = np.empty(n, dtype=np.int64)
        self._mark = np.zeros(n, dtype=np.bool_)

    def plan_flat(self, free_flat: np.ndarray, start: int, goal: int, heading: int = -1) -> np.ndarray | None:
        """heading: the move that arrived at `start` (0..5), so that a turn at the first step
        counts (-1 = none: a fresh segment). With the heading of the path so far, the plan from
        any cell of an expert path continues that path (the forward pass is Markov in the cell
        and the heading)."""
        sx, sy, sz = self.spec.shape
        p = _plan(free_flat, start, goal, sx, sy, sz, self._dist, self._queue, self._turns,
                  self._order, self._mark, heading)
        if p.size == 1 and p[0] < 0:
            return None
        return p

    def plan(self, free: np.ndarray, start: Sequence[int], goal: Sequence[int],
             heading: int = -1) -> list[tuple[int, int, int]] | None:
        """Shortest path start -> goal (start excluded, goal included) or None if unreachable."""
        if not (self.spec.in_bounds(start) and self.spec.in_bounds(goal)):
            return None
        flat = np.ascontiguousarray(free, dtype=np.bool_).reshape(-1)
        p = self.plan_flat(flat, self.spec.flat(start), self.spec.flat(goal), heading)
        if p is None:
            return None
        return [self.spec.unflat(f) for f in p]

    def distance(self, free: np.ndarray, start: Sequence[int], goal: Sequence[int]) -> int:
        """Shortest-path length in steps, -1 if unreachable."""
        sx, sy, sz = self.spec.shape
        flat = np.ascontiguousarray(free, dtype=np.bool_).reshape(-1)
        s, g = self.spec.flat(start), self.spec.flat(goal)
        if s == g:
            return 0
        if not (flat[s] and flat[g]):
            return -1
        return int(_bfs_to(flat, s, g, sx, sy, sz, self._dist, self._queue))
