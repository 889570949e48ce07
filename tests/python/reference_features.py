"""Frozen copy of the step-token features, scene patches and cached step of pathformer.model in
its first, straightforward form (before the step graph was made cheaper). A slow, obviously-correct
reference: the current implementation must compute the same values (tests/python/test_features.py).

Every function takes a PathFormer `m` for its config and parameters (the state_dict names did not
change); the probe constants are rebuilt here from the config, not read from the model.
Do not "fix" or speed up this file: its only job is to stay what the old code computed.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

from pathformer.lattice import MOVES

AXIS_ORDERS = ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0))


def _patch_offsets(cfg):
    hx, hy, hz = cfg.patch
    r = [torch.arange(-h, h + 1) for h in (hx, hy, hz)]
    return torch.stack(torch.meshgrid(*r, indexing="ij"), dim=-1).reshape(-1, 3)


def _ray_offsets(cfg):
    steps = torch.arange(1, cfg.ray_len + 1)
    m = torch.tensor(MOVES)
    return m[:, None, :] * steps[None, :, None]


def _gather(m, free_flat, idx3):
    b = free_flat.shape[0]
    shape = torch.tensor(m.cfg.lattice)
    inside = ((idx3 >= 0) & (idx3 < shape)).all(dim=-1)
    c = torch.minimum(torch.clamp(idx3, min=0), shape - 1)
    flat = (c[..., 0] * shape[1] + c[..., 1]) * shape[2] + c[..., 2]
    vals = torch.gather(free_flat, 1, flat.reshape(b, -1)).reshape(flat.shape)
    return vals * inside.to(vals.dtype)


def _ray_lengths(m, free_flat, idx):
    pts = idx[:, :, None, None, :] + _ray_offsets(m.cfg)
    vals = _gather(m, free_flat, pts)
    blocked_so_far = torch.cumsum(1.0 - vals, dim=-1)
    return (blocked_so_far < 0.5).to(vals.dtype).sum(dim=-1)


def _axis_path_blocks(m, free_flat, ci, off):
    eye = torch.eye(3, dtype=ci.dtype, device=ci.device)
    k = torch.arange(1, m.cfg.ray_len + 1)
    orders = torch.tensor(AXIS_ORDERS)
    starts = ci[:, :, None, :].expand(-1, -1, len(AXIS_ORDERS), -1)
    blocked_total = torch.zeros(starts.shape[:3], dtype=torch.float32)
    first = torch.zeros(starts.shape[:3], dtype=torch.float32)
    walked = torch.zeros(starts.shape[:3], dtype=torch.float32)
    pos = starts
    for j in range(3):
        axis = orders[:, j]
        e = eye[axis]
        d = (off[:, :, None, :] * e).sum(-1)
        n_steps = d.abs()
        sgn = torch.sign(d)
        pts = pos[:, :, :, None, :] + (sgn[..., None, None] * k[:, None]) * e[:, None, :]
        vals = _gather(m, free_flat, pts)
        inside = (k <= n_steps[..., None]).to(vals.dtype)
        blk = (1.0 - vals) * inside
        blocked_total = blocked_total + blk.sum(-1)
        any_blk = blk.sum(-1) > 0.5
        idx_first = torch.argmax(blk, dim=-1).to(vals.dtype) + 1.0 + walked
        first = torch.where((first == 0) & any_blk, idx_first, first)
        walked = walked + n_steps.to(vals.dtype)
        pos = pos + d[..., None] * e
    return blocked_total / m.cfg.ray_len, first / m.cfg.ray_len


def step_embedding(m, free_flat, cell, goal, phase, task, final, prev_move, t):
    """free_flat [B, C] float (one flattened grid per row) -> step token embeddings [B, N, D]."""
    cfg = m.cfg
    lat_min = torch.tensor(cfg.lattice_min)
    ci = cell - lat_min
    gi = goal - lat_min
    off = goal - cell
    sx, sy, sz = cfg.lattice
    e = (m.e_x(ci[..., 0].clamp(0, sx - 1)) + m.e_y(ci[..., 1].clamp(0, sy - 1))
         + m.e_z(ci[..., 2].clamp(0, sz - 1))
         + m.e_ox((off[..., 0] + sx - 1).clamp(0, 2 * sx - 2))
         + m.e_oy((off[..., 1] + sy - 1).clamp(0, 2 * sy - 2))
         + m.e_oz((off[..., 2] + sz - 1).clamp(0, 2 * sz - 2))
         + m.e_phase(phase) + m.e_task(task) + m.e_final(final) + m.e_move(prev_move)
         + m.e_seq(t.clamp(0, cfg.t_max)))
    patch = _gather(m, free_flat, ci[:, :, None, :] + _patch_offsets(cfg))
    rays = torch.cat([_ray_lengths(m, free_flat, ci), _ray_lengths(m, free_flat, gi)], dim=-1)
    blocked, first = _axis_path_blocks(m, free_flat, ci, off)
    feat = torch.cat([rays / cfg.ray_len, off.to(rays.dtype) / cfg.ray_len, blocked, first], dim=-1)
    return e + m.w_patch(patch * 2.0 - 1.0) + m.w_ray(feat)


def raw_features(m, free_flat, cell, goal):
    """The occupancy probes before any weight: patch [B,N,K], rays [B,N,12], feat [B,N,27]."""
    cfg = m.cfg
    lat_min = torch.tensor(cfg.lattice_min)
    ci, gi, off = cell - lat_min, goal - lat_min, goal - cell
    patch = _gather(m, free_flat, ci[:, :, None, :] + _patch_offsets(cfg))
    rays = torch.cat([_ray_lengths(m, free_flat, ci), _ray_lengths(m, free_flat, gi)], dim=-1)
    blocked, first = _axis_path_blocks(m, free_flat, ci, off)
    feat = torch.cat([rays / cfg.ray_len, off.to(rays.dtype) / cfg.ray_len, blocked, first], dim=-1)
    return patch, feat


def scene_patches(m, free_grid):
    cfg = m.cfg
    b = free_grid.shape[0]
    sx, sy, sz = cfg.lattice
    k = cfg.block
    g = free_grid[:, : (sx // k) * k, : (sy // k) * k, :]
    g = g.reshape(b, sx // k, k, sy // k, k, sz).permute(0, 1, 3, 2, 4, 5)
    return g.reshape(b, (sx // k) * (sy // k), k * k * sz)


def _attention(attn, x, mask, past_k=None, past_v=None):
    b, n, _ = x.shape
    q, k, v = attn.qkv(x).view(b, n, 3, attn.h, attn.dh).permute(2, 0, 3, 1, 4)
    if past_k is not None:
        k = torch.cat([past_k, k], dim=2)
        v = torch.cat([past_v, v], dim=2)
    y = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
    y = y.transpose(1, 2).reshape(b, n, attn.h * attn.dh)
    return attn.out(y), k, v


def _run_blocks(m, x, mask, past_k=None, past_v=None):
    ks, vs = [], []
    for i, blk in enumerate(m.blocks):
        a, k, v = _attention(blk.attn, blk.ln1(x), mask,
                             past_k[i] if past_k is not None else None, past_v[i] if past_v is not None else None)
        x = x + a
        x = x + blk.mlp(blk.ln2(x))
        ks.append(k)
        vs.append(v)
    return m.ln_f(x), torch.stack(ks), torch.stack(vs)


def forward(m, free, cell, goal, phase, task, final, prev_move, t, attn_mask=None):
    """The old PathFormer.forward (eval mode: no dropout)."""
    fg = free.to(torch.float32)
    free_flat = fg.reshape(fg.shape[0], -1)
    x = step_embedding(m, free_flat, cell, goal, phase, task, final, prev_move, t)
    n_pre = m.cfg.n_prefix
    if n_pre:
        pre = m.w_scene(scene_patches(m, fg) * 2.0 - 1.0) + m.e_scene[:n_pre]
        x = torch.cat([pre, x], dim=1)
    total = x.shape[1]
    if attn_mask is None:
        attn_mask = torch.ones(total, total, dtype=torch.bool).tril()[None, None]
    h, _, _ = _run_blocks(m, x, attn_mask)
    h = h[:, n_pre:]
    return m.head(h), m.remaining_head(h, cell, goal)


def step(m, free, n_prefix, cell, goal, phase, task, final, prev_move, t, past_k, past_v):
    """The old PathFormer.step: -> logits [B,N,7], present_k, present_v."""
    b = cell.shape[0]
    fg = free.to(torch.float32)[None]
    free_flat = fg.reshape(1, -1).expand(b, -1)
    x = step_embedding(m, free_flat, cell, goal, phase, task, final, prev_move, t)
    n_steps = x.shape[1]
    if m.cfg.scene_tokens:
        idx = torch.arange(int(n_prefix[0]))
        patches = scene_patches(m, fg)[0].index_select(0, idx)
        pre = m.w_scene(patches * 2.0 - 1.0) + m.e_scene.index_select(0, idx)
        x = torch.cat([pre[None].expand(b, -1, -1), x], dim=1)
    p = past_k.shape[3]
    n = x.shape[1]
    q_pos = torch.arange(n) + p
    k_pos = torch.arange(p + n)
    mask = (k_pos[None, :] <= q_pos[:, None])[None, None]
    h, pk, pv = _run_blocks(m, x, mask, past_k, past_v)
    h = h[:, n - n_steps:]
    return m.head(h), pk, pv
