"""pathformer.quantize: the int8 graph keeps the model's metadata (the C++ runtime reads its
lattice and decoder defaults from it), has the float graph's inputs and outputs and int8 matrix
products, and is the same bytes on every run."""
from pathlib import Path

import onnx
import onnxruntime as ort
import pytest

from pathformer.quantize import main, quantize

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "tests" / "data" / "tiny_model.onnx"


def test_int8_graph_keeps_metadata_and_is_deterministic(tmp_path):
    a, b = tmp_path / "a.onnx", tmp_path / "b.onnx"
    quantize(TINY, a)
    quantize(TINY, b)
    assert a.read_bytes() == b.read_bytes()
    src, q = onnx.load(str(TINY)), onnx.load(str(a))
    assert {p.key: p.value for p in q.metadata_props} == {p.key: p.value for p in src.metadata_props}
    assert any(n.op_type in ("DynamicQuantizeLinear", "MatMulInteger", "DynamicQuantizeMatMul") for n in q.graph.node)
    s_f = ort.InferenceSession(str(TINY), providers=["CPUExecutionProvider"])
    s_q = ort.InferenceSession(str(a), providers=["CPUExecutionProvider"])
    assert [i.name for i in s_q.get_inputs()] == [i.name for i in s_f.get_inputs()]
    assert [o.name for o in s_q.get_outputs()] == [o.name for o in s_f.get_outputs()]


def test_missing_model_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["--model", str(tmp_path / "none.onnx"), "--out", str(tmp_path / "o.onnx")])
    assert e.value.code == 2
    assert "does not exist" in capsys.readouterr().err
