"""Frozen golden files for cross-language parity (tests/data/golden_*.json).

`python -m pathformer.golden --model M.onnx --out tests/data/golden_X.json` records, for a fixed
scene and a few requests: the free mask (string of '0'/'1' in flat lattice order), the requests,
the first steps' raw logits of a greedy rollout, and the greedy and beam paths decoded through
onnxruntime. The Python tests check the current decoder against it; the C++ runtime reuses it.
"""
from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import numpy as np

from .corpus import _init_worker, generate_scene_block
from .decode import DecodeConfig, Request, beam_search, greedy, _feeds, _State
from .data import advance_goal
from .lattice import DEFAULT_SPEC, NUM_MOVES, manhattan, move_index
from .model_io import exported_beam, load_runner
from .workspace import omega_mask

N_LOGIT_STEPS = 4


def golden_case(seed: int = 123, n_requests: int = 3):
    _init_worker(omega_mask())
    scene, occ, free, trajs = generate_scene_block((seed, 0, 0, n_requests))
    return free, trajs[:n_requests]


def find_detour_case(runner, cfg, seed: int = 321, max_scenes: int = 400, ratio: float = 1.2, extra: int = 2):
    """A generated request whose greedy path succeeds as a detour (more cells than ratio x the L1
    length through the waypoints + extra: the C++ planner's detour test, PlanLatticeOptions) and
    whose beam path (the runtime's retry: the exported rules with the head's value, pruned at 4
    nats) succeeds shorter.
    Returns (free, [trajectory record]) of the first such request in scene order."""
    from dataclasses import replace
    from .metrics import score_trajectory
    is_success = lambda start, pred, wps, free: score_trajectory(start, wps, pred, [], free)["success"]  # noqa: E731
    _init_worker(omega_mask())
    beam_cfg = replace(cfg, prune=4.0, rollout=False, leg_best=False)   # the runtime's retry (RetryBeamConfig): the head's value
    for i in range(max_scenes):
        _, _, free, trajs = generate_scene_block((seed, 0, i, 2))
        for r in trajs:
            req = Request.from_record(r, free)
            wps = [tuple(w["cell"]) for w in r["waypoints"]]
            l1 = sum(manhattan(a, b) for a, b in zip([tuple(r["start"])] + wps[:-1], wps))
            g, _ = greedy(runner, req, cfg)
            if len(g) <= ratio * l1 + extra or not is_success(r["start"], g, wps, free):
                continue
            b, _ = beam_search(runner, req, beam_cfg)
            if len(b) < len(g) and is_success(r["start"], b, wps, free):
                return free, [r]
    raise RuntimeError(f"no detour case in {max_scenes} scenes of seed {seed}")


def find_leg_best_case(runner, cfg, kind: str, seed: int = 321, max_scenes: int = 400):
    """A generated request whose beam path (cfg, with leg_best) differs from the same beam's
    without leg_best, the first in scene order of its kind: "final", the paths part on the final
    leg (the completion is the answer), or "restart", on an earlier leg (the beam restarts from
    the completion). Returns (free, [trajectory record])."""
    from dataclasses import replace
    if not cfg.leg_best:
        raise RuntimeError("the model's exported beam has no leg_best")
    no_lb = replace(cfg, leg_best=False)
    _init_worker(omega_mask())
    for i in range(max_scenes):
        _, _, free, trajs = generate_scene_block((seed, 0, i, 2))
        for r in trajs:
            req = Request.from_record(r, free)
            if (kind == "restart") != (len(req.waypoints) > 1):
                continue
            a, b = beam_search(runner, req, cfg)[0], beam_search(runner, req, no_lb)[0]
            if a == b:
                continue
            wp = advance_goal(tuple(req.start), 0, req.waypoints)
            for ca, cb in zip(a, b):
                if ca != cb:
                    break
                wp = advance_goal(tuple(ca), wp, req.waypoints)
            if (wp == len(req.waypoints) - 1) == (kind == "final"):
                return free, [r]
    raise RuntimeError(f"no leg_best {kind} case in {max_scenes} scenes of seed {seed}")


def make_golden(model_path, out, t_max: int = 64, detour: bool = False, leg_best: str | None = None) -> dict:
    from dataclasses import replace
    runner, meta = load_runner(model_path)
    free, trajs = golden_case()
    cfg = DecodeConfig(**{**exported_beam(meta, runner), "t_max": t_max})
    if detour:
        free, trajs = find_detour_case(runner, cfg)
    if leg_best:
        free, trajs = find_leg_best_case(runner, cfg, leg_best)
    cases = []
    for r in trajs:
        req = Request.from_record(r, free)
        g, g_term = greedy(runner, req, cfg)
        b, b_term = beam_search(runner, req, cfg)
        extra = {"beam_path_no_leg_best": beam_search(runner, req, replace(cfg, leg_best=False))[0]} if leg_best else {}
        # raw logits of the first steps of the greedy rollout
        pk, pv = runner.empty_cache(1)
        s = _State(tuple(req.start), advance_goal(req.start, 0, req.waypoints), NUM_MOVES, [], 0.0)
        logits, remaining = [], []
        cells = [tuple(req.start)] + [tuple(c) for c in g]
        for t in range(min(N_LOGIT_STEPS, len(g))):
            args = (free.astype(np.uint8), runner.n_prefix if t == 0 else 0, _feeds(req, [s], t), pk, pv)
            if runner.has_remaining:
                lo, rem, pk, pv = runner.step_value(*args)
                remaining.append(float(rem[0, 0]))
            else:
                lo, pk, pv = runner.step(*args)
            logits.append([float(v) for v in lo[0, 0]])
            nxt = cells[t + 1]
            s.prev = move_index(s.cell, nxt)
            s.cell = nxt
            s.wp = advance_goal(nxt, s.wp, req.waypoints)
        cases.append({"id": len(cases), "task": r["task"], "start": r["start"], "waypoints": r["waypoints"],
                      "expert_path": r["path"], "greedy_path": g, "greedy_terminated": g_term,
                      "beam_path": b, "beam_terminated": b_term, "greedy_logits": logits,
                      **({"greedy_remaining": remaining} if remaining else {}), **extra})
    data = {"model": Path(model_path).name,
            "model_sha256": hashlib.sha256(Path(model_path).read_bytes()).hexdigest(),
            "lattice": DEFAULT_SPEC.to_dict(), "t_max": t_max, "decode": cfg.__dict__,
            "free": "".join("1" if v else "0" for v in free.reshape(-1)), "cases": cases}
    Path(out).write_text(json.dumps(data, indent=1))
    return data


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="pathformer.golden")
    p.add_argument("--model", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--t-max", type=int, default=64)
    p.add_argument("--detour-case", action="store_true",
                   help="one generated request whose greedy path is a detour that the beam shortens "
                        "(tests/data/golden_detour.json, for the planner's detour retry)")
    p.add_argument("--leg-best-case", choices=("final", "restart"), default=None,
                   help="one generated request where the beam's leg_best changes its path on the final "
                        "leg (tests/data/golden_leg_best.json) or on an earlier one (golden_leg_restart.json)")
    a = p.parse_args(argv)
    if a.detour_case and a.leg_best_case:
        p.error("--detour-case and --leg-best-case are exclusive")
    d = make_golden(a.model, a.out, 256 if a.detour_case or a.leg_best_case else a.t_max,
                    detour=a.detour_case, leg_best=a.leg_best_case)
    print(f"golden: {len(d['cases'])} cases -> {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
