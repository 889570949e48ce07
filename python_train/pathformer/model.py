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
  + W_ray * free run length along the 6 axis rays from the cell and from the goal
  [+ W_coarse * a coarse patch (ModelConfig.coarse_patch): the blocked fraction of 3x3x3-cell
  blocks, 7x7x5 of them around the cell's block, a +-10-cell view for 245 probes; off in models
  before it].
Scene prefix: 81 tokens, one per 5x5-cell column block of the free grid (5*5*35 values each),
  so every step can attend to the whole scene (where the tall obstacles are) — occupancy only.
No planner-derived input is used: no distance field, no A* cost, no expert path.
Output: logits [B, N, 7] over the 6 moves + TERMINAL, and an auxiliary remaining-length head
  on the final hidden state (the value-guided beam's h).

forward() (training) and step() (the exported ONNX step graph) share one feature implementation
(step_embedding / occupancy_features / scene_patches), written for a small graph: all 1,887
occupancy probes of a token are read with ONE gather from the flattened grid (a zero appended as
the value outside the lattice, no bounds mask), the 11 embedding lookups are one gather from the
concatenated tables, the step graph gathers only the prefix rows it emits, and cached attention
scores the past and the new keys separately (the past is copied once, into present_k/v).
tests/python/reference_features.py keeps the original, slower formulation they must equal.
"""
from __future__ import annotations

import dataclasses
import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from .lattice import DEFAULT_SPEC, MOVES, NUM_MOVES

# The remaining-length head predicts remaining steps / REMAINING_SCALE (L_len's target scale, so
# its output is O(1)); step(with_remaining=True) returns it in steps.
REMAINING_SCALE = 64.0

VALUE_TARGETS = ("total", "subgoal")

N_PHASES = 7
N_TASKS = 4
# The step embeddings, in the order they are concatenated into the one table the step graph
# gathers from (PathFormer._emb_tables; pathformer.import_onnx splits an exported table by it).
EMB_TABLES = ("e_x", "e_y", "e_z", "e_ox", "e_oy", "e_oz", "e_phase", "e_task", "e_final", "e_move", "e_seq")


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
    axis_features: bool = True      # ablation switch: no ray / axis-line features (W_ray term)
    value_hidden: int = 0           # remaining-steps head: 0 = linear on the final hidden state,
                                    # > 0 = an MLP with this hidden width (the value-guided beam's h)
    value_target: str = "total"     # what that head estimates, in steps: "total" = to the end of the
                                    # task; "subgoal" = to the current sub-goal, as |goal - cell|_1 +
                                    # a learned detour (what the step token's inputs determine;
                                    # decoders add the later legs' L1 lengths)
    value_turn_cost: float = 0.0    # a "subgoal" head's target adds this many steps per change of
                                    # direction on the expert's rest of the leg (its tie-break after
                                    # length), so h ranks equally short rivals by the turns still to
                                    # come; 0 = steps only (models before it)

    def __post_init__(self):
        if self.value_target not in VALUE_TARGETS:
            raise ValueError(f"value_target must be one of {VALUE_TARGETS}, got {self.value_target!r}")
        if (isinstance(self.value_turn_cost, bool) or not isinstance(self.value_turn_cost, (int, float))
                or not (self.value_turn_cost >= 0.0 and math.isfinite(self.value_turn_cost))):
            raise ValueError(f"value_turn_cost must be finite and >= 0, got {self.value_turn_cost!r}")
        if self.value_turn_cost > 0.0 and self.value_target != "subgoal":
            raise ValueError("value_turn_cost > 0 needs value_target \"subgoal\" (turns are counted per leg)")
    coarse_patch: tuple = ()        # half-extents, in coarse cells, of a pooled occupancy patch
                                    # per step (the blocked fraction of coarse_block^3 cells, around
                                    # the cell's coarse cell): a longer view than `patch` for few
                                    # probes. () = off (models before it)
    coarse_block: int = 3           # coarse cell edge, in lattice cells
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


def _probe_tables(cfg: ModelConfig) -> dict:
    """Constant tables for reading every occupancy probe of a step token with ONE gather.

    Probes, in this order (P = K + 12 L + 18 L):
      K      local patch cells         cell + patch offset
      6 L    axis rays from the cell   cell + k * move        (k = 1..L, move order of MOVES)
      6 L    axis rays from the goal   goal + k * move
      18 L   axis-line probes          order o (AXIS_ORDERS), segment j = 0..2, step k = 1..L:
             axes before a_j take the goal's coordinate, axis a_j takes cell + k * sign(goal - cell),
             axes after a_j keep the cell's coordinate (the 3-segment line cell -> goal).
    On axis x every probe coordinate is one of NC per-token *candidates*
      [cell_x + c for c in -R..R] + [goal_x + c for c in -R..R] + [cell_x + k * sign_x for k in 1..L]
    (R = max(L, patch half-extents)), so a token computes 3 NC candidate terms (`cand_w` [9, 3 NC]
    applied to [cell, goal, sign(goal - cell)], plus `cand_c`) and every probe's flat index is the
    sum of its 3 candidate terms: `probe_cand` [3 P] (axis-major: x * P + p) says which.
    Line probes also need their segment length |off[a_j]| (`seg_len` [3, 18 L], one-hot over x)
    and the distance walked before the segment (`walked` [3, 18 L]), both linear in |goal - cell|.
    """
    L = cfg.ray_len
    R = max(L, *cfg.patch)
    n_a = 2 * R + 1
    nc = 2 * n_a + L
    rows = []  # per probe: candidate index (within one axis) on x, y, z
    for d in _patch_offsets(cfg).tolist():
        rows.append([d[x] + R for x in range(3)])
    for base in (0, n_a):  # rays from the cell, then from the goal
        for m in MOVES:
            for k in range(1, L + 1):
                rows.append([base + m[x] * k + R for x in range(3)])
    seg_len = torch.zeros(3, len(AXIS_ORDERS) * 3 * L)
    walked = torch.zeros(3, len(AXIS_ORDERS) * 3 * L)
    col = 0
    for order in AXIS_ORDERS:
        for j in range(3):
            for k in range(1, L + 1):
                row = []
                for x in range(3):
                    if x in order[:j]:
                        row.append(n_a + R)          # goal_x
                    elif x == order[j]:
                        row.append(2 * n_a + k - 1)  # cell_x + k * sign_x
                    else:
                        row.append(R)                # cell_x
                rows.append(row)
                seg_len[order[j], col] = 1.0
                for x in order[:j]:
                    walked[x, col] = 1.0
                col += 1
    rows = torch.tensor(rows)                                          # [P, 3]
    probe_cand = (rows + torch.arange(3) * nc).t().reshape(-1)         # [3 P], axis-major
    w = torch.zeros(9, 3 * nc)
    c = torch.zeros(3 * nc)
    for x in range(3):
        o = x * nc
        w[x, o:o + n_a] = 1.0                                          # cell_x + c
        w[3 + x, o + n_a:o + 2 * n_a] = 1.0                            # goal_x + c
        w[x, o + 2 * n_a:o + nc] = 1.0                                 # cell_x + k * sign_x
        w[6 + x, o + 2 * n_a:o + nc] = torch.arange(1, L + 1, dtype=torch.float32)
        c[o:o + n_a] = torch.arange(-R, R + 1, dtype=torch.float32)
        c[o + n_a:o + 2 * n_a] = torch.arange(-R, R + 1, dtype=torch.float32)
    return {"probe_cand": probe_cand, "cand_w": w, "cand_c": c, "n_cand": nc, "reach": R,
            "seg_len": seg_len, "walked": walked,
            "line_k": torch.arange(1, L + 1, dtype=torch.float32).repeat(len(AXIS_ORDERS) * 3)}


def _scene_index(cfg: ModelConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """Flat cell indices of the scene prefix patches as (token base [n_prefix], cell offsets
    [block*block*sz]): token bx * (sy // block) + by holds cells (bx*block + i, by*block + j, z) in
    (i, j, z) order, index base + offset (two small tables instead of the [n_prefix, 875] one)."""
    sx, sy, sz = cfg.lattice
    k = cfg.block
    bx, by = torch.meshgrid(torch.arange(sx // k), torch.arange(sy // k), indexing="ij")
    i, j, z = torch.meshgrid(torch.arange(k), torch.arange(k), torch.arange(sz), indexing="ij")
    return ((bx * k * sy + by * k) * sz).reshape(-1), ((i * sy + j) * sz + z).reshape(-1)


class Attention(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.h = cfg.n_heads
        self.dh = cfg.d_model // cfg.n_heads
        self.qkv = nn.Linear(cfg.d_model, 3 * cfg.d_model)
        self.out = nn.Linear(cfg.d_model, cfg.d_model)

    def forward(self, x, mask):
        """Training / teacher forcing: x [B, N, D]; mask [B or 1, 1, N, N] bool (True = may attend)."""
        b, n, _ = x.shape
        q, k, v = self.qkv(x).view(b, n, 3, self.h, self.dh).permute(2, 0, 3, 1, 4)
        y = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
        y = y.transpose(1, 2).reshape(b, n, self.h * self.dh)
        return self.out(y)

    def step(self, x, b, n, p, mask_new, past_k, past_v):
        """Cached attention, the same function as forward() over [past, new] keys.

        x [b * n, D] new tokens (row-major); past_k/past_v [b, H, p, dh]; mask_new [n, n] additive
        (0 / -inf, causal among the new tokens; every new token sees the whole past). The scores
        against the past and the new keys are computed separately, so the past is never
        concatenated or scaled here (the caller writes present = [past, new] once for all layers).
        Returns (y [b * n, D], k_new, v_new [b, H, n, dh]).
        """
        qkv = self.qkv(x).reshape(b, n, 3 * self.h, self.dh).transpose(1, 2)   # [b, 3H, n, dh]
        q, k, v = qkv.split(self.h, dim=1)
        q = q * (1.0 / math.sqrt(self.dh))
        s = torch.cat([q @ past_k.transpose(-1, -2), q @ k.transpose(-1, -2) + mask_new], dim=-1)
        a = torch.softmax(s, dim=-1)
        y = a[..., :p] @ past_v + a[..., p:] @ v
        y = y.transpose(1, 2).reshape(-1, self.h * self.dh)
        return self.out(y), k, v


class Block(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.ln1 = nn.LayerNorm(cfg.d_model)
        self.attn = Attention(cfg)
        self.ln2 = nn.LayerNorm(cfg.d_model)
        self.mlp = nn.Sequential(nn.Linear(cfg.d_model, cfg.d_ff), nn.GELU(), nn.Linear(cfg.d_ff, cfg.d_model))
        self.drop = nn.Dropout(cfg.dropout)

    def forward(self, x, mask):
        x = x + self.drop(self.attn(self.ln1(x), mask))
        return x + self.drop(self.mlp(self.ln2(x)))

    def step(self, x, b, n, p, mask_new, past_k, past_v):
        a, k, v = self.attn.step(self.ln1(x), b, n, p, mask_new, past_k, past_v)
        x = x + self.drop(a)
        return x + self.drop(self.mlp(self.ln2(x))), k, v


class PathFormer(nn.Module):
    def __init__(self, cfg: ModelConfig = ModelConfig()):
        super().__init__()
        self.cfg = cfg
        d = cfg.d_model
        sx, sy, sz = cfg.lattice
        n_patch = _patch_offsets(cfg).shape[0]
        self._register_feature_constants()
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
        self.w_patch = nn.Linear(n_patch, d)
        n_feat = 2 * NUM_MOVES + 3 + 2 * len(AXIS_ORDERS)
        self.w_ray = nn.Sequential(nn.Linear(n_feat, d), nn.GELU(), nn.Linear(d, d))
        if cfg.scene_tokens:
            self.w_scene = nn.Linear(cfg.block * cfg.block * sz, d)
            self.e_scene = nn.Parameter(torch.zeros(cfg.n_prefix, d))
            nn.init.normal_(self.e_scene, std=0.02)
        self.blocks = nn.ModuleList([Block(cfg) for _ in range(cfg.n_layers)])
        self.ln_f = nn.LayerNorm(d)
        if cfg.coarse_patch:
            self.w_coarse = nn.Linear(self.coarse_offsets.shape[0], d)
        self.head = nn.Linear(d, NUM_MOVES + 1)
        if cfg.value_hidden > 0:
            self.len_head = nn.Sequential(nn.Linear(d, cfg.value_hidden), nn.GELU(), nn.Linear(cfg.value_hidden, 1))
        else:
            self.len_head = nn.Linear(d, 1)
        self.apply(self._init)
        if cfg.coarse_patch:   # zero: a model grown from one without it starts as the same function
            nn.init.zeros_(self.w_coarse.weight)

    def _register_feature_constants(self):
        """Non-persistent buffers (not in the state_dict): probe tables and index constants."""
        cfg = self.cfg
        sx, sy, sz = cfg.lattice
        L = cfg.ray_len
        buf = lambda name, v: self.register_buffer(name, v, persistent=False)  # noqa: E731
        t = _probe_tables(cfg)
        nc, reach = t["n_cand"], t["reach"]
        n_cells = sx * sy * sz
        buf("lat_min", torch.tensor(cfg.lattice_min))
        # cell and goal clamped to a safe range (keeps every probe's inside/outside status and makes
        # the float arithmetic exact); candidate bounds, strides; the sentinel = index of the zero
        # appended to the flattened grid (every probe outside the lattice reads it)
        lo = torch.tensor([-reach - 1] * 3)
        hi = torch.tensor([sx + reach, sy + reach, sz + reach])
        buf("safe_lo", torch.cat([lo, lo]))
        buf("safe_hi", torch.cat([hi, hi]))
        buf("cand_w", t["cand_w"])
        buf("cand_c", t["cand_c"])
        buf("cand_hi", torch.tensor([sx - 1, sy - 1, sz - 1], dtype=torch.float32).repeat_interleave(nc))
        buf("cand_stride", torch.tensor([sy * sz, sz, 1], dtype=torch.float32).repeat_interleave(nc))
        buf("probe_cand", t["probe_cand"])
        buf("sentinel", torch.tensor(float(n_cells)))
        buf("seg_len", t["seg_len"])
        buf("walked", t["walked"])
        buf("line_k", t["line_k"])
        buf("ray_k", torch.arange(L, dtype=torch.float32))
        # embedding lookups: one gather from the concatenated tables (order of _emb_tables)
        sizes = [sx, sy, sz, 2 * sx - 1, 2 * sy - 1, 2 * sz - 1, N_PHASES, N_TASKS, 2, NUM_MOVES + 1, cfg.t_max + 1]
        shift = torch.tensor([0, 0, 0, sx - 1, sy - 1, sz - 1, 0, 0, 0, 0, 0])
        buf("emb_lo", -shift)
        buf("emb_hi", torch.tensor(sizes) - 1 - shift)
        buf("emb_off", torch.cumsum(torch.tensor([0] + sizes[:-1]), 0) + shift)
        if cfg.scene_tokens:
            base, cells = _scene_index(cfg)
            buf("scene_base", base)
            buf("scene_cells", cells)
        if cfg.coarse_patch:
            cb = cfg.coarse_block
            dims = [-(-n // cb) for n in (sx, sy, sz)]
            r = [torch.arange(-h, h + 1) for h in cfg.coarse_patch]
            buf("coarse_offsets", torch.stack(torch.meshgrid(*r, indexing="ij"), dim=-1).reshape(-1, 3))
            for a in range(3):
                buf(f"coarse_r{a}", r[a])
            buf("coarse_z", (torch.arange(sz)[:, None] // cb == torch.arange(dims[2])[None]).to(torch.float32))
            buf("coarse_dims", torch.tensor(dims))
            buf("coarse_stride", torch.tensor([dims[1] * dims[2], dims[2], 1]))
            buf("coarse_sentinel", torch.tensor(dims[0] * dims[1] * dims[2]))

    @staticmethod
    def _init(m):
        if isinstance(m, nn.Linear):
            nn.init.normal_(m.weight, std=0.02)
            nn.init.zeros_(m.bias)
        elif isinstance(m, nn.Embedding):
            nn.init.normal_(m.weight, std=0.02)

    # ---- features (the only implementation; exported into the ONNX graph) ----
    def _emb_tables(self):
        return torch.cat([getattr(self, name).weight for name in EMB_TABLES])

    @staticmethod
    def grid_flat(free):
        """free [sx, sy, sz] or [B, sx, sy, sz] -> [1, B * (sx*sy*sz + 1)] uint8: each grid flattened
        with one 0 (blocked) appended, the sentinel every probe outside the lattice reads."""
        if free.dtype != torch.uint8:
            free = free.to(torch.uint8)
        rows = free.reshape(-1, free.shape[-3] * free.shape[-2] * free.shape[-1])
        return torch.cat([rows, torch.zeros_like(rows[:, :1])], dim=1).reshape(1, -1)

    def coarse_grid(self, free):
        """free [sx, sy, sz] or [B, sx, sy, sz] -> [1, B * (C + 1)] float32: per coarse cell the
        blocked fraction of its coarse_block^3 lattice cells (cells past the lattice edge count as
        blocked), C = product of coarse_dims, with one 1.0 (blocked) appended per grid: the sentinel
        that probes outside the coarse grid read. Free cells are counted (a [sz, dz] 0/1 matrix for z,
        one GEMM over the whole grid, then a sum over reshaped x / y blocks of the 1/cb-sized
        result), so that no padded copy of the grid is made (onnxruntime's profiler, one-token
        calls: Pad + AveragePool, or a ReduceSum over strided axes of the full grid, cost more than
        this GEMM + a ReduceSum of the small result). The exported step graph runs it once per map
        (an empty coarse_in; export._with_cached_coarse_grid); training runs it once per batch."""
        sx, sy, sz = self.cfg.lattice
        cb = self.cfg.coarse_block
        dx, dy, dz = (-(-n // cb) for n in (sx, sy, sz))
        f = free.reshape(-1, sx, sy, sz).to(torch.float32)
        if dx * cb != sx or dy * cb != sy:   # static: no Pad node for lattices the blocks divide
            f = F.pad(f, (0, 0, 0, dy * cb - sy, 0, dx * cb - sx))
        n_free = (f @ self.coarse_z).reshape(-1, dx, cb, dy, cb, dz).sum(dim=(2, 4))    # [B, dx, dy, dz]
        rows = 1.0 - n_free.reshape(-1, dx * dy * dz) * (1.0 / cb ** 3)
        return torch.cat([rows, torch.ones_like(rows[:, :1])], dim=1).reshape(1, -1)

    def coarse_features(self, cgrid, batch_row, ci):
        """Coarse patch [T, Kc] (blocked fraction) around each token's coarse cell, in the order of
        coarse_offsets (x-major). ci = cell - lattice min [T, 3]; batch_row [T, 1] the token's grid
        (None: one grid, the step graph)."""
        cc = torch.div(ci, self.cfg.coarse_block, rounding_mode="floor")
        v = [cc[:, a:a + 1] + getattr(self, f"coarse_r{a}") for a in range(3)]
        return self._gather3(cgrid, batch_row, v, self.coarse_dims, self.coarse_stride, self.coarse_sentinel)

    @staticmethod
    def _gather3(grid, batch_row, v, dims, stride, sentinel):
        """Values [T, n0 * n1 * n2] of a flat grid (rows of prod(dims) + 1, the last the sentinel) at
        the coordinates v[a] [T, n_a] (all combinations, x-major). Per axis a term (coordinate *
        stride, or the sentinel when outside), so a probe's index is the sum of three terms, clamped
        to the sentinel."""
        terms = []
        for a in range(3):
            inside = (v[a] >= 0) & (v[a] < dims[a])
            terms.append(torch.where(inside, v[a] * stride[a], sentinel))
        flat = terms[0][:, :, None, None] + terms[1][:, None, :, None] + terms[2][:, None, None, :]
        flat = torch.minimum(flat.reshape(v[0].shape[0], -1), sentinel)
        if batch_row is not None:
            flat = flat + batch_row * (sentinel + 1)
        return torch.gather(grid, 1, flat.reshape(1, -1)).reshape(flat.shape)

    def occupancy_features(self, grid, row_base, ci, off):
        """All occupancy probes with ONE gather (_probe_tables) -> (patch [T, K] 0/1, feat [T, 27]).

        Tokens are flattened: ci = cell - lattice min, off = goal - cell [T, 3] (T = B * N).
        grid: grid_flat() of one grid shared by all tokens (row_base None, the step graph) or of B
        grids (row_base [T, 1]: the token's grid * (cells + 1), training).
        feat = [rays, off, blocked, first] / L:
          rays     free run length along the 6 axis rays from the cell, then from the goal
          blocked  per axis order: blocked cells on the 3-segment line cell -> goal
          first    per axis order: position (1-based) of the first blocked cell on that line, 0 if none
        """
        L = self.cfg.ray_len
        n_probe = self.probe_cand.shape[0] // 3
        # candidate terms: coordinate * stride if inside the lattice on that axis, else the sentinel
        base = torch.minimum(torch.maximum(torch.cat([ci, ci + off], dim=-1), self.safe_lo), self.safe_hi)
        v = torch.cat([base, torch.sign(off)], dim=-1).to(torch.float32)          # [T, 9]
        c = v @ self.cand_w + self.cand_c                                          # [T, 3 NC]
        u = torch.minimum(torch.clamp(c, min=0.0), self.cand_hi)
        term = torch.where(u == c, u * self.cand_stride, self.sentinel)
        # probe index = sum of its 3 candidate terms; >= sentinel when outside on any axis.
        # torch.gather exports as GatherElements, several times cheaper per element in
        # onnxruntime than Gather (measured: 9.4k uint8 probes 12 us vs 40 us on one core)
        pt = torch.gather(term, 1, self.probe_cand.expand(term.shape[0], 3 * n_probe))
        flat = torch.minimum(pt.reshape(-1, 3, n_probe).sum(dim=1), self.sentinel).to(torch.long)  # [T, P]
        if row_base is not None:
            flat = flat + row_base
        vals = torch.gather(grid, 1, flat.reshape(1, -1)).reshape(-1, n_probe).to(torch.float32)
        k = self.w_patch.in_features
        rays = vals[:, k:k + 12 * L].reshape(-1, 12, L)
        run = torch.where(rays > 0.5, float(L), self.ray_k).amin(dim=-1)         # [T, 12]
        aoff = off.abs().to(torch.float32)
        seg_len = aoff @ self.seg_len                                            # [T, 18 L]
        pos = (aoff @ self.walked + self.line_k).reshape(-1, len(AXIS_ORDERS), 3 * L)
        blocked = (vals[:, k + 12 * L:] < 0.5) & (self.line_k <= seg_len)
        blocked = blocked.reshape(-1, len(AXIS_ORDERS), 3 * L)
        big = float(4 * L * max(self.cfg.lattice))
        first = torch.where(blocked, pos, big).amin(dim=-1)
        first = torch.where(first < big, first, 0.0)
        n_blocked = blocked.to(torch.float32).sum(dim=-1)
        feat = torch.cat([run, off.to(torch.float32), n_blocked, first], dim=-1) / L
        return vals[:, :k], feat

    def step_embedding(self, grid, row_base, cell, goal, phase, task, final, prev_move, t, cgrid=None,
                       batch_row=None):
        """Step token embeddings [T, D] of the flattened tokens (T = B * N; grid, row_base: see
        occupancy_features; step inputs [B, N, ...]).

        E_coord + E_offset + E_task + E_move + E_seq are one gather from the concatenated tables
        (indices clamped to each table, offset into the concatenation) and a sum; then
        W_patch * (patch as +-1) + MLP(feat).
        """
        ci = cell.reshape(-1, 3) - self.lat_min
        off = goal.reshape(-1, 3) - cell.reshape(-1, 3)
        idx = torch.cat([ci, off] + [a.reshape(-1, 1) for a in (phase, task, final, prev_move, t)], dim=-1)
        idx = torch.minimum(torch.maximum(idx, self.emb_lo), self.emb_hi) + self.emb_off
        e = self._emb_tables()[idx].sum(dim=1)
        patch, feat = self.occupancy_features(grid, row_base, ci, off)
        x = e + self.w_patch(patch * 2.0 - 1.0)
        if self.cfg.coarse_patch:
            x = x + self.w_coarse(self.coarse_features(cgrid, batch_row, ci) * 2.0 - 1.0)
        if self.cfg.axis_features:
            x = x + self.w_ray(feat)
        return x

    def scene_patches(self, grid, tokens, row_base=None):
        """Scene prefix patches of the prefix tokens `tokens` [n] (int64) -> [n, block*block*sz]
        float 0/1 from grid_flat() of one grid, or [B, n, ...] with row_base [B, 1, 1] (training)."""
        rows = self.scene_base.index_select(0, tokens)[:, None] + self.scene_cells
        if row_base is not None:
            rows = rows + row_base
        return torch.gather(grid, 1, rows.reshape(1, -1)).reshape((-1,) + rows.shape[1:]).to(torch.float32)

    def scene_embedding(self, patches, e_scene):
        """patches [..., n, block*block*sz] float 0/1; e_scene [n, D] -> prefix tokens [..., n, D]."""
        return self.w_scene(patches * 2.0 - 1.0) + e_scene

    # ---- network ----
    def forward(self, free, cell, goal, phase, task, final, prev_move, t, attn_mask=None):
        """Training / teacher forcing over whole packed sequences.

        free [B, sx, sy, sz]; step inputs [B, N, ...]; attn_mask [B, 1, P+N, P+N] bool over
        [prefix, steps] (default: causal). Returns (logits [B, N, 7], remaining [B, N]).
        """
        b, n = cell.shape[0], cell.shape[1]
        grid = self.grid_flat(free)
        row = torch.arange(b, device=cell.device) * (grid.shape[1] // b)
        cgrid = brow = None
        if self.cfg.coarse_patch:
            cgrid = self.coarse_grid(free)
            brow = torch.arange(b, device=cell.device).repeat_interleave(n)[:, None]
        x = self.step_embedding(grid, row.repeat_interleave(n)[:, None], cell, goal, phase, task, final,
                                prev_move, t, cgrid, brow)
        x = x.reshape(b, n, -1)
        n_pre = self.cfg.n_prefix
        if n_pre:
            patches = self.scene_patches(grid, torch.arange(n_pre, device=cell.device), row[:, None, None])
            x = torch.cat([self.scene_embedding(patches, self.e_scene), x], dim=1)
        total = x.shape[1]
        if attn_mask is None:
            attn_mask = torch.ones(total, total, dtype=torch.bool, device=x.device).tril()[None, None]
        for blk in self.blocks:
            x = blk(x, attn_mask)
        h = self.ln_f(x[:, n_pre:])
        return self.head(h), self.remaining_head(h, cell, goal)

    def remaining_head(self, h, cell, goal):
        """Remaining-steps estimate / REMAINING_SCALE [B, N] from the final hidden state h [B, N, D].
        A "subgoal" head is the L1 length of goal - cell (exact on 95 % of the expert's tokens:
        free space) plus the learned detour the occupancy forces; a "total" head is learned whole."""
        r = self.len_head(h).squeeze(-1)
        if self.cfg.value_target == "subgoal":
            r = r + (goal - cell).abs().sum(dim=-1).to(r.dtype) / REMAINING_SCALE
        return r

    def step(self, free, n_prefix, cell, goal, phase, task, final, prev_move, t, past_k, past_v,
             with_remaining: bool = False, cgrid=None):
        """Incremental decoding with a KV cache (this is what is exported to ONNX).

        free [sx, sy, sz] uint8 (shared by the B rows); n_prefix [1] int64: how many scene prefix
        tokens to emit in this call (n_prefix tokens at the first call, 0 afterwards); step inputs
        [B, N, ...]; past_k/past_v [L, B, H, P, dh] (P may be 0). Returns logits [B, N, 7] and
        present_k/present_v [L, B, H, P + n + N, dh] where n = emitted prefix tokens.
        with_remaining: also return the auxiliary head's remaining-steps estimate [B, N] in steps
        (the exported graph's `remaining` output, which the value-guided beam ranks by), as
        (logits, remaining, present_k, present_v).
        cgrid: coarse_grid(free) when the caller already has it (the exported graph computes it
        once per map and takes it back, like the KV cache); None: computed here.
        """
        d = self.cfg.d_model
        b, n_steps = cell.shape[0], cell.shape[1]
        grid = self.grid_flat(free)
        if self.cfg.coarse_patch and cgrid is None:
            cgrid = self.coarse_grid(free)
        x = self.step_embedding(grid, None, cell, goal, phase, task, final, prev_move, t, cgrid)   # [B N, D]
        if self.cfg.scene_tokens:
            idx = torch.arange(n_prefix[0])   # only the prefix rows emitted in this call (none later)
            patches = self.scene_patches(grid, idx)
            pre = self.scene_embedding(patches, self.e_scene.index_select(0, idx))
            x = torch.cat([pre[None].repeat(b, 1, 1), x.reshape(b, n_steps, d)], dim=1).reshape(-1, d)
        n = x.shape[0] // b                  # new tokens per row (prefix + steps)
        p = past_k.shape[3]
        r = torch.arange(n)
        mask_new = torch.where(r[None, :] <= r[:, None], 0.0, float("-inf"))
        ks, vs = [], []
        for i, blk in enumerate(self.blocks):
            x, k, v = blk.step(x, b, n, p, mask_new, past_k[i], past_v[i])
            ks.append(k)
            vs.append(v)
        h = self.ln_f(x.reshape(b, n, d)[:, n - n_steps:])
        present_k = torch.cat([past_k, torch.stack(ks)], dim=3)
        present_v = torch.cat([past_v, torch.stack(vs)], dim=3)
        if with_remaining:
            return self.head(h), self.remaining_head(h, cell, goal) * REMAINING_SCALE, present_k, present_v
        return self.head(h), present_k, present_v

    def empty_cache(self, batch: int = 1):
        cfg = self.cfg
        z = torch.zeros(cfg.n_layers, batch, cfg.n_heads, 0, cfg.d_model // cfg.n_heads)
        return z, z.clone()


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
