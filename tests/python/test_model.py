"""Model pipeline on a tiny config: training, decoding (greedy/beam), ONNX export parity, eval files,
bad input handling, and the committed golden file."""
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from pathformer.decode import DecodeConfig, Request, TorchRunner, beam_search, check_request, greedy
from pathformer.export import export, parity_error
from pathformer.model import ModelConfig, PathFormer
from pathformer.model_io import load_checkpoint, load_runner
from pathformer.train import train

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "python_train" / "configs" / "tiny.yaml"


@pytest.fixture(scope="module")
def tiny_run(small_corpus, tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "tiny"
    train(small_corpus, TINY, out, progress=False)
    return out


@pytest.fixture(scope="module")
def tiny_onnx(tiny_run, tmp_path_factory):
    p = tmp_path_factory.mktemp("onnx") / "tiny.onnx"
    info = export(tiny_run, p)
    assert info["max_abs_logit_diff"] <= 1e-4
    return p


def test_training_writes_log_checkpoint_and_is_deterministic(tiny_run, small_corpus, tmp_path):
    rows = (tiny_run / "log.csv").read_text().strip().splitlines()
    assert len(rows) >= 2 and rows[0].startswith("step,")
    assert (tiny_run / "checkpoint.pt").exists() and (tiny_run / "best.pt").exists()
    again = tmp_path / "again"
    train(small_corpus, TINY, again, progress=False)
    a = torch.load(tiny_run / "checkpoint.pt", weights_only=False)["model"]
    b = torch.load(again / "checkpoint.pt", weights_only=False)["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_resume_continues_from_the_checkpoint(small_corpus, tmp_path):
    import yaml
    cfg = yaml.safe_load(TINY.read_text())
    cfg["train"]["max_minutes"] = 1e-6  # stop after the first step
    c = tmp_path / "c.yaml"
    c.write_text(yaml.safe_dump(cfg))
    s1 = train(small_corpus, c, tmp_path / "r", progress=False)
    assert s1["step"] == 1
    cfg["train"]["max_minutes"] = 0
    c.write_text(yaml.safe_dump(cfg))
    s2 = train(small_corpus, c, tmp_path / "r", progress=False)
    assert s2["step"] > 1 and len((tmp_path / "r" / "log.csv").read_text().splitlines()) >= 3


def test_incremental_kv_cache_equals_full_forward():
    torch.manual_seed(0)
    m = PathFormer(ModelConfig(d_model=32, n_layers=2, n_heads=2, d_ff=64)).eval()
    free = (torch.rand(45, 45, 35) > 0.2).to(torch.uint8)
    n = 5
    cell = torch.randint(-10, 10, (1, n, 3))
    goal = torch.randint(-10, 10, (1, n, 3))
    z = torch.zeros(1, n, dtype=torch.long)
    prev = torch.randint(0, 7, (1, n))
    t = torch.arange(n)[None]
    with torch.no_grad():
        full, _ = m(free[None], cell, goal, z, z, z, prev, t)
        pk, pv = m.empty_cache(1)
        for i in range(n):
            lo, pk, pv = m.step(free, torch.tensor([m.cfg.n_prefix if i == 0 else 0]), cell[:, i:i + 1],
                                goal[:, i:i + 1], z[:, :1], z[:, :1], z[:, :1], prev[:, i:i + 1], t[:, i:i + 1], pk, pv)
            assert torch.allclose(lo[0, 0], full[0, i], atol=1e-5)
    assert pk.shape[3] == m.cfg.n_prefix + n


def test_onnx_parity_and_same_paths(tiny_run, tiny_onnx, small_corpus):
    from pathformer.corpus import load_scenes, load_trajectories
    model = load_checkpoint(tiny_run / "best.pt")
    assert parity_error(model, tiny_onnx) <= 1e-4
    ort_runner, meta = load_runner(tiny_onnx)
    torch_runner = TorchRunner(model)
    free, _ = load_scenes(small_corpus)
    for r in load_trajectories(small_corpus, "val")[:4]:
        req = Request.from_record(r, free[r["scene"]])
        cfg = DecodeConfig(t_max=40)
        assert greedy(ort_runner, req, cfg) == greedy(torch_runner, req, cfg)
        assert beam_search(ort_runner, req, cfg) == beam_search(torch_runner, req, cfg)
        vcfg = DecodeConfig(t_max=40, value_weight=0.15)
        assert beam_search(ort_runner, req, vcfg) == beam_search(torch_runner, req, vcfg)


def test_exported_graph_has_the_remaining_output_and_value_default(tiny_onnx):
    """The step graph outputs the remaining-steps head (in steps) and records the value-guided beam
    weight as the decoder default; eval and the C++ runtime read that default."""
    from pathformer.decode import EXPORT_VALUE_WEIGHTS
    EXPORT_VALUE_WEIGHT = EXPORT_VALUE_WEIGHTS["total"]   # the tiny config's head
    from pathformer.export import OUTPUT_NAMES
    from pathformer.model_io import default_value_weight
    runner, meta = load_runner(tiny_onnx)
    assert [o.name for o in runner.sess.get_outputs()] == list(OUTPUT_NAMES) and runner.has_remaining
    assert meta["decode"]["value_weight"] == EXPORT_VALUE_WEIGHT > 0
    assert default_value_weight(meta, runner) == EXPORT_VALUE_WEIGHT
    old, old_meta = load_runner(ROOT / "tests" / "data" / "tiny_model.onnx")   # exported before
    assert not old.has_remaining and default_value_weight(old_meta, old) == 0.0


def test_exported_beam_resolves_the_metadata_defaults_and_refuses_a_broken_chain():
    """One resolver for eval, dagger and the golden files: each rule left None is the metadata's
    value, made consistent with what it depends on; an explicit rule that breaks the chain, or a
    value weight for a graph without `remaining`, is an error naming the flag."""
    from pathformer.model_io import exported_beam

    class _R:
        has_remaining = True
    meta = {"t_max": 99, "decode": {"value_weight": 0.2, "turn_penalty": 0.5, "select": "shortest",
                                    "merge": True, "leg_stop": True, "closed": True,
                                    "rollout": True, "rollout_tau": 0.5, "rollout_turn_cost": 5.0,
                                    "rollout_slack": [2, 7], "rollout_width": 2, "leg_best": True}}
    assert exported_beam(meta, _R()) == dict(t_max=99, value_weight=0.2, turn_penalty=0.5, select="shortest",
                                             merge=True, leg_stop=True, closed=True,
                                             rollout=True, rollout_tau=0.5, rollout_turn_cost=5.0,
                                             rollout_width=2, rollout_slack=(2, 7), leg_best=True)
    # leg_best hangs on the rollout and leg_stop: off with either
    assert not exported_beam(meta, _R(), rollout=False)["leg_best"]
    assert not exported_beam(meta, _R(), leg_stop=False, closed=False)["leg_best"]
    # the rollout replaces the value: off with a zero weight; a graph before it: the head, with
    # the head's unit (value_turn_cost) should --rollout be asked for
    assert not exported_beam(meta, _R(), value_weight=0.0)["rollout"]
    old_meta = {"t_max": 9, "model_config": {"value_turn_cost": 5.0}, "decode": {"value_weight": 0.2}}
    assert not exported_beam(old_meta, _R())["rollout"]
    r = exported_beam(old_meta, _R(), rollout=True, rollout_tau=1.0)
    assert (r["rollout"], r["rollout_tau"], r["rollout_turn_cost"], r["rollout_slack"]) == (True, 1.0, 5.0, (3, 20))
    assert r["rollout_width"] == 1
    # select score: merge, leg_stop and what hangs on them fall back to off, not to the metadata
    r = exported_beam(meta, _R(), select="score")
    assert (r["merge"], r["leg_stop"], r["closed"]) == (False, False, False)
    r = exported_beam(meta, _R(), merge=False, value_weight=0.0)
    assert (r["merge"], r["leg_stop"], r["value_weight"]) == (False, True, 0.0)
    assert exported_beam({"t_max": 5}, _R())["select"] == "score"     # a graph without "decode"
    for kw, flag in ((dict(select="score", merge=True), "--merge"), (dict(select="score", leg_stop=True), "--leg-stop"),
                     (dict(leg_stop=False, closed=True), "--closed"),
                     (dict(select="best"), "--select"), (dict(value_weight=0.0, rollout=True), "--rollout"),
                     (dict(rollout_tau=-1.0), "--rollout-tau"), (dict(rollout_width=0), "--rollout-width"),
                     (dict(rollout=False, leg_best=True), "--leg-best")):
        with pytest.raises(ValueError, match=flag):
            exported_beam(meta, _R(), **kw)
    old, old_meta = load_runner(ROOT / "tests" / "data" / "tiny_model.onnx")   # no `remaining` output
    assert exported_beam(old_meta, old)["value_weight"] == 0.0
    with pytest.raises(ValueError, match="--value-weight must be 0"):
        exported_beam(old_meta, old, value_weight=0.1)


class _DistanceRunner:
    """A stand-in policy for the ranking rule alone: every move equally likely, and a remaining
    estimate equal to the Manhattan distance of the fed cell to its goal."""
    n_prefix = 0
    has_remaining = True

    def empty_cache(self, b):
        z = np.zeros((1, b, 1, 0, 1), dtype=np.float32)
        return z, z.copy()

    def step(self, free_u8, n_prefix, feeds, pk, pv):
        lo, _, pk, pv = self.step_value(free_u8, n_prefix, feeds, pk, pv)
        return lo, pk, pv

    def step_value(self, free_u8, n_prefix, feeds, pk, pv):
        b = feeds["cell"].shape[0]
        rem = np.abs(feeds["cell"] - feeds["goal"]).sum(-1).astype(np.float32)   # [B, 1]
        grow = np.zeros((1, b, 1, 1, 1), dtype=np.float32)
        return (np.zeros((b, 1, 7), dtype=np.float32), rem,
                np.concatenate([pk, grow], axis=3), np.concatenate([pv, grow], axis=3))


def test_value_guided_beam_ranks_by_the_remaining_estimate():
    """With flat logits only the value term separates hypotheses: value_weight > 0 walks a shortest
    path to the goal; value_weight = 0 falls back to the (beam, action) tie order and does not."""
    free = np.ones((45, 45, 35), dtype=bool)
    req = Request(free, (0, 0, 5), [(6, -4, 9)], [0], 0)
    path, term = beam_search(_DistanceRunner(), req, DecodeConfig(t_max=60, value_weight=0.2))
    assert term and path[-1] == [6, -4, 9] and len(path) == 6 + 4 + 4
    prev = req.start
    for c in path:
        assert sum(abs(a - b) for a, b in zip(c, prev)) == 1
        prev = c
    path0, term0 = beam_search(_DistanceRunner(), req, DecodeConfig(t_max=60, value_weight=0.0))
    assert not (term0 and len(path0) == 14)
    old, _ = load_runner(ROOT / "tests" / "data" / "tiny_model.onnx")
    with pytest.raises(ValueError, match="remaining"):
        beam_search(old, req, DecodeConfig(t_max=5, value_weight=0.1))


def _turns(start, path):
    from pathformer.misses import _turns as turns_of_cells
    return turns_of_cells([tuple(start)] + [tuple(c) for c in path])


class _ZigzagRunner(_DistanceRunner):
    """A stand-in policy that likes turning: the moves that close the gap to the goal score 2, plus
    turn_bonus (0.1) when they change direction; TERMINAL scores 4 on the goal; everything else -5."""
    has_remaining = False
    turn_bonus = 0.1

    def step_value(self, free_u8, n_prefix, feeds, pk, pv):
        from pathformer.lattice import MOVES_NP
        lo, rem, pk, pv = super().step_value(free_u8, n_prefix, feeds, pk, pv)
        for i in range(lo.shape[0]):
            cell, goal, prev = feeds["cell"][i, 0], feeds["goal"][i, 0], int(feeds["prev_move"][i, 0])
            for m, d in enumerate(MOVES_NP):
                closes = np.abs(cell + d - goal).sum() < np.abs(cell - goal).sum()
                lo[i, 0, m] = (2.0 + self.turn_bonus * (prev < len(MOVES_NP) and m != prev)) if closes else -5.0
            lo[i, 0, 6] = 4.0 if (cell == goal).all() else -5.0
        return lo, rem, pk, pv


def test_turn_penalty_prefers_the_straighter_of_equally_short_paths():
    """A policy 0.1 nats in favour of turning among the shortest moves zigzags; 0.5 nats per turn
    in the beam reverses that (2 turns: the fewest for a goal off all three axes); greedy ignores
    the penalty."""
    free = np.ones((45, 45, 35), dtype=bool)
    req = Request(free, (0, 0, 5), [(6, -4, 9)], [0], 0)
    base, t0 = beam_search(_ZigzagRunner(), req, DecodeConfig(t_max=60))
    straight, t1 = beam_search(_ZigzagRunner(), req, DecodeConfig(t_max=60, turn_penalty=0.5))
    assert t0 and t1 and base[-1] == straight[-1] == [6, -4, 9] and len(straight) == len(base) == 14
    assert _turns(req.start, straight) == 2 < _turns(req.start, base)
    g0, _ = greedy(_ZigzagRunner(), req, DecodeConfig(t_max=20))
    g1, _ = greedy(_ZigzagRunner(), req, DecodeConfig(t_max=20, turn_penalty=5.0))
    assert g0 == g1 and _turns(req.start, g0) > 2


class _TurnyRunner(_ZigzagRunner):
    turn_bonus = 1.0


class _DetourRunner(_ZigzagRunner):
    """_ZigzagRunner, except that the first step strongly prefers first_move (5, every other move
    0): rising (+z), so the best-scoring complete path is a detour over the top."""
    first_move = 0

    def step_value(self, free_u8, n_prefix, feeds, pk, pv):
        lo, rem, pk, pv = super().step_value(free_u8, n_prefix, feeds, pk, pv)
        for i in range(lo.shape[0]):
            if int(feeds["t"][i, 0]) == 0:
                lo[i, 0, :6] = 0.0
                lo[i, 0, self.first_move] = 5.0
        return lo, rem, pk, pv


def test_select_shortest_returns_the_shortest_then_straightest_finish():
    """select="shortest": the beam stops at its first finish and returns the shortest, fewest-turn
    complete path, first in the move order, where "score" returns the best log-probability (a
    longer detour, or a zigzag)."""
    free = np.ones((45, 45, 35), dtype=bool)
    req = Request(free, (0, 0, 5), [(2, 0, 5)], [0], 0)
    detour, t0 = beam_search(_DetourRunner(), req, DecodeConfig(t_max=30))
    short, t1 = beam_search(_DetourRunner(), req, DecodeConfig(t_max=30, select="shortest"))
    assert t0 and t1 and detour[-1] == short[-1] == [2, 0, 5]
    assert short == [[1, 0, 5], [2, 0, 5]] and len(detour) == 4
    req = Request(free, (0, 0, 5), [(2, -2, 5)], [0], 0)   # 6 shortest paths, 1 to 3 turns
    zig, _ = beam_search(_TurnyRunner(), req, DecodeConfig(t_max=30))
    smooth, _ = beam_search(_TurnyRunner(), req, DecodeConfig(t_max=30, select="shortest"))
    assert len(zig) == len(smooth) == 4 and _turns(req.start, smooth) == 1 < _turns(req.start, zig) == 3
    # of the two 1-turn paths, +x +x -y -y: +x comes before -y in the move order (lattice.MOVES)
    assert smooth == [[1, 0, 5], [2, 0, 5], [2, -1, 5], [2, -2, 5]]
    with pytest.raises(ValueError, match="select"):
        DecodeConfig(select="longest")


class _FlatZigzagRunner(_ZigzagRunner):
    turn_bonus = 0.0


def test_select_shortest_counts_turns_per_leg_as_the_expert_does():
    """The expert plans every leg on its own, so a change of direction at a waypoint is no turn:
    of the two 1-turn ways up and over from the first waypoint (+z +x, +x +z), the beam returns
    the expert's (+z first in the move order), not the one that keeps the arriving heading."""
    from pathformer.expert import Expert
    free = np.ones((45, 45, 35), dtype=bool)
    req = Request(free, (0, 0, 5), [(2, 0, 5), (3, 0, 6)], [0, 1], 0)
    path, term = beam_search(_FlatZigzagRunner(), req, DecodeConfig(t_max=30, select="shortest"))
    ex = Expert()
    expert = ex.plan(free, (0, 0, 5), (2, 0, 5)) + ex.plan(free, (2, 0, 5), (3, 0, 6))
    assert term and path == [list(c) for c in expert] == [[1, 0, 5], [2, 0, 5], [2, 0, 6], [3, 0, 6]]


class _RecordingRunner(_TurnyRunner):
    """_TurnyRunner that records the state (cell, arriving move, goal) of every row it is fed."""

    def __init__(self):
        self.calls = []

    def step_value(self, free_u8, n_prefix, feeds, pk, pv):
        self.calls.append([(tuple(feeds["cell"][i, 0]), int(feeds["prev_move"][i, 0]), tuple(feeds["goal"][i, 0]))
                           for i in range(feeds["cell"].shape[0])])
        return super().step_value(free_u8, n_prefix, feeds, pk, pv)


def test_merge_keeps_one_hypothesis_per_state_and_the_dominant_path():
    """merge: no step feeds two rows in the same state (cell, arriving move, sub-goal), where the
    plain beam of a policy that likes turning spends its slots on such duplicates; the merged
    beam's shortest path has no more turns. merge needs select "shortest"."""
    free = np.ones((45, 45, 35), dtype=bool)
    req = Request(free, (0, 0, 5), [(3, -3, 5)], [0], 0)
    out = {}
    for merge in (False, True):
        r = _RecordingRunner()
        path, term = beam_search(r, req, DecodeConfig(t_max=30, select="shortest", merge=merge))
        assert term and len(path) == 6 and path[-1] == [3, -3, 5]
        dups = sum(len(c) - len(set(c)) for c in r.calls)
        out[merge] = (path, dups)
    assert out[False][1] > 0 and out[True][1] == 0
    assert _turns(req.start, out[True][0]) <= _turns(req.start, out[False][0])
    with pytest.raises(ValueError, match="merge"):
        DecodeConfig(merge=True)


class _RecordingRiseRunner(_ZigzagRunner):
    """_ZigzagRunner without the turn bonus, except that the first step slightly prefers rising
    (+z 3 against 2 for the moves that close the gap), so the beam holds detours that rise first
    beside shortest paths; records the goal of every row it is fed, per call."""
    turn_bonus = 0.0

    def __init__(self):
        self.goals = []

    def step_value(self, free_u8, n_prefix, feeds, pk, pv):
        self.goals.append([tuple(feeds["goal"][i, 0]) for i in range(feeds["goal"].shape[0])])
        lo, rem, pk, pv = super().step_value(free_u8, n_prefix, feeds, pk, pv)
        for i in range(lo.shape[0]):
            if int(feeds["t"][i, 0]) == 0:
                lo[i, 0, 0] = 3.0
        return lo, rem, pk, pv


def test_leg_stop_drops_the_laggards_of_a_finished_leg():
    """leg_stop: once a row has reached the first waypoint, no later call feeds a row still on the
    first leg (the detours that rose first); without it such rows stay in the beam. Both return
    the same shortest path here; leg_stop needs select "shortest"."""
    free = np.ones((45, 45, 35), dtype=bool)
    w0, w1 = (2, -2, 5), (2, -2, 8)
    req = Request(free, (0, 0, 5), [w0, w1], [0, 1], 0)
    out = {}
    for leg_stop in (False, True):
        r = _RecordingRiseRunner()
        path, term = beam_search(r, req, DecodeConfig(t_max=30, select="shortest", leg_stop=leg_stop))
        assert term and path[-1] == list(w1) and len(path) == 4 + 3
        first = next(k for k, g in enumerate(r.goals) if w1 in g)
        out[leg_stop] = (path, sum(g.count(w0) for g in r.goals[first:]))
    assert out[False][1] > 0 and out[True][1] == 0
    assert out[True][0] == out[False][0]
    with pytest.raises(ValueError, match="leg_stop"):
        DecodeConfig(leg_stop=True)


class _RecordingFlatRunner(_FlatZigzagRunner):
    """_FlatZigzagRunner that records (cell, goal, t) of every row it is fed."""

    def __init__(self):
        self.rows = []

    def step_value(self, free_u8, n_prefix, feeds, pk, pv):
        self.rows += [(tuple(feeds["cell"][i, 0]), tuple(feeds["goal"][i, 0]), int(feeds["t"][i, 0]))
                      for i in range(feeds["cell"].shape[0])]
        return super().step_value(free_u8, n_prefix, feeds, pk, pv)


def _late_rows(rows):
    """Rows fed in a (cell, goal) that an earlier step had already fed."""
    first = {}
    for cell, goal, t in rows:
        first.setdefault((cell, goal), t)
    return sum(1 for cell, goal, t in rows if first[(cell, goal)] < t)


def test_closed_drops_candidates_that_reach_a_cell_of_the_leg_later():
    """closed: on a straight leg only one move closes the gap, so the plain beam fills its other
    slots with moves back to cells it already reached; with the closed set no row is fed in a
    (cell, sub-goal) that an earlier step reached. Same path; closed needs leg_stop."""
    free = np.ones((45, 45, 35), dtype=bool)
    req = Request(free, (0, 0, 5), [(4, 0, 5), (4, 0, 8)], [0, 1], 0)
    out = {}
    for closed in (False, True):
        r = _RecordingFlatRunner()
        cfg = DecodeConfig(t_max=30, select="shortest", merge=True, leg_stop=True, closed=closed)
        path, term = beam_search(r, req, cfg)
        assert term and path == [[1, 0, 5], [2, 0, 5], [3, 0, 5], [4, 0, 5], [4, 0, 6], [4, 0, 7], [4, 0, 8]]
        out[closed] = _late_rows(r.rows)
    assert out[False] > 0 and out[True] == 0
    with pytest.raises(ValueError, match="closed"):
        DecodeConfig(select="shortest", closed=True)


class _WrongWayRunner(_DetourRunner):
    """_DetourRunner without the turn bonus whose first step strongly prefers +x."""
    turn_bonus = 0.0
    first_move = 1


def test_closed_falls_back_to_closed_candidates_in_a_dead_end():
    """A one-cell corridor along x, the goal at its -x end, a beam of one that first goes +x: the
    closed set turns it away from the cells it came through, into the dead end; there every
    candidate is closed and the step keeps them, so it still arrives (later)."""
    free = np.zeros((45, 45, 35), dtype=bool)
    for x in range(-3, 4):
        free[x + 22, 22, 5] = True
    req = Request(free, (0, 0, 5), [(-3, 0, 5)], [0], 0)
    base = DecodeConfig(beam=1, t_max=30, select="shortest", merge=True, leg_stop=True)
    plain, term = beam_search(_WrongWayRunner(), req, base)
    assert term and [c[0] for c in plain] == [1, 0, -1, -2, -3]
    path, term = beam_search(_WrongWayRunner(), req, dataclasses.replace(base, closed=True))
    assert term and [c[0] for c in path] == [1, 2, 3, 2, 1, 0, -1, -2, -3]


def test_eval_refuses_a_bad_turn_penalty(small_corpus, tmp_path):
    from pathformer.evaluate import run_eval
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="turn-penalty"):
            run_eval(ROOT / "tests" / "data" / "tiny_model.onnx", small_corpus, out=str(tmp_path / "e"),
                     limit=2, baselines=False, turn_penalty=bad)


def test_model_without_scene_prefix_exports_the_same_contract(small_corpus, tmp_path):
    """The no-scene-prefix ablation: its graph keeps the fixed step-graph inputs (n_prefix unused) and
    decodes through onnxruntime exactly like torch."""
    from pathformer.corpus import load_scenes, load_trajectories
    from pathformer.export import INPUT_NAMES, export_model
    torch.manual_seed(0)
    model = PathFormer(ModelConfig(d_model=32, n_layers=1, n_heads=2, d_ff=64, scene_tokens=False)).eval()
    p = tmp_path / "noprefix.onnx"
    export_model(model, p)
    assert parity_error(model, p) <= 1e-4
    runner, meta = load_runner(p)
    assert [i.name for i in runner.sess.get_inputs()] == list(INPUT_NAMES) and meta["n_prefix"] == 0
    free, _ = load_scenes(small_corpus)
    r = load_trajectories(small_corpus, "val")[0]
    req = Request.from_record(r, free[r["scene"]])
    cfg = DecodeConfig(t_max=30)
    assert greedy(runner, req, cfg) == greedy(TorchRunner(model), req, cfg)


def test_model_without_axis_features_ignores_them_and_exports(tmp_path):
    """The no-axis-line-features ablation: the W_ray term is gone (its weights change nothing), the
    other inputs still matter, and the exported graph matches torch."""
    from pathformer.export import export_model
    torch.manual_seed(0)
    model = PathFormer(ModelConfig(d_model=32, n_layers=1, n_heads=2, d_ff=64, axis_features=False)).eval()
    free = (torch.rand(45, 45, 35) > 0.3).to(torch.uint8)
    cell = torch.tensor([[[5, -3, 8], [6, -3, 8]]])
    goal = torch.tensor([[[-8, 9, 2], [-8, 9, 2]]])
    z = torch.zeros(1, 2, dtype=torch.long)
    prev = torch.tensor([[6, 1]])
    t = torch.arange(2)[None]
    with torch.no_grad():
        a, _ = model(free[None], cell, goal, z, z, z, prev, t)
        for prm in model.w_ray.parameters():
            prm.add_(torch.randn_like(prm))
        b, _ = model(free[None], cell, goal, z, z, z, prev, t)
        c, _ = model(free[None], cell, goal + 3, z, z, z, prev, t)
    assert torch.allclose(a, b) and not torch.allclose(a, c, atol=1e-4)
    p = tmp_path / "noaxis.onnx"
    export_model(model, p)
    assert parity_error(model, p) <= 1e-4


def test_masked_decoding_is_always_legal(tiny_onnx, small_corpus):
    from pathformer.corpus import load_scenes, load_trajectories
    from pathformer.metrics import is_collision_free, is_valid
    runner, _ = load_runner(tiny_onnx)
    free, _ = load_scenes(small_corpus)
    for r in load_trajectories(small_corpus, "val")[:6]:
        req = Request.from_record(r, free[r["scene"]])
        for dec in (greedy, beam_search):
            path, _ = dec(runner, req, DecodeConfig(t_max=50))
            assert is_valid(r["start"], path) and is_collision_free(path, free[r["scene"]])


def test_metadata_carries_the_runtime_contract(tiny_onnx):
    _, meta = load_runner(tiny_onnx)
    assert meta["format"] == "pathformer-step-v1"
    assert meta["lattice"]["shape"] == [45, 45, 35]
    assert meta["n_prefix"] == 81 and meta["t_max"] == 256
    assert meta["phases"][0] == "reach" and len(meta["moves"]) == 6
    assert "urdf_sha256" in meta and "corpus_seed" in meta


def test_eval_writes_metrics_and_predictions(tiny_onnx, small_corpus, tmp_path):
    """The model's figures in metrics.json are those of its predictions.jsonl (scored against the
    corpus's paths on the corpus's scenes); the expert scored against itself is perfect."""
    from pathformer.corpus import load_scenes, load_trajectories
    from pathformer.evaluate import run_eval
    from pathformer.metrics import aggregate, score_trajectory
    m = run_eval(tiny_onnx, small_corpus, "val", "greedy", 5, tmp_path / "ev", limit=5)
    assert m["n"] == 5 and m["decoder"] == "greedy" and m["beam"] == 1
    preds = [json.loads(l) for l in (tmp_path / "ev" / "predictions.jsonl").read_text().splitlines()]
    recs = load_trajectories(small_corpus, "val")[:5]
    free, _ = load_scenes(small_corpus)
    assert [p["id"] for p in preds] == [r["id"] for r in recs] and all(p["gt"] == r["path"] for p, r in zip(preds, recs))
    scores = [score_trajectory(r["start"], [w["cell"] for w in r["waypoints"]], p["pred"], r["path"], free[r["scene"]])
              for p, r in zip(preds, recs)]
    assert [p["success"] for p in preds] == [s["success"] for s in scores]
    assert m["model"] == aggregate(scores)
    assert sum(d["n"] for d in m["model_by_density"].values()) == 5
    expert = m["baselines"]["expert"]
    assert {k: expert[k] for k in ("stepwise_accuracy", "precision", "recall", "f1", "valid_rate",
                                   "collision_free_rate", "success_rate", "length_ratio", "exact_match_rate")} == \
        dict.fromkeys(("stepwise_accuracy", "precision", "recall", "f1", "valid_rate", "collision_free_rate",
                       "success_rate", "length_ratio", "exact_match_rate"), 1.0)
    assert expert["errors"] == {"E1": 0, "E2": 0, "E3": 0, "other": 0}


def _blocked_neighbour(path, free):
    """(j, cell): the first path cell j with a blocked lattice neighbour, that neighbour."""
    from pathformer.lattice import DEFAULT_SPEC, MOVES
    for j, c in enumerate(path):
        for mv in MOVES:
            n = [a + b for a, b in zip(c, mv)]
            if DEFAULT_SPEC.in_bounds(n) and not free[DEFAULT_SPEC.index(n)] and n not in path:
                return j, n
    return None


def test_eval_scores_known_wrong_predictions_exactly(small_corpus, tmp_path, monkeypatch):
    """Scripted predictions through `pathformer eval` (the decoder replaced, the scoring not): an
    exact path, a truncation, nothing, a path that skips a cell, one that steps into a blocked
    cell; metrics.json holds the figures computed here from the definitions by hand."""
    import pathformer.evaluate as ev
    from pathformer.corpus import load_scenes, load_trajectories
    free, _ = load_scenes(small_corpus)
    recs = load_trajectories(small_corpus, "val")
    blocked = next((i, b) for i, r in enumerate(recs) if (b := _blocked_neighbour(r["path"], free[r["scene"]])))
    recs = [recs[blocked[0]]] + [r for i, r in enumerate(recs) if i != blocked[0]][:4]
    g = [r["path"] for r in recs]
    j, cell = blocked[1]
    half = len(g[1]) // 2
    scripted = [g[0][:j + 1] + [cell],             # steps into a blocked cell: not valid
                g[1][:half],                       # truncated: valid, not a success (E1)
                g[2][:1] + g[2][2:],               # skips its second cell: not adjacent
                [],                                # no path: valid, not a success (E1)
                g[4]]                              # exact
    order = [4, 1, 3, 2, 0]                        # the records in the order eval reads them
    key = lambda start, wps: (tuple(start), tuple(tuple(w) for w in wps))  # noqa: E731
    by_request = {key(r["start"], [w["cell"] for w in r["waypoints"]]): (pred, r["path"])
                  for r, pred in zip(recs, scripted)}
    assert len(by_request) == 5

    def fake_greedy(runner, req, cfg):   # the no-mask baseline gets the expert's path
        pred, gt = by_request[key(req.start, req.waypoints)]
        return (pred if cfg.use_mask else gt), True
    monkeypatch.setattr(ev, "greedy", fake_greedy)
    monkeypatch.setattr(ev, "load_trajectories", lambda corpus, split: [recs[k] for k in order])
    m = ev.run_eval(ROOT / "tests" / "data" / "tiny_model.onnx", small_corpus, "val", "greedy", 5, tmp_path / "ev")
    model = m["model"]
    # by hand, per record (in `recs` order)
    n = [len(p) for p in g]
    gs = [set(map(tuple, p)) for p in g]
    ps = [set(map(tuple, p)) for p in scripted]
    stepwise = [(j + 1) / max(j + 2, n[0]), half / n[1], 1 / n[2], 0.0, 1.0]
    prec = [len(ps[0] & gs[0]) / len(ps[0]), 1.0, len(ps[2] & gs[2]) / len(ps[2]), 0.0, 1.0]
    rec = [len(ps[0] & gs[0]) / len(gs[0]), len(ps[1]) / len(gs[1]), len(ps[2]) / len(gs[2]), 0.0, 1.0]
    f1 = [2 * p * r / (p + r) if p + r else 0.0 for p, r in zip(prec, rec)]
    mean = lambda v: sum(v) / 5  # noqa: E731
    assert model["n"] == 5
    assert model["stepwise_accuracy"] == pytest.approx(mean(stepwise), abs=1e-12)
    assert model["precision"] == pytest.approx(mean(prec), abs=1e-12)
    assert model["recall"] == pytest.approx(mean(rec), abs=1e-12)
    assert model["f1"] == pytest.approx(mean(f1), abs=1e-12)
    assert model["valid_rate"] == pytest.approx(3 / 5)           # exact, truncated, empty
    assert model["collision_free_rate"] == pytest.approx(4 / 5)  # all but the blocked step
    assert model["success_rate"] == pytest.approx(1 / 5) and model["exact_match_rate"] == pytest.approx(1 / 5)
    assert model["length_ratio"] == 1.0                          # over the one success
    assert model["errors"] == {"E1": 2, "E2": 0, "E3": 0, "other": 2}   # truncation and the empty path: E1
    preds = [json.loads(l) for l in (tmp_path / "ev" / "predictions.jsonl").read_text().splitlines()]
    assert [p["pred"] for p in preds] == [scripted[k] for k in order]
    assert [p["success"] for p in preds] == [k == 4 for k in order]
    nm = m["baselines"]["model_no_mask"]
    assert nm["stepwise_accuracy"] == 1.0 and nm["success_rate"] == 1.0


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "pathformer.cli", *args], cwd=ROOT / "python_train",
                          capture_output=True, text=True, timeout=300)


