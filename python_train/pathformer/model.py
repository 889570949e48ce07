"""PathFormer network: a causal Transformer decoder over [scene prefix tokens, step tokens].

Only the network and its config live here (data, training, decoding and export are separate).

Inputs (all computed into features INSIDE the network, so the exported ONNX graph is the only
feature implementation; the C++ runtime only supplies occupancy and cell indices):
  free      [B, 45, 45, 35] bool/uint8  free cells of the scene (Omega minus inflated obstacles)
  cell      [B, N, 3] int64  current TCP cell of each step token (lattice coordinates)
  goal      [B, N, 3] int64  the current sub-goal (waypoint of the task graph being executed)
  phase     [B, N] int64     phase of the sub-task (pathformer.tasks.PHASES)
  task      [B, N] int64     task type (pathformer.tasks.TASKS)
  final     [B, N] int64     1 when the sub-goal is the task's last waypoint
  prev_move [B, N] int64     previous move 0..5, or 6 at the first step
  t         [B, N] int64     step index (the "when" grid)
Step token embedding (paper Eq. for e(u)):  E_coord(x,y,z) + E_task(phase, task, final) + E_seq(t)
  + E_offset(goal - cell) + E_move(prev) + W_patch * local free patch (9x9x7 around the cell)
  + W_ray * free run length along the 6 axis rays from the cell and from the goal.
Scene prefix: 81 tokens, one per 5x5-cell column block of the free grid (5*5*35 values each),
  so every step can attend to the whole scene (where the tall obstacles are) — occupancy only.
No planner-derived input is used: no distance field, no A* cost, no expert path.
Output: logits [B, N, 7] over the 6 moves + TERMINAL, and an auxiliary remaining-length head.
"""
from __future__ import annotations

import dataclasses
import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from .lattice import DEFAULT_SPEC, MOVES, NUM_MOVES

N_PHASES = 7
N_TASKS = 4


@dataclasses.dataclass
class ModelConfig:
    d_model: int = 128
    n_layers: int = 4
    n_heads: int = 4
    d_ff: int = 512
    dropout: float = 0.0
    t_max: int = 256                # longest decodable trajectory (steps)
    patch: tuple[int, int, int] = (4, 4, 3)   # half-extent of the local patch: 9 x 9 x 7
    ray_len: int = 44               # cells probed along each axis ray
    block: int = 5                  # scene prefix token = block x block column of cells
    scene_tokens: bool = True       # ablation switch: no scene prefix
    lattice: tuple[int, int, int] = DEFAULT_SPEC.shape
    lattice_min: tuple[int, int, int] = (DEFAULT_SPEC.x_min, DEFAULT_SPEC.y_min, DEFAULT_SPEC.z_min)

    @property
    def n_prefix(self) -> int:
        sx, sy, _ = self.lattice
        return (sx // self.block) * (sy // self.block) if self.scene_tokens else 0

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ModelConfig":
        names = {f.name for f in dataclasses.fields(cls)}
        d = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items() if k in names}
        return cls(**d)


def _patch_offsets(cfg: ModelConfig) -> torch.Tensor:
    hx, hy, hz = cfg.patch
    r = [torch.arange(-h, h + 1) for h in (hx, hy, hz)]
    g = torch.stack(torch.meshgrid(*r, indexing="ij"), dim=-1).reshape(-1, 3)
    return g  # [K, 3]


AXIS_ORDERS = ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0))


def _ray_offsets(cfg: ModelConfig) -> torch.Tensor:
    steps = torch.arange(1, cfg.ray_len + 1)
    m = torch.tensor(MOVES)  # [6, 3]
    return m[:, None, :] * steps[None, :, None]  # [6, L, 3]


