"""The value head's own view of the map (ModelConfig.value_box): the box view equals a slow loop over
its definition, the step graph (torch and onnxruntime) gives the training forward's `remaining`,
the view reaches the head, a broken config is refused, and a model grown with it from one without
keeps every weight but the head's."""
import dataclasses

import numpy as np
import pytest
import torch

from pathformer.model import ModelConfig, PathFormer
from test_coarse_features import _two_maps_inside, reference_block
from test_features import ARGS, _grids, _model, _tokens

BOX = dict(coarse_patch=(3, 3, 2), coarse_block=3, scene_tokens=False, value_hidden=32,
           value_target="subgoal", value_box=(5, 4), value_box_margin=1)


def _reference_box(m, free, ci, off):
    """[Sx * Sy * Dz] blocked fraction read from the definition: the pooled columns (value_pool^2
    coarse cells) cell's + s * (k - margin) in x and y, every coarse z layer; a coarse cell's value
    its blocked fraction (past the lattice: blocked), a coarse cell past the coarse grid 1, a column
    past the pooled grid 1."""
    cb, pl, mg = m.cfg.coarse_block, m.cfg.value_pool, m.cfg.value_box_margin
    dims = [-(-n // cb) for n in m.cfg.lattice]
    pdims = [-(-dims[0] // pl), -(-dims[1] // pl)]

    def coarse(cx, cy, cz):
        return reference_block(m, free, (cx, cy, cz)) if (cx < dims[0] and cy < dims[1]) else 1.0

    axes = []
    for a in range(2):
        s = 1 if off[a] >= 0 else -1
        axes.append([ci[a] // (cb * pl) + s * (k - mg) for k in range(m.cfg.value_box[a])])
    out = []
    for px in axes[0]:
        for py in axes[1]:
            for cz in range(dims[2]):
                if not (0 <= px < pdims[0] and 0 <= py < pdims[1]):
                    out.append(1.0)
                    continue
                vals = [coarse(px * pl + i, py * pl + j, cz) for i in range(pl) for j in range(pl)]
                out.append(sum(vals) / len(vals))
    return np.array(out)


def test_the_box_view_equals_the_definition():
    m = _model(**BOX)
    b, n = 3, 5
    grids = _grids(b, 2)
    tok = _tokens(b, n, 2, m.cfg)
    ci = (tok["cell"] - m.lat_min).reshape(-1, 3)
    off = (tok["goal"] - tok["cell"]).reshape(-1, 3)
    row = torch.arange(b).repeat_interleave(n)[:, None]
    with torch.no_grad():
        batched = m.value_box_features(m.value_grid(m.coarse_grid(grids), b), row, ci, off)
        shared = m.value_box_features(m.value_grid(m.coarse_grid(grids[1]), 1), None, ci, off)
    assert batched.shape == (b * n, 5 * 4 * 12) and m.vbox_n == 5 * 4 * 12
    for t in range(b * n):
        want = _reference_box(m, grids[row[t, 0]].numpy(), ci[t].tolist(), off[t].tolist())
        assert np.abs(batched[t].numpy() - want).max() <= 1e-6
        want1 = _reference_box(m, grids[1].numpy(), ci[t].tolist(), off[t].tolist())
        assert np.abs(shared[t].numpy() - want1).max() <= 1e-6
    assert not torch.equal(batched[:n], shared[:n])


def test_step_graph_and_onnx_give_the_training_remaining(tmp_path):
    from pathformer.export import export_model, parity_error
    m = _model(**BOX)
    grids, tok = _two_maps_inside(m.cfg)
    with torch.no_grad():
        logits, rem = m(grids, *[tok[k] for k in ARGS])
        k, v = m.empty_cache(1)
        step, step_rem, _, _ = m.step(grids[1], torch.tensor([0]), *[tok[a][1:2] for a in ARGS], k, v,
                                      with_remaining=True)
    assert (logits[1:2] - step).abs().max() <= 1e-5
    assert (rem[1:2] * 64.0 - step_rem).abs().max() <= 1e-4
    p = tmp_path / "box.onnx"
    export_model(m, p)
    assert parity_error(m, p) <= 1e-4


def test_the_head_sees_the_box_and_nothing_else_of_it_changes():
    """Occupancy far from the cell's local probes but inside the box changes `remaining` only."""
    m = _model(**BOX)
    free = torch.ones(1, 45, 45, 35, dtype=torch.bool)
    lo = torch.tensor(m.cfg.lattice_min)
    cell = (lo + torch.tensor([2, 22, 2]))[None, None]
    goal = (lo + torch.tensor([42, 22, 2]))[None, None]   # 40 cells along x: the wall at x 22 is off the patch
    args = [cell, goal] + [torch.zeros(1, 1, dtype=torch.long)] * 4 + [torch.zeros(1, 1, dtype=torch.long)]
    wall = free.clone()
    wall[0, 21:24, :, :] = False
    wall[0, 21:24, 22, 2] = True          # only the straight line cell -> goal (y 22, z 2) stays free
    with torch.no_grad():
        a_logits, a_rem = m(free, *args)
        b_logits, b_rem = m(wall, *args)
        m_off = PathFormer(dataclasses.replace(m.cfg, value_box=())).eval()
    assert torch.equal(a_logits, b_logits)   # patch, coarse patch, rays and lines miss the wall
    assert (a_rem - b_rem).abs().max() > 1e-4
    with torch.no_grad():
        c_logits, c_rem = m_off(free, *args), m_off(wall, *args)
    assert torch.equal(c_logits[1], c_rem[1])   # without the box the head cannot tell them apart
    assert not hasattr(m_off, "vbox_f0")


@pytest.mark.parametrize("bad", [dict(value_box=(4,)), dict(value_box=(4, 1)), dict(value_box=(4, 4), coarse_patch=()),
                                 dict(value_box=(4, 4), value_hidden=0),
                                 dict(value_box=(4, 4), value_pool=0)])
def test_a_broken_box_config_is_refused(bad):
    with pytest.raises(ValueError, match="value_box"):
        ModelConfig(**{**BOX, **bad})


def _grow(tmp_path, src_kw, **changes):
    """A model without the window (BOX but value_box (), then src_kw), saved as a checkpoint, and
    one with the window (value_box (5, 4), then changes) started from it through `init_from`
    (train._init_weights); with two grids and 2 x 5 step tokens to compare them on."""
    from pathformer.train import _init_weights
    src = _model(**{**BOX, "value_box": (), **src_kw})
    ck = tmp_path / "src.pt"
    torch.save({"model": src.state_dict(), "model_config": src.cfg.to_dict(), "meta": {}}, ck)
    grown = PathFormer(dataclasses.replace(src.cfg, value_box=(5, 4), **changes))
    _init_weights(grown, ck, "box.yaml", "cpu")
    return src, grown.eval(), _grids(2, 4), _tokens(2, 5, 4, src.cfg)


def test_a_model_grown_with_the_box_keeps_its_source_but_the_head(tmp_path):
    src, grown, grids, tok = _grow(tmp_path, {"value_hidden": 16}, value_hidden=32)
    with torch.no_grad():
        a, _ = src(grids, *[tok[k] for k in ARGS])
        b, _ = grown(grids, *[tok[k] for k in ARGS])
    assert torch.equal(a, b)
    assert grown.len_head[0].in_features == src.cfg.d_model + 27 + 5 * 4 * 12


def test_a_window_added_as_a_correction_starts_as_the_source_head(tmp_path):
    """value_box_hidden > 0: the source's head is kept and len_head_box (last layer zero) adds
    nothing until trained; the step graph and onnxruntime agree with the training forward."""
    from pathformer.export import export_model, parity_error
    src, grown, grids, tok = _grow(tmp_path, {}, value_box_hidden=16)
    with torch.no_grad():
        a_logits, a_rem = src(grids, *[tok[k] for k in ARGS])
        b_logits, b_rem = grown(grids, *[tok[k] for k in ARGS])
        assert torch.equal(a_logits, b_logits) and torch.equal(a_rem, b_rem)
        assert torch.equal(grown.len_head[0].weight, src.len_head[0].weight)
        grown.len_head_box[-1].weight.normal_(0.0, 0.5)
        _, c_rem = grown(grids, *[tok[k] for k in ARGS])
    assert (a_rem - c_rem).abs().max() > 1e-3
    p = tmp_path / "box_corr.onnx"
    export_model(grown, p)
    assert parity_error(grown, p) <= 1e-4