def test_bad_inputs_give_clear_errors(tmp_path, small_corpus, tiny_onnx):
    r = run_cli("eval", "--model", str(tmp_path / "missing.onnx"), "--corpus", str(small_corpus), "--out", str(tmp_path / "o"))
    assert r.returncode == 1 and "does not exist" in r.stderr and "Traceback" not in r.stderr
    bad = tmp_path / "corrupt.onnx"
    bad.write_bytes(b"\x00garbage" * 100)
    r = run_cli("eval", "--model", str(bad), "--corpus", str(small_corpus), "--out", str(tmp_path / "o"))
    assert r.returncode == 1 and "cannot load model" in r.stderr and "Traceback" not in r.stderr
    # a corpus from another lattice spec
    other = tmp_path / "other"
    other.mkdir()
    m = json.loads((small_corpus / "manifest.json").read_text())
    m["lattice"]["resolution_m"] = 0.01
    (other / "manifest.json").write_text(json.dumps(m))
    r = run_cli("eval", "--model", str(tiny_onnx), "--corpus", str(other), "--out", str(tmp_path / "o"))
    assert r.returncode == 1 and "lattice" in r.stderr and "Traceback" not in r.stderr
    # a start outside Omega
    free = np.ones((45, 45, 35), dtype=bool)
    free[22, 22, :] = False   # the base axis is outside Omega
    with pytest.raises(ValueError, match="not a free cell"):
        check_request(Request(free, (0, 0, 3), [(5, 5, 3)], [0], 0))