class Attention(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.h = cfg.n_heads
        self.dh = cfg.d_model // cfg.n_heads
        self.qkv = nn.Linear(cfg.d_model, 3 * cfg.d_model)
        self.out = nn.Linear(cfg.d_model, cfg.d_model)

    def forward(self, x, mask, past_k=None, past_v=None):
        """x [B, N, D]; mask [B or 1, 1, N, P+N] bool (True = may attend); past [B, H, P, dh]."""
        b, n, _ = x.shape
        q, k, v = self.qkv(x).view(b, n, 3, self.h, self.dh).permute(2, 0, 3, 1, 4)
        if past_k is not None:
            k = torch.cat([past_k, k], dim=2)
            v = torch.cat([past_v, v], dim=2)
        y = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
        y = y.transpose(1, 2).reshape(b, n, self.h * self.dh)
        return self.out(y), k, v


class Block(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.ln1 = nn.LayerNorm(cfg.d_model)
        self.attn = Attention(cfg)
        self.ln2 = nn.LayerNorm(cfg.d_model)
        self.mlp = nn.Sequential(nn.Linear(cfg.d_model, cfg.d_ff), nn.GELU(), nn.Linear(cfg.d_ff, cfg.d_model))
        self.drop = nn.Dropout(cfg.dropout)

    def forward(self, x, mask, past_k=None, past_v=None):
        a, k, v = self.attn(self.ln1(x), mask, past_k, past_v)
        x = x + self.drop(a)
        x = x + self.drop(self.mlp(self.ln2(x)))
        return x, k, v


class PathFormer(nn.Module):
    def __init__(self, cfg: ModelConfig = ModelConfig()):
        super().__init__()
        self.cfg = cfg
        d = cfg.d_model
        sx, sy, sz = cfg.lattice
        self.register_buffer("patch_off", _patch_offsets(cfg), persistent=False)
        self.register_buffer("ray_off", _ray_offsets(cfg), persistent=False)
        self.register_buffer("lat_min", torch.tensor(cfg.lattice_min), persistent=False)
        self.register_buffer("lat_shape", torch.tensor(cfg.lattice), persistent=False)
        self.e_x = nn.Embedding(sx, d)
        self.e_y = nn.Embedding(sy, d)
        self.e_z = nn.Embedding(sz, d)
        self.e_ox = nn.Embedding(2 * sx - 1, d)
        self.e_oy = nn.Embedding(2 * sy - 1, d)
        self.e_oz = nn.Embedding(2 * sz - 1, d)
        self.e_phase = nn.Embedding(N_PHASES, d)
        self.e_task = nn.Embedding(N_TASKS, d)
        self.e_final = nn.Embedding(2, d)
        self.e_move = nn.Embedding(NUM_MOVES + 1, d)
        self.e_seq = nn.Embedding(cfg.t_max + 1, d)
        self.w_patch = nn.Linear(self.patch_off.shape[0], d)
        self.register_buffer("orders", torch.tensor(AXIS_ORDERS), persistent=False)
        self.register_buffer("steps", torch.arange(1, cfg.ray_len + 1), persistent=False)
        n_feat = 2 * NUM_MOVES + 3 + 2 * len(AXIS_ORDERS)
        self.w_ray = nn.Sequential(nn.Linear(n_feat, d), nn.GELU(), nn.Linear(d, d))
        if cfg.scene_tokens:
            self.w_scene = nn.Linear(cfg.block * cfg.block * sz, d)
            self.e_scene = nn.Parameter(torch.zeros(cfg.n_prefix, d))
            nn.init.normal_(self.e_scene, std=0.02)
        self.blocks = nn.ModuleList([Block(cfg) for _ in range(cfg.n_layers)])
        self.ln_f = nn.LayerNorm(d)
        self.head = nn.Linear(d, NUM_MOVES + 1)
        self.len_head = nn.Linear(d, 1)
        self.apply(self._init)

    @staticmethod
    def _init(m):
        if isinstance(m, nn.Linear):
            nn.init.normal_(m.weight, std=0.02)
            nn.init.zeros_(m.bias)
        elif isinstance(m, nn.Embedding):
            nn.init.normal_(m.weight, std=0.02)

    # ---- features (the only implementation; exported into the ONNX graph) ----
    def _gather(self, free_flat, idx3):
        """free_flat [B, C] float; idx3 [B, ..., 3] lattice-array indices -> [B, ...] (0 outside)."""
        b = free_flat.shape[0]
        shape = self.lat_shape
        inside = ((idx3 >= 0) & (idx3 < shape)).all(dim=-1)
        c = torch.minimum(torch.clamp(idx3, min=0), shape - 1)
        flat = (c[..., 0] * shape[1] + c[..., 1]) * shape[2] + c[..., 2]
        vals = torch.gather(free_flat, 1, flat.reshape(b, -1)).reshape(flat.shape)
        return vals * inside.to(vals.dtype)

    def _ray_lengths(self, free_flat, idx):
        """Free run length (cells) along each of the 6 axis rays from idx [B, N, 3] -> [B, N, 6]."""
        pts = idx[:, :, None, None, :] + self.ray_off  # [B, N, 6, L, 3]
        vals = self._gather(free_flat, pts)
        blocked_so_far = torch.cumsum(1.0 - vals, dim=-1)
        return (blocked_so_far < 0.5).to(vals.dtype).sum(dim=-1)

    def _axis_path_blocks(self, free_flat, ci, off):
        """Occupancy along the 6 axis-aligned 3-segment lines from the cell to the goal.

        For each axis order (a1, a2, a3): walk |off[a1]| cells along a1, then |off[a2]| along a2,
        then |off[a3]| along a3 (the straight lines of "how far each axis line is free", chained
        toward the goal). Returns [B, N, 6] blocked-cell counts and [B, N, 6] index (1-based, 0 if
        none) of the first blocked cell, both normalised. A fixed family of lines is probed; no
        search is done, so this is an occupancy feature, not a planner output.
        """
        eye = torch.eye(3, dtype=ci.dtype, device=ci.device)
        k = self.steps  # [L]
        starts = ci[:, :, None, :].expand(-1, -1, len(AXIS_ORDERS), -1)  # [B, N, 6, 3]
        blocked_total = torch.zeros(starts.shape[:3], dtype=torch.float32)
        first = torch.zeros(starts.shape[:3], dtype=torch.float32)
        walked = torch.zeros(starts.shape[:3], dtype=torch.float32)
        pos = starts
        for j in range(3):
            axis = self.orders[:, j]                         # [6]
            e = eye[axis]                                     # [6, 3]
            d = (off[:, :, None, :] * e).sum(-1)              # [B, N, 6] signed offset on that axis
            n_steps = d.abs()
            sgn = torch.sign(d)
            pts = pos[:, :, :, None, :] + (sgn[..., None, None] * k[:, None]) * e[:, None, :]  # [B,N,6,L,3]
            vals = self._gather(free_flat, pts)
            inside = (k <= n_steps[..., None]).to(vals.dtype)
            blk = (1.0 - vals) * inside                        # [B, N, 6, L]
            blocked_total = blocked_total + blk.sum(-1)
            # index of the first blocked cell on this segment, counted along the whole line
            any_blk = blk.sum(-1) > 0.5
            idx_first = torch.argmax(blk, dim=-1).to(vals.dtype) + 1.0 + walked
            first = torch.where((first == 0) & any_blk, idx_first, first)
            walked = walked + n_steps.to(vals.dtype)
            pos = pos + d[..., None] * e
        return blocked_total / self.cfg.ray_len, first / self.cfg.ray_len

    def step_embedding(self, free_flat, cell, goal, phase, task, final, prev_move, t):
        cfg = self.cfg
        ci = cell - self.lat_min
        gi = goal - self.lat_min
        off = goal - cell
        sx, sy, sz = cfg.lattice
        e = (self.e_x(ci[..., 0].clamp(0, sx - 1)) + self.e_y(ci[..., 1].clamp(0, sy - 1))
             + self.e_z(ci[..., 2].clamp(0, sz - 1))
             + self.e_ox((off[..., 0] + sx - 1).clamp(0, 2 * sx - 2))
             + self.e_oy((off[..., 1] + sy - 1).clamp(0, 2 * sy - 2))
             + self.e_oz((off[..., 2] + sz - 1).clamp(0, 2 * sz - 2))
             + self.e_phase(phase) + self.e_task(task) + self.e_final(final) + self.e_move(prev_move)
             + self.e_seq(t.clamp(0, cfg.t_max)))
        patch = self._gather(free_flat, ci[:, :, None, :] + self.patch_off)  # [B, N, K]
        rays = torch.cat([self._ray_lengths(free_flat, ci), self._ray_lengths(free_flat, gi)], dim=-1)
        # ray runs compared with the offsets: whether the straight line toward the goal is clear
        blocked, first = self._axis_path_blocks(free_flat, ci, off)
        feat = torch.cat([rays / cfg.ray_len, off.to(rays.dtype) / cfg.ray_len, blocked, first], dim=-1)
        return e + self.w_patch(patch * 2.0 - 1.0) + self.w_ray(feat)

    def scene_patches(self, free_grid):
        """free_grid [B, sx, sy, sz] float -> [B, n_prefix, block*block*sz] column-block patches."""
        cfg = self.cfg
        b = free_grid.shape[0]
        sx, sy, sz = cfg.lattice
        k = cfg.block
        g = free_grid[:, : (sx // k) * k, : (sy // k) * k, :]
        g = g.reshape(b, sx // k, k, sy // k, k, sz).permute(0, 1, 3, 2, 4, 5)
        return g.reshape(b, (sx // k) * (sy // k), k * k * sz)

    def scene_embedding(self, patches):
        return self.w_scene(patches * 2.0 - 1.0) + self.e_scene[: patches.shape[1]]

    # ---- network ----
    def run_blocks(self, x, mask, past_k=None, past_v=None):
        """x [B, N, D] -> (hidden [B, N, D], present_k, present_v [L, B, H, P+N, dh])."""
        ks, vs = [], []
        for i, blk in enumerate(self.blocks):
            pk = past_k[i] if past_k is not None else None
            pv = past_v[i] if past_v is not None else None
            x, k, v = blk(x, mask, pk, pv)
            ks.append(k)
            vs.append(v)
        return self.ln_f(x), torch.stack(ks), torch.stack(vs)

    def forward(self, free, cell, goal, phase, task, final, prev_move, t, attn_mask=None):
        """Training / teacher forcing over whole packed sequences.

        free [B, sx, sy, sz]; step inputs [B, N, ...]; attn_mask [B, 1, P+N, P+N] bool over
        [prefix, steps] (default: causal). Returns (logits [B, N, 7], remaining [B, N]).
        """
        fg = free.to(torch.float32)
        free_flat = fg.reshape(fg.shape[0], -1)
        x = self.step_embedding(free_flat, cell, goal, phase, task, final, prev_move, t)
        n_pre = self.cfg.n_prefix
        if n_pre:
            x = torch.cat([self.scene_embedding(self.scene_patches(fg)), x], dim=1)
        total = x.shape[1]
        if attn_mask is None:
            attn_mask = torch.ones(total, total, dtype=torch.bool, device=x.device).tril()[None, None]
        h, _, _ = self.run_blocks(x, attn_mask)
        h = h[:, n_pre:]
        return self.head(h), self.len_head(h).squeeze(-1)

    def step(self, free, n_prefix, cell, goal, phase, task, final, prev_move, t, past_k, past_v):
        """Incremental decoding with a KV cache (this is what is exported to ONNX).

        free [sx, sy, sz] uint8 (shared by the B rows); n_prefix [1] int64: how many scene prefix
        tokens to emit in this call (n_prefix tokens at the first call, 0 afterwards); step inputs
        [B, N, ...]; past_k/past_v [L, B, H, P, dh] (P may be 0). Returns logits [B, N, 7] and
        present_k/present_v [L, B, H, P + n + N, dh] where n = emitted prefix tokens.
        """
        b = cell.shape[0]
        fg = free.to(torch.float32)[None]
        free_flat = fg.reshape(1, -1).expand(b, -1)
        x = self.step_embedding(free_flat, cell, goal, phase, task, final, prev_move, t)
        n_steps = x.shape[1]
        if self.cfg.scene_tokens:
            idx = torch.arange(n_prefix[0])
            patches = self.scene_patches(fg)[0].index_select(0, idx)
            pre = self.w_scene(patches * 2.0 - 1.0) + self.e_scene.index_select(0, idx)
            x = torch.cat([pre[None].expand(b, -1, -1), x], dim=1)
        p = past_k.shape[3]
        n = x.shape[1]
        q_pos = torch.arange(n) + p
        k_pos = torch.arange(p + n)
        mask = (k_pos[None, :] <= q_pos[:, None])[None, None]
        h, pk, pv = self.run_blocks(x, mask, past_k, past_v)
        h = h[:, n - n_steps:]
        return self.head(h), pk, pv

    def empty_cache(self, batch: int = 1):
        cfg = self.cfg
        z = torch.zeros(cfg.n_layers, batch, cfg.n_heads, 0, cfg.d_model // cfg.n_heads)
        return z, z.clone()


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
