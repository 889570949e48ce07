"""The step-token features, scene prefix, training forward and cached step of pathformer.model equal
the frozen pre-optimisation code (tests/python/reference_features.py), the parameters (state_dict)
are unchanged, and the exported step graph stays small and equal to the reference."""
import hashlib
import json

import numpy as np
import pytest
import torch

import reference_features as R
from pathformer.model import ModelConfig, PathFormer

SMALL = dict(d_model=32, n_layers=2, n_heads=2, d_ff=64)


def _model(seed=0, **kw):
    torch.manual_seed(seed)
    m = PathFormer(ModelConfig(**{**SMALL, **kw})).eval()
    # non-trivial weights everywhere (biases, LayerNorms, embeddings), like a trained model
    with torch.no_grad():
        for p in m.parameters():
            p.add_(0.05 * torch.randn_like(p))
    return m


def _grids(b, seed):
    """b grids: random occupancy of different densities, one all-free and one all-blocked."""
    g = torch.Generator().manual_seed(seed)
    dens = [0.2, 0.5, 0.8, 0.0, 1.0]
    return torch.stack([torch.rand(45, 45, 35, generator=g) >= dens[i % len(dens)] for i in range(b)])


def _cells(b, n, seed, cfg):
    """Cells and goals inside, on/near the border of and well outside the lattice."""
    g = torch.Generator().manual_seed(seed)
    lo = torch.tensor(cfg.lattice_min)
    shape = torch.tensor(cfg.lattice)
    out = []
    for _ in range(2):
        kind = torch.randint(0, 4, (b, n, 1), generator=g)
        inside = lo + (torch.rand(b, n, 3, generator=g) * shape).long()
        border = lo + torch.where(torch.rand(b, n, 3, generator=g) < 0.5, 0, shape - 1) \
            + torch.randint(-3, 4, (b, n, 3), generator=g)
        far = lo + torch.randint(-70, 110, (b, n, 3), generator=g)
        mixed = torch.where(torch.rand(b, n, 3, generator=g) < 0.5, inside, border)
        out.append(torch.where(kind == 0, inside, torch.where(kind == 1, border, torch.where(kind == 2, far, mixed))))
    return out


def _tokens(b, n, seed, cfg):
    g = torch.Generator().manual_seed(seed + 1)
    cell, goal = _cells(b, n, seed, cfg)
    return dict(cell=cell, goal=goal, phase=torch.randint(0, 7, (b, n), generator=g),
                task=torch.randint(0, 4, (b, n), generator=g), final=torch.randint(0, 2, (b, n), generator=g),
                prev_move=torch.randint(0, 7, (b, n), generator=g), t=torch.randint(-5, 300, (b, n), generator=g))


ARGS = ("cell", "goal", "phase", "task", "final", "prev_move", "t")