def test_committed_golden_file_still_holds():
    """The decoder and the committed tiny model still reproduce the frozen golden paths."""
    golden = json.loads((ROOT / "tests" / "data" / "golden_tiny.json").read_text())
    runner, _ = load_runner(ROOT / "tests" / "data" / "tiny_model.onnx")
    free = np.frombuffer(golden["free"].encode(), dtype=np.uint8).reshape(45, 45, 35) == ord("1")
    from pathformer.data import PHASE_ID, TASK_ID
    for c in golden["cases"]:
        req = Request(free, tuple(c["start"]), [tuple(w["cell"]) for w in c["waypoints"]],
                      [PHASE_ID[w["phase"]] for w in c["waypoints"]], TASK_ID[c["task"]])
        cfg = DecodeConfig(t_max=golden["t_max"])
        assert greedy(runner, req, cfg)[0] == c["greedy_path"]
        assert beam_search(runner, req, cfg)[0] == c["beam_path"]


def test_bench_prints_one_json_object(tiny_onnx):
    r = run_cli("bench", "--model", str(tiny_onnx), "--repeats", "5", "--greedy-runs", "1")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert {"step_ms", "greedy60_ms_p50", "greedy_steps", "nodes", "nodes_optimized", "threads"} <= set(out)
    for key in ("B1_t10", "B1_t100", "B5_t10", "B5_t100"):
        assert 0 < out["step_ms"][key]["p50"] <= out["step_ms"][key]["p99"]
    assert out["greedy_steps"] == 60 and out["greedy60_ms_p50"] > 0
    assert out["nodes"] >= out["nodes_optimized"] > 0
    r = run_cli("bench", "--model", str(tiny_onnx), "--threads", "0")
    assert r.returncode == 1 and "Traceback" not in r.stderr


