"""Research script (session 30, not part of the package or the shipped model): a goal-conditioned
map network in place of the exported value head, measured with the Python beam.

Why: the beam ranks hypotheses by log p - w * h; with the expert's exact h on the states where
its cost exceeds the free-space bound by more than 10 (14 % of the states the beam ranks) and the
head elsewhere, the first 300 seed-7 requests go from 0.9754 to 0.9889 stepwise (`oracle big`);
the head errs by about 8 there. This network sees the whole map: a 2-D CNN over the lattice's
columns (the blocked bit of every z layer as channels, the sub-goal as five more channels,
dilated residual convolutions, receptive field 97 columns) computes C features per column, plus
zk per (column, z), once per (map, sub-goal); a state's value reads its own and its four
neighbours' columns with the cell's z, the goal's z, the heading and the goal offsets, and
(--routes) occupancy-only line tests: whether each of the two L-shaped xy routes to the goal's
column is blocked at each height, and the lowest height at which it is free. Output: the free-
space bound (L1 + 5 x the fewest turns from the heading, occupancy-free) plus a learned excess,
in the head's unit (steps + 5 x turns to the sub-goal). Inputs are occupancy, cells, offsets and
the heading only; the expert's cost is the training label, as for the head.

  value_cnn.py build CORPUS DAGGER_DIR... --out states.npz      states: corpus train paths + beam records
  value_cnn.py train A.npz,B.npz CORPUS_A,CORPUS_B --out net.pt [--routes --init net0.pt --steps N]
  value_cnn.py eval net.pt MODEL CORPUS --n 1000 --w 0.15 [--head] [--diag]
  value_cnn.py oracle MODEL CORPUS --mode all|big|small --n 300 --w 0.15   (diagnosis only)
Run from the repository root with the project's venv python.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from pathformer.corpus import load_manifest, load_scenes, load_trajectories  # noqa: E402
from pathformer.dagger import beam_config, load_dagger  # noqa: E402
from pathformer.data import tokenize, waypoint_tails  # noqa: E402
from pathformer.decode import Request, beam_search  # noqa: E402
from pathformer.metrics import stepwise_accuracy, precision_recall_f1  # noqa: E402
from pathformer.expert import Expert  # noqa: E402
from pathformer.lattice import DEFAULT_SPEC, MOVES_NP, NUM_MOVES, move_index  # noqa: E402
from pathformer.model_io import load_runner  # noqa: E402

TURN = 5.0
LO = np.array([DEFAULT_SPEC.x_min, DEFAULT_SPEC.y_min, DEFAULT_SPEC.z_min])
SX, SY, SZ = DEFAULT_SPEC.shape
XY_SCALE = float(DEFAULT_SPEC.x_max)   # offset normalisation: the lattice's half-width in x, cells
Z_SCALE = float(DEFAULT_SPEC.z_max)


def states_of(rec, free):
    """(cells, goals, headings, costs) of a corpus or dagger record's counted states: the cost is
    the expert's steps + TURN x turns to the state's sub-goal, the heading NUM_MOVES where a leg starts."""
    tk = tokenize(rec, free)
    n = len(tk.cell)
    ks_change = np.zeros(n, bool)
    ks_change[0] = True
    ks_change[1:] = (tk.goal[1:] != tk.goal[:-1]).any(-1)
    heading = np.where(ks_change, NUM_MOVES, tk.prev_move)
    tt = tk.turns_to_goal
    ok = tk.learn & np.isfinite(tt)
    cost = tk.to_goal + TURN * np.nan_to_num(tt)
    return tk.cell[ok], tk.goal[ok], heading[ok], cost[ok]


def build(a):
    free, _ = load_scenes(a.corpus)
    man = load_manifest(a.corpus)
    trajs = load_trajectories(a.corpus, "train")
    train_scenes = {r["scene"] for r in trajs}
    recs = list(trajs)
    byid = {r["id"]: r for r in trajs}
    for d in a.dagger:
        dr = load_dagger(d, man, train_scenes)
        for r in dr:
            r.setdefault("wp_tail", waypoint_tails(byid[r["id"]]))
        recs += dr
    out = {k: [] for k in ("scene", "cell", "goal", "heading", "cost")}
    for r in recs:
        c, g, h, y = states_of(r, free[r["scene"]])
        out["scene"].append(np.full(len(c), r["scene"], np.int32))
        out["cell"].append(c.astype(np.int16))
        out["goal"].append(g.astype(np.int16))
        out["heading"].append(h.astype(np.int8))
        out["cost"].append(y.astype(np.float32))
    out = {k: np.concatenate(v) for k, v in out.items()}
    # dedupe identical states (the beam's leaves share prefixes)
    key = np.concatenate([out["scene"][:, None].astype(np.int64), out["cell"], out["goal"], out["heading"][:, None]], 1)
    _, idx = np.unique(key, axis=0, return_index=True)
    out = {k: v[np.sort(idx)] for k, v in out.items()}
    print(json.dumps({"records": len(recs), "states": int(len(out["cost"]))}))
    np.savez(a.out, **out)


_MOVES_T = torch.cat([torch.from_numpy(MOVES_NP).float(), torch.zeros(1, 3)])   # row NUM_MOVES: no heading


def free_turns(d, heading):
    """Fewest changes of direction an empty lattice needs for offset d [N, 3] from heading [N]
    (NUM_MOVES = a fresh leg: the first move is no turn): occupancy-free, the beam's count."""
    n_ax = (d != 0).sum(-1).float()
    aligned = ((_MOVES_T[heading] * d) > 0).any(-1) | (heading == NUM_MOVES)
    return torch.where(n_ax == 0, torch.zeros_like(n_ax), n_ax - aligned.float())


