"""Tilted calibration poses (pathformer.sim.calib_poses): the tilt convention the daemon uses, the
pose IK, and that every generated pose is reachable and shows the board (no GL: nothing is
rendered; the rendered table is docs/calibration-poses.md's)."""
import math

import numpy as np
import pytest

from pathformer import robot
from pathformer.sim import calib_poses, calib_render
from test_calib_render import _board_png


def test_tilt_is_about_base_x_then_base_y():
    down = np.array([0.0, 0.0, -1.0])
    # 20 deg about x turns the downward tool axis towards +y (right-handed about +x).
    t = calib_poses.tilt_rotation(math.radians(20), 0.0) @ down
    assert np.allclose(t, [0.0, math.sin(math.radians(20)), -math.cos(math.radians(20))])
    # About y afterwards (extrinsic): the same as Ry @ Rx.
    a, b = math.radians(15), math.radians(-25)
    Rx = calib_poses.tilt_rotation(a, 0.0)
    Ry = calib_poses.tilt_rotation(0.0, b)
    assert np.allclose(calib_poses.tilt_rotation(a, b), Ry @ Rx)
    assert all(abs(x) + abs(y) <= calib_poses.MAX_TILT_DEG for x, y in calib_poses.TILTS_DEG)


def test_pose_ik_reaches_a_tilted_tool_and_refuses_the_unreachable():
    chain = robot.load_chain(tip="tcp")
    p = np.array([0.30, 0.05, 0.25])
    q0, ok = robot.ik_tool_down(chain, p[None], robot.TOOL_DOWN_SEEDS)
    assert ok[0]
    T0, _, _ = robot.forward_kinematics(chain, q0)
    R = calib_poses.tilt_rotation(math.radians(25), math.radians(-15)) @ T0[0, :3, :3]
    q = calib_poses.ik_pose(chain, p, R, q0[0])
    assert q is not None
    T, _, _ = robot.forward_kinematics(chain, q[None])
    assert np.linalg.norm(T[0, :3, 3] - p) < 5e-4
    assert np.allclose(T[0, :3, :3], R, atol=5e-3)
    assert np.all(q >= chain.lower) and np.all(q <= chain.upper)
    assert calib_poses.ik_pose(chain, np.array([1.5, 0.0, 0.3]), R, q0[0]) is None   # out of reach


@pytest.mark.parametrize("setup", ["eye_in_hand"])
def test_generated_poses_are_reachable_visible_and_tilted(setup, monkeypatch):
    # A cut-down candidate set keeps the test short; the selection and the checks are the tool's.
    full = calib_poses._candidates
    monkeypatch.setattr(calib_poses, "_candidates", lambda cfg: full(cfg)[::8])
    cfg = calib_render.RenderConfig(setup=setup, board_px_per_square=20, board_margin_px=10,
                                    image_margin_px=calib_poses.IMAGE_MARGIN_PX)
    doc = calib_poses.generate(cfg, _board_png(cfg), count=3)
    assert len(doc["targets_mm"]) == len(doc["joints_rad"]) == 3
    chain = robot.load_chain(tip="tcp")
    tilted = 0
    for t, q in zip(doc["targets_mm"], doc["joints_rad"]):
        assert len(t) == 5 and abs(t[3]) <= 45 and abs(t[4]) <= 45
        tilted += (t[3], t[4]) != (0.0, 0.0)
        T, _, _ = robot.forward_kinematics(chain, np.asarray(q)[None])
        assert np.linalg.norm(T[0, :3, 3] * 1e3 - np.asarray(t[:3])) < 1.0   # the TCP at the target
        # The tool axis is the tilt of "down" (the yaw is the tool-down IK's).
        want = calib_poses.tilt_rotation(math.radians(t[3]), math.radians(t[4])) @ np.array([0.0, 0.0, -1.0])
        assert np.allclose(T[0, :3, 2], want, atol=5e-3)
    assert tilted >= 2