def test_pruned_beam_is_the_exact_beam_without_near_rivals():
    """prune = 0 or huge: the exact beam (golden paths); a finite prune keeps fewer hypotheses but
    still decodes legal, finished paths and never widens the beam."""
    golden = json.loads((ROOT / "tests" / "data" / "golden_tiny.json").read_text())
    runner, _ = load_runner(ROOT / "tests" / "data" / "tiny_model.onnx")
    free = np.frombuffer(golden["free"].encode(), dtype=np.uint8).reshape(45, 45, 35) == ord("1")
    from pathformer.data import PHASE_ID, TASK_ID

    widths = []

    class Counting:
        n_prefix = runner.n_prefix

        def empty_cache(self, b):
            return runner.empty_cache(b)

        def step(self, free_u8, n_prefix, feeds, pk, pv):
            widths.append(feeds["cell"].shape[0])
            return runner.step(free_u8, n_prefix, feeds, pk, pv)

    for c in golden["cases"]:
        req = Request(free, tuple(c["start"]), [tuple(w["cell"]) for w in c["waypoints"]],
                      [PHASE_ID[w["phase"]] for w in c["waypoints"]], TASK_ID[c["task"]])
        assert beam_search(runner, req, DecodeConfig(t_max=golden["t_max"], prune=1e9))[0] == c["beam_path"]
        widths.clear()
        beam_search(Counting(), req, DecodeConfig(t_max=golden["t_max"]))
        exact = list(widths)
        widths.clear()
        path, _ = beam_search(Counting(), req, DecodeConfig(t_max=golden["t_max"], prune=0.5))
        assert sum(widths) < sum(exact) and max(widths) <= 5
        prev = c["start"]
        for cell in path:
            assert sum(abs(a - b) for a, b in zip(cell, prev)) == 1 and free[tuple(np.subtract(cell, (-22, -22, 0)))]
            prev = cell


