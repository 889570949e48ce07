"""`pathformer import-onnx MODEL --out RUN/checkpoint.pt`: a training checkpoint from a step graph.

The shipped model exists only as `models/pathformer.onnx` (the runs that made it are not in the
repository), so fine-tuning it on a lab's own data, or starting a smaller network from its layers
(`init_from`, `init_blocks`), starts here. The exporter writes every parameter as an initializer:
under its own name (`m.<name>`), as an Identity of an equal initializer (the exporter deduplicates
equal tensors), as the transposed right operand of a bias-free MatMul (`/<module path>/MatMul`),
or, for the embedding tables, as the one concatenated table the step graph gathers from (in
`model.EMB_TABLES` order). The result is checked: torch with the recovered weights must give
the graph's logits and remaining estimate to 1e-4 (the export bound), or the import fails.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from .export import FORMAT, parity_error
from .model import EMB_TABLES, ModelConfig, PathFormer

PARITY_TOL = 1e-4   # the same bound `pathformer export` holds the graph to


def _matmul_node_name(param: str) -> str:
    """'len_head.0.weight' -> '/len_head/len_head.0/MatMul' (torch.onnx's scope naming)."""
    parts = param.split(".")[:-1]
    # a numbered child of a Sequential is scoped with its parent's name ('len_head.0')
    scopes = [".".join(parts[: i + 1]) if part.isdigit() else part for i, part in enumerate(parts)]
    return "/" + "/".join(scopes) + "/MatMul"


def weights_from_onnx(path) -> tuple[ModelConfig, dict, dict]:
    """-> (model config, state_dict of numpy arrays, metadata) recovered from a step graph."""
    import onnx
    from onnx import numpy_helper
    p = Path(path)
    if not p.exists():
        raise ValueError(f"model file {p} does not exist")
    try:
        proto = onnx.load(str(p))
    except Exception as e:  # onnx raises protobuf's own errors
        raise ValueError(f"cannot load model {p}: {str(e).splitlines()[0][:200]}") from e
    meta = {e.key: e.value for e in proto.metadata_props}
    if meta.get("format") != FORMAT or "model_config" not in meta:
        raise ValueError(f"{p} is not a PathFormer step graph (format {meta.get('format')!r})")
    cfg = ModelConfig.from_dict(json.loads(meta["model_config"]))
    init = {i.name: numpy_helper.to_array(i) for i in proto.graph.initializer}
    alias = {n.output[0]: n.input[0] for n in proto.graph.node if n.op_type == "Identity" and n.input[0] in init}
    matmul = {n.name: n.input[1] for n in proto.graph.node if n.op_type == "MatMul" and n.input[1] in init}
    model = PathFormer(cfg)
    want = model.state_dict()
    sizes = [want[f"{t}.weight"].shape[0] for t in EMB_TABLES]
    tables = [a for a in init.values() if a.shape == (sum(sizes), cfg.d_model)]
    out = {}
    for name in want:
        key = "m." + name
        if key in init:
            out[name] = init[key]
        elif key in alias:
            out[name] = init[alias[key]]
        elif (node := _matmul_node_name(name)) in matmul:
            out[name] = init[matmul[node]].T
    if any(f"{t}.weight" not in out for t in EMB_TABLES):
        if len(tables) != 1:
            raise ValueError(f"{p}: cannot find the concatenated embedding table ({len(tables)} candidates)")
        for t, part in zip(EMB_TABLES, np.split(tables[0], np.cumsum(sizes)[:-1])):
            out.setdefault(f"{t}.weight", part)
    missing = [n for n in want if n not in out]
    if missing:
        raise ValueError(f"{p}: no weights found for {', '.join(missing[:5])}")
    bad = [n for n in want if tuple(out[n].shape) != tuple(want[n].shape)]
    if bad:
        raise ValueError(f"{p}: wrong shapes for {', '.join(bad[:5])}")
    return cfg, out, meta


def import_onnx(path, out) -> dict:
    """Write a checkpoint (`pathformer train` format) with the graph's weights; check parity."""
    cfg, weights, meta = weights_from_onnx(path)
    model = PathFormer(cfg)
    model.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in weights.items()})
    model.eval()
    err = parity_error(model, path)
    if not err <= PARITY_TOL:
        raise ValueError(f"{path}: recovered weights differ from the graph by {err:.2e} (> {PARITY_TOL})")
    train_meta = json.loads(meta.get("train_meta", "{}"))
    ck_meta = {"model": cfg.to_dict(), "lattice": json.loads(meta["lattice"]),
               "corpus_seed": meta.get("corpus_seed", ""), "imported_from": str(path), **train_meta}
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"model": model.state_dict(), "model_config": cfg.to_dict(), "meta": ck_meta}, out)
    return {"out": str(out), "model": str(path), "max_abs_diff": err,
            "n_params": int(sum(v.size for v in weights.values()))}
