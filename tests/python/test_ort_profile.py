"""pathformer.ort_profile: ONNX Runtime's op-by-op profile of the shipped step graph."""
from pathlib import Path

import pytest

from pathformer.ort_profile import SHAPES, _summarise, profile

MODEL = Path(__file__).resolve().parents[2] / "models" / "pathformer.onnx"


def test_profile_of_the_shipped_graph_accounts_for_every_call_shape():
    r = profile(MODEL, calls=5)
    for name in SHAPES:
        s = r[name]
        assert s["calls"] == 5
        assert s["kernels_per_call"] > 10          # a transformer step is many kernels
        assert 0 < s["kernel_us"] <= s["run_us"]   # kernels run inside the call
        assert s["unprofiled_us"] > 0
        assert s["unprofiled_us_per_kernel"] == pytest.approx(s["unprofiled_us"] / s["kernels_per_call"], rel=0.02)
        ops = s["by_op"]
        assert ops == sorted(ops, key=lambda o: o["us"], reverse=True)
        assert {"MatMul", "Gemm"} & {o["op"] for o in ops}
        # the per-op means add up to the kernels' mean per call, the kernel counts to the count
        assert sum(o["us"] for o in ops) == pytest.approx(s["kernel_us_mean"], abs=0.1 * len(ops) + 0.1)
        assert sum(o["kernels"] for o in ops) == pytest.approx(s["kernels_per_call"], abs=0.1 * len(ops))


def test_summary_assigns_kernels_to_the_call_that_holds_them():
    ev = [{"cat": "Session", "name": "model_run", "ts": 0, "dur": 100},
          {"cat": "Node", "name": "a_kernel_time", "ts": 10, "dur": 30, "args": {"op_name": "MatMul"}},
          {"cat": "Session", "name": "model_run", "ts": 200, "dur": 50},
          {"cat": "Node", "name": "b_kernel_time", "ts": 210, "dur": 20, "args": {"op_name": "Add"}},
          {"cat": "Node", "name": "c_kernel_time", "ts": 220, "dur": 10, "args": {"op_name": "MatMul"}}]
    s = _summarise(ev, calls=2)
    assert s["run_us"] == 75.0 and s["kernel_us"] == 30.0 and s["outside_kernels_us"] == 45.0
    assert s["by_op"][0] == {"op": "MatMul", "kernels": 1.0, "us": 20.0}
    with pytest.raises(RuntimeError, match="model_run"):
        _summarise(ev, calls=3)


def test_profile_refuses_what_it_cannot_profile(tmp_path):
    with pytest.raises(ValueError, match="onnx"):
        profile(tmp_path / "run.pt", calls=1)
    with pytest.raises(ValueError, match="calls"):
        profile(MODEL, calls=0)