class _SubgoalDistanceRunner(_DistanceRunner):
    """_DistanceRunner as a "subgoal" head: its estimate is the distance to the fed sub-goal only."""
    value_target = "subgoal"


def test_subgoal_head_adds_the_later_legs_and_walks_through_the_waypoints():
    """A "subgoal" estimate alone would penalise reaching a sub-goal (the estimate jumps to the next
    leg); value_tails adds the later legs' L1 lengths, so the beam walks a shortest path through
    both waypoints."""
    from pathformer.decode import value_tails
    wps = [(4, 0, 5), (4, 6, 9), (0, 6, 9)]
    assert value_tails(wps, "subgoal") == [14.0, 4.0, 0.0] and value_tails(wps, "total") == [0.0] * 3
    with pytest.raises(ValueError, match="value_target"):
        value_tails(wps, "elsewhere")
    free = np.ones((45, 45, 35), dtype=bool)
    req = Request(free, (0, 0, 5), wps[:2], [0, 1], 0)
    path, term = beam_search(_SubgoalDistanceRunner(), req, DecodeConfig(t_max=60, value_weight=0.2))
    assert term and list(map(tuple, path)).index((4, 0, 5)) == 3 and len(path) == 4 + 10
    with pytest.raises(ValueError, match="value_target"):
        ModelConfig(value_target="elsewhere")


