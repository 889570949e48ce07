"""render_frames: RGB-D frames with truth, the perception fixtures' and benchmark's source."""
import json

import numpy as np

from pathformer.scenes import COLORS, PALETTES
from pathformer.sim import render_frames


def test_frames_carry_depth_colour_and_truth(tmp_path):
    assert render_frames.main(["--out", str(tmp_path), "--per-level", "1", "--levels", "medium",
                               "--width", "160", "--height", "120", "--seed", "5"]) == 0
    rec = json.loads((tmp_path / "frames.json").read_text())["frames"]
    assert len(rec) == 1 and rec[0]["level"] == "medium"
    z = np.load(tmp_path / rec[0]["file"])
    depth = z["depth_mm_le"].reshape(-1).view("<u2").reshape(120, 160)
    assert z["rgb"].shape == (120, 160, 3)
    assert 500 < np.median(depth[depth > 0]) < 2000, "millimetres to a table about 1 m away"
    objs = rec[0]["objects"]
    assert len(objs) >= 5
    for o in objs:
        assert o["color"] in PALETTES[o["label"]] and o["color"] in COLORS
        assert abs(o["centre_m"][2] - o["size_m"][2] / 2) < 0.01, "standing on the table"
    assert any(o["visible_px"] > 50 for o in objs)
    # Deterministic per seed.
    rec2, depth2, rgb2 = render_frames.render_frame(5, "medium", 160, 120)
    np.testing.assert_array_equal(depth2, z["depth_mm_le"])
    assert rec2["objects"] == objs


def test_unknown_level_is_refused(tmp_path):
    assert render_frames.main(["--out", str(tmp_path), "--levels", "jungle"]) == 2
