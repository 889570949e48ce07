"""pathformer-camera through the real pyrealsense2: frames injected into an rs.software_device come
out as depth_frame_t with the device's intrinsics, its depth units and the calibrated pose; the
recorded tests/data/realsense_box.db3 plays back; no device, a wrong profile, dropped frames and
bad extrinsics files give clear errors."""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

rs = pytest.importorskip("pyrealsense2")

from pathformer.adapters import extrinsics, real_config, realsense_camera as cam_mod
from pathformer.sim import config as simcfg, lcm_types, messages

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "standins"))
from realsense_software import SoftwareCamera  # noqa: E402

DATA = REPO / "tests" / "data"
EXTR = """camera_serial: "000000000001"
T_base_camera:
  translation_m: [0.62, 0.0, 0.95]
  rotation_rpy_rad: [-2.5, 0.0, 1.5707963267948966]
"""


@pytest.fixture()
def extr():
    return extrinsics.parse(EXTR)


def _frames(sw, n, units_raw=1500):
    raw = np.full((sw.h, sw.w), units_raw, np.uint16)
    raw[0, 0] = 0
    raw[10, 20] = 777
    return raw


def test_injected_frames_arrive_with_intrinsics_units_and_pose(extr):
    sw = SoftwareCamera(64, 48, 50.0, 51.0, 31.5, 23.5, depth_units_m=0.0001)   # a D4xx at 0.1 mm units
    src = sw.start()
    conv = cam_mod.FrameConverter(extr, src.depth_units_m)
    raw = _frames(sw, 1, units_raw=15000)
    sw.inject(raw)
    fs = src.wait(2000)
    m = conv.convert(fs.get_depth_frame())
    sw.stop()
    msg, z = messages.decode_depth_frame(m.encode())       # the bus's own validation
    assert (msg.width, msg.height) == (64, 48)
    assert (msg.fx, msg.fy, msg.cx, msg.cy) == pytest.approx((50.0, 51.0, 31.5, 23.5))
    assert z[5, 5] == pytest.approx(1.5, abs=1e-6)           # 15000 x 0.1 mm
    assert z[0, 0] == 0.0 and z[10, 20] == pytest.approx(0.078, abs=1e-6)      # rounded to whole mm
    assert np.allclose(msg.T_base_camera_position_m, [0.62, 0.0, 0.95])
    R = extrinsics.quat_to_matrix(np.array(msg.T_base_camera_quaternion_xyzw))
    assert np.allclose(R, extr.T_base_camera[:3, :3], atol=1e-9)
    assert abs(src.depth_units_m - 0.0001) < 1e-9


def test_dropped_frames_are_counted(extr):
    sw = SoftwareCamera(32, 24, 30.0, 30.0, 15.5, 11.5)
    src = sw.start()
    conv = cam_mod.FrameConverter(extr, src.depth_units_m)
    raw = _frames(sw, 1)
    for number in (1, 2, 6, 7):                               # 3, 4, 5 never arrive
        sw.inject(raw, number=number)
        conv.convert(src.wait(2000).get_depth_frame())
    sw.stop()
    assert conv.converted == 4 and conv.dropped == 3


def test_camera_node_publishes_and_reports_timeouts(extr):
    import lcm
    lc = lcm.LCM("memq://")
    t = lcm_types.load()
    got, statuses = [], []
    cfg = simcfg.load_config(None)
    lc.subscribe(cfg.channels.depth_frame, lambda c, d: got.append(messages.decode_depth_frame(d)[0]))
    lc.subscribe(cfg.channels.status, lambda c, d: statuses.append(t.status_t.decode(d)))
    sw = SoftwareCamera(32, 24, 30.0, 30.0, 15.5, 11.5)
    src = sw.start()
    node = cam_mod.CameraNode(src, extr, cfg, real_config.CameraConfig(frame_timeout_ms=200.0), lc=lc)
    import threading
    import time

    def feed():
        for i in range(3):
            time.sleep(0.1)
            sw.inject(_frames(sw, 1))
    threading.Thread(target=feed, daemon=True).start()
    node.run(max_frames=3)
    # No frame: a timeout is counted and an error status goes out; the node keeps running.
    threading.Timer(0.5, lambda: setattr(node, "stop", True)).start()
    node.run()
    sw.stop()
    while lc.handle_timeout(10) > 0:
        pass
    assert len(got) == 3 and all(m.width == 32 for m in got)
    assert node.timeouts >= 1
    assert any("no frame" in s.log and s.state == 5 for s in statuses)