class _MisleadingRunner(_SubgoalDistanceRunner):
    """A goal-seeking policy with a misleading value head: the moves that close the gap to the
    sub-goal score 0.5, the others 0, TERMINAL 4 on the goal (else -5); the head's estimate is
    50 - the distance, so it favours the hypotheses that walk away. Counts the rows fed to step()
    (the rollouts' policy work; the beam's calls go through step_value)."""

    def __init__(self):
        self.rollout_rows = 0

    def step(self, free_u8, n_prefix, feeds, pk, pv):
        self.rollout_rows += feeds["cell"].shape[0]
        return super().step(free_u8, n_prefix, feeds, pk, pv)

    def step_value(self, free_u8, n_prefix, feeds, pk, pv):
        from pathformer.lattice import MOVES_NP
        lo, rem, pk, pv = super().step_value(free_u8, n_prefix, feeds, pk, pv)
        for i in range(lo.shape[0]):
            cell, goal = feeds["cell"][i, 0], feeds["goal"][i, 0]
            for m, d in enumerate(MOVES_NP):
                lo[i, 0, m] = 0.5 if np.abs(cell + d - goal).sum() < np.abs(cell - goal).sum() else 0.0
            lo[i, 0, 6] = 4.0 if (cell == goal).all() else -5.0
        return lo, 50.0 - rem, pk, pv