LMAX = SX + SY   # an L-route visits at most |dx| + |dy| + 1 <= sx + sy - 1 columns


def route_features(bl, pair, ci, gi):
    """Occupancy-only line tests per state: for the two L-shaped xy routes from the cell's column
    to the goal's (x first / y first), whether the route is blocked at each height z, and the
    cell's and the goal's own columns ([N, 4 * sz] 0/1, bl [P, sx, sy, sz] blocked), then six
    scalars: per route the lowest free height above max(cell z, goal z) and its blocked bits at
    the two heights -> [N, 4 * sz + 6]."""
    n = len(pair)
    d = gi - ci
    ax, ay = d[:, 0].abs(), d[:, 1].abs()
    sgx, sgy = d[:, 0].sign(), d[:, 1].sign()
    t = torch.arange(LMAX)[None]
    valid = t <= (ax + ay)[:, None]
    out = []
    for first_x in (True, False):
        if first_x:
            on1 = t <= ax[:, None]
            x = torch.where(on1, ci[:, 0:1] + sgx[:, None] * t, gi[:, 0:1])
            y = torch.where(on1, ci[:, 1:2], ci[:, 1:2] + sgy[:, None] * (t - ax[:, None]))
        else:
            on1 = t <= ay[:, None]
            y = torch.where(on1, ci[:, 1:2] + sgy[:, None] * t, gi[:, 1:2])
            x = torch.where(on1, ci[:, 0:1], ci[:, 0:1] + sgx[:, None] * (t - ay[:, None]))
        x = x.clamp(0, bl.shape[1] - 1)
        y = y.clamp(0, bl.shape[2] - 1)
        col = bl[pair[:, None].expand(n, LMAX), x, y]          # [N, L, sz]
        out.append((col * valid[..., None]).amax(1))
    out.append(bl[pair, ci[:, 0], ci[:, 1]])
    out.append(bl[pair, gi[:, 0], gi[:, 1]])
    # per route: the lowest height >= max(cell z, goal z) at which the whole route is free, above
    # that max (sz when none), and whether it is blocked at the cell's and at the goal's height
    sz = bl.shape[3]
    zs = torch.arange(sz)[None]
    zm = torch.maximum(ci[:, 2], gi[:, 2])[:, None]
    sc = []
    for r in out[:2]:
        ok = (r == 0) & (zs >= zm)
        first = torch.where(ok.any(1), ok.float().argmax(1), torch.full((n,), sz))
        sc += [(first - zm[:, 0]).float() / 10.0, r.gather(1, ci[:, 2:3])[:, 0], r.gather(1, gi[:, 2:3])[:, 0]]
    return torch.cat(out + [torch.stack(sc, -1)], -1)


