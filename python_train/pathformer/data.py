"""Training data: corpus trajectories -> step tokens, packed per scene behind one scene prefix.

Token t of a trajectory is the state after t moves (t = 0 .. T): current cell, current sub-goal
(the waypoint being executed; it advances as soon as the cell reaches it), phase, task, whether the
sub-goal is the last one, previous move, t. Its target is the next move, or TERMINAL at t = T.
Per token we also keep the legality mask (the decoder's mask M_t), the on-path mask (moves that
stay on the ground-truth cell set, for L_coord) and the expert's remaining steps, to the end of the
task and to the current sub-goal (the two L_len targets, ModelConfig.value_target).

Packing: all trajectories of a scene follow one scene prefix; attention is causal and a step token
sees only the prefix and its own trajectory, which is exactly what it sees at inference time.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import torch

from .lattice import DEFAULT_SPEC, MOVES_NP, NUM_MOVES, TERMINAL, LatticeSpec
from .tasks import PHASES, TASKS

PHASE_ID = {p: i for i, p in enumerate(PHASES)}
TASK_ID = {t: i for i, t in enumerate(TASKS)}


def advance_goal(cell, wp_idx: int, waypoints) -> int:
    """Index of the sub-goal to execute from `cell`: skips waypoints already reached."""
    while wp_idx < len(waypoints) - 1 and tuple(cell) == tuple(waypoints[wp_idx]):
        wp_idx += 1
    return wp_idx


def legal_mask(free: np.ndarray, cells: np.ndarray, at_final: np.ndarray,
               spec: LatticeSpec = DEFAULT_SPEC) -> np.ndarray:
    """[T, 7] bool: move m legal iff the neighbour is inside the lattice and free; TERMINAL legal
    iff the cell is the task's final waypoint (the task graph is not done before)."""
    nb = cells[:, None, :] + MOVES_NP[None]  # [T, 6, 3]
    lo = np.array([spec.x_min, spec.y_min, spec.z_min])
    idx = nb - lo
    shape = np.array(spec.shape)
    inside = ((idx >= 0) & (idx < shape)).all(-1)
    c = np.clip(idx, 0, shape - 1)
    ok = free[c[..., 0], c[..., 1], c[..., 2]] & inside
    return np.concatenate([ok, at_final[:, None]], axis=1)


@dataclasses.dataclass
class TrajTokens:
    cell: np.ndarray       # [T+1, 3] int64
    goal: np.ndarray       # [T+1, 3]
    phase: np.ndarray      # [T+1]
    task: np.ndarray       # [T+1]
    final: np.ndarray      # [T+1]
    prev_move: np.ndarray  # [T+1]
    t: np.ndarray          # [T+1]
    target: np.ndarray     # [T+1]
    legal: np.ndarray      # [T+1, 7] bool
    onpath: np.ndarray     # [T+1, 7] bool
    remaining: np.ndarray  # [T+1] float32: the expert's steps from this state to the end of the task
    to_goal: np.ndarray    # [T+1] float32: the expert's steps from this state to its current sub-goal
    turns_to_goal: np.ndarray  # [T+1] float32: the expert's changes of direction on the rest of this
                               # leg, counted as the beam counts them (not at the start, not on the
                               # first move of a leg); on dagger records the expert's from each
                               # state (dagger.label_states), NaN on records written before it
    learn: np.ndarray      # [T+1] bool: the token's loss counts (dagger: states off the expert path)


