"""`pathformer dagger`: the model's own rollouts on training scenes, labelled by the expert.

One-step imitation only ever shows the network states on the expert's path; at decode time one
wrong move puts it in states it has never been trained on, and the rest of the path pays for it
(the dominant error of the D1 table is a divergence at a turn). DAgger (Ross et al., 2011) closes
that gap: decode the current model greedily (the runtime's decoder, masked, through the exported
graph) on training requests, and label every state it visits with what the expert would do from
there. Training on corpus + these records teaches recovery from its own mistakes.

A record is written only for rollouts that leave the expert's path. Its states are the rollout's
(start, then the model's cells, capped at len(expert) + max_extra); per state:
  labels[i]      the expert's next move from state i toward its current sub-goal (TERMINAL on the
                 final waypoint) -- pathformer.expert, the same deterministic expert as the corpus,
                 given the heading that arrived at state i (so on the expert's own path the labels
                 are the corpus moves: a turn now costs what it cost the expert)
  remaining[i]   the expert's number of steps from state i through the remaining waypoints
  onpath_bits[i] bit m set when move m lands on the expert's remaining path from state i
                 (L_coord's cell set; TERMINAL's bit on the final waypoint)
  turns_to_goal[i] the expert's changes of direction from state i to its current sub-goal, the
                 first move counted against the heading that arrived (none at a leg's start):
                 data.TrajTokens.turns_to_goal, the value_turn_cost target (records before it
                 lack it and are left out of that target)
  wp_tail[k]     the expert's steps from waypoint k to the end (data.waypoint_tails of the corpus
                 record), so remaining - wp_tail[k] is the steps to the current sub-goal k
  learn_from     index of the first state off the expert's path; earlier states are the expert's
                 own, already in the corpus, and are context only (no loss)
The model's moves stay the inputs (cell, prev_move); only the targets are the expert's.

Only train-split trajectories are rolled out (the D1 val scenes are never seen); the output
directory holds manifest.json (format "pathformer-dagger", source corpus and its seed, model
file and sha256, counts) and records.jsonl. Deterministic: the request subset is a seeded
permutation, greedy decoding and the expert are deterministic.
"""
from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import time
from pathlib import Path

import numpy as np

from .corpus import DAGGER_FORMAT, CorpusError, check_spec, load_manifest, load_scenes, load_trajectories
from .data import advance_goal, waypoint_tails
from .decode import DecodeConfig, Request, beam_search, check_request, greedy
from .expert import Expert
from .lattice import DEFAULT_SPEC, MOVES_NP, NUM_MOVES, TERMINAL, move_index
from .model_io import check_lattice, exported_beam, load_runner

_W: dict = {}


def _init(model_path, corpus):
    _W["runner"], _W["meta"] = load_runner(model_path, 1)
    _W["free"], _ = load_scenes(corpus)
    _W["expert"] = Expert(DEFAULT_SPEC)


def beam_config(meta: dict, runner, beam: int = 5) -> DecodeConfig:
    """The model's exported beam (its decoder defaults, pathformer.model_io), at width `beam`."""
    return DecodeConfig(beam=beam, **exported_beam(meta, runner))


class _CachedExpert:
    """The expert with its plans memoised per (start, goal, heading): the beam's hypotheses share
    most of their states, and label_states plans from every state of every leaf."""

    def __init__(self, expert: Expert):
        self.expert = expert
        self.cache: dict = {}

    def plan(self, free, start, goal, heading=-1):
        key = (tuple(start), tuple(goal), heading)
        if key not in self.cache:
            self.cache[key] = self.expert.plan(free, start, goal, heading)
        return self.cache[key]