def test_rollout_value_replaces_a_misleading_head_and_reuses_the_parents_rollout(monkeypatch):
    """rollout: each live hypothesis is valued by the cost of the policy's own greedy rollout to
    its sub-goal (here the exact distance: the policy closes the gap), so the beam walks a shortest
    path where the misleading head walks away. A child that takes its parent's rollout's first
    move keeps the rest of it: the same path with fewer policy calls than re-rolling every state.
    rollout needs a value weight."""
    import pathformer.decode as dec
    free = np.ones((45, 45, 35), dtype=bool)
    req = Request(free, (0, 0, 5), [(6, -4, 9)], [0], 0)
    head, head_term = beam_search(_MisleadingRunner(), req, DecodeConfig(t_max=40, value_weight=1.0))
    assert not (head_term and len(head) == 14)
    r = _MisleadingRunner()
    path, term = beam_search(r, req, DecodeConfig(t_max=40, value_weight=1.0, rollout=True))
    assert term and path[-1] == [6, -4, 9] and len(path) == 14
    reused = r.rollout_rows
    monkeypatch.setattr(dec, "_child_ro", lambda s, cell, wp: None)
    r = _MisleadingRunner()
    again, _ = beam_search(r, req, DecodeConfig(t_max=40, value_weight=1.0, rollout=True))
    assert again == path and 0 < reused < r.rollout_rows
    with pytest.raises(ValueError, match="rollout"):
        DecodeConfig(rollout=True)
    with pytest.raises(ValueError, match="leg_best needs rollout"):
        DecodeConfig(value_weight=0.1, select="shortest", leg_stop=True, leg_best=True)