@pytest.mark.parametrize("b,n", [(1, 1), (5, 1), (1, 6), (5, 6)])
@pytest.mark.parametrize("cfg_kw", [{}, {"patch": (2, 3, 1), "ray_len": 10}])
@pytest.mark.parametrize("shared", [True, False])
def test_features_equal_reference(b, n, cfg_kw, shared):
    """Occupancy features and step embeddings: one grid shared by the rows (the step graph) or one
    grid per row (training), cells near and outside the lattice border."""
    m = _model(**cfg_kw)
    for seed in range(3):
        grids = _grids(b, seed)
        if shared:
            grids = grids[:1].expand(b, -1, -1, -1)
        tok = _tokens(b, n, seed, m.cfg)
        free_flat = grids.to(torch.float32).reshape(b, -1)
        with torch.no_grad():
            ref_patch, ref_feat = R.raw_features(m, free_flat, tok["cell"], tok["goal"])
            ref_e = R.step_embedding(m, free_flat, *[tok[k] for k in ARGS])
            if shared:
                grid, row_base = m.grid_flat(grids[0]), None
            else:
                grid = m.grid_flat(grids)
                row_base = (torch.arange(b) * (grid.shape[1] // b)).repeat_interleave(n)[:, None]
            ci = (tok["cell"] - m.lat_min).reshape(-1, 3)
            off = (tok["goal"] - tok["cell"]).reshape(-1, 3)
            patch, feat = m.occupancy_features(grid, row_base, ci, off)
            e = m.step_embedding(grid, row_base, *[tok[k] for k in ARGS])
        assert patch.shape == (b * n, ref_patch.shape[-1]) and feat.shape == (b * n, 27)
        assert torch.equal(patch, ref_patch.reshape(b * n, -1))
        assert (feat - ref_feat.reshape(b * n, -1)).abs().max() <= 1e-6
        assert (e - ref_e.reshape(b * n, -1)).abs().max() <= 1e-6


def test_features_see_the_blocked_cells():
    """The comparison above is not vacuous: features react to the occupancy."""
    m = _model()
    tok = _tokens(1, 4, 0, m.cfg)
    a = m.grid_flat(_grids(1, 0)[0])
    b = m.grid_flat(torch.ones(45, 45, 35, dtype=torch.bool))
    ci = (tok["cell"] - m.lat_min).reshape(-1, 3)
    off = (tok["goal"] - tok["cell"]).reshape(-1, 3)
    assert not torch.equal(m.occupancy_features(a, None, ci, off)[1], m.occupancy_features(b, None, ci, off)[1])


def test_scene_patches_equal_reference():
    m = _model()
    grids = _grids(3, 1)
    grid = m.grid_flat(grids)
    row = torch.arange(3) * (grid.shape[1] // 3)
    ref = R.scene_patches(m, grids.to(torch.float32))
    assert torch.equal(m.scene_patches(grid, torch.arange(m.cfg.n_prefix), row[:, None, None]), ref)
    one = m.grid_flat(grids[1])
    assert torch.equal(m.scene_patches(one, torch.arange(m.cfg.n_prefix)), ref[1])
    assert torch.equal(m.scene_patches(one, torch.arange(7)), ref[1, :7])
    assert m.scene_patches(one, torch.arange(0)).shape == (0, ref.shape[-1])


@pytest.mark.parametrize("scene_tokens", [True, False])
def test_forward_equals_reference(scene_tokens):
    m = _model(scene_tokens=scene_tokens)
    b, n = 3, 9
    tok = _tokens(b, n, 2, m.cfg)
    grids = _grids(b, 2)
    with torch.no_grad():
        lo, rem = m(grids, *[tok[k] for k in ARGS])
        lo_r, rem_r = R.forward(m, grids, *[tok[k] for k in ARGS])
        # a packed-sequence mask (two trajectories behind one prefix), as collate() builds it
        tot = m.cfg.n_prefix + n
        seg = torch.tensor([0] * m.cfg.n_prefix + [1] * 4 + [2] * 5)
        mask = (torch.ones(tot, tot, dtype=torch.bool).tril() & ((seg[:, None] == seg[None]) | (seg[None] == 0)))
        mask = mask[None, None].expand(b, -1, -1, -1)
        lo_m, _ = m(grids, *[tok[k] for k in ARGS], attn_mask=mask)
        lo_mr, _ = R.forward(m, grids, *[tok[k] for k in ARGS], attn_mask=mask)
    assert (lo - lo_r).abs().max() <= 1e-5 and (rem - rem_r).abs().max() <= 1e-5
    assert (lo_m - lo_mr).abs().max() <= 1e-5


def test_training_gradients_equal_reference():
    m = _model()
    m.train()
    tok = _tokens(2, 5, 3, m.cfg)
    grids = _grids(2, 3)
    lo, rem = m(grids, *[tok[k] for k in ARGS])
    (lo.square().sum() + rem.sum()).backward()
    g_new = {k: p.grad.clone() for k, p in m.named_parameters()}
    m.zero_grad()
    lo, rem = R.forward(m, grids, *[tok[k] for k in ARGS])
    (lo.square().sum() + rem.sum()).backward()
    for k, p in m.named_parameters():
        assert (g_new[k] - p.grad).abs().max() <= 1e-5 * max(1.0, float(p.grad.abs().max())), k


def _rollout(m, step_fn, free, seed):
    """Prefix + 1 token, 2 more single tokens, a 3-token call, then a beam of 5 rows (cache
    reordered like beam search does) for 2 steps. Returns all outputs."""
    outs = []
    pk, pv = m.empty_cache(1)
    b = 1
    for i, n in enumerate([1, 1, 1, 3, 1, 1]):
        if i == 4:
            idx = torch.tensor([0, 0, 0, 0, 0])
            pk, pv, b = pk[:, idx], pv[:, idx], 5
        if i == 5:
            idx = torch.tensor([4, 2, 2, 0, 1])
            pk, pv = pk[:, idx], pv[:, idx]
        tok = _tokens(b, n, seed + i, m.cfg)
        n_pre = torch.tensor([m.cfg.n_prefix if i == 0 else 0])
        with torch.no_grad():
            lo, pk, pv = step_fn(m, free, n_pre, *[tok[k] for k in ARGS], pk, pv)
        outs.append((lo, pk, pv))
    return outs


@pytest.mark.parametrize("scene_tokens", [True, False])
def test_step_equals_reference(scene_tokens):
    m = _model(scene_tokens=scene_tokens)
    free = _grids(1, 4)[0].to(torch.uint8)
    new = _rollout(m, PathFormer.step, free, 10)
    ref = _rollout(m, R.step, free, 10)
    for (a, ak, av), (r, rk, rv) in zip(new, ref):
        assert a.shape == r.shape and ak.shape == rk.shape
        assert (a - r).abs().max() <= 1e-5
        assert (ak - rk).abs().max() <= 1e-5 and (av - rv).abs().max() <= 1e-5


# (name, shape) of every state_dict entry of PathFormer(ModelConfig()), frozen with the first form of
# the step graph (reference_features.py): checkpoints trained with any version must still load.
STATE_DICT_SHA256 = "91f2aa63806920fbda473956a7f4ab6be3a964c349eb4926b659546701af4c24"
STATE_DICT_ENTRIES = 74


def test_state_dict_names_and_shapes_unchanged():
    sd = PathFormer(ModelConfig()).state_dict()
    entries = [[k, list(v.shape)] for k, v in sd.items()]
    assert len(entries) == STATE_DICT_ENTRIES
    assert hashlib.sha256(json.dumps(entries).encode()).hexdigest() == STATE_DICT_SHA256


# Node counts of the exported default-config step graph: before this optimisation 1089 stored / 637
# after onnxruntime's ORT_ENABLE_ALL; measured after it: see the bounds below (a little headroom).
MAX_NODES = 560
MAX_NODES_OPTIMIZED = 260


@pytest.fixture(scope="module")
def default_onnx(tmp_path_factory):
    from pathformer.export import export_model
    m = _model(seed=1, **{k: v for k, v in ModelConfig().to_dict().items() if k in SMALL})
    p = tmp_path_factory.mktemp("onnx") / "default.onnx"
    export_model(m, p)
    return m, p


def test_exported_step_graph_is_small(default_onnx):
    from pathformer.bench import node_counts
    m, p = default_onnx
    assert m.cfg.d_model == 128 and m.cfg.n_layers == 4
    c = node_counts(p)
    assert c["nodes"] <= MAX_NODES and c["nodes_optimized"] <= MAX_NODES_OPTIMIZED, c


def test_exported_step_graph_equals_reference(default_onnx):
    """onnxruntime on the exported graph vs the frozen torch step: prefix call, cache growth to a
    beam of 5 rows with reordering, a multi-token call."""
    import onnxruntime as ort
    from pathformer.decode import FEED_NAMES
    m, p = default_onnx
    sess = ort.InferenceSession(str(p), providers=["CPUExecutionProvider"])

    def ort_step(_m, free, n_pre, *args):
        feeds = {"free": free.numpy(), "n_prefix": n_pre.numpy()}
        feeds.update({k: a.numpy() for k, a in zip(FEED_NAMES + ("past_k", "past_v"), args)})
        return tuple(torch.from_numpy(x) for x in sess.run(["logits", "present_k", "present_v"], feeds))

    free = _grids(1, 5)[0].to(torch.uint8)
    ref = _rollout(m, R.step, free, 20)
    got = _rollout(m, ort_step, free, 20)
    for (a, ak, av), (r, rk, rv) in zip(got, ref):
        assert a.shape == r.shape and ak.shape == rk.shape
        assert (a - r).abs().max() <= 1e-4
        assert (ak - rk).abs().max() <= 1e-4 and (av - rv).abs().max() <= 1e-4
    assert np.isfinite(got[-1][0].numpy()).all()
