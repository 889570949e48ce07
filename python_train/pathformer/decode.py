"""Constraint-masked decoding (paper Algorithm 1): greedy and beam search, one implementation.

The network is reached through a *runner* with one method,
  step(free_u8 [sx,sy,sz], n_prefix, feeds {name: int64 [B,1,...]}, past_k, past_v)
      -> (logits [B,1,7] float32, present_k, present_v)
implemented for torch (`TorchRunner`) and onnxruntime (`OrtRunner`, the graph the C++ runtime
runs), so train-time validation, `pathformer eval` and the export checks share this decoder.

Masking: move m is legal iff the neighbour is inside the lattice and free (free already excludes
cells outside Omega and inflated obstacles); TERMINAL is legal only on the task's final waypoint.
The sub-goal advances when the path reaches the current waypoint (the task graph's order).
Beam search ranks finished hypotheses by  logp / lp(L) - beta * (waypoints not reached), with
lp(L) = ((5 + L) / 6) ** alpha (length normalisation) and the coverage penalty beta against
early truncation; hypotheses cut at T_max are ranked with the same score. With prune > 0, live
hypotheses more than `prune` below the best live one are dropped after each step. With
select = "shortest" the beam stops at the first step where a hypothesis finishes and returns,
among the hypotheses finishing there (its shortest complete paths), the one with the fewest
changes of direction, then the one first in the corpus's move order (DecodeConfig.select);
with merge it applies that rule at every step to hypotheses that reach the same state, with
leg_stop to every leg: a leg's first finish drops that step's candidates still on the leg; with
closed to every cell of a leg: a candidate reaching a cell later than the beam first reached it on
that leg is dropped (a closed set, as in graph search). With rollout (the value of each live
hypothesis is the cost of the policy's own greedy rollout to its sub-goal) and leg_best, each
rollout is also a completion of its hypothesis' leg; when the leg finishes, the best completion
by that rule replaces the beam if it beats every finisher.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .data import PHASE_ID, TASK_ID, advance_goal
from .lattice import DEFAULT_SPEC, MOVES_NP, NUM_MOVES, TERMINAL, LatticeSpec, move_index
from .model import VALUE_TARGETS

FEED_NAMES = ("cell", "goal", "phase", "task", "final", "prev_move", "t")


# The decoder defaults written into an exported model's "decode" metadata (export.py), which
# `pathformer eval`, `pathformer_eval` and the C++ runtime take as their defaults. Every one was
# chosen on tuning corpora that are never trained on and are not D1 (seed 7: 1,000 requests;
# seed 21: 5,000 requests; `pathformer_eval --value-weight W --turn-penalty T --rollout ...`), one
# rule at a time with the rules before it in place; docs/experiments.md has the sweeps.
#
# The value-guided beam's weight w (DecodeConfig.value_weight), per kind of remaining head
# (ModelConfig.value_target). "subgoal" (the shipped kind), seed 21 with the shipped weights:
# w 0.1 / 0.15 / 0.2 / 0.3 -> stepwise 0.9668 / 0.9684 / 0.9679 / 0.9661; seed 7: 0.9633 / 0.9641 /
# 0.9613 / 0.9609. "total" (a head trained whole with L_len's 64-step transition): 0.15 too
# (first 600 D1 requests of the 4-layer model: beam-5 stepwise 0.835 -> 0.862; above 0.2 success
# drops).
EXPORT_VALUE_WEIGHTS = {"total": 0.15, "subgoal": 0.15}
# The beam's turn penalty tau (DecodeConfig.turn_penalty), nats per change of direction: seed 7,
# select "shortest", w 0.1: tau 0.25 / 0.5 / 0.75 -> stepwise 0.9428 / 0.9431 / 0.9422; on seed
# 21 flat below 0.35 within that corpus' noise.
EXPORT_TURN_PENALTY = 0.5
# How the beam picks among its finished hypotheses (DecodeConfig.select): seed 7, tau 0.5, w 0.3:
# "score" 0.9095, "shortest" 0.9349 (0.9283 when the last tie-break is the score instead of the
# move order).
EXPORT_SELECT = "shortest"
# One hypothesis per state (DecodeConfig.merge).
EXPORT_MERGE = True
# Each leg stops at its first finish (DecodeConfig.leg_stop): seed 7, stepwise 0.9483 -> 0.9501.
EXPORT_LEG_STOP = True
# A closed set per leg (DecodeConfig.closed): seed 7, stepwise 0.9501 -> 0.9529.
EXPORT_CLOSED = True
BEAM_SELECT = ("score", "shortest")
# A rollout (DecodeConfig.rollout) gives up after factor * |goal - cell|_1 + steps moves (the
# model's greedy paths are ~1.04x the expert's; a detour around a wall of the workspace is longer
# than L1 but not 3x), and where it would run past t_max (the KV cache's reserved length).
ROLLOUT_SLACK = (3, 20)
# The value from the policy's own greedy rollouts (DecodeConfig.rollout), their turn aversion
# (rollout_tau) and rollouts per state (rollout_width). Seed 7, w 0.15, tau 0.5, stepwise / exact
# requests: the head's value 0.9641 / 936, width 1 0.9701, width 2 0.9729 / 953, width 3 0.9738 /
# 957; tau 0 / 0.5 / 1 / 2 at width 1: 0.9695 / 0.9701 / 0.9700 / 0.9663. Seed 21: the head 0.9684,
# width 1 0.9710, width 2 0.9742. Width 2 costs about twice width 1's rollouts.
EXPORT_ROLLOUT = True
EXPORT_ROLLOUT_TAU = 0.5
EXPORT_ROLLOUT_WIDTH = 2
# A leg's best rollout completion replaces the beam when it beats every finisher
# (DecodeConfig.leg_best): seed 7, stepwise 0.9729 -> 0.9822, F1 0.9764 -> 0.9837, exact 953 -> 960.
EXPORT_LEG_BEST = True


@dataclasses.dataclass(frozen=True)
class DecodeConfig:
    beam: int = 5
    alpha: float = 0.0         # length normalisation exponent
    beta: float = 5.0          # coverage penalty per waypoint not reached
    t_max: int = 256
    use_mask: bool = True      # False = validity ablation (raw argmax, no legality mask)
    prune: float = 0.0         # beam: drop live hypotheses more than this (nats) below the best
                               # live one (relative-threshold pruning); 0 = the exact beam
    value_weight: float = 0.0  # beam: rank by logp - value_weight * max(remaining, 1), where
                               # remaining is the model's own remaining-steps estimate (L_len head)
                               # of the parent state; finished hypotheses pay value_weight per
                               # step. 0 = rank by logp alone. Models are exported with
                               # EXPORT_VALUE_WEIGHTS[value_target] in their "decode" metadata, which eval and the
                               # C++ runtime take as their default.
    turn_penalty: float = 0.0  # beam: nats charged for each change of direction (a move other
                               # than the previous one; the first move of each leg and TERMINAL
                               # are free), subtracted from the hypothesis' log-probability (so it
                               # is in both the rank key and the finished score): a smoothness prior,
                               # since among equally short paths the expert keeps the fewest
                               # turns. Greedy ignores it (measured no gain there). 0 = off.
    select: str = "score"      # beam: which finished hypothesis is returned. "score": the best
                               # final score (the paper's length-normalised log-probability).
                               # "shortest": the beam stops at the first step where any hypothesis
                               # finishes, and of those (all equally long: the shortest complete
                               # paths in the beam) returns the one with the fewest changes of
                               # direction, then the one whose move sequence comes first in the
                               # move order of lattice.MOVES (+z, +x, -x, +y, -y, -z: the corpus's
                               # convention, rise before travel, x before y, descend last). The
                               # task's objective (short, smooth paths, that convention) applied to
                               # the model's own candidates only: no planner cost is consulted.

    merge: bool = False        # beam, select "shortest" only: hypotheses that reach the same
                               # state (cell, arriving move, sub-goal) at the same step have the
                               # same continuations, so of two such paths the one the selection
                               # rule prefers (fewer changes of direction, then first in the move
                               # order) dominates the other; the beam keeps one hypothesis per
                               # state, the better-ranked one's key with the dominant path (and
                               # its KV cache), instead of spending its B slots on duplicates.
    leg_stop: bool = False     # beam, select "shortest" only: each leg stops at its first finish,
                               # as the whole beam does. When a candidate reaches a waypoint, the
                               # candidates of the same step still on that leg are dropped: they
                               # finish the leg later, and every leg's continuation from its
                               # waypoint is the same, so their paths are longer (the expert's path
                               # is shortest leg by leg).
    closed: bool = False       # beam, with leg_stop only: a closed set per leg. A candidate that
                               # reaches a cell at a later step than any candidate of an earlier
                               # step reached it on the same leg is dropped: with leg_stop every
                               # live hypothesis starts its leg at the same step, so a prefix of a
                               # shortest leg reaches each of its cells first and a later arrival
                               # is on a longer leg. When every candidate of a step is closed (and
                               # none finished), the step keeps them (a dead end is not a failure).

    rollout: bool = False      # value-guided beam: each live hypothesis' value is the cost of the
                               # model's own masked greedy rollout from it to its sub-goal (steps +
                               # rollout_turn_cost per change of direction, TERMINAL never chosen),
                               # instead of the value head's estimate: a path the policy finds from
                               # occupancy alone, so an upper bound of the true cost. Greedy is
                               # deterministic given the history, so a child that takes its
                               # parent's rollout's first move keeps the rest of it (no new
                               # rollout); a rollout that meets a dead end or runs past
                               # rollout_slack (or t_max) falls back to the head for that state.
    rollout_tau: float = 0.0   # rollout: logits charged per change of direction in its argmax (a
                               # turn-averse rollout; the first move of a leg is free)
    rollout_width: int = 1     # rollout: rollouts per state, the r-th starting with the r-th best
                               # legal move, then greedy; the value is the cheapest (all are paths
                               # that exist, so each is an upper bound of the true cost)
    rollout_turn_cost: float = 0.0  # rollout: steps charged per change of direction in its cost;
                               # export writes the model's value_turn_cost (the head's unit)
    rollout_slack: tuple = ROLLOUT_SLACK  # rollout: (factor, moves): it gives up after
                               # factor * |goal - cell|_1 + moves moves (exported: the C++ reads it)
    leg_best: bool = False     # rollout, with leg_stop: every successful rollout completes its
                               # state's leg (the state's path + the rollout's cells, a path the
                               # policy itself found); when the leg finishes, the best completion
                               # by the selection rule (shorter, fewer turns, first in the move
                               # order) replaces the beam if it beats every finisher: the beam
                               # restarts from it alone (its KV rows re-fed). Legs are planned on
                               # their own (a leg's first move is no turn), so the rule is leg by leg.

    def __post_init__(self):
        if self.select not in BEAM_SELECT:
            raise ValueError(f"select must be one of {BEAM_SELECT}, got {self.select!r}")
        if self.merge and self.select != "shortest":
            raise ValueError("merge needs select = \"shortest\" (it applies that rule to hypotheses "
                             "that reach the same state)")
        if self.leg_stop and self.select != "shortest":
            raise ValueError("leg_stop needs select = \"shortest\" (it applies that rule to each leg)")
        if isinstance(self.rollout_width, bool) or not isinstance(self.rollout_width, int) or not 1 <= self.rollout_width <= 6:
            raise ValueError(f"rollout_width must be an integer in [1, 6], got {self.rollout_width!r}")
        if self.rollout and self.value_weight <= 0:
            raise ValueError("rollout needs value_weight > 0 (it replaces the value the beam ranks by)")
        if self.closed and not self.leg_stop:
            raise ValueError("closed needs leg_stop (every hypothesis on a leg must have started it at "
                             "the same step)")
        if self.leg_best and not (self.rollout and self.leg_stop):
            raise ValueError("leg_best needs rollout (its completions) and leg_stop (a leg's finish)")


@dataclasses.dataclass
class Request:
    free: np.ndarray           # bool [sx, sy, sz]
    start: tuple
    waypoints: list            # list of cells
    phases: list               # phase id per waypoint
    task: int

    @classmethod
    def from_record(cls, rec: dict, free: np.ndarray) -> "Request":
        return cls(free, tuple(rec["start"]), [tuple(w["cell"]) for w in rec["waypoints"]],
                   [PHASE_ID[w["phase"]] for w in rec["waypoints"]], TASK_ID[rec["task"]])


def legal_moves(free: np.ndarray, cell, at_final: bool, spec: LatticeSpec = DEFAULT_SPEC) -> np.ndarray:
    out = np.zeros(NUM_MOVES + 1, dtype=bool)
    for m in range(NUM_MOVES):
        v = (cell[0] + MOVES_NP[m, 0], cell[1] + MOVES_NP[m, 1], cell[2] + MOVES_NP[m, 2])
        out[m] = spec.in_bounds(v) and bool(free[spec.index(v)])
    out[TERMINAL] = at_final
    return out


def value_tails(waypoints, value_target: str) -> list[float]:
    """Per sub-goal index k, what the value-guided beam adds to the model's remaining estimate:
    0 for a "total" head (it estimates the steps to the end of the task), and for a "subgoal" head
    (steps to waypoint k) the L1 lengths of the later legs wp_k -> wp_k+1 -> ... -> last, a
    geometric lower bound from the request alone (no planner cost): states on one sub-goal share
    it, so it only ranks hypotheses that are on different sub-goals."""
    n = len(waypoints)
    out = [0.0] * n
    if value_target == "subgoal":
        for k in range(n - 2, -1, -1):
            out[k] = out[k + 1] + float(sum(abs(int(a) - int(b)) for a, b in zip(waypoints[k], waypoints[k + 1])))
    elif value_target not in VALUE_TARGETS:
        raise ValueError(f"unknown value_target {value_target!r}")
    return out


def check_request(req: Request, spec: LatticeSpec = DEFAULT_SPEC) -> None:
    """Clear errors for requests the decoder cannot serve."""
    if req.free.shape != spec.shape:
        raise ValueError(f"occupancy has shape {req.free.shape}, the model's lattice is {spec.shape}")
    if not req.waypoints:
        raise ValueError("request has no waypoints")
    for name, c in [("start", req.start)] + [(f"waypoint {i}", w) for i, w in enumerate(req.waypoints)]:
        if not spec.in_bounds(c):
            raise ValueError(f"{name} {list(c)} is outside the lattice")
        if not req.free[spec.index(c)]:
            raise ValueError(f"{name} {list(c)} is not a free cell of the workspace (outside Omega or blocked)")


class _State:
    __slots__ = ("cell", "wp", "prev", "path", "logp", "turns", "fresh", "ro")

    def __init__(self, cell, wp, prev, path, logp, turns=0, fresh=True, ro=None):
        """turns: changes of direction along path (a move other than the previous one) within
        each leg; fresh: the next move starts a leg (the start, or this cell reached a waypoint),
        so it is no turn: the expert plans every leg on its own and counts turns the same way;
        ro (DecodeConfig.rollout): the cells of the greedy rollout from here to the sub-goal,
        None while unknown or where it failed."""
        self.cell, self.wp, self.prev, self.path, self.logp, self.turns = cell, wp, prev, path, logp, turns
        self.fresh, self.ro = fresh, ro


def _feeds(req: Request, states: list, t: int) -> dict:
    last = len(req.waypoints) - 1
    b = len(states)
    f = {
        "cell": np.array([[s.cell] for s in states], dtype=np.int64).reshape(b, 1, 3),
        "goal": np.array([[req.waypoints[s.wp]] for s in states], dtype=np.int64).reshape(b, 1, 3),
        "phase": np.array([[req.phases[s.wp]] for s in states], dtype=np.int64),
        "task": np.full((b, 1), req.task, dtype=np.int64),
        "final": np.array([[int(s.wp == last)] for s in states], dtype=np.int64),
        "prev_move": np.array([[s.prev] for s in states], dtype=np.int64),
        "t": np.full((b, 1), t, dtype=np.int64),
    }
    return f


def _at_final(req, s) -> bool:
    return s.wp == len(req.waypoints) - 1 and tuple(s.cell) == tuple(req.waypoints[-1])


def greedy(runner, req: Request, cfg: DecodeConfig = DecodeConfig(), spec: LatticeSpec = DEFAULT_SPEC):
    """Returns (path as list of [x,y,z], stopped_on_terminal)."""
    free_u8 = np.ascontiguousarray(req.free, dtype=np.uint8)
    s = _State(tuple(req.start), advance_goal(req.start, 0, req.waypoints), NUM_MOVES, [], 0.0)
    past_k, past_v = runner.empty_cache(1)
    n_prefix = runner.n_prefix
    for t in range(cfg.t_max):
        logits, past_k, past_v = runner.step(free_u8, n_prefix, _feeds(req, [s], t), past_k, past_v)
        n_prefix = 0
        z = logits[0, 0].astype(np.float64)
        if cfg.use_mask:
            z = np.where(legal_moves(req.free, s.cell, _at_final(req, s), spec), z, -np.inf)
        a = int(np.argmax(z))
        if a == TERMINAL:
            return s.path, True
        cell = tuple(int(v) for v in np.asarray(s.cell) + MOVES_NP[a])
        s.path.append(list(cell))
        if not spec.in_bounds(cell):   # only reachable without the mask
            return s.path, False
        s.cell, s.prev = cell, a
        s.wp = advance_goal(cell, s.wp, req.waypoints)
    return s.path, False


def _moves(start, path) -> list[int]:
    """Move indices (lattice.MOVES) along path from start."""
    cells = [tuple(start)] + [tuple(c) for c in path]
    return [move_index(a, b) for a, b in zip(cells, cells[1:])]


def _turning(prev: int) -> np.ndarray:
    """[NUM_MOVES + 1] 1.0 for the moves that change direction after move `prev`, else 0.0."""
    out = np.zeros(NUM_MOVES + 1)
    if prev < NUM_MOVES:
        out[:NUM_MOVES] = 1.0
        out[prev] = 0.0
    return out


def _child_ro(s, cell, wp):
    """The rollout a child of s at `cell` on sub-goal wp inherits: the rest of s's, when the child
    took its first move and is still on the leg (greedy from the child's history is that rest)."""
    if s.ro is not None and len(s.ro) > 1 and wp == s.wp and s.ro[0] == cell:
        return s.ro[1:]
    return None


def _rollout_cost(s, turn_cost: float) -> float:
    """Steps + turn_cost per change of direction along s.ro, from s's heading (none at a leg's start)."""
    cost, prev, cell = 0.0, NUM_MOVES if s.fresh else s.prev, s.cell
    for c in s.ro:
        m = move_index(cell, c)
        cost += 1.0 + turn_cost * (prev != NUM_MOVES and m != prev)
        prev, cell = m, c
    return cost


def _rollout_pass(runner, req, free_u8, states, rows, logits, past_k, past_v, t, cfg, spec, rank):
    """One batched pass of masked greedy rollouts of states[i], i in rows, to their sub-goals, the
    first move the rank-th best legal one (0 = the argmax). logits [B, 1, 7] and the present cache
    are this step's (row i = states[i]); every move after the first costs a policy call. Returns
    {i: the rollout's cells, or None where it met a dead end, ran past its limit (rollout_slack,
    t_max) or the state has no rank-th legal move}."""
    fut, head, cell, limit = {}, {}, {}, {}
    for i in rows:
        s = states[i]
        g = req.waypoints[s.wp]
        l1 = sum(abs(int(a) - int(b)) for a, b in zip(s.cell, g))
        fut[i], head[i], cell[i] = [], NUM_MOVES if s.fresh else s.prev, tuple(s.cell)
        limit[i] = min(int(cfg.rollout_slack[0]) * l1 + int(cfg.rollout_slack[1]), cfg.t_max - t - 1)
    act = list(rows)
    lo = logits[act, 0].astype(np.float64)
    kk, vv = past_k[:, act], past_v[:, act]
    tt = t + 1
    while act:
        keep, nxt = [], []
        for a, i in enumerate(act):
            legal = legal_moves(req.free, cell[i], False, spec)
            first = not fut[i]
            if not legal.any() or len(fut[i]) >= limit[i] or (first and rank >= int(legal.sum())):
                fut[i] = None
                continue
            sc = np.where(legal, lo[a] - cfg.rollout_tau * _turning(head[i]), -np.inf)
            m = int(np.argsort(-sc, kind="stable")[rank]) if first and rank > 0 else int(np.argmax(sc))
            cell[i] = tuple(int(x) for x in np.asarray(cell[i]) + MOVES_NP[m])
            head[i] = m
            fut[i].append(cell[i])
            if cell[i] != tuple(req.waypoints[states[i].wp]):
                keep.append(a)
                nxt.append(i)
        if not nxt:
            break
        kk, vv = kk[:, keep], vv[:, keep]
        feeds = _feeds(req, [_State(cell[i], states[i].wp, head[i], [], 0.0, fresh=False) for i in nxt], tt)
        lo_t, kk, vv = runner.step(free_u8, 0, feeds, kk, vv)
        lo = lo_t[:, 0].astype(np.float64)
        act, tt = nxt, tt + 1
    return fut


def _rollouts(runner, req, free_u8, states, rows, logits, past_k, past_v, t, cfg, spec, sink=None):
    """The rollouts of states[i], i in rows (DecodeConfig.rollout): rollout_width passes, the
    r-th starting with the r-th best legal move; each is a path the policy finds, so the cheapest
    (the first of equal costs) is the best bound and becomes states[i].ro (None if all failed)."""
    best = {i: None for i in rows}
    for rank in range(cfg.rollout_width):
        fut = _rollout_pass(runner, req, free_u8, states, rows, logits, past_k, past_v, t, cfg, spec, rank)
        for i in rows:
            if fut[i] is None:
                continue
            states[i].ro = fut[i]
            if sink is not None:
                sink.append(states[i].path + [list(c) for c in fut[i]])
            c = _rollout_cost(states[i], cfg.rollout_turn_cost)
            if best[i] is None or c < best[i][0]:
                best[i] = (c, fut[i])
    for i in rows:
        states[i].ro = best[i][1] if best[i] is not None else None


def _path_key(req, path) -> tuple:
    """The selection rule's key of a path from req.start: (length, turns within legs, moves)."""
    mv = _moves(req.start, path)
    wp = advance_goal(tuple(req.start), 0, req.waypoints)
    turns, prev, fresh = 0, NUM_MOVES, True
    for c, m in zip((tuple(c) for c in path), mv):
        turns += int(not fresh and m != prev)
        prev, nwp = m, advance_goal(c, wp, req.waypoints)
        fresh, wp = nwp != wp, nwp
    return len(path), turns, mv


def _restart(runner, req, free_u8, path):
    """(state at the end of path, past_k, past_v): the states before each of path's moves fed as
    the tokens 0..len-1 of one row in one call from an empty cache (the C++ feeds the same tokens
    in calls of up to max_tokens_per_step: the same values up to float rounding)."""
    cells = [tuple(req.start)] + [tuple(c) for c in path]
    s = _State(cells[0], advance_goal(cells[0], 0, req.waypoints), NUM_MOVES, [], 0.0)
    states = [s]
    turns = 0
    for c in cells[1:]:
        m = move_index(s.cell, c)
        turns += int(not s.fresh and s.prev < NUM_MOVES and m != s.prev)
        wp = advance_goal(c, s.wp, req.waypoints)
        s = _State(c, wp, m, s.path + [list(c)], 0.0, turns, wp != s.wp)
        states.append(s)
    rows = [_feeds(req, [st], j) for j, st in enumerate(states[:-1])]
    feeds = {k: np.concatenate([r[k] for r in rows], axis=1) for k in FEED_NAMES}
    past_k, past_v = runner.empty_cache(1)
    _, past_k, past_v = runner.step(free_u8, runner.n_prefix, feeds, past_k, past_v)
    return s, past_k, past_v


def _final_score(req, s, cfg) -> float:
    missing = len(req.waypoints) - s.wp - (1 if _at_final(req, s) else 0)
    lp = ((5.0 + len(s.path)) / 6.0) ** cfg.alpha
    return s.logp / lp - cfg.beta * missing - cfg.value_weight * len(s.path)


def beam_search(runner, req: Request, cfg: DecodeConfig = DecodeConfig(), spec: LatticeSpec = DEFAULT_SPEC,
                visit=None):
    """Returns (best path, finished_on_terminal).

    visit: called with the path (list of cells, start excluded) of every live hypothesis at every
    step, the states the beam ranks (pathformer.dagger's beam rollouts); None = not recorded.

    Candidates are ranked by key = logp - value_weight * max(remaining_i, 1), remaining_i being
    the model's remaining-steps estimate at the parent state i (for a model whose head estimates
    the steps to the current sub-goal, plus value_tails: the later legs' L1 lengths, which the
    step token's inputs cannot tell it; every live hypothesis has the same
    length t, so this is an A*-style f = g + h with the model's own h). A finished hypothesis
    scores logp / ((5 + L) / 6)^alpha - beta * (waypoints not reached) - value_weight * L.
    Pruning keeps keys within `prune` of the best live key. select (DecodeConfig) picks the
    returned finished hypothesis; merge, leg_stop and closed drop dominated hypotheses (DecodeConfig)."""
    lam = cfg.value_weight
    shortest = cfg.select == "shortest"
    tails = value_tails(req.waypoints, getattr(runner, "value_target", "total"))
    if lam > 0 and not runner.has_remaining:
        raise ValueError("this model's graph has no `remaining` output (exported before the "
                         "value-guided beam): decode it with value_weight = 0")
    free_u8 = np.ascontiguousarray(req.free, dtype=np.uint8)
    live = [_State(tuple(req.start), advance_goal(req.start, 0, req.waypoints), NUM_MOVES, [], 0.0)]
    keys = [0.0]
    finished: list[tuple[float, _State]] = []
    # closed: (cell, sub-goal) -> the first step a candidate reached it (all live hypotheses are on
    # one leg, the furthest reached, so entries of earlier legs are never read again)
    reached = {(live[0].cell, live[0].wp): 0}
    past_k, past_v = runner.empty_cache(1)
    n_prefix = runner.n_prefix
    comp: list = []   # leg_best: the current leg's rollout completions (paths)
    t = -1
    while t + 1 < cfg.t_max:
        t += 1
        if visit is not None:
            for s in live:
                visit(s.path)
        if lam > 0:
            logits, rem, past_k, past_v = runner.step_value(free_u8, n_prefix, _feeds(req, live, t), past_k, past_v)
            rem = rem[:, 0].astype(np.float64)
            if cfg.rollout:
                for s in live:   # at the final waypoint: nothing left on the leg
                    if s.ro is None and tuple(s.cell) == tuple(req.waypoints[s.wp]):
                        s.ro = []
                todo = [i for i, s in enumerate(live) if s.ro is None]
                if todo:
                    _rollouts(runner, req, free_u8, live, todo, logits, past_k, past_v, t, cfg, spec,
                              comp if cfg.leg_best else None)
                rem = [_rollout_cost(s, cfg.rollout_turn_cost) if s.ro is not None else rem[i]
                       for i, s in enumerate(live)]
            h = [lam * max(float(rem[i]) + tails[s.wp], 1.0) for i, s in enumerate(live)]
        else:
            logits, past_k, past_v = runner.step(free_u8, n_prefix, _feeds(req, live, t), past_k, past_v)
            h = [0.0] * len(live)
        n_prefix = 0
        z = logits[:, 0].astype(np.float64)
        cand = []  # (key, beam index, action, logp)
        for i, s in enumerate(live):
            legal = legal_moves(req.free, s.cell, _at_final(req, s), spec)
            zi = np.where(legal, z[i], -np.inf)
            m = zi.max()
            lse = m + np.log(np.exp(zi - m).sum())
            turn = _turning(NUM_MOVES if s.fresh else s.prev) * cfg.turn_penalty
            for a in np.nonzero(legal)[0]:
                lp = s.logp + zi[a] - lse - turn[a]
                cand.append((lp - h[i], i, int(a), lp))
        if not cand:
            break
        # deterministic order: key desc, then beam index, then action
        cand.sort(key=lambda c: (-c[0], c[1], c[2]))
        new_live, parents, keys = [], [], []
        top = -1   # leg_stop: the furthest sub-goal any candidate reaches
        if cfg.leg_stop:
            for key, i, a, lp in cand:
                if a != TERMINAL:
                    c = tuple(int(v) for v in np.asarray(live[i].cell) + MOVES_NP[a])
                    top = max(top, advance_goal(c, live[i].wp, req.waypoints))
        closed = []   # closed candidates, in key order: the step's fallback when nothing else is left
        for fallback in (False, True):
            if fallback and (new_live or finished or not closed):
                break
            for key, i, a, lp in (closed if fallback else cand):
                s = live[i]
                if a == TERMINAL:
                    fs = _State(s.cell, s.wp, s.prev, s.path, lp, s.turns, s.fresh)
                    finished.append((_final_score(req, fs, cfg), fs))
                    continue
                cell = tuple(int(v) for v in np.asarray(s.cell) + MOVES_NP[a])
                wp = advance_goal(cell, s.wp, req.waypoints)
                if wp < top:   # a leg's laggard: longer than a candidate that finished that leg
                    continue
                if cfg.closed and not fallback and reached.setdefault((cell, wp), t + 1) < t + 1:
                    closed.append((key, i, a, lp))   # reached earlier on this leg: a longer leg
                    continue
                turns = s.turns + int(not s.fresh and s.prev < NUM_MOVES and a != s.prev)
                if cfg.merge:
                    dup = next((k for k, o in enumerate(new_live) if o.cell == cell and o.prev == a and o.wp == wp), -1)
                    if dup >= 0:   # same state, lower key: keep the key, take the path if it dominates
                        o = new_live[dup]
                        path = s.path + [list(cell)]
                        if (turns, _moves(req.start, path)) < (o.turns, _moves(req.start, o.path)):
                            new_live[dup] = _State(cell, wp, a, path, o.logp, turns, wp != s.wp,
                                                   _child_ro(s, cell, wp))
                            parents[dup] = i
                        continue
                if len(new_live) < cfg.beam:
                    new_live.append(_State(cell, wp, a, s.path + [list(cell)], lp, turns, wp != s.wp,
                                           _child_ro(s, cell, wp)))
                    parents.append(i)
                    keys.append(key)
                if len(new_live) >= cfg.beam and len(finished) >= cfg.beam:
                    break
        if cfg.prune > 0 and new_live:   # new_live is in key order: [0] is the best
            keep = [k for k in range(len(new_live)) if keys[k] >= keys[0] - cfg.prune]
            new_live, parents = [new_live[k] for k in keep], [parents[k] for k in keep]
            keys = [keys[k] for k in keep]
        if cfg.leg_best and comp:
            cur = max(s.wp for s in live)
            done = [f[1].path for f in finished] + [s.path for s in new_live if s.wp > cur]
            if done:
                best_c = min(comp, key=lambda p: _path_key(req, p))
                if _path_key(req, best_c) < min(_path_key(req, p) for p in done):
                    if finished:   # the final leg: the completion is the answer
                        return best_c, True
                    s0, past_k, past_v = _restart(runner, req, free_u8, best_c)
                    live, keys, t = [s0], [0.0], len(best_c) - 1
                    reached = {(s0.cell, s0.wp): t + 1}
                    comp = []
                    continue
                comp = []
        if shortest and finished:   # every later finish would be longer
            live = new_live
            break
        if len(finished) >= cfg.beam or not new_live:
            live = new_live
            break
        # stop once no live hypothesis can beat the best finished one (log-probs only decrease,
        # and a live hypothesis of length t + 1 finishes with length >= t + 1)
        if finished and cfg.alpha == 0.0:
            best_f = max(f[0] for f in finished)
            if max(s.logp for s in new_live) - lam * (t + 1) <= best_f:
                live = new_live
                break
        idx = np.asarray(parents, dtype=np.int64)
        past_k, past_v = past_k[:, idx], past_v[:, idx]
        live = new_live
    if finished:   # max(): the first of equal maxima (candidate order) wins
        if shortest:
            best = min(finished, key=lambda f: (len(f[1].path), f[1].turns, _moves(req.start, f[1].path)))[1]
        else:
            best = max(finished, key=lambda f: f[0])[1]
        return best.path, True
    if live:
        best = max(live, key=lambda s: _final_score(req, s, cfg))
        return best.path, False
    return [], False


class TorchRunner:
    def __init__(self, model):
        import torch
        self.torch = torch
        self.model = model.eval()
        self.n_prefix = model.cfg.n_prefix
        self.has_remaining = True
        self.value_target = model.cfg.value_target

    def empty_cache(self, b):
        k, v = self.model.empty_cache(b)
        return k.numpy(), v.numpy()

    def step(self, free_u8, n_prefix, feeds, past_k, past_v):
        lo, _, k, v = self.step_value(free_u8, n_prefix, feeds, past_k, past_v)
        return lo, k, v

    def step_value(self, free_u8, n_prefix, feeds, past_k, past_v):
        """step() plus the remaining-steps estimate [B, N] (in steps)."""
        T = self.torch
        with T.no_grad():
            lo, rem, k, v = self.model.step(T.from_numpy(free_u8), T.tensor([n_prefix]),
                                            *[T.from_numpy(feeds[n]) for n in FEED_NAMES],
                                            T.from_numpy(np.ascontiguousarray(past_k)),
                                            T.from_numpy(np.ascontiguousarray(past_v)), with_remaining=True)
        return lo.numpy(), rem.numpy(), k.numpy(), v.numpy()


class OrtRunner:
    def __init__(self, session, meta: dict):
        self.sess = session
        cfg = meta["model_config"]
        self.n_prefix = int(meta["n_prefix"])
        self.shape = (cfg["n_layers"], cfg["n_heads"], cfg["d_model"] // cfg["n_heads"])
        self.has_remaining = "remaining" in {o.name for o in session.get_outputs()}
        self.value_target = cfg.get("value_target", "total")   # graphs before it: the task's end
        if self.value_target not in VALUE_TARGETS:
            raise ValueError(f"model_config metadata has an unknown value_target {self.value_target!r}")
        # A coarse-patch graph computes its coarse grid when given an empty coarse_in and returns
        # it as coarse_out; it is fed back while the map (free) is unchanged.
        self.has_coarse = "coarse_in" in {i.name for i in session.get_inputs()}
        self._coarse_free = self._coarse = None
        self.coarse_grids_computed = 0

    def empty_cache(self, b):
        l, h, dh = self.shape
        z = np.zeros((l, b, h, 0, dh), dtype=np.float32)
        return z, z.copy()

    def step(self, free_u8, n_prefix, feeds, past_k, past_v):
        return self._run(["logits", "present_k", "present_v"], free_u8, n_prefix, feeds, past_k, past_v)

    def step_value(self, free_u8, n_prefix, feeds, past_k, past_v):
        """step() plus the graph's `remaining` output [B, N] (in steps)."""
        if not self.has_remaining:
            raise ValueError("this model's graph has no `remaining` output")
        return self._run(["logits", "remaining", "present_k", "present_v"], free_u8, n_prefix, feeds,
                         past_k, past_v)

    def _run(self, names, free_u8, n_prefix, feeds, past_k, past_v) -> tuple:
        inputs = {"free": free_u8, "n_prefix": np.array([n_prefix], dtype=np.int64),
                  "past_k": np.ascontiguousarray(past_k), "past_v": np.ascontiguousarray(past_v)}
        inputs.update(feeds)
        if not self.has_coarse:
            return tuple(self.sess.run(names, inputs))
        if self._coarse_free is not None and np.array_equal(self._coarse_free, free_u8):
            inputs["coarse_in"] = self._coarse
            return tuple(self.sess.run(names, inputs))
        inputs["coarse_in"] = np.zeros((1, 0), dtype=np.float32)
        *out, self._coarse = self.sess.run(names + ["coarse_out"], inputs)
        self._coarse_free = np.array(free_u8, dtype=np.uint8, copy=True)
        self.coarse_grids_computed += 1
        return tuple(out)
