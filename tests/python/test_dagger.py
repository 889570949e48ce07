"""DAgger records: expert labels of arbitrary states, rollouts of a model, their checks, and
fine-tuning on corpus + records."""
import json
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from pathformer.corpus import CorpusError, load_dagger, load_manifest, load_scenes, load_trajectories
from pathformer.dagger import label_states, run_dagger
from pathformer.data import tokenize
from pathformer.decode import legal_moves
from pathformer.expert import Expert
from pathformer.export import export
from pathformer.lattice import MOVES_NP, NUM_MOVES, TERMINAL
from pathformer.train import train

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "python_train" / "configs" / "tiny.yaml"


@pytest.fixture(scope="module")
def tiny_model(small_corpus, tmp_path_factory):
    run = tmp_path_factory.mktemp("dg") / "run"
    train(small_corpus, TINY, run, progress=False)
    onnx = run.parent / "tiny.onnx"
    export(run, onnx)
    return run, onnx


@pytest.fixture(scope="module")
def dagger_set(tiny_model, small_corpus, tmp_path_factory):
    out = tmp_path_factory.mktemp("dg") / "set"
    info = run_dagger(tiny_model[1], small_corpus, out, limit=60, seed=1, workers=1)
    return out, info


def test_labels_of_the_expert_path_are_the_corpus_targets(small_corpus):
    free, _ = load_scenes(small_corpus)
    expert = Expert()
    for rec in load_trajectories(small_corpus, "train")[:25]:
        states = [rec["start"]] + rec["path"]
        labels, remaining, bits = label_states(expert, free[rec["scene"]], states,
                                               [w["cell"] for w in rec["waypoints"]])
        ref = tokenize(rec, free[rec["scene"]])
        assert labels == ref.target.tolist()
        assert remaining == ref.remaining.astype(int).tolist()
        for i, b in enumerate(bits):
            assert b >> labels[i] & 1
            # the remaining path's cells are a subset of the corpus's whole path set
            on = [bool(b >> m & 1) for m in range(NUM_MOVES + 1)]
            assert all(r or not o for o, r in zip(on, ref.onpath[i].tolist()))


def test_labels_from_a_state_off_the_path_lead_back_by_the_shortest_way(small_corpus):
    free, _ = load_scenes(small_corpus)
    expert = Expert()
    rec = next(r for r in load_trajectories(small_corpus, "train") if len(r["waypoints"]) == 1 and len(r["path"]) > 4)
    fr = free[rec["scene"]]
    goal = tuple(rec["waypoints"][0]["cell"])
    start = tuple(rec["start"])
    # a detour: one legal move that is not the expert's first move
    first = tuple(rec["path"][0])
    legal = legal_moves(fr, start, False)
    off = next(c for c in (tuple(int(v) for v in np.asarray(start) + MOVES_NP[m]) for m in range(NUM_MOVES)
                           if legal[m]) if c != first and expert.distance(fr, c, goal) > 0)
    labels, remaining, _ = label_states(expert, fr, [start, off], [goal])
    assert remaining[1] == expert.distance(fr, off, goal)
    nxt = tuple(int(v) for v in np.asarray(off) + MOVES_NP[labels[1]])
    assert expert.distance(fr, nxt, goal) == remaining[1] - 1


def test_rollouts_are_labelled_train_records(dagger_set, small_corpus):
    out, info = dagger_set
    m = json.loads((out / "manifest.json").read_text())
    assert m["format"] == "pathformer-dagger" and m["rollouts"] == 60 and m["records"] == info["records"] > 0
    by_id = {r["id"]: r for r in load_trajectories(small_corpus, "all")}
    free, _ = load_scenes(small_corpus)
    for line in (out / "records.jsonl").read_text().splitlines():
        r = json.loads(line)
        src = by_id[r["id"]]
        assert src["split"] == "train" and r["scene"] == src["scene"]
        ref = [src["start"]] + src["path"]
        states = [r["start"]] + r["path"]
        k = r["learn_from"]
        assert states[:k] == ref[:k] and (k >= len(ref) or states[k] != ref[k])
        tok = tokenize(r, free[r["scene"]])   # labels legal (tokenize checks), lengths consistent
        assert tok.learn.tolist() == [i >= k for i in range(len(states))]
        assert (tok.target[tok.legal[np.arange(len(states)), tok.target]] == tok.target).all()


