"""`pathformer export RUN --out models/pathformer.onnx`: the step graph with a KV cache.

Graph inputs: free uint8 [45,45,35]; n_prefix int64 [1] (scene prefix tokens to emit: n at the
first call, 0 afterwards); cell/goal int64 [B,N,3]; phase/task/final/prev_move/t int64 [B,N];
past_k/past_v float32 [L,B,H,P,dh]; and for a model with a coarse patch coarse_in float32 [1,C]
(C = 0 at the first call of a map: the graph computes the coarse grid; afterwards the coarse_out
it returned, so the grid is computed once per map, not per call).  Outputs: logits [B,N,7] (raw; the decoder masks them),
remaining float32 [B,N] (the auxiliary head's remaining-steps estimate, in steps: the value-guided
beam ranks by it), present_k/present_v [L,B,H,P+n+N,dh] (and coarse_out [1,C_grid]). One decoding step therefore costs O(P), not O(P^2).
metadata_props carry everything the runtime needs (no side file): lattice spec, move/phase/task
vocabularies, T_max, model config, n_prefix, decoder defaults, workspace rule, URDF hash, corpus
seed and the D1 metrics.
"""
from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np
import torch

from . import __version__
from .decode import (EXPORT_CLOSED, EXPORT_LEG_STOP, EXPORT_MERGE, EXPORT_ROLLOUT,
                     EXPORT_ROLLOUT_TAU, EXPORT_ROLLOUT_WIDTH, EXPORT_SELECT, EXPORT_TURN_PENALTY,
                     EXPORT_LEG_BEST,
                     EXPORT_VALUE_WEIGHTS, FEED_NAMES, DecodeConfig)
from .lattice import DEFAULT_SPEC, MOVES
from .robot import load_chain
from .tasks import PHASES, TASKS, TaskConfig
from .workspace import DEFAULT_WORKSPACE

INPUT_NAMES = ("free", "n_prefix") + FEED_NAMES + ("past_k", "past_v")
OUTPUT_NAMES = ("logits", "remaining", "present_k", "present_v")
COARSE_INPUT, COARSE_OUTPUT = "coarse_in", "coarse_out"   # graphs of models with a coarse patch
FORMAT = "pathformer-step-v1"


class _Step(torch.nn.Module):
    def __init__(self, m):
        super().__init__()
        self.m = m

    def forward(self, free, n_prefix, cell, goal, phase, task, final, prev_move, t, past_k, past_v):
        return self.m.step(free, n_prefix, cell, goal, phase, task, final, prev_move, t, past_k, past_v,
                           with_remaining=True)


class _StepGivenCoarse(_Step):
    def forward(self, free, n_prefix, cell, goal, phase, task, final, prev_move, t, past_k, past_v, cgrid):
        return self.m.step(free, n_prefix, cell, goal, phase, task, final, prev_move, t, past_k, past_v,
                           with_remaining=True, cgrid=cgrid)


class _CoarseGrid(torch.nn.Module):
    def __init__(self, m):
        super().__init__()
        self.m = m

    def forward(self, free):
        return self.m.coarse_grid(free)


def _with_cached_coarse_grid(step_proto, grid_proto, n_grid: int):
    """The step graph (its coarse grid a graph input "coarse_grid") with that input replaced by
    If(Size(coarse_in) == 0, the grid graph on `free`, coarse_in), the grid also returned as
    coarse_out [1, n_grid]: the caller feeds an empty coarse_in at a map's first call and the
    returned grid afterwards. Names of the grid graph are prefixed so they cannot clash."""
    import onnx
    from onnx import TensorProto, helper
    g = step_proto.graph
    pre = "coarse_grid_graph/"
    ren = lambda n: n if n in ("", "free") else pre + n  # noqa: E731
    sub = grid_proto.graph
    nodes = []
    for nd in sub.node:
        c = onnx.NodeProto()
        c.CopyFrom(nd)
        c.name = pre + nd.name
        c.input[:] = [ren(i) for i in nd.input]
        c.output[:] = [ren(o) for o in nd.output]
        nodes.append(c)
    inits = []
    for t in sub.initializer:
        c = onnx.TensorProto()
        c.CopyFrom(t)
        c.name = ren(t.name)
        inits.append(c)
    grid_out = helper.make_tensor_value_info(ren(sub.output[0].name), TensorProto.FLOAT, [1, n_grid])
    then_g = helper.make_graph(nodes, "compute_coarse_grid", [], [grid_out], initializer=inits)
    else_g = helper.make_graph([helper.make_node("Identity", [COARSE_INPUT], [pre + "given"])], "given_coarse_grid",
                               [], [helper.make_tensor_value_info(pre + "given", TensorProto.FLOAT, [1, None])])
    head = [helper.make_node("Size", [COARSE_INPUT], [pre + "size"]),
            helper.make_node("Equal", [pre + "size", pre + "zero"], [pre + "first_call"]),
            helper.make_node("If", [pre + "first_call"], ["coarse_grid"], then_branch=then_g, else_branch=else_g)]
    g.initializer.append(helper.make_tensor(pre + "zero", TensorProto.INT64, [], [0]))
    nodes_main = head + list(g.node) + [helper.make_node("Identity", ["coarse_grid"], [COARSE_OUTPUT])]
    del g.node[:]
    g.node.extend(nodes_main)
    keep = [i for i in g.input if i.name != "coarse_grid"]
    del g.input[:]
    g.input.extend(keep + [helper.make_tensor_value_info(COARSE_INPUT, TensorProto.FLOAT, [1, "C"])])
    g.output.append(helper.make_tensor_value_info(COARSE_OUTPUT, TensorProto.FLOAT, [1, n_grid]))
    return step_proto


