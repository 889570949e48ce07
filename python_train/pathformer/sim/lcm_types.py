"""The generated Python LCM types (package `pathformer_lcm`, from proto_lcm/*.lcm).

Where they come from (see proto_lcm/README.md):
  1. PATHFORMER_LCM_PY, when set: a folder holding `pathformer_lcm/` (e.g. <build>/generated/python,
     which the CMake build generates);
  2. otherwise they are generated on first import with `lcm-gen --python` into the ignored cache
     $PATHFORMER_CACHE/lcm_py/<hash of the .lcm files> (default <repo>/.cache/pathformer), so the
     twin and the Python tests work before / without a C++ build and never see stale types.
"""
from __future__ import annotations

import hashlib
import importlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from types import ModuleType

REPO_ROOT = Path(__file__).resolve().parents[3]
PROTO_DIR = REPO_ROOT / "proto_lcm"
PACKAGE = "pathformer_lcm"


def lcm_files(proto_dir: Path = PROTO_DIR) -> list[Path]:
    files = sorted(proto_dir.glob("*.lcm"))
    if not files:
        raise RuntimeError(f"no .lcm files in {proto_dir}")
    return files


def _types_hash(files: list[Path]) -> str:
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _lcm_gen() -> str:
    env = os.environ.get("LCM_GEN")
    if env:
        return env
    found = shutil.which("lcm-gen") or shutil.which("lcm-gen", path=str(Path(sys.executable).parent))
    if not found:
        raise RuntimeError("lcm-gen not found (install liblcm-bin, or set LCM_GEN or PATHFORMER_LCM_PY)")
    return found


def generate(out_dir: Path, proto_dir: Path = PROTO_DIR) -> Path:
    """Runs lcm-gen --python into out_dir (atomically: a temp folder renamed into place)."""
    files = lcm_files(proto_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=out_dir.name + ".", dir=out_dir.parent))
    try:
        subprocess.run([_lcm_gen(), "--python", "--ppath", str(tmp), *map(str, files)], check=True,
                       capture_output=True, text=True)
        try:
            tmp.rename(out_dir)
        except OSError:
            if not (out_dir / PACKAGE / "__init__.py").exists():  # lost a race only if the winner succeeded
                raise
    except subprocess.CalledProcessError as e:
        raise RuntimeError(f"lcm-gen failed: {e.stderr.strip()}") from e
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out_dir


def types_dir() -> Path:
    env = os.environ.get("PATHFORMER_LCM_PY")
    if env:
        d = Path(env)
        if not (d / PACKAGE / "__init__.py").exists():
            raise RuntimeError(f"PATHFORMER_LCM_PY={env} holds no {PACKAGE}/__init__.py (build the project "
                               "or unset it to generate the types into the cache)")
        return d
    cache = Path(os.environ.get("PATHFORMER_CACHE", REPO_ROOT / ".cache" / "pathformer"))
    d = cache / "lcm_py" / _types_hash(lcm_files())
    if not (d / PACKAGE / "__init__.py").exists():
        generate(d)
    return d


_MODULE: ModuleType | None = None


def load() -> ModuleType:
    """The `pathformer_lcm` module (imported once per process)."""
    global _MODULE
    if _MODULE is None:
        d = str(types_dir())
        if d not in sys.path:
            sys.path.insert(0, d)
        _MODULE = importlib.import_module(PACKAGE)
        if not str(Path(_MODULE.__file__).resolve()).startswith(str(Path(d).resolve())):
            raise RuntimeError(f"{PACKAGE} was imported from {_MODULE.__file__}, not from {d}")
    return _MODULE
