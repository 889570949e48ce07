"""`pathformer bench --model FILE`: latency of the exported step graph on this machine's CPU.

One JSON object: per-step onnxruntime latency (p50/p99, ms) of one incremental step with the KV
cache at step t = 10 and t = 100 (the cache then holds n_prefix + t tokens) for batch 1 and 5
(greedy and beam-5 decoding) and of a 13-token call at t = 100 (the C++ speculative greedy
step, key B1_t100_N13), the wall time of a 60-step greedy decode (p50, ms, prefix step
included, through the Python decoder), and the graph's node count (as stored and after
onnxruntime's ORT_ENABLE_ALL optimisation, which the C++ runtime also uses).
The session is built like `pathformer eval` / the C++ OnnxPolicy: CPU, intra-op threads as given,
one inter-op thread, sequential. Timings are noisy on a shared machine: compare two models only
within one run of interleaved calls or by repeating runs.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

# (batch, t, tokens per call): one token at t = 10 / 100 for greedy (B 1) and beam 5; and the C++
# runtime's speculative greedy call (1 + a 12-move draft verified in one call; the runtime's default
# draft is 16 moves)
CONFIGS = ((1, 10, 1), (1, 100, 1), (5, 10, 1), (5, 100, 1), (1, 100, 13))
GREEDY_STEPS = 60


def node_counts(path) -> dict:
    """{'nodes': stored graph, 'nodes_optimized': after ORT_ENABLE_ALL (CPU)}."""
    import tempfile

    import onnx
    import onnxruntime as ort
    stored = len(onnx.load(str(path)).graph.node)
    with tempfile.TemporaryDirectory() as d:
        so = ort.SessionOptions()
        so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        so.optimized_model_filepath = str(Path(d) / "opt.onnx")
        so.log_severity_level = 3
        ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
        optimized = len(onnx.load(so.optimized_model_filepath).graph.node)
    return {"nodes": stored, "nodes_optimized": optimized}


def _percentiles(times_s) -> dict:
    ms = np.asarray(times_s) * 1e3
    return {"p50": round(float(np.percentile(ms, 50)), 4), "p99": round(float(np.percentile(ms, 99)), 4)}


def _step_feeds(rng, lattice_min, b: int, t: int, n: int) -> dict:
    cell = (np.asarray(lattice_min) + rng.integers(5, 30, (b, n, 3))).astype(np.int64)
    goal = (np.asarray(lattice_min) + rng.integers(5, 30, (b, n, 3))).astype(np.int64)
    z = np.zeros((b, n), dtype=np.int64)
    return {"cell": cell, "goal": goal, "phase": z, "task": z, "final": z,
            "prev_move": np.full((b, n), 2, dtype=np.int64),
            "t": np.broadcast_to(np.arange(t, t + n, dtype=np.int64), (b, n)).copy()}


def bench(model, threads: int = 1, repeats: int = 200, greedy_runs: int = 10, seed: int = 0) -> dict:
    from .decode import DecodeConfig, Request, greedy
    from .lattice import LatticeSpec
    from .model_io import load_runner
    if threads < 1 or repeats < 1 or greedy_runs < 1:
        raise ValueError("threads, repeats and greedy runs must be >= 1")
    runner, meta = load_runner(model, threads=threads)
    spec = LatticeSpec.from_dict(meta["lattice"])
    rng = np.random.default_rng(seed)
    free = (rng.random(spec.shape) > 0.2).astype(np.uint8)
    n_prefix = int(meta["n_prefix"])
    warmup = max(5, repeats // 10)
    step = {}
    for b, t, n in CONFIGS:
        k, v = runner.empty_cache(b)
        shape = list(k.shape)
        shape[3] = n_prefix + t
        past_k = rng.standard_normal(shape).astype(np.float32)
        past_v = rng.standard_normal(shape).astype(np.float32)
        feeds = _step_feeds(rng, (spec.x_min, spec.y_min, spec.z_min), b, t, n)
        times = []
        for i in range(warmup + repeats):
            t0 = time.perf_counter()
            runner.step(free, 0, feeds, past_k, past_v)
            if i >= warmup:
                times.append(time.perf_counter() - t0)
        step[f"B{b}_t{t}" + (f"_N{n}" if n > 1 else "")] = _percentiles(times)
    # greedy decode of exactly GREEDY_STEPS steps: all-free scene, the goal farther away than that
    lo = (spec.x_min, spec.y_min, spec.z_min)
    hi = tuple(m + s - 1 for m, s in zip(lo, spec.shape))
    req = Request(np.ones(spec.shape, dtype=bool), lo, [hi], [0], 0)
    cfg = DecodeConfig(t_max=GREEDY_STEPS)
    greedy(runner, req, cfg)
    times, n_steps = [], 0
    for _ in range(greedy_runs):
        t0 = time.perf_counter()
        path, _ = greedy(runner, req, cfg)
        times.append(time.perf_counter() - t0)
        n_steps = len(path)
    out = {"model": str(model), "threads": threads, "repeats": repeats, "step_ms": step,
           "greedy60_ms_p50": round(float(np.median(times)) * 1e3, 3), "greedy_steps": n_steps,
           "greedy_runs": greedy_runs}
    if Path(model).suffix == ".onnx":
        out.update(node_counts(model))
    else:
        out.update({"nodes": None, "nodes_optimized": None})
    return out
