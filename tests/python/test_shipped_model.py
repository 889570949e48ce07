"""The committed default model (models/pathformer.onnx) on a small FRESH corpus (seed 11, 120
trajectories, never trained on). The floors sit just below the figures measured on this corpus
(decoding is deterministic; the margin absorbs float differences between onnxruntime builds), so a
change that costs the model or the default decoder more than about 0.005 fails here."""
import json
from pathlib import Path

import numpy as np
import pytest

from pathformer.corpus import generate_corpus
from pathformer.decode import (EXPORT_CLOSED, EXPORT_LEG_STOP, EXPORT_MERGE, EXPORT_ROLLOUT, EXPORT_ROLLOUT_TAU,
                               EXPORT_ROLLOUT_WIDTH, EXPORT_LEG_BEST, EXPORT_SELECT, EXPORT_TURN_PENALTY, EXPORT_VALUE_WEIGHTS,
                               DecodeConfig, Request, beam_search, greedy)
from pathformer.evaluate import run_eval
from pathformer.model_io import load_runner

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "models" / "pathformer.onnx"
# Measured on this corpus (`pytest tests/python/test_shipped_model.py`, the same run_eval calls):
#   greedy: stepwise 0.8531, F1 0.8942, success 1.0, length ratio 1.0378 (the masked greedy
#           heuristic: stepwise 0.6265)
#   default beam 5 (value-guided w 0.15 by two greedy rollouts per state, a leg's best rollout
#           completion taken when it beats every finisher, turn penalty 0.5, select "shortest",
#           merged, legs stopped at their first finish, a closed set per leg): stepwise 0.9920,
#           F1 0.9917, success 1.0, length ratio 1.0
GREEDY_MIN = {"success_rate": 0.995, "stepwise_accuracy": 0.848, "f1": 0.889}
GREEDY_MAX_LENGTH = 1.043
BEAM_MIN = {"success_rate": 0.995, "stepwise_accuracy": 0.987, "f1": 0.987}
BEAM_MAX_LENGTH = 1.005


@pytest.fixture(scope="module")
def fresh_corpus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fresh") / "c"
    generate_corpus(120, 11, out, workers=1, progress=False)
    return out


def test_committed_model_on_a_fresh_corpus(fresh_corpus, tmp_path):
    m = run_eval(MODEL, fresh_corpus, "all", "greedy", 5, tmp_path / "ev", baselines=True)
    model = m["model"]
    assert model["n"] == 120
    assert model["valid_rate"] == 1.0 and model["collision_free_rate"] == 1.0
    for k, floor in GREEDY_MIN.items():
        assert model[k] >= floor, (k, model[k])
    assert model["length_ratio"] <= GREEDY_MAX_LENGTH
    # clearly ahead of the masked greedy heuristic
    heur = m["baselines"]["masked_greedy_heuristic"]
    assert model["stepwise_accuracy"] > heur["stepwise_accuracy"] + 0.05
    # the default beam (value-guided, the model's exported weight) on the same requests
    b = run_eval(MODEL, fresh_corpus, "all", "beam", 5, tmp_path / "evb", baselines=False)
    assert b["decode_config"]["value_weight"] == EXPORT_VALUE_WEIGHTS["subgoal"]
    assert b["decode_config"]["turn_penalty"] == EXPORT_TURN_PENALTY > 0
    assert b["decode_config"]["select"] == EXPORT_SELECT == "shortest"
    assert b["decode_config"]["merge"] is EXPORT_MERGE is True
    assert b["decode_config"]["leg_stop"] is EXPORT_LEG_STOP is True
    assert b["decode_config"]["closed"] is EXPORT_CLOSED is True
    assert b["decode_config"]["rollout"] is EXPORT_ROLLOUT is True
    assert b["decode_config"]["rollout_width"] == EXPORT_ROLLOUT_WIDTH == 2
    assert b["decode_config"]["rollout_tau"] == EXPORT_ROLLOUT_TAU
    assert b["decode_config"]["leg_best"] is EXPORT_LEG_BEST is True
    beam = b["model"]
    assert beam["valid_rate"] == 1.0 and beam["collision_free_rate"] == 1.0
    for k, floor in BEAM_MIN.items():
        assert beam[k] >= floor, (k, beam[k])
    assert beam["length_ratio"] <= BEAM_MAX_LENGTH


def test_committed_model_metadata_and_golden():
    runner, meta = load_runner(MODEL)
    assert meta["format"] == "pathformer-step-v1" and meta["corpus_seed"] == "0"
    golden = json.loads((ROOT / "tests" / "data" / "golden_default.json").read_text())
    assert golden["model_sha256"] == __import__("hashlib").sha256(MODEL.read_bytes()).hexdigest(), \
        "models/pathformer.onnx changed: regenerate tests/data/golden_default.json (python -m pathformer.golden)"
    from pathformer.data import PHASE_ID, TASK_ID
    free = np.frombuffer(golden["free"].encode(), dtype=np.uint8).reshape(45, 45, 35) == ord("1")
    for c in golden["cases"]:
        req = Request(free, tuple(c["start"]), [tuple(w["cell"]) for w in c["waypoints"]],
                      [PHASE_ID[w["phase"]] for w in c["waypoints"]], TASK_ID[c["task"]])
        assert greedy(runner, req, DecodeConfig(t_max=golden["t_max"]))[0] == c["greedy_path"]
        vcfg = DecodeConfig(t_max=golden["t_max"], value_weight=golden["decode"]["value_weight"],
                            turn_penalty=golden["decode"]["turn_penalty"], select=golden["decode"]["select"],
                            merge=golden["decode"]["merge"], leg_stop=golden["decode"]["leg_stop"],
                            closed=golden["decode"]["closed"], rollout=golden["decode"]["rollout"],
                            rollout_tau=golden["decode"]["rollout_tau"],
                            rollout_width=golden["decode"]["rollout_width"],
                            rollout_turn_cost=golden["decode"]["rollout_turn_cost"],
                            rollout_slack=tuple(golden["decode"]["rollout_slack"]),
                            leg_best=golden["decode"]["leg_best"])
        assert beam_search(runner, req, vcfg)[0] == c["beam_path"]
    # the shipped graph carries the remaining head, and its beam default is value-guided
    assert runner.has_remaining and runner.value_target == "subgoal"
    assert meta["decode"]["value_weight"] == EXPORT_VALUE_WEIGHTS["subgoal"]
    assert golden["decode"]["value_weight"] == EXPORT_VALUE_WEIGHTS["subgoal"]
    assert meta["decode"]["turn_penalty"] == golden["decode"]["turn_penalty"] == EXPORT_TURN_PENALTY
    assert meta["decode"]["select"] == golden["decode"]["select"] == EXPORT_SELECT