class ValueNet(nn.Module):
    def __init__(self, sz=SZ, c=32, dil=(1, 2, 4, 8, 16, 1, 2, 4, 8, 1), hidden=256, zk=0, routes=False):
        super().__init__()
        self.inp = nn.Conv2d(sz + 5, c, 3, padding=1)
        self.blocks = nn.ModuleList(nn.Conv2d(c, c, 3, padding=d, dilation=d) for d in dil)
        self.zk = zk
        self.zout = nn.Conv2d(c, sz * zk, 1) if zk else None
        self.z_emb = nn.Embedding(sz, 16)
        self.gz_emb = nn.Embedding(sz, 16)
        self.h_emb = nn.Embedding(NUM_MOVES + 1, 16)
        n_in = 5 * (c + zk) + 3 * 16 + 5 + (4 * sz + 6 if routes else 0)   # columns, embeddings, offsets
        self.mlp = nn.Sequential(nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                                 nn.Linear(hidden, 1))
        self.c = c
        self.routes = routes

    def grid(self, blocked, goal_ci):
        """blocked [P, sx, sy, sz] float; goal_ci [P, 3] long (lattice index) -> features [P, C, sx, sy]."""
        p, sx, sy, sz = blocked.shape
        xs = torch.arange(sx, dtype=torch.float32)[None, :, None]
        ys = torch.arange(sy, dtype=torch.float32)[None, None, :]
        gx = goal_ci[:, 0, None, None].float()
        gy = goal_ci[:, 1, None, None].float()
        dx = (gx - xs).expand(p, sx, sy) / XY_SCALE
        dy = (gy - ys).expand(p, sx, sy) / XY_SCALE
        onehot = ((dx == 0) & (dy == 0)).float()
        gz = (goal_ci[:, 2, None, None].float() / Z_SCALE).expand(p, sx, sy)
        x = torch.cat([blocked.permute(0, 3, 1, 2), torch.stack([dx, dy, dx.abs() + dy.abs(), onehot, gz], 1)], 1)
        f = F.relu(self.inp(x))
        for b in self.blocks:
            f = f + F.relu(b(f))
        if self.zk:
            f = torch.cat([f, self.zout(f)], 1)
        return f

    def readout(self, f, pair, ci, goal_ci, heading, bl=None):
        """f [P, C, sx, sy]; per state: pair [N] index into f, ci/goal_ci [N, 3], heading [N] -> cost [N]."""
        p, c, sx, sy = f.shape
        fp = F.pad(f, (1, 1, 1, 1))
        cols = []
        zsel = self.c + ci[:, 2:3] * self.zk + torch.arange(self.zk)[None]      # [N, zk]
        for ox, oy in ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)):
            col = fp[pair, :, ci[:, 0] + 1 + ox, ci[:, 1] + 1 + oy]               # [N, C + sz * zk]
            cols.append(col[:, :self.c])
            if self.zk:
                cols.append(torch.gather(col, 1, zsel))
        d = (goal_ci - ci).float()
        l1 = d.abs().sum(-1)
        bound = l1 + TURN * free_turns(d, heading)
        x = torch.cat(cols + [self.z_emb(ci[:, 2]), self.gz_emb(goal_ci[:, 2]), self.h_emb(heading),
                              d / XY_SCALE, l1[:, None] / 60.0, bound[:, None] / 60.0]
                      + ([route_features(bl, pair, ci, goal_ci)] if self.routes else []), -1)
        return bound + self.mlp(x).squeeze(-1) * 10.0


