"""The research script python_train/experiments/value_cnn.py (session 30's map-wide value): its
occupancy-free bound is the expert's exact cost on an open lattice and never above it in clutter,
its L-route line tests equal a slow loop over their definition, and the network reads a wall
between the cell and the goal (the same state with and without it gets different values)."""
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "python_train" / "experiments"))
import value_cnn as V  # noqa: E402

from pathformer.expert import Expert  # noqa: E402
from pathformer.lattice import DEFAULT_SPEC, NUM_MOVES  # noqa: E402

SHAPE = DEFAULT_SPEC.shape
LO = V.LO


def _random_states(rng, free, n):
    cells = np.argwhere(free)
    out = []
    while len(out) < n:
        a, b = cells[rng.integers(len(cells), size=2)]
        hd = int(rng.integers(NUM_MOVES + 1))
        out.append((tuple(int(v) for v in a + LO), tuple(int(v) for v in b + LO), hd))
    return out


def test_bound_is_exact_in_the_open_and_never_above_the_expert():
    rng = np.random.default_rng(3)
    expert = Expert(DEFAULT_SPEC)
    open_lattice = np.ones(SHAPE, dtype=bool)
    for cell, goal, hd in _random_states(rng, open_lattice, 40):
        cost, bound, _ = V.expert_cost(expert, open_lattice, cell, goal, hd)
        assert cost == bound, (cell, goal, hd)
    clutter = open_lattice.copy()
    clutter[10:30, 20:24, :15] = False          # a wall the expert must go over or around
    clutter[5:9, 5:40, :25] = False
    exceeded = 0
    for cell, goal, hd in _random_states(rng, clutter, 60):
        c = V.expert_cost(expert, clutter, cell, goal, hd)
        if c is None:
            continue
        assert c[1] <= c[0], (cell, goal, hd, c)
        exceeded += c[0] > c[1]
    assert exceeded > 0   # the walls force detours the bound does not see


def _slow_routes(blocked, ci, gi):
    """[4 * sz + 6] from the definition: per L-route (x first, then y first) the max of the
    blocked bits of its columns at each z, the cell's and the goal's columns, then per route the
    lowest free height >= max(cell z, goal z) above that max (sz if none), blocked at cell z, at goal z."""
    sz = blocked.shape[2]
    cx, cy, cz = ci
    gx, gy, gz = gi
    sx = 1 if gx >= cx else -1
    sy = 1 if gy >= cy else -1
    xs = list(range(cx, gx + sx, sx))
    ys = list(range(cy, gy + sy, sy))
    route_x = [(x, cy) for x in xs] + [(gx, y) for y in ys[1:]]
    route_y = [(cx, y) for y in ys] + [(x, gy) for x in xs[1:]]
    routes = [np.max([blocked[x, y] for x, y in r], axis=0) for r in (route_x, route_y)]
    out = routes + [blocked[cx, cy], blocked[gx, gy]]
    zm = max(cz, gz)
    sc = []
    for r in routes:
        free_z = [z for z in range(zm, sz) if r[z] == 0]
        sc += [((free_z[0] if free_z else sz) - zm) / 10.0, r[cz], r[gz]]
    return np.concatenate(out + [np.array(sc)])


def test_route_features_equal_the_slow_definition():
    rng = np.random.default_rng(5)
    blocked = (rng.random(SHAPE) < 0.15).astype(np.float32)
    blocked[:, :, 30:] = 0.0   # some heights free on every route
    states = [(rng.integers(0, SHAPE[0], 3) % np.array(SHAPE), rng.integers(0, SHAPE[0], 3) % np.array(SHAPE))
              for _ in range(50)]
    ci = torch.tensor(np.array([s[0] for s in states]))
    gi = torch.tensor(np.array([s[1] for s in states]))
    fast = V.route_features(torch.from_numpy(blocked)[None], torch.zeros(len(states), dtype=torch.long), ci, gi)
    for k, (c, g) in enumerate(states):
        np.testing.assert_allclose(fast[k].numpy(), _slow_routes(blocked, tuple(c), tuple(g)), atol=1e-6)


def test_the_network_reads_a_wall_between_cell_and_goal():
    torch.manual_seed(0)
    net = V.ValueNet(c=8, zk=2, routes=True).eval()
    open_map = torch.zeros((1,) + SHAPE)
    walled = open_map.clone()
    walled[0, 22, 10:30, :20] = 1.0
    ci = torch.tensor([[10, 20, 5]])
    gi = torch.tensor([[34, 20, 5]])
    hd = torch.tensor([NUM_MOVES])
    pair = torch.zeros(1, dtype=torch.long)
    with torch.no_grad():
        v_open = net.readout(net.grid(open_map, gi), pair, ci, gi, hd, open_map)
        v_wall = net.readout(net.grid(walled, gi), pair, ci, gi, hd, walled)
    assert not torch.allclose(v_open, v_wall)
