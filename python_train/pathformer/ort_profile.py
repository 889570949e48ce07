"""Op-by-op cost of the exported step graph, from ONNX Runtime's own profiler.

`pathformer bench --model FILE --profile` adds a "profile" object to the bench JSON. For each call
shape the runtime makes (one token, a speculative greedy block, a wide-beam call, the first call
of a map that computes the coarse grid) it runs `calls` profiled calls on one intra-op thread and
reports, per call (p50 over calls, microseconds):

* `run_us`: the session's `model_run` event (everything ORT does for the call);
* `kernel_us`: the sum of the node kernels' own time (`kernel_us_mean`: its mean);
* `outside_kernels_us`: run minus kernels (input checks, allocation, the executor's walk);
* `by_op`: per op type, kernels per call and their mean time per call, largest first;
* `unprofiled_us`: the same calls timed without the profiler (p50), and per kernel.

Times are wall-clock as the profiler records them (it adds a little per kernel): profile on a quiet
host; the kernel counts do not depend on the load.

The C++ runtime loads the same library (third_party/onnxruntime is the PyPI wheel's), so these are
the costs `OnnxPolicy::StepTokens` pays, less its own buffer handling.
"""
from __future__ import annotations

import json
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

# name -> (rows, cache tokens before the call, tokens per row, first call of a map)
SHAPES = {
    "one_token_t10": (1, 10, 1, False),
    "greedy_block_17_t30": (1, 30, 17, False),
    "wide_beam_12x4_t30": (12, 30, 4, False),
    "first_call_coarse_grid": (1, 0, 1, True),
}


def _feeds(rng, lattice_min, b: int, t: int, n: int) -> dict:
    lo = np.asarray(lattice_min)
    z = np.zeros((b, n), dtype=np.int64)
    return {"cell": (lo + rng.integers(5, 30, (b, n, 3))).astype(np.int64),
            "goal": (lo + rng.integers(5, 30, (b, n, 3))).astype(np.int64),
            "phase": z, "task": z, "final": z, "prev_move": np.full((b, n), 2, dtype=np.int64),
            "t": np.broadcast_to(np.arange(t, t + n, dtype=np.int64), (b, n)).copy()}


def _summarise(events: list, calls: int) -> dict:
    """Per-call figures from one profile's events (one shape, `calls` timed calls)."""
    runs = [e["dur"] for e in events if e.get("cat") == "Session" and e.get("name") == "model_run"]
    nodes = [e for e in events if e.get("cat") == "Node" and e.get("name", "").endswith("_kernel_time")]
    if len(runs) < calls:
        raise RuntimeError(f"profile holds {len(runs)} model_run events, expected {calls}")
    runs = runs[-calls:]  # warm-up calls come first
    # Kernel events belong to the call whose model_run interval holds them.
    spans = [(e["ts"], e["ts"] + e["dur"]) for e in events
             if e.get("cat") == "Session" and e.get("name") == "model_run"][-calls:]
    per_call = [0.0] * calls
    by_op_time: dict = defaultdict(float)
    by_op_count: dict = defaultdict(int)
    for e in nodes:
        for i, (a, b) in enumerate(spans):
            if a <= e["ts"] <= b:
                per_call[i] += e["dur"]
                op = e.get("args", {}).get("op_name", "?")
                by_op_time[op] += e["dur"]
                by_op_count[op] += 1
                break
    run_p50 = float(np.median(runs))
    kern_p50 = float(np.median(per_call))
    ops = sorted(by_op_time, key=by_op_time.get, reverse=True)
    return {
        "calls": calls,
        "run_us": round(run_p50, 1),
        "kernel_us": round(kern_p50, 1),
        "kernel_us_mean": round(sum(per_call) / calls, 1),
        "outside_kernels_us": round(run_p50 - kern_p50, 1),
        "kernels_per_call": round(sum(by_op_count.values()) / calls, 1),
        "by_op": [{"op": op, "kernels": round(by_op_count[op] / calls, 1),
                   "us": round(by_op_time[op] / calls, 1)} for op in ops],
    }


def profile(model, calls: int = 200, seed: int = 0) -> dict:
    """{shape name: per-call summary} for the step graph at `model` (an .onnx file)."""
    import onnxruntime as ort

    from .decode import OrtRunner
    from .lattice import LatticeSpec
    from .model_io import read_metadata
    if calls < 1:
        raise ValueError("calls must be >= 1")
    if Path(model).suffix != ".onnx":
        raise ValueError(f"{model}: the profile needs an exported .onnx graph")
    rng = np.random.default_rng(seed)
    out = {"onnxruntime": ort.__version__, "intra_op_threads": 1}
    with tempfile.TemporaryDirectory() as tmp:
        for name, (b, t, n, first) in SHAPES.items():
            so = ort.SessionOptions()
            so.intra_op_num_threads = 1
            so.inter_op_num_threads = 1
            so.log_severity_level = 3
            so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
            so.enable_profiling = True
            so.profile_file_prefix = str(Path(tmp) / name)
            sess = ort.InferenceSession(str(model), so, providers=["CPUExecutionProvider"])
            meta = read_metadata(sess)
            runner = OrtRunner(sess, meta)
            spec = LatticeSpec.from_dict(meta["lattice"])
            free = (rng.random(spec.shape) > 0.2).astype(np.uint8)
            k, v = runner.empty_cache(b)
            shape = list(k.shape)
            shape[3] = runner.n_prefix + t
            past_k = rng.standard_normal(shape).astype(np.float32)
            past_v = rng.standard_normal(shape).astype(np.float32)
            feeds = _feeds(rng, (spec.x_min, spec.y_min, spec.z_min), b, t, n)
            warmup = max(5, calls // 10)

            def call(r):
                if first:
                    r._coarse_free = None  # every call computes the coarse grid anew
                r.step(free, r.n_prefix if first else 0, feeds, past_k, past_v)

            for _ in range(warmup + calls):
                call(runner)
            events = json.loads(Path(sess.end_profiling()).read_text())
            s = _summarise(events, calls)
            # The profiler costs a few microseconds a kernel: the same calls without it, timed.
            so.enable_profiling = False
            plain = OrtRunner(ort.InferenceSession(str(model), so, providers=["CPUExecutionProvider"]), meta)
            times = []
            for i in range(warmup + calls):
                t0 = time.perf_counter()
                call(plain)
                if i >= warmup:
                    times.append(time.perf_counter() - t0)
            unprofiled = float(np.median(times)) * 1e6
            s.update({"rows": b, "cache_tokens": t, "tokens_per_row": n,
                      "unprofiled_us": round(unprofiled, 1),
                      "unprofiled_us_per_kernel": round(unprofiled / s["kernels_per_call"], 2)})
            out[name] = s
    return out