def tokenize(rec: dict, free: np.ndarray, spec: LatticeSpec = DEFAULT_SPEC) -> TrajTokens:
    """Step tokens of a corpus trajectory (targets = its own next moves), or of a dagger record
    (pathformer.dagger: the model's states as inputs, the expert's labels as targets)."""
    cells = np.asarray([rec["start"]] + rec["path"], dtype=np.int64)
    n = len(cells)
    wps = [tuple(w["cell"]) for w in rec["waypoints"]]
    wp_phase = [PHASE_ID[w["phase"]] for w in rec["waypoints"]]
    goal = np.zeros((n, 3), dtype=np.int64)
    phase = np.zeros(n, dtype=np.int64)
    final = np.zeros(n, dtype=np.int64)
    ks = np.zeros(n, dtype=np.int64)
    k = 0
    for i in range(n):
        k = advance_goal(cells[i], k, wps)
        ks[i] = k
        goal[i] = wps[k]
        phase[i] = wp_phase[k]
        final[i] = int(k == len(wps) - 1)
    d = cells[1:] - cells[:-1]
    moves = np.array([MOVES_NP.tolist().index(list(v)) for v in d], dtype=np.int64) if n > 1 else np.zeros(0, np.int64)
    prev = np.concatenate([[NUM_MOVES], moves])
    at_final = (cells == np.asarray(wps[-1])).all(-1) & (final == 1)
    legal = legal_mask(free, cells, at_final, spec)
    learn = np.ones(n, dtype=bool)
    turns_to_goal = np.full(n, np.nan, dtype=np.float32)
    if "labels" in rec:
        target = np.asarray(rec["labels"], dtype=np.int64)
        bits = np.asarray(rec["onpath_bits"], dtype=np.int64)
        onpath = ((bits[:, None] >> np.arange(NUM_MOVES + 1)) & 1).astype(bool) & legal
        remaining = np.asarray(rec["remaining"], dtype=np.float32)
        learn[: int(rec["learn_from"])] = False
        if "wp_tail" not in rec:
            raise ValueError(f"dagger record {rec.get('id')} has no wp_tail (attach waypoint_tails of its corpus record)")
        tail = np.asarray(rec["wp_tail"], dtype=np.float32)
        if "turns_to_goal" in rec:
            turns_to_goal = np.asarray(rec["turns_to_goal"], dtype=np.float32)
        if not legal[np.arange(n), target].all():
            raise ValueError(f"dagger record {rec.get('id')}: an expert label is not a legal move")
    else:
        target = np.concatenate([moves, [TERMINAL]])
        path_set = {tuple(c) for c in cells[1:].tolist()}
        nb = cells[:, None, :] + MOVES_NP[None]
        onpath = np.array([[tuple(v) in path_set for v in row] for row in nb.tolist()], dtype=bool)
        onpath = np.concatenate([onpath, np.zeros((n, 1), bool)], axis=1)
        onpath[-1, TERMINAL] = True
        onpath &= legal
        remaining = (n - 1 - np.arange(n)).astype(np.float32)
        tail = np.asarray(waypoint_tails(rec), dtype=np.float32)
        turns_to_goal = leg_turns_to_go(moves, ks)
    onpath[np.arange(n), target] = True
    return TrajTokens(cells, goal, phase, np.full(n, TASK_ID[rec["task"]], np.int64), final, prev,
                      np.arange(n, dtype=np.int64), target, legal, onpath, remaining, remaining - tail[ks],
                      turns_to_goal, learn)


def leg_turns_to_go(moves: np.ndarray, ks: np.ndarray) -> np.ndarray:
    """Per state i of a path (moves [n-1]: the move out of cell i; ks [n]: the sub-goal after
    arriving at cell i), the changes of direction among the moves left on i's leg. The move out
    of cell j >= 1 is a turn when it differs from the move into j and j did not start a new leg
    (advance_goal moved on there), the beam's count (DecodeConfig.turn_penalty)."""
    n = len(ks)
    out = np.zeros(n, dtype=np.float32)
    for i in range(n - 2, -1, -1):
        turn = float(i >= 1 and moves[i] != moves[i - 1] and ks[i] == ks[i - 1])
        out[i] = turn + (out[i + 1] if ks[i + 1] == ks[i] else 0.0)
    return out