def test_the_same_command_gives_the_same_records(dagger_set, tiny_model, small_corpus, tmp_path):
    out, _ = dagger_set
    run_dagger(tiny_model[1], small_corpus, tmp_path / "again", limit=60, seed=1, workers=2)
    assert (tmp_path / "again" / "records.jsonl").read_bytes() == (out / "records.jsonl").read_bytes()


def test_dagger_sets_are_checked_against_the_corpus(dagger_set, small_corpus, tmp_path):
    out, _ = dagger_set
    man = load_manifest(small_corpus)
    train_scenes = {r["scene"] for r in load_trajectories(small_corpus, "train")}
    assert load_dagger(out, man, train_scenes)
    with pytest.raises(CorpusError, match="another corpus"):
        load_dagger(out, {**man, "seed": 99}, train_scenes)
    with pytest.raises(CorpusError, match="not on a training scene"):
        load_dagger(out, man, set())
    with pytest.raises(CorpusError, match="no manifest"):
        load_dagger(tmp_path, man, train_scenes)


def test_fine_tuning_on_corpus_and_records(dagger_set, tiny_model, small_corpus, tmp_path):
    run, _ = tiny_model
    out, info = dagger_set
    cfg = yaml.safe_load(TINY.read_text())
    cfg["train"].update({"init_from": str(run / "best.pt"), "dagger_sets": [str(out)], "epochs": 1, "lr": 1e-3})
    c = tmp_path / "ft.yaml"
    c.write_text(yaml.safe_dump(cfg))
    state = train(small_corpus, c, tmp_path / "ft", progress=False)
    meta = json.loads((tmp_path / "ft" / "config.json").read_text())
    assert meta["n_dagger_records"] == info["records"] and state["step"] > 0
    base = torch.load(run / "best.pt", weights_only=False)["model"]
    tuned = torch.load(tmp_path / "ft" / "checkpoint.pt", weights_only=False)["model"]
    assert any(not torch.equal(base[k], tuned[k]) for k in base)
    # a checkpoint of another architecture is refused
    other = yaml.safe_load(TINY.read_text())
    other["model"]["d_model"] = 16
    other["train"]["init_from"] = str(run / "best.pt")
    c.write_text(yaml.safe_dump(other))
    with pytest.raises(ValueError, match="another model config"):
        train(small_corpus, c, tmp_path / "bad", progress=False)


def test_terminal_label_on_the_final_waypoint(small_corpus):
    free, _ = load_scenes(small_corpus)
    rec = load_trajectories(small_corpus, "train")[0]
    goal = rec["waypoints"][-1]["cell"]
    labels, remaining, bits = label_states(Expert(), free[rec["scene"]], [rec["start"]] + rec["path"],
                                           [w["cell"] for w in rec["waypoints"]])
    assert rec["path"][-1] == goal and labels[-1] == TERMINAL and remaining[-1] == 0 and bits[-1] == 1 << TERMINAL


def test_to_goal_targets_are_the_expert_distance_to_the_sub_goal(dagger_set, small_corpus):
    """L_len's "subgoal" target: on corpus tokens and on dagger states (the model's own, off the
    expert's path) it is the shortest-path length from the token's cell to its current sub-goal."""
    free, _ = load_scenes(small_corpus)
    expert = Expert()
    out, _ = dagger_set
    man = load_manifest(small_corpus)
    train_scenes = {r["scene"] for r in load_trajectories(small_corpus, "train")}
    recs = load_trajectories(small_corpus, "train")[:20] + load_dagger(out, man, train_scenes)[:20]
    assert any("labels" in r for r in recs) and any(len(r["waypoints"]) > 1 for r in recs)
    for rec in recs:
        fr = free[rec["scene"]]
        tok = tokenize(rec, fr)
        for i in range(len(tok.t)):
            assert tok.to_goal[i] == expert.distance(fr, tok.cell[i], tok.goal[i]), (rec["id"], i)
        assert (tok.to_goal <= tok.remaining).all()
    with pytest.raises(ValueError, match="wp_tail"):
        tokenize({k: v for k, v in recs[-1].items() if k != "wp_tail"}, free[recs[-1]["scene"]])


