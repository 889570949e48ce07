"""Corpus generation: format, invariants, determinism, bad arguments."""
import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from pathformer.corpus import CorpusError, generate_corpus, load_scenes, load_trajectories
from pathformer.expert import Expert
from pathformer.lattice import DEFAULT_SPEC as S
from pathformer.lattice import manhattan
from pathformer.stats import corpus_stats

ROOT = Path(__file__).resolve().parents[2]


def test_every_trajectory_is_valid_collision_free_and_segmentwise_shortest(small_corpus):
    free, occ = load_scenes(small_corpus)
    assert free.shape[1:] == S.shape and free.dtype == bool and not (free & occ).any()
    recs = load_trajectories(small_corpus)
    assert len(recs) == 300
    e = Expert()
    for r in recs:
        f = free[r["scene"]]
        cells = [r["start"]] + r["path"]
        assert all(manhattan(a, b) == 1 for a, b in zip(cells, cells[1:]))
        assert all(S.in_bounds(c) and f[S.index(c)] for c in cells)
        assert r["path"][-1] == r["waypoints"][-1]["cell"]
        assert len(r["phases"]) == len(r["path"])
        # each segment between consecutive waypoints is a shortest path on the free cells
        cur, k = tuple(r["start"]), 0
        for w in r["waypoints"]:
            d = e.distance(f, cur, w["cell"])
            seg = r["path"][k:k + d]
            assert seg[-1] == w["cell"] and set(r["phases"][k:k + d]) == {w["phase"]}
            k += d
            cur = tuple(w["cell"])
        assert k == len(r["path"])


def test_split_is_by_scene_and_exact(small_corpus):
    recs = load_trajectories(small_corpus)
    m = json.loads((small_corpus / "manifest.json").read_text())
    assert m["counts"]["train"] == 240 and m["counts"]["val"] == 60
    train_scenes = {r["scene"] for r in recs if r["split"] == "train"}
    val_scenes = {r["scene"] for r in recs if r["split"] == "val"}
    assert not train_scenes & val_scenes
    assert m["lattice"]["shape"] == [45, 45, 35]


def digest(d: Path) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(d.iterdir())}


def test_same_seed_gives_byte_identical_files_whatever_the_workers(tmp_path, small_corpus):
    generate_corpus(300, 7, tmp_path / "again", workers=2, progress=False)
    assert digest(tmp_path / "again") == digest(small_corpus)
    generate_corpus(300, 8, tmp_path / "other", workers=1, progress=False)
    assert digest(tmp_path / "other")["trajectories.jsonl"] != digest(small_corpus)["trajectories.jsonl"]


def test_stats_profile(small_corpus):
    st = corpus_stats(small_corpus)
    assert sum(c.get("train", 0) + c.get("val", 0) for c in st["per_task"].values()) == 300
    assert set(st["per_task"]) == {"reach", "pick", "place", "pick_place"}
    # the shares and lengths are those of the records, counted here from the definition
    recs = load_trajectories(small_corpus, "all")
    for split in ("train", "val"):
        rs = [r for r in recs if r["split"] == split]
        l1 = [sum(abs(a - b) for w0, w1 in zip([r["start"]] + [w["cell"] for w in r["waypoints"]][:-1],
                                               [w["cell"] for w in r["waypoints"]])
                  for a, b in zip(w0, w1)) for r in rs]
        share = sum(len(r["path"]) > m for r, m in zip(rs, l1)) / len(rs)
        assert st["detour_share"][split] == round(share, 4)
        assert st["length"][split]["max"] == max(len(r["path"]) for r in rs)
        assert st["length"][split]["mean"] == pytest.approx(sum(len(r["path"]) for r in rs) / len(rs))
    assert 0.0 < st["detour_share"]["train"] < 1.0   # the corpus has both kinds


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "pathformer.cli", *args], cwd=ROOT / "python_train",
                          capture_output=True, text=True, timeout=300)


def test_bad_arguments_fail_cleanly(tmp_path):
    r = run_cli("corpus", "--n", "0", "--out", str(tmp_path / "x"))
    assert r.returncode != 0 and "positive integer" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x").exists()
    blocker = tmp_path / "file"
    blocker.write_text("not a dir")
    r = run_cli("corpus", "--n", "5", "--out", str(blocker / "sub"))
    assert r.returncode == 1 and "cannot write" in r.stderr and "Traceback" not in r.stderr
    r = run_cli("stats", str(tmp_path))
    assert r.returncode == 1 and "not a corpus" in r.stderr


def test_non_empty_out_is_not_overwritten_without_force(tmp_path):
    (tmp_path / "keep.txt").write_text("precious")
    with pytest.raises(CorpusError, match="not empty"):
        generate_corpus(5, 0, tmp_path, progress=False)
    assert (tmp_path / "keep.txt").read_text() == "precious"


def test_interrupted_generation_leaves_no_corpus(tmp_path, monkeypatch):
    import pathformer.corpus as corpus

    def boom(*a, **k):
        raise RuntimeError("killed")
    monkeypatch.setattr(corpus, "_write_npz_deterministic", boom)
    with pytest.raises(RuntimeError):
        corpus.generate_corpus(20, 0, tmp_path / "c", progress=False)
    assert not (tmp_path / "c").exists()
    assert not list(tmp_path.glob(".c.tmp-*"))