def _example_inputs(model):
    cfg = model.cfg
    z = lambda: torch.zeros(1, 1, dtype=torch.long)  # noqa: E731
    k, v = model.empty_cache(1)
    return (torch.ones(cfg.lattice, dtype=torch.uint8), torch.tensor([cfg.n_prefix]),
            torch.tensor([[[5, 0, 5]]]), torch.tensor([[[8, 2, 1]]]), z(), z(), z(),
            torch.full((1, 1), 6), z(), k, v)


def export_model(model, out_path, extra_meta: dict | None = None) -> dict:
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    model.eval()
    dyn = {n: {0: "B", 1: "N"} for n in FEED_NAMES}
    for n in ("past_k", "past_v"):
        dyn[n] = {1: "B", 3: "P"}
    dyn["logits"] = {0: "B", 1: "N"}
    dyn["remaining"] = {0: "B", 1: "N"}
    for n in ("present_k", "present_v"):
        dyn[n] = {1: "B", 3: "P_out"}
    tmp = out_path.with_suffix(".tmp.onnx")
    coarse = bool(model.cfg.coarse_patch)
    example = _example_inputs(model)
    if coarse:
        example = example + (model.coarse_grid(example[0]),)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(_StepGivenCoarse(model) if coarse else _Step(model), example, str(tmp),
                          input_names=list(INPUT_NAMES) + (["coarse_grid"] if coarse else []),
                          output_names=list(OUTPUT_NAMES), dynamic_axes=dyn, opset_version=17, dynamo=False)
        if coarse:
            tmp_grid = out_path.with_suffix(".grid.tmp.onnx")
            torch.onnx.export(_CoarseGrid(model), (example[0],), str(tmp_grid), input_names=["free"],
                              output_names=["coarse_grid"], opset_version=17, dynamo=False)
    import onnx
    proto = onnx.load(str(tmp))
    if coarse:
        proto = _with_cached_coarse_grid(proto, onnx.load(str(tmp_grid)), int(example[-1].shape[1]))
        tmp_grid.unlink(missing_ok=True)
    # The step-graph contract has fixed inputs; the exporter drops n_prefix when the model has no
    # scene prefix (scene_tokens=false), so put it back as a declared, unused input.
    names = [i.name for i in proto.graph.input]
    if "n_prefix" not in names:
        proto.graph.input.insert(1, onnx.helper.make_tensor_value_info("n_prefix", onnx.TensorProto.INT64, [1]))
    meta = {
        "format": FORMAT,
        "pathformer_version": __version__,
        "lattice": json.dumps(DEFAULT_SPEC.to_dict(), sort_keys=True),
        "moves": json.dumps([list(m) for m in MOVES]),
        "phases": json.dumps(list(PHASES)),
        "tasks": json.dumps(list(TASKS)),
        "t_max": str(model.cfg.t_max),
        "n_prefix": str(model.cfg.n_prefix),
        "model_config": json.dumps(model.cfg.to_dict(), sort_keys=True),
        "decode": json.dumps(dataclasses.asdict(DecodeConfig(value_weight=EXPORT_VALUE_WEIGHTS[model.cfg.value_target],
                                                             turn_penalty=EXPORT_TURN_PENALTY,
                                                             select=EXPORT_SELECT, merge=EXPORT_MERGE,
                                                             leg_stop=EXPORT_LEG_STOP,
                                                             closed=EXPORT_CLOSED,
                                                             rollout=EXPORT_ROLLOUT,
                                                             rollout_tau=EXPORT_ROLLOUT_TAU,
                                                             rollout_width=EXPORT_ROLLOUT_WIDTH,
                                                             leg_best=EXPORT_LEG_BEST and EXPORT_ROLLOUT,
                                                             rollout_turn_cost=model.cfg.value_turn_cost)),
                             sort_keys=True),
        "workspace": json.dumps(DEFAULT_WORKSPACE.to_dict(), sort_keys=True),
        "task_config": json.dumps({k: v for k, v in dataclasses.asdict(TaskConfig()).items()
                                   if k.endswith("_cells")}, sort_keys=True),
        "urdf_sha256": load_chain().urdf_sha256,
        "inputs": ",".join(INPUT_NAMES + ((COARSE_INPUT,) if coarse else ())),
        "outputs": ",".join(OUTPUT_NAMES + ((COARSE_OUTPUT,) if coarse else ())),
    }
    for k, v in (extra_meta or {}).items():
        meta[k] = v if isinstance(v, str) else json.dumps(v, sort_keys=True)
    del proto.metadata_props[:]
    for k in sorted(meta):
        e = proto.metadata_props.add()
        e.key, e.value = k, meta[k]
    onnx.checker.check_model(proto)
    onnx.save(proto, str(out_path))
    tmp.unlink(missing_ok=True)
    return meta


