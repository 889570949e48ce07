"""Distillation (TrainConfig.distill_*, losses.distill_loss): a student trained on a teacher's
masked move distribution as well as the expert's moves."""
import pytest
import torch

from pathformer.corpus import load_scenes, load_trajectories
from pathformer.data import collate, pack_by_scene
from pathformer.losses import distill_loss
from pathformer.train import TrainConfig, load_checkpoint, load_config, train

TEACHER = """model: {d_model: 32, n_layers: 2, n_heads: 2, d_ff: 64, value_hidden: 16, value_target: subgoal}
train: {seed: 0, epochs: 2, batch_packs: 4, lr: 3.0e-3, warmup_steps: 5, eval_every: 20, val_packs: 8, threads: 1}
"""
STUDENT = """model: {d_model: 32, n_layers: 1, n_heads: 2, d_ff: 64, value_hidden: 16, value_target: subgoal}
train: {seed: 1, epochs: 1, batch_packs: 4, lr: 1.0e-3, warmup_steps: 5, eval_every: 20, val_packs: 8, threads: 1,
        init_from: %s, init_blocks: [0], distill_from: %s, distill_weight: %s}
"""


def _batch(corpus, n_prefix=0, n_packs=8):
    free, _ = load_scenes(corpus)
    recs = [r for r in load_trajectories(corpus, "all") if r["split"] == "val"]
    return collate(pack_by_scene(recs, free, 512)[:n_packs], free, n_prefix)


def _logits(model, b):
    with torch.no_grad():
        logits, _ = model(b["free"], b["cell"], b["goal"], b["phase"], b["task"], b["final"], b["prev_move"],
                          b["t"], b["attn_mask"])
    return logits


@pytest.fixture(scope="module")
def teacher(small_corpus, tmp_path_factory):
    d = tmp_path_factory.mktemp("kd")
    (d / "t.yaml").write_text(TEACHER)
    train(small_corpus, d / "t.yaml", d / "teacher", progress=False)
    return d


def test_distill_loss_is_zero_for_the_teacher_itself_and_ignores_illegal_moves(small_corpus):
    b = _batch(small_corpus)
    torch.manual_seed(0)
    t = torch.randn(b["legal"].shape)
    # the same logits up to a constant per token: the same distribution
    assert float(distill_loss(t + 3.0, t, b)) == pytest.approx(0.0, abs=1e-6)
    # illegal moves carry no probability: changing them changes nothing
    s = t.masked_fill(~b["legal"], 50.0)
    assert float(distill_loss(s, t, b)) == pytest.approx(0.0, abs=1e-6)
    other = torch.randn(b["legal"].shape)
    kl = float(distill_loss(other, t, b))
    assert kl > 0.01
    # T^2 scaling keeps the loss at the same order at another temperature
    assert 0.1 * kl < float(distill_loss(other, t, b, temperature=2.0)) < 10 * kl


def test_bad_distill_settings_are_refused(tmp_path):
    with pytest.raises(ValueError, match="distill_from"):
        TrainConfig(distill_weight=1.0)
    with pytest.raises(ValueError, match="distill_weight"):
        TrainConfig(distill_from="x.pt", distill_weight=-1.0)
    with pytest.raises(ValueError, match="distill_temperature"):
        TrainConfig(distill_from="x.pt", distill_weight=1.0, distill_temperature=0.0)
    with pytest.raises(ValueError, match="distill_weight"):
        TrainConfig(distill_from="x.pt", distill_weight=float("nan"))


def test_a_distilled_student_is_closer_to_its_teacher(teacher, small_corpus, tmp_path):
    """Same init, seed and data; only the distillation term differs: the distilled one-block
    student's move distribution is nearer the two-block teacher's on val tokens."""
    ck = teacher / "teacher" / "checkpoint.pt"
    kls = {}
    for w in (0.0, 5.0):
        cfg = tmp_path / f"s{w}.yaml"
        cfg.write_text(STUDENT % (ck, ck if w else '""', w))
        train(small_corpus, cfg, tmp_path / f"s{w}", progress=False)
        student, t = load_checkpoint(tmp_path / f"s{w}" / "checkpoint.pt"), load_checkpoint(ck)
        b = _batch(small_corpus, t.cfg.n_prefix)
        kls[w] = float(distill_loss(_logits(student, b), _logits(t, b), b))
    assert kls[5.0] < kls[0.0]


def test_a_teacher_of_another_lattice_or_prefix_is_refused(teacher, small_corpus, tmp_path):
    ck = teacher / "teacher" / "checkpoint.pt"
    cfg = tmp_path / "p.yaml"
    cfg.write_text((STUDENT % ('""', ck, 1.0)).replace("value_target: subgoal}", "value_target: subgoal, scene_tokens: false}")
                   .replace("init_blocks: [0], ", ""))
    mc, _, _ = load_config(cfg)
    assert mc.n_prefix == 0 and load_checkpoint(ck).cfg.n_prefix > 0
    with pytest.raises(ValueError, match="scene prefix"):
        train(small_corpus, cfg, tmp_path / "p", progress=False)
    missing = tmp_path / "m.yaml"
    missing.write_text(STUDENT % (ck, tmp_path / "none.pt", 1.0))
    with pytest.raises(ValueError, match="cannot load checkpoint"):
        train(small_corpus, missing, tmp_path / "m", progress=False)