def test_frame_over_the_bus_cap_is_a_clear_error(extr):
    sw = SoftwareCamera(1600, 1000, 900.0, 900.0, 799.5, 499.5)
    src = sw.start()
    sw.inject(np.full((1000, 1600), 1000, np.uint16))
    depth = src.wait(2000).get_depth_frame()
    with pytest.raises(cam_mod.CameraError, match="frame cap"):
        cam_mod.FrameConverter(extr, src.depth_units_m).convert(depth)
    sw.stop()


def test_no_device_is_a_clear_error():
    if len(rs.context().query_devices()):
        pytest.skip("a RealSense is connected")
    with pytest.raises(cam_mod.CameraError, match="no RealSense device connected"):
        cam_mod.open_pipeline(real_config.CameraConfig(), "", None, None)


def test_no_device_main_exits_with_a_message(tmp_path, capsys):
    if len(rs.context().query_devices()):
        pytest.skip("a RealSense is connected")
    p = tmp_path / "e.yaml"
    p.write_text(EXTR)
    rc = cam_mod.main(["--extrinsics", str(p), "--lcm-url", "memq://"])
    assert rc == 3 and "no RealSense device connected" in capsys.readouterr().err


def test_recorded_db3_plays_back(tmp_path):
    stats = tmp_path / "s.json"
    rc = cam_mod.main(["--playback", str(DATA / "realsense_box.db3"), "--extrinsics",
                       str(DATA / "realsense_box_extrinsics.yaml"), "--lcm-url", "memq://", "--stats-out", str(stats)])
    s = json.loads(stats.read_text())
    assert rc == 0 and s["frames"] == 4 and s["dropped"] == 0 and s["serial"] == "000000000042", s
    assert (DATA / "realsense_box.db3").stat().st_size < 1_000_000


def test_extrinsics_for_another_serial_are_refused(tmp_path, capsys):
    p = tmp_path / "e.yaml"
    p.write_text(EXTR.replace("000000000001", "999"))
    rc = cam_mod.main(["--playback", str(DATA / "realsense_box.db3"), "--extrinsics", str(p), "--lcm-url", "memq://"])
    assert rc == 2 and "are for camera 999" in capsys.readouterr().err


@pytest.mark.parametrize("text,err", [
    ("T_base_camera: {translation_m: [0, 0, 1]}", "rotation_xyzw or rotation_rpy_rad"),
    ("T_base_camera: {translation_m: [0, 0], rotation_xyzw: [0, 0, 0, 1]}", "list of 3"),
    ("T_base_camera: {translation_m: [0, 0, 1], rotation_xyzw: [0, 0, 0, 2]}", "not a unit quaternion"),
    ("T_base_camera: {translation_m: [0, 0, .nan], rotation_xyzw: [0, 0, 0, 1]}", "not finite"),
    ("T_flange_camera: {translation_m: [0, 0, 1], rotation_xyzw: [0, 0, 0, 1]}", "eye-in-hand"),
    ("something: 1", "missing key"),
    ("- 1", "mapping"),
])
def test_extrinsics_errors(text, err):
    with pytest.raises(ValueError, match=err):
        extrinsics.parse(text)


def test_extrinsics_missing_file():
    with pytest.raises(ValueError, match="cannot open"):
        extrinsics.load("/nonexistent/x.yaml")


def test_colour_aligned_to_depth_rides_in_the_same_frame(extr):
    sw = SoftwareCamera(32, 24, 30.0, 30.0, 15.5, 11.5, color=True)
    src = sw.start()
    conv = cam_mod.FrameConverter(extr, src.depth_units_m, color=True)
    rgb = np.zeros((24, 32, 3), np.uint8)
    rgb[..., 0] = 200
    rgb[5, 7] = (1, 2, 3)
    m = m_depth_only = None
    sw.inject(_frames(sw, 1), rgb=rgb)
    depth = src.wait(2000).get_depth_frame()
    color = sw.color_queue.wait_for_frame(2000).as_video_frame()
    m = conv.convert(depth, color)
    m_depth_only = conv.convert(depth, None)
    sw.stop()
    assert m is not None, "no depth and colour frame"
    msg, _ = messages.decode_depth_frame(m.encode())
    got = messages.color_of(msg)
    assert got is not None and got.shape == (24, 32, 3)
    assert tuple(got[5, 7]) == (1, 2, 3) and got[0, 0, 0] == 200
    assert messages.color_of(m_depth_only) is None
