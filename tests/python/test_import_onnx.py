"""`pathformer import-onnx` (weights back from an exported graph) and `init_blocks` (a shallower
student started from a deeper model's blocks)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from pathformer.export import export, parity_error
from pathformer.import_onnx import import_onnx, weights_from_onnx
from pathformer.model_io import load_checkpoint
from pathformer.train import train

ROOT = Path(__file__).resolve().parents[2]
CONFIG = """model: {d_model: 32, n_layers: 3, n_heads: 2, d_ff: 64, value_hidden: 16, value_target: subgoal}
train: {seed: 0, epochs: 1, batch_packs: 4, lr: 3.0e-3, warmup_steps: 5, eval_every: 20, val_packs: 8, threads: 1}
"""
STUDENT = """model: {d_model: 32, n_layers: 2, n_heads: 2, d_ff: 64, value_hidden: 16, value_target: subgoal,
        scene_tokens: %s}
train: {seed: 0, epochs: 1, batch_packs: 4, lr: 1.0e-3, warmup_steps: 5, eval_every: 20, val_packs: 8, threads: 1,
        init_from: %s, init_blocks: %s}
"""


@pytest.fixture(scope="module")
def three_layer(small_corpus, tmp_path_factory):
    d = tmp_path_factory.mktemp("imp")
    (d / "c.yaml").write_text(CONFIG)
    train(small_corpus, d / "c.yaml", d / "run", progress=False)
    export(d / "run", d / "m.onnx")
    return d


def test_import_recovers_every_weight_exactly(three_layer, tmp_path):
    info = import_onnx(three_layer / "m.onnx", tmp_path / "ck.pt")
    assert info["max_abs_diff"] <= 1e-4
    src = torch.load(three_layer / "run" / "best.pt", weights_only=False)["model"]
    got = torch.load(tmp_path / "ck.pt", weights_only=False)["model"]
    assert set(got) == set(src)
    for k in src:
        assert torch.equal(got[k], src[k]), k
    m = load_checkpoint(tmp_path / "ck.pt")
    assert m.meta["imported_from"].endswith("m.onnx") and m.cfg.n_layers == 3


def test_import_of_the_shipped_model_matches_its_graph(tmp_path):
    onnx_path = ROOT / "models" / "pathformer.onnx"
    cfg, weights, meta = weights_from_onnx(onnx_path)
    assert cfg.d_model == json.loads(meta["model_config"])["d_model"]
    import_onnx(onnx_path, tmp_path / "ck.pt")
    assert parity_error(load_checkpoint(tmp_path / "ck.pt"), onnx_path) <= 1e-4


def test_bad_files_give_clear_errors(tmp_path):
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="cannot load model"):
        weights_from_onnx(bad)
    with pytest.raises(ValueError, match="does not exist"):
        weights_from_onnx(tmp_path / "missing.onnx")
    r = subprocess.run([sys.executable, "-m", "pathformer.cli", "import-onnx", str(bad), "--out",
                        str(tmp_path / "x.pt")], capture_output=True, text=True, cwd=ROOT / "python_train")
    assert r.returncode != 0 and "cannot load model" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("scene", [True, False])
def test_init_blocks_starts_a_shallower_student_from_chosen_blocks(three_layer, small_corpus, tmp_path, scene):
    import_onnx(three_layer / "m.onnx", tmp_path / "teacher.pt")
    (tmp_path / "s.yaml").write_text(STUDENT % (str(scene).lower(), tmp_path / "teacher.pt", "[0, 2]"))
    from pathformer.model import PathFormer
    from pathformer.train import _init_weights, load_config
    mc, tc, _ = load_config(tmp_path / "s.yaml")
    student = PathFormer(mc)
    _init_weights(student, tc.init_from, tmp_path / "s.yaml", "cpu", tc.init_blocks)
    t = load_checkpoint(tmp_path / "teacher.pt").state_dict()
    s = student.state_dict()
    for k, v in s.items():
        if k.startswith("blocks.1."):
            assert torch.equal(v, t["blocks.2." + k[len("blocks.1."):]]), k   # block 1 <- teacher block 2
        elif k in t:
            assert torch.equal(v, t[k]), k
    assert ("e_scene" in s) == scene and "blocks.2.ln1.weight" not in s
    run = train(small_corpus, tmp_path / "s.yaml", tmp_path / "run", progress=False)
    assert run["step"] > 0


def test_init_blocks_rejects_impossible_mappings(three_layer, tmp_path):
    import_onnx(three_layer / "m.onnx", tmp_path / "teacher.pt")
    from pathformer.model import PathFormer
    from pathformer.train import _init_weights, load_config
    for blocks in ("[0]", "[0, 3]", "[0, -1]"):
        (tmp_path / "s.yaml").write_text(STUDENT % ("true", tmp_path / "teacher.pt", blocks))
        mc, tc, _ = load_config(tmp_path / "s.yaml")
        with pytest.raises(ValueError, match="init_blocks"):
            _init_weights(PathFormer(mc), tc.init_from, tmp_path / "s.yaml", "cpu", tc.init_blocks)