def train(a):
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    torch.set_num_threads(a.threads)
    frees, cols, off = [], {k: [] for k in ("scene", "cell", "goal", "heading", "cost")}, 0
    for st, co in zip(a.states.split(","), a.corpus.split(",")):
        z = np.load(st)
        fr, _ = load_scenes(co)
        frees.append(fr)
        for k in cols:
            cols[k].append(z[k].astype(np.int64) + off if k == "scene" else z[k])
        off += len(fr)
    free = np.concatenate(frees)
    blocked_all = torch.from_numpy(~free).float()
    scene, cell, goal, heading, cost = (np.concatenate(cols[k]) for k in ("scene", "cell", "goal", "heading", "cost"))
    ci = cell.astype(np.int64) - LO
    gi = goal.astype(np.int64) - LO
    pk = np.concatenate([scene[:, None].astype(np.int64), gi], 1)
    pairs, inv = np.unique(pk, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    order = np.argsort(inv, kind="stable")
    starts = np.searchsorted(inv[order], np.arange(len(pairs) + 1))
    val_scenes = set(rng.choice(np.unique(scene), size=max(1, len(np.unique(scene)) // 20), replace=False).tolist())
    is_val = np.array([p[0] in val_scenes for p in pairs])
    tr_pairs = np.nonzero(~is_val)[0]
    va_pairs = np.nonzero(is_val)[0]
    print(json.dumps({"states": len(cost), "pairs": len(pairs), "val_pairs": len(va_pairs)}), flush=True)
    net = ValueNet(c=a.c, zk=a.zk, routes=a.routes)
    if a.init:
        sd = {k: v for k, v in torch.load(a.init)["state"].items() if not (a.routes and k.startswith("mlp.0."))}
        print(net.load_state_dict(sd, strict=False))
    opt = torch.optim.AdamW(net.parameters(), lr=a.lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=a.lr, total_steps=a.steps, pct_start=0.05)

    def batch(pids, per):
        idx, pr = [], []
        for j, p in enumerate(pids):
            s = order[starts[p]:starts[p + 1]]
            if len(s) > per:
                s = rng.choice(s, per, replace=False)
            idx.append(s)
            pr.append(np.full(len(s), j))
        idx, pr = np.concatenate(idx), np.concatenate(pr)
        return (torch.from_numpy(pr), torch.from_numpy(ci[idx]), torch.from_numpy(gi[idx]),
                torch.from_numpy(heading[idx].astype(np.int64)), torch.from_numpy(cost[idx]),
                blocked_all[torch.from_numpy(pairs[pids, 0])], torch.from_numpy(pairs[pids, 1:]))

    def evaluate():
        net.eval()
        errs, excess = [], []
        with torch.no_grad():
            for k in range(0, min(len(va_pairs), 400), 16):
                pr, c_, g_, h_, y, bl, gg = batch(va_pairs[k:k + 16], 10 ** 9)
                pred = net.readout(net.grid(bl, gg), pr, c_, g_, h_, bl)
                errs.append((pred - y).numpy())
                excess.append((y - (g_ - c_).abs().sum(-1).float()).numpy())
        net.train()
        e, x = np.concatenate(errs), np.concatenate(excess)
        big = x > 10
        return {"mae": float(np.abs(e).mean()), "bias": float(e.mean()), "mae_big": float(np.abs(e[big]).mean()),
                "bias_big": float(e[big].mean()), "frac_big": float(big.mean())}

    t0 = time.time()
    for step in range(a.steps):
        pids = rng.choice(tr_pairs, a.pairs, replace=False)
        pr, c_, g_, h_, y, bl, gg = batch(pids, a.per)
        pred = net.readout(net.grid(bl, gg), pr, c_, g_, h_, bl)
        loss = F.smooth_l1_loss(pred, y, beta=1.0)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        if step % 200 == 0 or step == a.steps - 1:   # the last step included: the checkpoint is the end
            print(json.dumps({"step": step, "loss": float(loss.detach()), "s": round(time.time() - t0), **evaluate()}), flush=True)
            torch.save({"state": net.state_dict(), "c": a.c, "zk": a.zk, "routes": a.routes}, a.out)


class ValueRunner:
    """A runner whose `remaining` is the ValueNet's estimate (mix 1), a blend with the graph's
    head (0 < mix < 1) or the larger of the two (mix < 0); set req and blocked per request."""

    def __init__(self, runner, net, mix=1.0):
        self.r, self.net, self.mix = runner, net, mix
        self.n_prefix, self.has_remaining = runner.n_prefix, True
        self.value_target = runner.value_target
        self.req, self.cache, self.log, self.blocked = None, {}, None, None

    def empty_cache(self, b):
        return self.r.empty_cache(b)

    def step(self, *a):
        return self.r.step(*a)

    def _states(self, feeds):
        """(cell, goal, heading) per row; heading NUM_MOVES where the next move starts a leg."""
        wps = [tuple(w) for w in self.req.waypoints]
        out = []
        for c, g, pm in zip(feeds["cell"][:, 0], feeds["goal"][:, 0], feeds["prev_move"][:, 0]):
            c, g = tuple(int(x) for x in c), tuple(int(x) for x in g)
            j = wps.index(g)
            fresh = int(feeds["t"][0, 0]) == 0 or (j > 0 and c == wps[j - 1])
            out.append((c, g, NUM_MOVES if fresh else int(pm)))
        return out

    def step_value(self, free_u8, n_prefix, feeds, past_k, past_v):
        logits, rem, k, v = self.r.step_value(free_u8, n_prefix, feeds, past_k, past_v)
        cells = feeds["cell"][:, 0]
        goals = feeds["goal"][:, 0]
        heading = [h for _, _, h in self._states(feeds)]
        out = np.zeros(len(cells), np.float32)
        with torch.no_grad():
            for gkey in {tuple(int(x) for x in g) for g in goals}:
                if gkey not in self.cache:   # once per (map, sub-goal)
                    self.cache[gkey] = self.net.grid(self.blocked, torch.tensor([gkey]) - torch.from_numpy(LO)[None])
                rows = [i for i, g in enumerate(goals) if tuple(int(x) for x in g) == gkey]
                ci = torch.from_numpy(cells[rows].astype(np.int64) - LO)
                gi = torch.from_numpy(goals[rows].astype(np.int64) - LO)
                pr = torch.zeros(len(rows), dtype=torch.long)
                out[rows] = self.net.readout(self.cache[gkey], pr, ci, gi, torch.tensor([heading[i] for i in rows]),
                                             self.blocked).numpy()
        rem = rem.copy()
        if self.log is not None:
            for i in range(len(cells)):
                self.log.append((tuple(int(x) for x in cells[i]), tuple(int(x) for x in goals[i]), heading[i],
                                 float(rem[i, 0]), float(out[i])))
        if self.mix < 0:   # max of the two (both underestimate)
            rem[:, 0] = np.maximum(out, rem[:, 0])
        else:
            rem[:, 0] = self.mix * out + (1 - self.mix) * rem[:, 0]
        return logits, rem, k, v


def expert_cost(expert, free, cell, goal, hd):
    """(the expert's steps + TURN x turns from cell to goal with heading hd, the free-space bound,
    the highest z on its path) or None when unreachable; turns counted as the beam counts them."""
    seg = expert.plan(free, cell, goal, -1 if hd == NUM_MOVES else hd)
    if seg is None:
        return None
    if not seg:
        return 0.0, 0.0, cell[2]
    mv = [move_index(cell, tuple(seg[0]))] + [move_index(tuple(x), tuple(y)) for x, y in zip(seg[:-1], seg[1:])]
    turns = int(hd != NUM_MOVES and mv[0] != hd) + sum(int(x != y) for x, y in zip(mv[:-1], mv[1:]))
    d = torch.tensor([[g - c for g, c in zip(goal, cell)]], dtype=torch.float32)
    bound = float(d.abs().sum() + TURN * free_turns(d, torch.tensor([hd]))[0])
    return len(seg) + TURN * turns, bound, max(c[2] for c in seg)


class OracleRunner(ValueRunner):
    """Diagnosis only (planner-derived, never shipped): the expert's exact cost in place of the
    head on the states of `mode`: all, big (cost - bound > 10) or small (the rest)."""

    def __init__(self, runner, mode):
        super().__init__(runner, None)
        self.mode, self.expert = mode, Expert(DEFAULT_SPEC)

    def step_value(self, free_u8, n_prefix, feeds, past_k, past_v):
        logits, rem, k, v = self.r.step_value(free_u8, n_prefix, feeds, past_k, past_v)
        rem = rem.copy()
        for i, (cell, goal, hd) in enumerate(self._states(feeds)):
            c = expert_cost(self.expert, self.req.free, cell, goal, hd)
            if c is not None and (self.mode == "all" or (self.mode == "big") == (c[0] - c[1] > 10)):
                rem[i, 0] = c[0]
        return logits, rem, k, v


def _load_net(path):
    ck = torch.load(path)
    net = ValueNet(c=ck["c"], zk=ck.get("zk", 0), routes=ck.get("routes", False))
    net.load_state_dict(ck["state"])
    return net.eval()


def evaluate_beam(a):
    """The exported beam (width 5, w = --w) on the first --n requests of CORPUS (all splits)."""
    torch.set_num_threads(1)
    runner, meta = load_runner(a.model, 1)
    if a.cmd == "oracle":
        runner = OracleRunner(runner, a.mode)
    elif not a.head:
        runner = ValueRunner(runner, _load_net(a.net), a.mix)
    cfg = dataclasses.replace(beam_config(meta, runner, 5), value_weight=a.w)
    free, _ = load_scenes(a.corpus)
    recs = load_trajectories(a.corpus, "all")[a.skip:a.skip + a.n]
    exact, acc, errs, t0 = 0, [], [], time.time()
    diag = getattr(a, "diag", False) and isinstance(runner, ValueRunner) and not isinstance(runner, OracleRunner)
    expert = Expert(DEFAULT_SPEC) if diag else None
    for r in recs:
        req = Request.from_record(r, free[r["scene"]])
        if isinstance(runner, ValueRunner):
            runner.req, runner.cache = req, {}
            runner.blocked = torch.from_numpy(~req.free).float()[None]
            runner.log = [] if diag else None
        pred, _ = beam_search(runner, req, cfg)
        for cell, goal, hd, hv, cv in (set(runner.log) if diag else ()):
            c = expert_cost(expert, req.free, cell, goal, hd)
            if c is not None:
                errs.append((c[0], c[1], hv, cv, c[2] > max(cell[2], goal[2])))
        gt = [tuple(c) for c in r["path"]]
        pred = [tuple(c) for c in pred]
        exact += pred == gt
        acc.append((stepwise_accuracy(pred, gt), precision_recall_f1(pred, gt)[2]))
    if errs:   # the value errors on the states this beam ranked, by kind of state
        e = np.asarray(errs)
        big, ex, over = e[:, 0] - e[:, 1] > 10, e[:, 0] == e[:, 1], e[:, 4] > 0
        for name, col in (("head", 2), ("net", 3)):
            err = e[:, col] - e[:, 0]
            print(json.dumps({"value": name, "states": len(e), "mae": float(np.abs(err).mean()),
                              "bias": float(err.mean()), "mae_bound_exact": float(np.abs(err[ex]).mean()),
                              "mae_big": float(np.abs(err[big]).mean()), "bias_big": float(err[big].mean()),
                              "mae_big_over": float(np.abs(err[big & over]).mean()),
                              "mae_big_around": float(np.abs(err[big & ~over]).mean()),
                              "frac_big": float(big.mean()), "frac_big_over": float((big & over).mean())}))
    print(json.dumps({"n": len(recs), "exact": exact, "stepwise": float(np.mean([x[0] for x in acc])),
                      "f1": float(np.mean([x[1] for x in acc])), "w": a.w, "value": _value_name(a),
                      "s": round(time.time() - t0)}), flush=True)


def _value_name(a):
    if a.cmd == "oracle":
        return f"oracle-{a.mode}"
    return "head" if a.head else f"net(mix {a.mix})"


def main():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build")
    b.add_argument("corpus")
    b.add_argument("dagger", nargs="*")
    b.add_argument("--out", required=True)
    t = sub.add_parser("train")
    t.add_argument("states")
    t.add_argument("corpus")
    t.add_argument("--out", required=True)
    t.add_argument("--steps", type=int, default=2000)
    t.add_argument("--pairs", type=int, default=16)
    t.add_argument("--per", type=int, default=128)
    t.add_argument("--c", type=int, default=32)
    t.add_argument("--zk", type=int, default=0)
    t.add_argument("--init", default="")
    t.add_argument("--routes", action="store_true")
    t.add_argument("--lr", type=float, default=2e-3)
    t.add_argument("--seed", type=int, default=40)
    t.add_argument("--threads", type=int, default=2)
    e = sub.add_parser("eval")
    e.add_argument("net")
    e.add_argument("model")
    e.add_argument("corpus")
    e.add_argument("--n", type=int, default=300)
    e.add_argument("--skip", type=int, default=0)
    e.add_argument("--w", type=float, default=0.15)
    e.add_argument("--mix", type=float, default=1.0)
    e.add_argument("--head", action="store_true")
    e.add_argument("--diag", action="store_true", help="also the value errors on the ranked states (expert-labelled)")
    o = sub.add_parser("oracle")
    o.add_argument("model")
    o.add_argument("corpus")
    o.add_argument("--mode", choices=["all", "big", "small"], required=True)
    for q in (o,):
        q.add_argument("--n", type=int, default=300)
        q.add_argument("--skip", type=int, default=0)
        q.add_argument("--w", type=float, default=0.15)
    a = p.parse_args()
    {"build": build, "train": train, "eval": evaluate_beam, "oracle": evaluate_beam}[a.cmd](a)


if __name__ == "__main__":
    main()
