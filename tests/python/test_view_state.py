"""The operator view's state: what it draws from LCM bytes, and that bad bytes are counted, not raised."""
import numpy as np
import pytest

from pathformer.sim import lcm_types, messages
from pathformer.view.state import ViewConfig, ViewState, depth_points


@pytest.fixture(scope="module")
def t():
    return lcm_types.load()


def _status(t, state=2, rid=7, log="executing"):
    m = t.status_t()
    m.utime, m.state, m.request_id, m.result, m.error_message, m.log = 1, state, rid, 0, "", log
    return m.encode()


def test_joint_state_and_status_are_drawn(t):
    s = ViewState()
    q = [0.1, -0.2, 0.3, 0.0, 0.5, -0.6]
    s.on_joint_state(messages.joint_state(q, [0.0] * 6, True, 0.02, "cube", utime=123).encode())
    s.on_status(_status(t))
    assert s.js_utime == 123 and np.allclose(s.q_measured, q) and s.gripper == (True, 0.02, "cube")
    assert s.status.state == 2 and list(s.log_lines) == [(7, "executing")]
    c = s.counters()
    assert c["joint_state"]["accepted"] == 1 and c["status"]["accepted"] == 1 and s.rejected_total() == 0


def test_malformed_messages_are_counted_per_reason_and_keep_the_last_good_state(t):
    s = ViewState()
    s.on_status(_status(t, rid=5))
    s.on_status(b"\x00garbage")                                  # wrong fingerprint
    s.on_status(_status(t)[:-3])                                 # truncated
    s.on_status(_status(t, state=42))                            # bad enum
    s.on_joint_state(messages.joint_state([np.nan] * 6, [0.0] * 6, False, 0.0, "").encode())
    c = s.counters()
    assert c["status"]["received"] == 4 and c["status"]["accepted"] == 1
    assert sum(c["status"]["rejected"].values()) == 3 and c["status"]["rejected"]["bad_enum"] == 1
    assert c["joint_state"]["rejected"] == {"not_finite": 1}
    assert s.status.request_id == 5 and s.q_measured is None and s.rejected_total() == 4


def test_depth_points_land_on_the_table_plane(t):
    # A camera 1 m above the table looking straight down (optical z = -base z) sees z = 0 at 1 m.
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[2, 3] = 1.0
    depth = np.full((40, 60), 1000, dtype=np.uint16)
    m = messages.depth_frame(depth, 50.0, 50.0, 30.0, 20.0, T, [1.0, 0.0, 0.0, 0.0], utime=1)
    s = ViewState(ViewConfig(depth_stride_px=4))
    s.on_depth(m.encode())
    pts, rgb = s.points
    assert pts.shape == (150, 3) and rgb.shape == (150, 3)
    assert np.allclose(pts[:, 2], 0.0, atol=1e-5)
    assert np.isclose(pts[:, 0].min(), -0.6) and np.isclose(pts[:, 1].max(), 0.4)
    s.on_depth(m.encode())                                       # within 1 / depth_max_hz: skipped, counted
    assert s.counters()["depth_frame"]["skipped"] == 1


def test_plan_and_detections(t):
    s = ViewState()
    p = t.plan_t()
    p.utime, p.request_id, p.n_cells, p.cells, p.phases = 1, 9, 2, [[10, 0, 1], [11, 0, 1]], ["approach", "approach"]
    p.n_waypoints, p.waypoints_m, p.used_fallback = 2, [[0.2, 0.0, 0.02], [0.22, 0.0, 0.02]], False
    s.on_plan(p.encode())
    assert s.plan[0] == 9 and s.plan[1].shape == (2, 3) and s.plan[2].shape == (2, 3)
    d = t.detection_t()
    d.label, d.position_m, d.size_m, d.confidence = "cube", [0.2, -0.2, 0.02], [0.045] * 3, 0.9
    m = t.detections_t()
    m.utime, m.n_detections, m.detections = 1, 1, [d]
    s.on_detections(m.encode())
    assert s.detections[0][0] == "cube"
    d.confidence = 1.5
    s.on_detections(m.encode())
    assert s.counters()["detections"]["rejected"] == {"out_of_bounds": 1} and len(s.detections) == 1


def test_trail_grows_only_when_the_tcp_moves():
    s = ViewState()
    for q in ([0.0] * 6, [0.0] * 6, [0.3, 0, 0, 0, 0, 0]):
        s.on_joint_state(messages.joint_state(q, [0.0] * 6, False, 0.0, "").encode())
        s.update_trail()
    assert len(s.trail) == 2
