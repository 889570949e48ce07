"""The committed default model (models/pathformer.onnx) on a small FRESH corpus (seed 11, never
trained on). Thresholds are the measured D1 greedy figures (README) minus a margin; the issue's
target F1 >= 0.98 is not met yet by this model (stepwise >= 0.97 is), see models/MODEL_CARD.md."""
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
# Default beam 5 (value-guided w 0.15 by two greedy rollouts per state, a leg's best rollout
# completion taken when it beats every finisher, turn penalty 0.5, select "shortest", merged, legs
# stopped at their first finish, a closed set per leg, turns per leg) on the same 120 fresh
# trajectories, measured for the shipped 2-layer model (stage 11's weights, the rollout beam with
# leg_best of session 32): stepwise 0.992, F1 0.992, success 1.0, length 1.0 (without leg_best,
# session 31's default: 0.979, F1 0.980, length 1.0009; the head's value, `--no-rollout`, as shipped
# in sessions 27-30: 0.967, F1 0.969, length 1.0032); greedy (the policy is stage 10's, bit for
# bit) 0.853, F1 0.894, length 1.038 (earlier stages and decoders: git log of this file). The
# floors are the D1 targets less a margin.
BEAM_MIN = {"success_rate": 0.98, "stepwise_accuracy": 0.96, "f1": 0.97}
BEAM_MAX_LENGTH = 1.02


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
    # measured for the shipped 2-layer model (stage 10): success 1.0, stepwise 0.853, F1 0.894,
    # length 1.038 (stage 9: 1.0, 0.872, 0.904, 1.025); the masked greedy heuristic: stepwise 0.627
    assert model["success_rate"] >= 0.97
    assert model["stepwise_accuracy"] >= 0.80
    assert model["f1"] >= 0.83
    assert model["length_ratio"] <= 1.10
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
    assert beam["success_rate"] >= BEAM_MIN["success_rate"]
    assert beam["stepwise_accuracy"] >= BEAM_MIN["stepwise_accuracy"]
    assert beam["f1"] >= BEAM_MIN["f1"]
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