def test_turns_to_goal_counts_the_expert_turns_left_on_each_leg(dagger_set, small_corpus):
    """value_turn_cost's target: on corpus tokens the changes of direction left on the token's leg,
    counted as the beam counts turns (none at the start or on a leg's first move), recounted here
    from the path by brute force; on dagger states the expert's own from each state; NaN where a
    record has none, which L_len then leaves out."""
    from pathformer.data import leg_turns_to_go
    from pathformer.losses import LossWeights, composite_loss
    free, _ = load_scenes(small_corpus)
    out, _ = dagger_set
    man = load_manifest(small_corpus)
    recs = load_trajectories(small_corpus, "train")[:40]
    assert any(len(r["waypoints"]) > 1 for r in recs)
    seen_turns = 0
    for rec in recs:
        tok = tokenize(rec, free[rec["scene"]])
        n = len(tok.t)
        moves = [MOVES_NP.tolist().index((tok.cell[j + 1] - tok.cell[j]).tolist()) for j in range(n - 1)]
        leg = [tuple(g) for g in tok.goal]
        for i in range(n):
            want, j = 0, i
            # the leg of state i: moves out of cells i.. until the cell where its sub-goal is reached
            while j < n - 1 and tuple(tok.cell[j]) != leg[i]:
                fresh = j == 0 or leg[j] != leg[j - 1]
                want += int(not fresh and moves[j] != moves[j - 1])
                j += 1
            assert tok.turns_to_goal[i] == want, (rec["id"], i)
        seen_turns += int(tok.turns_to_goal.max())
    assert seen_turns > 0
    np.testing.assert_array_equal(leg_turns_to_go(np.array([0, 0, 2, 2, 4]), np.array([0, 0, 0, 1, 1, 1])),
                                  [1, 1, 1, 1, 1, 0])
    # dagger states: the expert's turns from each state; on the expert's own prefix (before
    # learn_from) they are the corpus record's, and a record written before them has none (NaN)
    by_id = {r["id"]: r for r in load_trajectories(small_corpus, "train")}
    dags = load_dagger(out, man, {r["scene"] for r in by_id.values()})
    checked = 0
    for dag in dags:
        tok = tokenize(dag, free[dag["scene"]])
        ref = tokenize(by_id[dag["id"]], free[dag["scene"]])
        assert np.isfinite(tok.turns_to_goal).all() and (tok.turns_to_goal >= 0).all()
        k = dag["learn_from"]
        np.testing.assert_array_equal(tok.turns_to_goal[:k], ref.turns_to_goal[:k])
        checked += k
    assert checked > 0
    old = {k: v for k, v in dags[0].items() if k != "turns_to_goal"}
    assert np.isnan(tokenize(old, free[old["scene"]]).turns_to_goal).all()
    # L_len with a turn cost: the target moves by cost * turns, and NaN tokens drop out
    b = {"valid": torch.ones(1, 3, dtype=torch.bool), "legal": torch.ones(1, 3, 7, dtype=torch.bool),
         "onpath": torch.ones(1, 3, 7, dtype=torch.bool), "target": torch.zeros(1, 3, dtype=torch.int64),
         "to_goal": torch.tensor([[2.0, 1.0, 0.0]]), "remaining": torch.tensor([[2.0, 1.0, 0.0]]),
         "turns_to_goal": torch.tensor([[1.0, float("nan"), 0.0]])}
    logits = torch.zeros(1, 3, 7)
    w = LossWeights(coord=0, valid=0, cov=0, length=1.0, length_beta=1.0)
    exact = torch.tensor([[7.0, 123.0, 0.0]]) / 64.0
    assert composite_loss(logits, exact, b, w, "subgoal", 5.0)[1]["len"] == 0.0
    assert composite_loss(logits, exact, b, w, "subgoal", 0.0)[1]["len"] > 0.0
    from pathformer.model import ModelConfig
    for bad in (-1.0, float("nan"), "5", True):
        with pytest.raises(ValueError, match="value_turn_cost"):
            ModelConfig(value_target="subgoal", value_turn_cost=bad)
    with pytest.raises(ValueError, match="value_turn_cost"):
        ModelConfig(value_target="total", value_turn_cost=5.0)


