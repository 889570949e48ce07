"""Writes tests/data/realsense_box.db3 (+ realsense_box_extrinsics.yaml): a few depth frames of the
twin's camera looking at a 8 cm box on the table, recorded by librealsense's recorder from a
software device (the real SDK's file format). Small on purpose (< 1 MB): 160 x 120, 4 frames.

  python tests/data/make_realsense_recording.py
"""
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "tests" / "standins"))
from realsense_software import SoftwareCamera  # noqa: E402

from pathformer.scenes import Scene, SceneObject  # noqa: E402
from pathformer.sim.depth_camera import CameraConfig  # noqa: E402
from pathformer.sim.physics import TwinConfig, TwinSim  # noqa: E402

BOX = SceneObject("cube", "box", (0.25, -0.10), (0.08, 0.08, 0.08))
W, H = 160, 120


def main():
    cam_cfg = CameraConfig(width=W, height=H)
    sim = TwinSim(Scene("custom", (BOX,)), TwinConfig(noise=False, camera=cam_cfg))
    sim.settle(0.2)
    z = sim.render_depth()
    mm = sim.camera.to_uint16_mm(z)
    c = sim.camera
    out = HERE / "realsense_box.db3"
    if out.exists():
        out.unlink()
    sw = SoftwareCamera(W, H, c.fx, c.fy, c.cx, c.cy, depth_units_m=0.001, fps=10, serial="000000000042")
    src = sw.start(recorder_path=str(out))
    for _ in range(4):
        sw.inject(mm)
        src.wait(1000)
        time.sleep(0.1)
    sw.stop()
    del sw
    T, q = c.T_base_camera, c.quaternion_xyzw
    (HERE / "realsense_box_extrinsics.yaml").write_text(
        "# The twin camera's pose for realsense_box.db3 (make_realsense_recording.py).\n"
        'camera_serial: "000000000042"\n'
        "T_base_camera:\n"
        f"  translation_m: [{T[0, 3]:.9f}, {T[1, 3]:.9f}, {T[2, 3]:.9f}]\n"
        f"  rotation_xyzw: [{q[0]:.9f}, {q[1]:.9f}, {q[2]:.9f}, {q[3]:.9f}]\n")
    print(out, out.stat().st_size if out.exists() else "missing")


if __name__ == "__main__":
    main()
