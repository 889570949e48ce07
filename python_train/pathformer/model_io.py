"""Loading a model for decoding: an exported ONNX file (preferred) or a training checkpoint.

Every failure is a ValueError with a readable message: missing file, corrupt file, a graph that
is not a PathFormer step graph, a model built for another lattice.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from .lattice import DEFAULT_SPEC, LatticeSpec

REQUIRED_META = ("format", "lattice", "model_config", "n_prefix", "t_max")


def read_metadata(sess) -> dict:
    raw = sess.get_modelmeta().custom_metadata_map
    missing = [k for k in REQUIRED_META if k not in raw]
    if missing:
        raise ValueError(f"model metadata lacks {', '.join(missing)}: not a PathFormer step graph")
    meta = dict(raw)
    for k in ("lattice", "model_config", "decode", "moves", "phases", "tasks", "workspace"):
        if k in meta:
            meta[k] = json.loads(meta[k])
    meta["n_prefix"] = int(meta["n_prefix"])
    meta["t_max"] = int(meta["t_max"])
    return meta


def load_runner(path, threads: int = 1):
    """-> (runner, meta) for an .onnx or .pt file."""
    p = Path(path)
    if not p.exists():
        raise ValueError(f"model file {p} does not exist")
    if p.suffix == ".pt":
        from .decode import TorchRunner
        m = load_checkpoint(p)
        meta = {"lattice": m.meta.get("lattice", DEFAULT_SPEC.to_dict()), "model_config": m.cfg.to_dict(),
                "n_prefix": m.cfg.n_prefix, "t_max": m.cfg.t_max, "format": "checkpoint"}
        return TorchRunner(m), meta
    import onnxruntime as ort
    from .decode import OrtRunner
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.log_severity_level = 3
    try:
        sess = ort.InferenceSession(str(p), so, providers=["CPUExecutionProvider"])
    except Exception as e:  # onnxruntime raises its own exception types
        raise ValueError(f"cannot load model {p}: {str(e).splitlines()[0][:200]}") from e
    meta = read_metadata(sess)
    return OrtRunner(sess, meta), meta


def load_checkpoint(path, device="cpu"):
    """A training checkpoint (RUN/best.pt, RUN/checkpoint.pt, `pathformer import-onnx`) as a
    PathFormer in eval mode, its training metadata as .meta."""
    import torch

    from .model import ModelConfig, PathFormer
    try:
        c = torch.load(path, map_location=device, weights_only=False)
    except Exception as e:
        raise ValueError(f"cannot load checkpoint {path}: {e}") from e
    if not isinstance(c, dict) or "model" not in c or "model_config" not in c:
        raise ValueError(f"{path} is not a PathFormer checkpoint")
    m = PathFormer(ModelConfig.from_dict(c["model_config"]))
    m.load_state_dict(c["model"])
    m.eval()
    m.meta = c.get("meta", {})
    return m


def check_lattice(meta: dict, other: dict, what: str) -> None:
    a, b = LatticeSpec.from_dict(meta["lattice"]), LatticeSpec.from_dict(other)
    if a != b:
        raise ValueError(f"{what} uses lattice {b}, but the model was trained on {a}")


def default_value_weight(meta: dict, runner) -> float:
    """The value-guided beam's weight this model was exported with (metadata "decode"), 0 for a
    graph without the `remaining` output or exported before the option existed."""
    if not getattr(runner, "has_remaining", False):
        return 0.0
    return float(meta.get("decode", {}).get("value_weight", 0.0))



def default_turn_penalty(meta: dict) -> float:
    """The per-turn penalty this model was exported with (metadata "decode"), 0 for a graph
    exported before the option existed."""
    return float(meta.get("decode", {}).get("turn_penalty", 0.0))


def default_merge(meta: dict) -> bool:
    """Whether this model's exported beam merges hypotheses that reach the same state (metadata
    "decode"), False for a graph exported before the option existed."""
    return bool(meta.get("decode", {}).get("merge", False))


def default_leg_stop(meta: dict) -> bool:
    """Whether this model's exported beam stops each leg at its first finish (metadata "decode"),
    False for a graph exported before the option existed."""
    return bool(meta.get("decode", {}).get("leg_stop", False))


def default_closed(meta: dict) -> bool:
    """Whether this model's exported beam keeps a closed set per leg (metadata "decode"), False
    for a graph exported before the option existed."""
    return bool(meta.get("decode", {}).get("closed", False))


def default_rollout(meta: dict) -> tuple[bool, float, float]:
    """(rollout, rollout_tau, rollout_turn_cost) of this model's exported value-guided beam
    (metadata "decode"): the head's value, (False, 0, 0), for a graph exported before the option."""
    d = meta.get("decode", {})
    return bool(d.get("rollout", False)), float(d.get("rollout_tau", 0.0)), float(d.get("rollout_turn_cost", 0.0))


