"""The calibration renderer's model and its error measure (no GL needed: nothing is rendered here;
the rendered pipeline is the ctest calibration_twin)."""
import io
import math

import numpy as np
import pytest
import yaml
from PIL import Image

from pathformer.sim import calib_render
from pathformer.sim.depth_camera import CameraConfig, DepthCamera
from pathformer.sim.mjcf import build_mjcf


def _board_png(cfg: calib_render.RenderConfig) -> bytes:
    w = cfg.squares_x * cfg.board_px_per_square + 2 * cfg.board_margin_px
    h = cfg.squares_y * cfg.board_px_per_square + 2 * cfg.board_margin_px
    buf = io.BytesIO()
    Image.fromarray(np.full((h, w), 255, np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


@pytest.mark.parametrize("setup", ["eye_to_hand", "eye_in_hand"])
def test_the_calibration_camera_is_the_twins(setup):
    import mujoco
    cfg = calib_render.RenderConfig(setup=setup, board_px_per_square=20, board_margin_px=10)
    camera = CameraConfig(width=cfg.width, height=cfg.height)
    model = calib_render.build_model(cfg, _board_png(cfg), camera)
    scene = calib_render._Scene(cfg, model, camera)
    q = np.array([0.3, 0.2, 0.9, -0.4, 0.7, 1.1])
    scene.set_q(q)
    if setup == "eye_to_hand":
        truth = DepthCamera(mujoco.MjModel.from_xml_string(build_mjcf()), camera).T_base_camera
    else:
        truth = scene.flange_pose() @ calib_render.flange_camera_pose(cfg)
    assert np.abs(scene.camera_pose() - truth).max() < 1e-9
    # The board's face (+z of the box) is where the set-up puts it.
    Tb = scene.board_pose()
    if setup == "eye_to_hand":
        assert np.allclose(np.linalg.inv(scene.flange_pose()) @ Tb[:, 3], [0, 0, cfg.board_offset_m, 1], atol=1e-9)
    else:
        assert np.allclose(Tb[:3, 3], cfg.board_centre_m, atol=1e-9)


def test_compare_measures_translation_and_rotation(tmp_path):
    T = np.eye(4)
    T[:3, 3] = [0.62, 0.0, 0.95]
    truth = {"setup": "eye_to_hand", "T_base_camera": calib_render._pose_dict(T)}
    a = math.radians(0.3)
    T2 = T.copy()
    T2[:3, :3] = [[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]]
    T2[:3, 3] += [0.003, -0.004, 0.0]
    got = {"camera_serial": "x", "T_base_camera": calib_render._pose_dict(T2)}
    (tmp_path / "t.yaml").write_text(yaml.safe_dump(truth))
    (tmp_path / "e.yaml").write_text(yaml.safe_dump(got))
    r = calib_render.compare(tmp_path / "t.yaml", tmp_path / "e.yaml")
    assert r["translation_error_mm"] == pytest.approx(5.0, abs=1e-9)
    assert r["rotation_error_deg"] == pytest.approx(0.3, abs=1e-6)
    assert calib_render.main(["compare", "--truth", str(tmp_path / "t.yaml"), "--extrinsics",
                              str(tmp_path / "e.yaml"), "--max-translation-mm", "2"]) == 1
    # An eye-in-hand file against an eye-to-hand truth is an error, not a number.
    (tmp_path / "h.yaml").write_text(yaml.safe_dump({"T_flange_camera": calib_render._pose_dict(T2)}))
    assert calib_render.main(["compare", "--truth", str(tmp_path / "t.yaml"), "--extrinsics",
                              str(tmp_path / "h.yaml")]) == 1


def test_render_refuses_a_board_image_of_another_layout(tmp_path):
    cfg = calib_render.RenderConfig(views=1)
    (tmp_path / "b.png").write_bytes(_board_png(calib_render.RenderConfig(board_px_per_square=10)))
    with pytest.raises(ValueError, match="expected"):
        calib_render.render(cfg, tmp_path / "b.png", tmp_path / "out")