def test_value_head_fine_tune_keeps_the_policy_and_learns_the_subgoal_head(dagger_set, tiny_model,
                                                                           small_corpus, tmp_path):
    """train_only = [len_head] with a fresh "subgoal" head: every other weight stays bit-identical
    (so the policy logits do), the head learns, and the export carries the head to the graph."""
    from pathformer.model_io import load_runner
    run, _ = tiny_model
    out, _ = dagger_set
    cfg = yaml.safe_load(TINY.read_text())
    cfg["model"].update({"value_hidden": 16, "value_target": "subgoal"})
    cfg["train"].update({"init_from": str(run / "best.pt"), "dagger_sets": [str(out)], "lr": 3e-3, "eval_every": 3,
                         "train_only": ["len_head"]})
    cfg["loss"] = {"length": 1.0, "length_beta": 1.0}
    c = tmp_path / "vh.yaml"
    c.write_text(yaml.safe_dump(cfg))
    train(small_corpus, c, tmp_path / "vh", progress=False)
    base = torch.load(run / "best.pt", weights_only=False)["model"]
    tuned = torch.load(tmp_path / "vh" / "best.pt", weights_only=False)["model"]
    assert {k for k in tuned if k.startswith("len_head.")} == {"len_head.0.weight", "len_head.0.bias",
                                                               "len_head.2.weight", "len_head.2.bias"}
    assert all(torch.equal(base[k], tuned[k]) for k in base if not k.startswith("len_head."))
    log = (tmp_path / "vh" / "log.csv").read_text().strip().splitlines()
    val_len = [float(r.split(",")[-1]) for r in log[1:]]
    assert len(val_len) >= 2 and min(val_len[1:]) < val_len[0]
    onnx = tmp_path / "vh.onnx"
    info = export(tmp_path / "vh", onnx)
    assert info["max_abs_logit_diff"] <= 1e-4   # logits and remaining, torch vs onnxruntime
    runner, meta = load_runner(onnx)
    assert runner.value_target == "subgoal" and meta["model_config"]["value_target"] == "subgoal"
    # a config naming no parameter is refused
    cfg["train"]["train_only"] = ["no_such_layer"]
    c.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match="matches no parameter"):
        train(small_corpus, c, tmp_path / "bad", progress=False)


def test_beam_rollouts_are_the_leaves_of_the_beams_tree(tiny_model, small_corpus, tmp_path):
    """--decoder beam: one record per leaf of the exported beam's tree that leaves the expert's
    path (every state the beam ranked is in some record), expert-labelled like greedy rollouts;
    deterministic across worker counts; bad settings are clear errors."""
    from pathformer.dagger import beam_config
    from pathformer.decode import Request, beam_search
    from pathformer.model_io import load_runner
    _, onnx = tiny_model
    info = run_dagger(onnx, small_corpus, tmp_path / "b", limit=12, seed=3, workers=1, decoder="beam", beam=3)
    assert info["decoder"] == "beam" and info["beam"] == 3 and info["records"] > 12
    recs = [json.loads(l) for l in (tmp_path / "b" / "records.jsonl").read_text().splitlines()]
    free, _ = load_scenes(small_corpus)
    by_id = {r["id"]: r for r in load_trajectories(small_corpus, "train")}
    runner, meta = load_runner(onnx)
    cfg = beam_config(meta, runner, 3)
    got: dict = {}
    for r in recs:
        src_id = r["id"]
        assert isinstance(r["leaf"], int) and src_id in by_id
        src = by_id[src_id]
        ref = [src["start"]] + src["path"]
        states = [r["start"]] + r["path"]
        k = r["learn_from"]
        assert states[:k] == ref[:k] and states[k] != ref[k]
        tok = tokenize(r, free[r["scene"]])   # neighbour moves, legal labels
        assert np.isfinite(tok.turns_to_goal).all()
        got.setdefault(src_id, set()).add(tuple(map(tuple, r["path"])))
    for src_id, paths in got.items():
        src = by_id[src_id]
        seen = set()
        beam_search(runner, Request.from_record(src, free[src["scene"]]), cfg,
                    visit=lambda p: seen.add(tuple(tuple(int(v) for v in c) for c in p)))
        gt = tuple(map(tuple, src["path"]))
        off = {p for p in seen if p and p != gt[:len(p)]}
        assert paths <= off   # every record is a hypothesis the beam ranked
        # and every such one is in a record, up to max_extra (30) states beyond the expert's length
        assert all(any(q[:len(p)] == p for q in paths) for p in off if len(p) <= len(gt) + 30)
        assert not any(p != q and q[:len(p)] == p for p in paths for q in paths)   # leaves only
    run_dagger(onnx, small_corpus, tmp_path / "b2", limit=12, seed=3, workers=2, decoder="beam", beam=3)
    assert (tmp_path / "b2" / "records.jsonl").read_bytes() == (tmp_path / "b" / "records.jsonl").read_bytes()
    with pytest.raises(ValueError, match="greedy or beam"):
        run_dagger(onnx, small_corpus, tmp_path / "x", limit=2, decoder="sample")
    with pytest.raises(ValueError, match="--beam"):
        run_dagger(onnx, small_corpus, tmp_path / "x", limit=2, decoder="beam", beam=0)
