"""The training recipe (pathformer.recipe): its stage table against the configs, and its first stage
run end to end on a small corpus (the full recipe is documented in docs/training.md, not run here)."""
import json
from pathlib import Path

import onnx
import pytest
import yaml

from pathformer import recipe
from pathformer.cli import main

CONFIGS = Path(__file__).resolve().parents[2] / "python_train" / "configs"


@pytest.fixture(scope="module")
def recipe_corpus(tmp_path_factory):
    """100 paths on 12 scenes: 11 train scene packs, so the teacher's config (6 packs a step)
    trains 1 step an epoch, 5 in all: the whole first stage in seconds."""
    from pathformer.corpus import generate_corpus
    out = tmp_path_factory.mktemp("recipe") / "c"
    generate_corpus(100, 3, out, workers=1, progress=False)
    return out


def test_every_stage_reads_a_config_and_starts_from_an_earlier_stage():
    seen = []
    for st in recipe.STAGES:
        assert (CONFIGS / st.config).is_file(), st.config
        if st.init:
            assert st.init[0] in seen, f"{st.name} starts from {st.init[0]}, not an earlier stage"
            assert st.init[1] in ("best", "last")
        for r in st.dagger:
            assert r.stage in seen, f"{st.name} trains on rollouts of {r.stage}, not an earlier stage"
        assert all(s in range(1, 7) for s in st.extra_seeds), "extra corpora use seeds 1-6 only"
        seen.append(st.name)
    assert len(set(seen)) == len(seen)
    # the student starts from the teacher's blocks: the config keeps `init_blocks`
    student = yaml.safe_load((CONFIGS / "student_2l.yaml").read_text())
    assert student["train"]["init_blocks"] == [0, 1]
    assert recipe.STAGES[0].init == () and recipe.STAGES[-1].config == "value_beamstates.yaml"


def test_a_stage_config_points_into_the_run_folder_and_keeps_everything_else(tmp_path):
    runs = tmp_path / "runs"
    (runs / "student-4").mkdir(parents=True)
    (runs / "student-4" / "best.pt").write_bytes(b"x")
    st = next(s for s in recipe.STAGES if s.name == "student-5")
    extra = [runs / "corpora" / f"seed-{s}" for s in st.extra_seeds]
    dagger = [runs / "rollouts" / r.name for r in st.dagger]
    d = recipe.stage_config(st, runs, extra, dagger)
    src = yaml.safe_load((CONFIGS / st.config).read_text())
    assert d["train"]["init_from"] == str(runs / "student-4" / "best.pt")
    assert d["train"]["extra_corpora"] == [str(p) for p in extra] and len(extra) == 6
    assert d["train"]["dagger_sets"] == [str(runs / "rollouts" / "student-r1"), str(runs / "rollouts" / "student4-r1")]
    for key in ("model", "loss"):
        assert d[key] == src[key]
    for key, v in src["train"].items():
        if key not in ("init_from", "extra_corpora", "dagger_sets"):
            assert d["train"][key] == v, key
    # without the earlier stage's checkpoint the stage refuses to start
    with pytest.raises(ValueError, match="no checkpoint"):
        recipe.stage_config(st, tmp_path / "empty", extra, dagger)


def test_the_first_stage_runs_end_to_end_and_hands_its_run_to_the_next(recipe_corpus, tmp_path, capsys):
    runs = tmp_path / "runs"
    assert main(["recipe", "--corpus", str(recipe_corpus), "--out", str(runs), "--stages", "1", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    run = runs / "teacher-imitation"
    assert out["stages"] == {"teacher-imitation": str(run)}
    trained = yaml.safe_load((run / "config.yaml").read_text())
    assert trained["train"]["init_from"] == "" and trained["model"]["n_layers"] == 4
    rows = (run / "log.csv").read_text().splitlines()
    assert len(rows) >= 2 and float(rows[-1].split(",")[1]) == pytest.approx(5.0)  # 5 epochs
    meta = {p.key: p.value for p in onnx.load(str(run / "model.onnx")).metadata_props}
    assert json.loads(meta["model_config"])["n_layers"] == 4
    assert (run / "done.json").exists()
    # the second stage starts from this run's best checkpoint
    nxt = recipe.stage_config(recipe.STAGES[1], runs, [], [runs / "rollouts" / "teacher-r1"])
    assert nxt["train"]["init_from"] == str(run / "best.pt")
    # a finished stage is not trained again
    mtime = (run / "checkpoint.pt").stat().st_mtime_ns
    assert main(["recipe", "--corpus", str(recipe_corpus), "--out", str(runs), "--stages", "1", "--quiet"]) == 0
    assert (run / "checkpoint.pt").stat().st_mtime_ns == mtime


def test_bad_stage_count_is_a_clear_error(tmp_path, capsys):
    assert main(["recipe", "--corpus", str(tmp_path / "c"), "--out", str(tmp_path / "r"), "--stages", "99"]) == 1
    assert "--stages must be" in capsys.readouterr().err
    assert main(["recipe", "--stages", "1"]) == 1
    assert "--corpus and --out are required" in capsys.readouterr().err


def test_list_prints_every_stage_with_its_config(capsys):
    assert main(["recipe", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(recipe.STAGES)
    for line, st in zip(lines, recipe.STAGES):
        assert st.name in line and st.config in line