def export(run, out, metrics=()) -> dict:
    from .model_io import load_checkpoint
    run = Path(run)
    ckpt = run / "best.pt" if (run / "best.pt").exists() else run / "checkpoint.pt"
    if run.suffix == ".pt":
        ckpt = run
    if not ckpt.exists():
        raise ValueError(f"{run}: no best.pt or checkpoint.pt to export")
    model = load_checkpoint(ckpt)
    extra = {"corpus_seed": str(model.meta.get("corpus_seed", "")),
             "train_meta": {k: model.meta.get(k) for k in ("train", "loss", "n_params", "n_train_packs", "corpus")}}
    for mpath in metrics:
        m = json.loads(Path(mpath).read_text())
        extra[f"metrics_{m.get('decoder', 'unknown')}"] = m
    meta = export_model(model, out, extra)
    # parity on random steps: torch vs onnxruntime
    err = parity_error(model, out)
    if err > 1e-4:
        raise RuntimeError(f"exported graph differs from torch by {err:.2e} (> 1e-4)")
    return {"out": str(out), "checkpoint": str(ckpt), "max_abs_logit_diff": err, "bytes": Path(out).stat().st_size}


def parity_error(model, onnx_path, n_steps: int = 6, seed: int = 0) -> float:
    """Max |logit| and |remaining| difference between torch and onnxruntime over an incremental
    rollout (B=2)."""
    import onnxruntime as ort
    from .decode import OrtRunner, TorchRunner
    from .model_io import read_metadata
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    ortr = OrtRunner(sess, read_metadata(sess))
    tr = TorchRunner(model)
    rng = np.random.default_rng(seed)
    free = (rng.random(model.cfg.lattice) > 0.2).astype(np.uint8)
    pk_t, pv_t = tr.empty_cache(1)
    pk_o, pv_o = ortr.empty_cache(1)
    worst = 0.0
    b = 1
    for t in range(n_steps):
        feeds = {"cell": rng.integers(-10, 10, (b, 1, 3)), "goal": rng.integers(-10, 10, (b, 1, 3)),
                 "phase": rng.integers(0, 7, (b, 1)), "task": rng.integers(0, 4, (b, 1)),
                 "final": rng.integers(0, 2, (b, 1)), "prev_move": rng.integers(0, 7, (b, 1)),
                 "t": np.full((b, 1), t)}
        feeds = {k: v.astype(np.int64) for k, v in feeds.items()}
        n_pre = model.cfg.n_prefix if t == 0 else 0
        lt, rt, pk_t, pv_t = tr.step_value(free, n_pre, feeds, pk_t, pv_t)
        lo, ro, pk_o, pv_o = ortr.step_value(free, n_pre, feeds, pk_o, pv_o)
        worst = max(worst, float(np.abs(lt - lo).max()), float(np.abs(rt - ro).max()))
        if t == 1:  # grow to a batch of 2 like a beam does
            pk_t, pv_t = pk_t[:, [0, 0]], pv_t[:, [0, 0]]
            pk_o, pv_o = pk_o[:, [0, 0]], pv_o[:, [0, 0]]
            b = 2
    return worst