def waypoint_tails(rec: dict) -> list[int]:
    """Per waypoint k of a corpus record, the expert's steps from waypoint k to the end of the task
    (its path's length after the step that reaches it, the sub-goal order of advance_goal; 0 for
    the last). remaining - tail[k] is then the steps to the current sub-goal k."""
    wps = [tuple(w["cell"]) for w in rec["waypoints"]]
    cells = [tuple(rec["start"])] + [tuple(c) for c in rec["path"]]
    n = len(cells)
    tail = [0] * len(wps)
    k = 0
    for i, c in enumerate(cells):
        k2 = advance_goal(c, k, wps)
        for j in range(k, k2):
            tail[j] = n - 1 - i
        k = k2
    return tail


FIELDS = ("cell", "goal", "phase", "task", "final", "prev_move", "t", "target", "legal", "onpath", "remaining",
          "to_goal", "turns_to_goal", "learn")


@dataclasses.dataclass
class SceneSequence:
    scene: int
    seg: np.ndarray           # [N] trajectory index within the pack, 1-based
    fields: dict              # FIELDS -> concatenated arrays over the pack


def pack_by_scene(records: list[dict], free_all: np.ndarray, max_tokens: int = 512) -> list[SceneSequence]:
    """Group trajectories by scene into packs of at most `max_tokens` step tokens."""
    by_scene: dict[int, list[dict]] = {}
    for r in records:
        by_scene.setdefault(r["scene"], []).append(r)
    packs = []
    for s in sorted(by_scene):
        cur: list[TrajTokens] = []
        total = 0
        for r in by_scene[s]:
            tok = tokenize(r, free_all[s])
            if cur and total + len(tok.t) > max_tokens:
                packs.append(_make_pack(s, cur))
                cur, total = [], 0
            cur.append(tok)
            total += len(tok.t)
        if cur:
            packs.append(_make_pack(s, cur))
    return packs


def _make_pack(scene: int, toks: list[TrajTokens]) -> SceneSequence:
    fields = {f: np.concatenate([getattr(t, f) for t in toks]) for f in FIELDS}
    seg = np.concatenate([np.full(len(t.t), i + 1, np.int64) for i, t in enumerate(toks)])
    return SceneSequence(scene, seg, fields)


def collate(packs: list[SceneSequence], free_all: np.ndarray, n_prefix: int):
    """Pad a list of packs into a batch. Returns dict of tensors incl. attn_mask [B,1,P+N,P+N]."""
    b = len(packs)
    n = max(len(p.seg) for p in packs)
    out = {}
    for f in FIELDS:
        a0 = packs[0].fields[f]
        shape = (b, n) + a0.shape[1:]
        arr = np.zeros(shape, dtype=a0.dtype)
        for i, p in enumerate(packs):
            arr[i, : len(p.seg)] = p.fields[f]
        out[f] = torch.from_numpy(arr)
    valid = np.zeros((b, n), dtype=bool)
    seg = np.full((b, n), -1, dtype=np.int64)  # padding: its own segment
    for i, p in enumerate(packs):
        valid[i, : len(p.seg)] = True
        seg[i, : len(p.seg)] = p.seg
    # padded tokens: make the legal mask permissive so the masked softmax stays finite
    out["legal"][~torch.from_numpy(valid)] = True
    out["onpath"][~torch.from_numpy(valid)] = True
    full_seg = np.concatenate([np.zeros((b, n_prefix), np.int64), seg], axis=1)
    tot = n_prefix + n
    causal = np.tril(np.ones((tot, tot), dtype=bool))
    same = (full_seg[:, :, None] == full_seg[:, None, :]) | (full_seg[:, None, :] == 0)
    mask = causal[None] & same
    out["attn_mask"] = torch.from_numpy(mask[:, None])
    out["valid"] = torch.from_numpy(valid)
    out["free"] = torch.from_numpy(np.stack([free_all[p.scene] for p in packs]))
    return out
