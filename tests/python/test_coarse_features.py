"""The coarse occupancy patch (ModelConfig.coarse_patch) equals a slow loop over its definition, in
the training forward (one grid per row) and the step graph (one shared grid), and a model grown
with it from one without starts as exactly the same function."""
import dataclasses

import numpy as np
import pytest
import torch

from pathformer.model import PathFormer
from test_features import ARGS, _grids, _model, _tokens

COARSE = dict(coarse_patch=(3, 3, 2), coarse_block=3, scene_tokens=False)


def reference_block(m, free, c):
    """Blocked fraction of coarse cell c (3 coarse coordinates inside the coarse grid), straight
    from the definition: its coarse_block^3 lattice cells, those past the lattice counted blocked."""
    cb = m.cfg.coarse_block
    sx, sy, sz = m.cfg.lattice
    n_blocked = 0
    for i in range(cb):
        for j in range(cb):
            for k in range(cb):
                x, y, z = c[0] * cb + i, c[1] * cb + j, c[2] * cb + k
                n_blocked += 1 if (x >= sx or y >= sy or z >= sz) else int(not free[x, y, z])
    return n_blocked / cb ** 3


def _reference_patch(m, free, ci):
    """[Kc] blocked fraction of the coarse cells around ci's, straight from the definition."""
    cb = m.cfg.coarse_block
    dims = [-(-n // cb) for n in m.cfg.lattice]
    out = []
    for d in m.coarse_offsets.tolist():
        c = [ci[a] // cb + d[a] for a in range(3)]
        if any(not 0 <= c[a] < dims[a] for a in range(3)):
            out.append(1.0)   # outside the coarse grid: blocked
            continue
        out.append(reference_block(m, free, c))
    return np.array(out)


@pytest.mark.parametrize("block", [3, 4])   # 4 does not divide the 45 x 45 x 35 lattice: padded edges
def test_coarse_patch_equals_the_definition(block):
    m = _model(**{**COARSE, "coarse_block": block})
    b, n = 3, 5
    grids = _grids(b, 2)
    tok = _tokens(b, n, 2, m.cfg)
    ci = (tok["cell"] - m.lat_min).reshape(-1, 3)
    row = torch.arange(b).repeat_interleave(n)[:, None]
    with torch.no_grad():
        batched = m.coarse_features(m.coarse_grid(grids), row, ci)
        shared = m.coarse_features(m.coarse_grid(grids[1]), None, ci)
    assert batched.shape == (b * n, 7 * 7 * 5)
    assert m.coarse_grid(grids).shape == (1, b * (int(m.coarse_dims.prod()) + 1))
    for t in range(b * n):
        want = _reference_patch(m, grids[row[t, 0]].numpy(), ci[t].tolist())
        assert np.abs(batched[t].numpy() - want).max() <= 1e-6
        assert np.abs(shared[t].numpy() - _reference_patch(m, grids[1].numpy(), ci[t].tolist())).max() <= 1e-6
    # not vacuous: grids of different densities give different patches for cells inside
    assert not torch.equal(batched[:n], shared[:n])


def _two_maps_inside(cfg):
    """Two grids and 2 x 6 step tokens whose cells lie inside the lattice, t = 0..5 (the steps a
    decode makes), for comparing the step graph with the training forward."""
    grids = _grids(2, 3)
    tok = _tokens(2, 6, 3, cfg)
    inside = torch.tensor(cfg.lattice_min) + torch.randint(0, 30, (2, 6, 3), generator=torch.Generator().manual_seed(0))
    tok["cell"], tok["t"] = inside, torch.arange(6).repeat(2, 1)
    return grids, tok


def test_step_graph_path_equals_training_forward_with_the_patch():
    m = _model(**COARSE)
    grids, tok = _two_maps_inside(m.cfg)
    with torch.no_grad():
        logits, _ = m(grids, *[tok[k] for k in ARGS])
        k, v = m.empty_cache(1)
        step, _, _ = m.step(grids[1], torch.tensor([0]), *[tok[a][1:2] for a in ARGS], k, v)
    assert (logits[1:2] - step).abs().max() <= 1e-5


def test_a_model_grown_with_the_patch_starts_as_its_source(tmp_path):
    """Through `init_from` (train._init_weights), as student_2l_coarse.yaml adds the patch to a
    model trained without it."""
    from pathformer.train import _init_weights
    src = _model(scene_tokens=False)
    ck = tmp_path / "src.pt"
    torch.save({"model": src.state_dict(), "model_config": src.cfg.to_dict(), "meta": {}}, ck)
    grown = PathFormer(dataclasses.replace(src.cfg, coarse_patch=COARSE["coarse_patch"]))
    _init_weights(grown, ck, "coarse.yaml", "cpu")
    grown.eval()
    assert torch.equal(grown.w_coarse.weight, torch.zeros_like(grown.w_coarse.weight))
    grids = _grids(2, 4)
    tok = _tokens(2, 5, 4, src.cfg)
    with torch.no_grad():
        a, _ = src(grids, *[tok[k] for k in ARGS])
        b, _ = grown(grids, *[tok[k] for k in ARGS])
        torch.nn.init.normal_(grown.w_coarse.weight, std=0.1)   # a trained projection does change it
        c, _ = grown(grids, *[tok[k] for k in ARGS])
    assert torch.equal(a, b)
    assert (a - c).abs().max() > 1e-3


def test_a_model_with_the_patch_exports_and_imports(tmp_path):
    """The coarse grid and patch are computed inside the step graph (onnxruntime = torch), and the
    graph's weights come back with `pathformer import-onnx`."""
    from pathformer.export import export_model, parity_error
    from pathformer.import_onnx import import_onnx
    m = _model(**COARSE)
    p = tmp_path / "coarse.onnx"
    export_model(m, p)
    assert parity_error(m, p) <= 1e-4
    out = import_onnx(p, tmp_path / "run" / "checkpoint.pt")
    assert out["max_abs_diff"] <= 1e-4


def test_the_exported_graph_computes_the_coarse_grid_once_per_map(tmp_path):
    """The step graph returns its coarse grid (coarse_out) for an empty coarse_in and uses a given
    one otherwise; OrtRunner feeds it back while the map is unchanged and recomputes it when the map
    changes: logits = torch's at every step of two maps, and a stale grid would be visible."""
    import onnxruntime as ort
    from pathformer.decode import OrtRunner, TorchRunner
    from pathformer.export import export_model
    from pathformer.model_io import read_metadata
    m = _model(**COARSE)
    with torch.no_grad():
        m.w_coarse.weight.normal_(0.0, 0.5)        # the grid must matter for the check to bite
    p = tmp_path / "coarse.onnx"
    export_model(m, p)
    sess = ort.InferenceSession(str(p), providers=["CPUExecutionProvider"])
    assert [i.name for i in sess.get_inputs()][-1] == "coarse_in"
    assert [o.name for o in sess.get_outputs()][-1] == "coarse_out"
    ortr, tr = OrtRunner(sess, read_metadata(sess)), TorchRunner(m)
    maps = [g.numpy().astype(np.uint8) for g in _grids(2, seed=5)]
    rng = np.random.default_rng(3)
    for i, free in enumerate(maps):
        pk_o, pv_o = ortr.empty_cache(1)
        pk_t, pv_t = tr.empty_cache(1)
        for t in range(3):
            feeds = {"cell": rng.integers(0, 40, (1, 2, 3)), "goal": rng.integers(0, 40, (1, 2, 3)),
                     "phase": rng.integers(0, 7, (1, 2)), "task": rng.integers(0, 4, (1, 2)),
                     "final": rng.integers(0, 2, (1, 2)), "prev_move": rng.integers(0, 7, (1, 2)),
                     "t": np.array([[2 * t, 2 * t + 1]])}
            feeds = {k: v.astype(np.int64) for k, v in feeds.items()}
            lo, pk_o, pv_o = ortr.step(free, 0, feeds, pk_o, pv_o)
            lt, pk_t, pv_t = tr.step(free, 0, feeds, pk_t, pv_t)
            assert np.abs(lo - lt).max() <= 1e-4
            assert ortr.coarse_grids_computed == i + 1          # once per map, not per call
    grid_b = m.coarse_grid(torch.from_numpy(maps[1])).numpy()
    assert np.abs(ortr._coarse - grid_b).max() == 0.0
    # map 1's step fed map 0's grid: the graph uses what it is given (so a stale cache would show)
    stale = m.coarse_grid(torch.from_numpy(maps[0])).numpy()
    k0, v0 = ortr.empty_cache(1)
    inputs = {"free": maps[1], "n_prefix": np.zeros(1, np.int64), "past_k": k0, "past_v": v0, **feeds,
              "t": np.array([[0, 1]], dtype=np.int64)}
    fresh = sess.run(["logits"], {**inputs, "coarse_in": np.zeros((1, 0), np.float32)})[0]
    given = sess.run(["logits"], {**inputs, "coarse_in": grid_b})[0]
    wrong = sess.run(["logits"], {**inputs, "coarse_in": stale})[0]
    assert np.abs(fresh - given).max() <= 1e-5
    assert np.abs(fresh - wrong).max() > 1e-3
