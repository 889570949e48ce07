"""`python -m pathformer.quantize --model IN.onnx --out OUT.onnx`: int8 dynamic quantisation of the
exported step graph (onnxruntime.quantization.quantize_dynamic: MatMul / Gemm weights stored as
int8, activations quantised per call), with the model's metadata copied, so the C++ runtime and
`pathformer eval` load it like the float graph. Deterministic: the same input gives the same bytes.
Measured against the float graph in docs/performance.md (per-call time and D1-style accuracy on a
tuning corpus); not shipped.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path


def quantize(model: Path, out: Path) -> None:
    import onnx
    from onnxruntime.quantization import QuantType, quantize_dynamic
    src = onnx.load(str(model))
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d) / "q.onnx"
        quantize_dynamic(str(model), str(tmp), weight_type=QuantType.QInt8,
                         op_types_to_quantize=["MatMul", "Gemm"])
        q = onnx.load(str(tmp))
    del q.metadata_props[:]
    for p in src.metadata_props:
        q.metadata_props.add(key=p.key, value=p.value)
    onnx.save(q, str(out))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", required=True, type=Path)
    ap.add_argument("--out", required=True, type=Path)
    a = ap.parse_args(argv)
    if not a.model.is_file():
        ap.error(f"model {a.model} does not exist")
    quantize(a.model, a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
