"""pathformer.misses: the first divergence judged on its task segment."""
import json

import pytest

from pathformer.misses import classify_miss, miss_profile

S = (0, 0, 0)
GT = [(1, 0, 0), (2, 0, 0), (2, 1, 0), (2, 2, 0)]          # +x +x +y +y: 1 turn
W = [(2, 2, 0)]


def test_equal_length_paths_are_told_apart_by_their_turns():
    assert classify_miss(S, W, GT, GT, True) == "exact"
    zigzag = [(1, 0, 0), (1, 1, 0), (2, 1, 0), (2, 2, 0)]  # +x +y +x +y: 3 turns
    assert classify_miss(S, W, zigzag, GT, True) == "equal_length_more_turns"
    other_order = [(0, 1, 0), (0, 2, 0), (1, 2, 0), (2, 2, 0)]  # +y +y +x +x: 1 turn
    assert classify_miss(S, W, other_order, GT, True) == "equal_length_same_turns"
    detour = [(1, 0, 0), (2, 0, 0), (3, 0, 0), (3, 1, 0), (3, 2, 0), (2, 2, 0)]
    assert classify_miss(S, W, detour, GT, True) == "longer"
    assert classify_miss(S, W, zigzag, GT, False) == "failed"


def test_the_heading_into_the_divergence_counts():
    # both turn once after the shared +x, but the expert's turn comes later: with the shared move
    # counted the expert has 1 turn (+x +x +y) and the prediction 2 (+x +y +x)
    gt, pred, w = [(1, 0, 0), (2, 0, 0), (2, 1, 0)], [(1, 0, 0), (1, 1, 0), (2, 1, 0)], [(2, 1, 0)]
    assert classify_miss(S, w, pred, gt, True) == "equal_length_more_turns"


def test_the_segment_is_the_one_the_divergence_is_in():
    # first waypoint (1, 0, 0) shared, the divergence and the detour are on the second segment
    w = [(1, 0, 0), (2, 2, 0)]
    detour = [(1, 0, 0), (2, 0, 0), (3, 0, 0), (3, 1, 0), (3, 2, 0), (2, 2, 0)]
    assert classify_miss(S, w, detour, GT, True) == "longer"


def test_profile_of_a_predictions_file(small_corpus, tmp_path):
    from pathformer.corpus import load_trajectories
    recs = load_trajectories(small_corpus, "all")[:3]
    p = tmp_path / "predictions.jsonl"
    p.write_text("".join(json.dumps({"id": r["id"], "pred": r["path"]}) + "\n" for r in recs))
    prof = miss_profile(small_corpus, p)
    assert prof["n"] == 3 and prof["exact"] == 3
    p.write_text(json.dumps({"id": 10 ** 9, "pred": []}) + "\n")
    with pytest.raises(ValueError, match="not in corpus"):
        miss_profile(small_corpus, p)


def test_bad_predictions_lines_are_refused(small_corpus, tmp_path):
    p = tmp_path / "predictions.jsonl"
    for bad in ('{"id": 1}', '[1, 2]', '{"pred": []}', '{"id": 1, "pred": 3}'):
        p.write_text(bad + "\n")
        with pytest.raises(ValueError, match="without an id and a pred"):
            miss_profile(small_corpus, p)
    p.write_text("{not json\n")
    with pytest.raises(ValueError):
        miss_profile(small_corpus, p)


def test_misses_cli_counts_the_kinds(small_corpus, tmp_path, capsys):
    from pathformer.cli import main
    from pathformer.corpus import load_trajectories
    recs = load_trajectories(small_corpus, "all")[:3]
    p = tmp_path / "predictions.jsonl"
    # two cut after one cell (not successes), one exact
    p.write_text("".join(json.dumps({"id": r["id"], "pred": r["path"][:1] if i < 2 else r["path"]}) + "\n"
                         for i, r in enumerate(recs)))
    assert main(["misses", "--corpus", str(small_corpus), "--predictions", str(p)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["n"], out["failed"], out["exact"]) == (3, 2, 1)
    assert main(["misses", "--corpus", str(small_corpus), "--predictions", str(tmp_path / "none.jsonl")]) == 1
    assert "no predictions file" in capsys.readouterr().err