def label_states(expert: Expert, free: np.ndarray, states: list, waypoints: list, with_turns: bool = False):
    """Expert labels of a sequence of states (cells; states[i+1] is a neighbour of states[i]).

    Returns (labels, remaining, onpath_bits) per state, following the sub-goal the way the
    decoder does (advance_goal along the states); with_turns, also turns_to_goal (module doc)."""
    wps = [tuple(w) for w in waypoints]
    last = len(wps) - 1
    # expert segments between consecutive waypoints (fixed per record)
    tail_len = [0] * (last + 1)
    tail_cells: list[set] = [set() for _ in range(last + 1)]
    for j in range(last - 1, -1, -1):
        seg = expert.plan(free, wps[j], wps[j + 1])
        if seg is None:
            raise ValueError(f"waypoints {wps[j]} -> {wps[j + 1]} are not connected")
        tail_len[j] = tail_len[j + 1] + len(seg)
        tail_cells[j] = tail_cells[j + 1] | {tuple(c) for c in seg}
    labels, remaining, bits, turns = [], [], [], []
    k = 0
    prev = None
    for cell in states:
        cell = tuple(int(v) for v in cell)
        # the heading that arrived here; a segment starts fresh at its waypoint (as the corpus does)
        heading = move_index(prev, cell) if prev is not None else -1
        k_before = k
        k = advance_goal(cell, k, wps)
        if k != k_before:
            heading = -1
        prev = cell
        if k == last and cell == wps[last]:
            labels.append(TERMINAL)
            remaining.append(0)
            bits.append(1 << TERMINAL)
            turns.append(0)
            continue
        seg = expert.plan(free, cell, wps[k], heading)
        if seg is None or not seg:
            raise ValueError(f"state {cell} cannot reach waypoint {wps[k]}")
        labels.append(move_index(cell, seg[0]))
        mv = [labels[-1]] + [move_index(tuple(a), tuple(b)) for a, b in zip(seg[:-1], seg[1:])]
        turns.append(int(heading >= 0 and mv[0] != heading) + sum(int(a != b) for a, b in zip(mv[:-1], mv[1:])))
        remaining.append(len(seg) + tail_len[k])
        on = {tuple(c) for c in seg} | tail_cells[k]
        b = 1 << labels[-1]
        for m in range(NUM_MOVES):
            if tuple(int(v) for v in np.asarray(cell) + MOVES_NP[m]) in on:
                b |= 1 << m
        bits.append(b)
    return (labels, remaining, bits, turns) if with_turns else (labels, remaining, bits)


def _rollout(args):
    rec, t_max, max_extra = args
    free = _W["free"][rec["scene"]]
    req = Request.from_record(rec, free)
    check_request(req)
    pred, _ = greedy(_W["runner"], req, DecodeConfig(t_max=t_max))
    gt = [tuple(c) for c in rec["path"]]
    pred = [tuple(c) for c in pred]
    if pred == gt:
        return None
    states = [tuple(rec["start"])] + pred[: len(gt) + max_extra]
    out = _record(rec, None, states, [tuple(rec["start"])] + gt, _W["expert"], free)
    out["rollout_success"] = pred[-1:] == gt[-1:]
    return out


def _record(rec, leaf, states, ref, expert, free) -> dict:
    """The record of rollout states (start first) against the expert's states ref; leaf: its index
    among a beam's leaves (None for a greedy rollout: no such field)."""
    learn_from = next((i for i, (a, b) in enumerate(zip(states, ref)) if a != b), min(len(states), len(ref)))
    if learn_from >= len(states):
        # the rollout is a strict prefix of the expert path (stopped early): its last state is on
        # the path, so label from the state where it stopped
        learn_from = len(states) - 1
    labels, remaining, bits, turns = label_states(expert, free, states, [w["cell"] for w in rec["waypoints"]],
                                                  with_turns=True)
    return {"id": rec["id"], **({} if leaf is None else {"leaf": leaf}), "scene": rec["scene"], "split": "train",
            "task": rec["task"], "start": list(rec["start"]), "waypoints": rec["waypoints"],
            "path": [list(c) for c in states[1:]], "labels": labels, "remaining": remaining,
            "onpath_bits": bits, "turns_to_goal": turns, "learn_from": int(learn_from),
            "wp_tail": waypoint_tails(rec)}


