"""The expert: shortest paths, fewest turns, the documented priority, unreachable requests."""
import itertools

import numpy as np

from pathformer.expert import Expert
from pathformer.lattice import DEFAULT_SPEC as S
from pathformer.lattice import manhattan


def bfs_len(free, a, b):
    """Slow reference: plain BFS over a dict."""
    from collections import deque
    seen = {tuple(a): 0}
    q = deque([tuple(a)])
    while q:
        u = q.popleft()
        if u == tuple(b):
            return seen[u]
        for m in ((0, 0, 1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, -1)):
            v = (u[0] + m[0], u[1] + m[1], u[2] + m[2])
            if S.in_bounds(v) and free[S.index(v)] and v not in seen:
                seen[v] = seen[u] + 1
                q.append(v)
    return -1


def turns(start, path):
    cells = [tuple(start)] + [tuple(c) for c in path]
    moves = [tuple(b - a for a, b in zip(p, q)) for p, q in zip(cells, cells[1:])]
    return sum(1 for a, b in zip(moves, moves[1:]) if a != b)


def test_free_space_order_rise_x_y_descend():
    free = np.ones(S.shape, dtype=bool)
    e = Expert()
    p = e.plan(free, (0, 0, 5), (3, 2, 1))
    moves = [tuple(b - a for a, b in zip(u, v)) for u, v in zip([(0, 0, 5)] + p, p)]
    assert moves == [(1, 0, 0)] * 3 + [(0, 1, 0)] * 2 + [(0, 0, -1)] * 4
    p = e.plan(free, (0, 0, 1), (-2, -1, 4))
    moves = [tuple(b - a for a, b in zip(u, v)) for u, v in zip([(0, 0, 1)] + p, p)]
    assert moves == [(0, 0, 1)] * 3 + [(-1, 0, 0)] * 2 + [(0, -1, 0)]


def test_wall_detour_is_shortest_with_fewest_turns():
    free = np.ones(S.shape, dtype=bool)
    # a wall at x = 2 for y in [-5, 5], all heights up to 10
    for y, z in itertools.product(range(-5, 6), range(0, 11)):
        free[S.index((2, y, z))] = False
    e = Expert()
    a, b = (0, 0, 3), (4, 0, 3)
    p = e.plan(free, a, b)
    assert len(p) == bfs_len(free, a, b) > manhattan(a, b)
    assert all(free[S.index(c)] for c in p)
    assert all(manhattan(u, v) == 1 for u, v in zip([a] + p, p))
    # around the wall's end (16 steps) beats over it (20); 3 straight runs = 2 turns; +y before -y
    assert len(p) == 16 and turns(a, p) == 2 and p[0] == (0, 1, 3)


def test_random_obstacles_match_reference_bfs():
    rng = np.random.default_rng(3)
    e = Expert()
    for _ in range(20):
        free = rng.random(S.shape) > 0.25
        a = tuple(int(v) for v in np.argwhere(free)[rng.integers(free.sum())] + [S.x_min, S.y_min, S.z_min])
        b = tuple(int(v) for v in np.argwhere(free)[rng.integers(free.sum())] + [S.x_min, S.y_min, S.z_min])
        ref = bfs_len(free, a, b)
        p = e.plan(free, a, b)
        if ref < 0:
            assert p is None
        else:
            assert p is not None and len(p) == ref and (not p or tuple(p[-1]) == b)
            assert all(free[S.index(c)] for c in p)


def test_unreachable_and_blocked_requests():
    free = np.ones(S.shape, dtype=bool)
    free[S.index((5, 5, 5))] = False
    e = Expert()
    assert e.plan(free, (0, 0, 0), (5, 5, 5)) is None        # goal occupied
    enclosed = np.zeros(S.shape, dtype=bool)
    enclosed[S.index((0, 0, 0))] = True
    enclosed[S.index((3, 0, 0))] = True
    assert e.plan(enclosed, (0, 0, 0), (3, 0, 0)) is None    # no connection
    assert e.distance(enclosed, (0, 0, 0), (3, 0, 0)) == -1
    assert e.plan(free, (0, 0, 0), (99, 0, 0)) is None       # out of the lattice
    assert e.plan(free, (1, 1, 1), (1, 1, 1)) == []