def default_rollout_width(meta: dict) -> int:
    """Rollouts per state (DecodeConfig.rollout_width) this model was exported with, 1 before the option."""
    return int(meta.get("decode", {}).get("rollout_width", 1))


def default_rollout_slack(meta: dict) -> tuple[int, int]:
    """The rollout's give-up rule (DecodeConfig.rollout_slack) this model was exported with,
    decode.ROLLOUT_SLACK for a graph exported before the option."""
    from .decode import ROLLOUT_SLACK
    sl = meta.get("decode", {}).get("rollout_slack", ROLLOUT_SLACK)
    return int(sl[0]), int(sl[1])


def default_select(meta: dict) -> str:
    """How the beam picks among finished hypotheses in this model's exported decoder defaults
    (metadata "decode"), "score" for a graph exported before the option existed."""
    return str(meta.get("decode", {}).get("select", "score"))


def exported_beam(meta: dict, runner, *, value_weight: float | None = None, turn_penalty: float | None = None,
                  select: str | None = None, merge: bool | None = None, leg_stop: bool | None = None,
                  closed: bool | None = None,
                  rollout: bool | None = None, rollout_tau: float | None = None,
                  rollout_width: int | None = None, leg_best: bool | None = None) -> dict:
    """The beam's rules as DecodeConfig keyword arguments: each None is this model's exported
    default, kept consistent with the rules it depends on (merge and leg_stop need select
    "shortest", closed needs leg_stop, rollout a value weight > 0, so the
    exported rollout is off when the weight is set to 0, leg_best the rollout and leg_stop); an explicit rule that breaks that
    chain, or a value weight for a graph without the `remaining` output, is a ValueError. The one
    place that resolves the exported decoder (eval, dagger and the golden files use it)."""
    from .decode import BEAM_SELECT
    if value_weight is None:
        value_weight = default_value_weight(meta, runner)
    elif value_weight > 0 and not getattr(runner, "has_remaining", False):
        raise ValueError("no `remaining` output in the graph: --value-weight must be 0")
    if turn_penalty is None:
        turn_penalty = default_turn_penalty(meta)
    if select is None:
        select = default_select(meta)
    if select not in BEAM_SELECT:
        raise ValueError(f"--select must be one of {BEAM_SELECT}, got {select!r}")
    if merge is None:
        merge = default_merge(meta) and select == "shortest"
    elif merge and select != "shortest":
        raise ValueError("--merge needs --select shortest")
    if leg_stop is None:
        leg_stop = default_leg_stop(meta) and select == "shortest"
    elif leg_stop and select != "shortest":
        raise ValueError("--leg-stop needs --select shortest")
    if closed is None:
        closed = default_closed(meta) and leg_stop
    elif closed and not leg_stop:
        raise ValueError("--closed needs --leg-stop")
    ro_default, tau_default, turn_cost = default_rollout(meta)
    if rollout is None:
        rollout = ro_default and value_weight > 0
    elif rollout and not value_weight > 0:
        raise ValueError("--rollout needs a value weight > 0")
    if rollout_tau is None:
        rollout_tau = tau_default
    elif not (rollout_tau >= 0.0 and math.isfinite(rollout_tau)):
        raise ValueError(f"--rollout-tau must be a finite number >= 0, got {rollout_tau}")
    if rollout_width is None:
        rollout_width = default_rollout_width(meta)
    elif not 1 <= rollout_width <= 6:
        raise ValueError(f"--rollout-width must be in [1, 6], got {rollout_width}")
    if leg_best is None:
        leg_best = bool(meta.get("decode", {}).get("leg_best", False)) and rollout and leg_stop
    elif leg_best and not (rollout and leg_stop):
        raise ValueError("--leg-best needs --rollout and --leg-stop")
    if rollout and "rollout_turn_cost" not in meta.get("decode", {}):   # an older graph: the head's unit
        turn_cost = float(meta.get("model_config", {}).get("value_turn_cost", 0.0))
    return dict(t_max=int(meta.get("t_max", 256)), value_weight=float(value_weight),
                turn_penalty=float(turn_penalty), select=select, merge=bool(merge),
                leg_stop=bool(leg_stop), closed=bool(closed),
                rollout=bool(rollout), rollout_tau=float(rollout_tau), rollout_turn_cost=float(turn_cost),
                rollout_width=int(rollout_width), rollout_slack=default_rollout_slack(meta),
                leg_best=bool(leg_best))