def _rollout_beam(args):
    """Beam rollouts: every state the beam ranked (its live hypotheses at every step) that is off
    the expert's path, as the leaves of the beam's tree (a hypothesis no later live one extends),
    one record each; the value-guided beam compares the value head's estimates exactly there."""
    rec, cfg, max_extra = args
    free = _W["free"][rec["scene"]]
    req = Request.from_record(rec, free)
    check_request(req)
    seen: set = set()
    beam_search(_W["runner"], req, cfg, visit=lambda path: seen.add(tuple(tuple(int(v) for v in c) for c in path)))
    gt = tuple(tuple(c) for c in rec["path"])
    leaves = sorted(p for p in seen if p and p != gt[:len(p)])
    inner = {p[:-1] for p in leaves}
    leaves = [p for p in leaves if p not in inner]
    start = tuple(rec["start"])
    ref = [start] + list(gt)
    expert = _CachedExpert(_W["expert"])
    return [_record(rec, j, [start] + list(p[: len(gt) + max_extra]), ref, expert, free)
            for j, p in enumerate(leaves)]


def _sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def run_dagger(model_path, corpus, out, limit: int = 0, seed: int = 0, workers: int = 1,
               max_extra: int = 30, decoder: str = "greedy", beam: int = 5) -> dict:
    """decoder "greedy": one record per rollout that leaves the expert's path (module doc);
    "beam": the exported beam at width `beam`, one record per leaf of its tree off the path."""
    if decoder not in ("greedy", "beam"):
        raise ValueError(f"decoder must be greedy or beam, got {decoder!r}")
    if beam < 1:
        raise ValueError(f"--beam must be >= 1, got {beam}")
    manifest = load_manifest(corpus)
    check_spec(manifest)
    runner, meta = load_runner(model_path, 1)
    check_lattice(meta, manifest["lattice"], f"corpus {corpus}")
    cfg = beam_config(meta, runner, beam) if decoder == "beam" else None
    del runner
    recs = load_trajectories(corpus, "train")
    if not recs:
        raise CorpusError(f"corpus {corpus} has no train trajectories")
    order = np.random.default_rng(seed).permutation(len(recs))
    if limit:
        order = order[:limit]
    recs = [recs[i] for i in sorted(order)]
    t_max = int(meta.get("t_max", 256))
    fn = _rollout_beam if decoder == "beam" else _rollout
    jobs = [(r, cfg, max_extra) if decoder == "beam" else (r, t_max, max_extra) for r in recs]
    t0 = time.time()
    if workers > 1:
        with mp.get_context("fork").Pool(workers, initializer=_init, initargs=(model_path, corpus)) as pool:
            results = pool.map(fn, jobs, chunksize=16)
    else:
        _init(model_path, corpus)
        results = [fn(j) for j in jobs]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if decoder == "beam":
        results = [r for rs in results for r in rs]
    kept = [r for r in results if r is not None]
    with open(out / "records.jsonl", "w") as f:
        for r in kept:
            f.write(json.dumps(r, separators=(",", ":")) + "\n")
    info = {"format": DAGGER_FORMAT, "corpus": str(corpus), "corpus_seed": manifest["seed"],
            "lattice": manifest["lattice"], "model": str(model_path), "model_sha256": _sha256(model_path),
            "seed": seed, "limit": limit, "max_extra": max_extra, "rollouts": len(recs),
            "decoder": decoder, "beam": beam if decoder == "beam" else None,
            "records": len(kept), "rollouts_off_expert": len(kept) / max(1, len(recs)),
            "learn_tokens": int(sum(len(r["labels"]) - r["learn_from"] for r in kept)),
            "seconds": round(time.time() - t0, 1)}
    (out / "manifest.json").write_text(json.dumps(info, indent=2, sort_keys=True) + "\n")
    return info