@pytest.mark.parametrize("name", ["golden_leg_best.json", "golden_leg_restart.json"])
def test_leg_best_takes_a_rollouts_completion_that_beats_every_finisher(name):
    """leg_best (the shipped default): on the golden requests (pathformer.golden --leg-best-case
    final / restart: the first generated ones where it changes the path, on the final leg / on an
    earlier one) the beam returns a path that comes first by the selection rule (shorter, or as
    short with fewer turns) against the same beam without it; the restart re-feeds the completion
    from an empty cache, whose logits equal the beam's rows."""
    import dataclasses
    import pathformer.decode as dec
    from pathformer.data import PHASE_ID, TASK_ID
    golden = json.loads((ROOT / "tests" / "data" / name).read_text())
    model = ROOT / "models" / "pathformer.onnx"
    assert golden["model_sha256"] == __import__("hashlib").sha256(model.read_bytes()).hexdigest(), \
        f"models/pathformer.onnx changed: regenerate tests/data/{name} (python -m pathformer.golden)"
    runner, meta = load_runner(model)
    cfg = DecodeConfig(**{k: (tuple(v) if k == "rollout_slack" else v) for k, v in golden["decode"].items()})
    assert cfg.leg_best and meta["decode"]["leg_best"]
    free = np.frombuffer(golden["free"].encode(), dtype=np.uint8).reshape(45, 45, 35) == ord("1")
    (c,) = golden["cases"]
    req = Request(free, tuple(c["start"]), [tuple(w["cell"]) for w in c["waypoints"]],
                  [PHASE_ID[w["phase"]] for w in c["waypoints"]], TASK_ID[c["task"]])
    with_lb, term = beam_search(runner, req, cfg)
    without, _ = beam_search(runner, req, dataclasses.replace(cfg, leg_best=False))
    assert term and with_lb == c["beam_path"] and without == c["beam_path_no_leg_best"]
    assert dec._path_key(req, with_lb) < dec._path_key(req, without)
    assert with_lb[-1] == list(req.waypoints[-1])
    if name == "golden_leg_restart.json":
        assert len(req.waypoints) > 1
        # the re-fed cache continues like the step-by-step one: the last token's logits agree
        k = len(with_lb) // 2
        s, pk, pv = dec._restart(runner, req, np.ascontiguousarray(free, dtype=np.uint8), with_lb[:k])
        assert s.cell == tuple(with_lb[k - 1]) and pk.shape[3] == runner.n_prefix + k
        st = dec._State(tuple(req.start), dec.advance_goal(req.start, 0, req.waypoints), dec.NUM_MOVES, [], 0.0)
        pk1, pv1 = runner.empty_cache(1)
        cells = [tuple(req.start)] + [tuple(x) for x in with_lb]
        for j in range(k + 1):
            lo1, pk1, pv1 = runner.step(np.ascontiguousarray(free, dtype=np.uint8), runner.n_prefix if j == 0 else 0,
                                        dec._feeds(req, [st], j), pk1, pv1)
            if j < k:
                m = dec.move_index(st.cell, cells[j + 1])
                st = dec._State(cells[j + 1], dec.advance_goal(cells[j + 1], st.wp, req.waypoints), m, [], 0.0)
        lo2, _, _ = runner.step(np.ascontiguousarray(free, dtype=np.uint8), 0, dec._feeds(req, [s], k), pk, pv)
        np.testing.assert_allclose(lo1, lo2, atol=1e-4)


def test_rollout_is_the_greedy_path_of_the_leg_and_reuse_changes_no_path(small_corpus, monkeypatch):
    """With the shipped model: the batched, cached rollout from a request's start is
    greedy decoding's first leg (or None where greedy does not reach the sub-goal within the
    rollout's limit), and the rollout beam decodes the same paths with and without reuse."""
    import pathformer.decode as dec
    from pathformer.corpus import load_scenes, load_trajectories
    from pathformer.data import advance_goal
    runner, _ = load_runner(ROOT / "models" / "pathformer.onnx")
    free, _ = load_scenes(small_corpus)
    recs = load_trajectories(small_corpus, "all")[:6]
    cfg = DecodeConfig(t_max=80, value_weight=0.1, rollout=True)
    reached = 0
    for rec in recs:
        req = Request.from_record(rec, free[rec["scene"]])
        s = dec._State(tuple(req.start), advance_goal(req.start, 0, req.waypoints), dec.NUM_MOVES, [], 0.0)
        free_u8 = np.ascontiguousarray(req.free, dtype=np.uint8)
        pk, pv = runner.empty_cache(1)
        lo, _, pk, pv = runner.step_value(free_u8, runner.n_prefix, dec._feeds(req, [s], 0), pk, pv)
        dec._rollouts(runner, req, free_u8, [s], [0], lo, pk, pv, 0, cfg, dec.DEFAULT_SPEC)
        g, _ = greedy(runner, req, cfg)
        goal = list(req.waypoints[s.wp])
        l1 = sum(abs(a - b) for a, b in zip(req.start, goal))
        limit = min(3 * l1 + 20, cfg.t_max - 1)
        k = g.index(goal) if goal in g else len(g)
        if k < limit:
            assert s.ro == [tuple(c) for c in g[:k + 1]]
            reached += 1
        else:
            assert s.ro is None
    assert reached >= 5   # greedy reaches nearly every first sub-goal
    paths = [beam_search(runner, Request.from_record(r, free[r["scene"]]), cfg)[0] for r in recs]
    monkeypatch.setattr(dec, "_child_ro", lambda s, cell, wp: None)
    assert paths == [beam_search(runner, Request.from_record(r, free[r["scene"]]), cfg)[0] for r in recs]
