import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python_train"))
os.environ.setdefault("PATHFORMER_CACHE", str(ROOT / ".cache" / "pathformer"))
# The twin's colour camera renders offscreen; without a display only EGL works (read at `import mujoco`).
os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session")
def small_corpus(tmp_path_factory):
    """A 300-trajectory corpus (seed 7) shared by the tests of one session."""
    from pathformer.corpus import generate_corpus
    out = tmp_path_factory.mktemp("corpus") / "c"
    generate_corpus(300, 7, out, workers=1, progress=False)
    return out
