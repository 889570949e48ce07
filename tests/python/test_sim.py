"""The MuJoCo twin without the bus: model from the URDF, depth camera, gripper, monitor, injections."""

import mujoco
import numpy as np
import pytest

from pathformer import robot
from pathformer.scenes import COLORS, Scene, SceneObject, generate_scene
from pathformer.sim.depth_camera import CameraConfig, look_at_rotation
from pathformer.sim.mjcf import arm_joint_names, build_mjcf, parse_urdf
from pathformer.sim.physics import GRIPPER_CLOSE, GRIPPER_HOLD, GRIPPER_OPEN, InjectConfig, TwinConfig, TwinSim

CHAIN = robot.load_chain()


def ik(p):
    q, ok = robot.ik_tool_down(CHAIN, np.asarray(p, float)[None], robot.TOOL_DOWN_SEEDS)
    assert ok[0], f"no IK for {p}"
    return q[0]


def move_to(sim: TwinSim, q, gripper=GRIPPER_HOLD, max_s=6.0):
    sim.command(q, gripper=gripper)
    for _ in range(int(max_s / 0.05)):
        sim.step(25)
        if np.max(np.abs(sim.q - sim.q_target)) < 1e-9:
            return
    raise AssertionError("the arm did not reach its target")


def one_object_scene(obj: SceneObject) -> Scene:
    return Scene("custom", (obj,))


def test_mjcf_fk_matches_the_urdf_chain_at_random_q():
    m = mujoco.MjModel.from_xml_string(build_mjcf(generate_scene(np.random.default_rng(2), density="light")))
    d = mujoco.MjData(m)
    names = arm_joint_names()
    assert names == [f"joint{i}" for i in range(1, 7)]
    qadr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names]
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tcp")
    # Joint ranges and axes come from the URDF, not from hand-copied numbers.
    jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
    np.testing.assert_allclose(m.jnt_range[jids], np.stack([CHAIN.lower, CHAIN.upper], 1))
    rng = np.random.default_rng(0)
    qs = rng.uniform(CHAIN.lower, CHAIN.upper, size=(200, 6))
    T_ref, _, _ = robot.forward_kinematics(CHAIN, qs)
    worst_pos = worst_rot = 0.0
    for q, T in zip(qs, T_ref):
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        worst_pos = max(worst_pos, np.linalg.norm(d.site_xpos[site] - T[:3, 3]))
        worst_rot = max(worst_rot, np.abs(d.site_xmat[site].reshape(3, 3) - T[:3, :3]).max())
    assert worst_pos < 1e-3       # the requirement: 1 mm
    assert worst_pos < 1e-9 and worst_rot < 1e-9   # in fact exact
    d.qpos[qadr] = 0
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(d.site_xpos[site], [0.087, 0.0, 0.0842], atol=1e-9)


def test_mjcf_collision_shapes_come_from_the_urdf():
    urdf = parse_urdf()
    m = mujoco.MjModel.from_xml_string(build_mjcf(None))
    for link in urdf.links.values():
        for k, g in enumerate(link.collisions):
            gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{link.name}_c{k}")
            assert gid >= 0
            if g.kind == "cylinder":
                np.testing.assert_allclose(m.geom_size[gid][:2], [g.size[0], g.size[1] / 2])
            elif g.kind == "box":
                np.testing.assert_allclose(m.geom_size[gid], np.asarray(g.size) / 2)


def test_urdf_geometry_and_origin_parsing(tmp_path):
    import xml.etree.ElementTree as ET
    g = ET.fromstring('<geometry><cylinder radius="0.04" length="0.2"/></geometry>')
    assert robot.geometry_shape(g) == ("cylinder", (0.04, 0.2))
    assert robot.geometry_shape(ET.fromstring('<geometry><box size="0.1 0.2 0.3"/></geometry>')) == \
        ("box", (0.1, 0.2, 0.3))
    assert robot.geometry_shape(ET.fromstring('<geometry><mesh filename="a.stl"/></geometry>')) == ("mesh", ())
    assert robot.geometry_shape(ET.fromstring("<geometry/>")) is None
    T = robot.origin_transform(ET.fromstring('<origin xyz="1 2 3" rpy="0 0 1.5707963267948966"/>'))
    np.testing.assert_allclose(T[:3, 3], [1, 2, 3])
    np.testing.assert_allclose(T[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_array_equal(robot.origin_transform(None), np.eye(4))
    bad = tmp_path / "mesh.urdf"      # the twin refuses a collision mesh with a clear message
    bad.write_text('<robot name="r"><link name="a"><collision><geometry><mesh filename="m.stl"/>'
                   '</geometry></collision></link></robot>')
    with pytest.raises(ValueError, match="collision <mesh> is not supported"):
        parse_urdf(bad)


def test_depth_sees_a_box_on_the_table_at_the_right_distance():
    box = SceneObject("box", "box", (0.3, 0.0), (0.1, 0.1, 0.1))
    cam = CameraConfig(position_m=(0.3, 0.0, 1.0), look_at_m=(0.3, 0.0, 0.0))
    sim = TwinSim(one_object_scene(box), TwinConfig(noise=False, camera=cam))
    sim.settle(0.2)
    z = sim.render_depth()
    assert z.shape == (240, 320)
    top = sim.object_pose(0)[2, 3] + 0.05
    assert top == pytest.approx(0.1, abs=5e-4)             # resting (MuJoCo contacts are soft)
    assert z[120, 160] == pytest.approx(1.0 - top, abs=1e-5)   # camera at 1.0 m, box top below it
    assert z[120, 300] == pytest.approx(1.0, abs=1e-5)     # table beside it
    mm = sim.camera.to_uint16_mm(z)
    assert mm.dtype == np.dtype("<u2") and mm[120, 160] == 900


def test_depth_backprojects_onto_the_scene_surfaces_from_the_default_camera():
    box = SceneObject("box", "box", (0.25, -0.1), (0.1, 0.12, 0.1))
    sim = TwinSim(one_object_scene(box), TwinConfig(noise=False))
    sim.settle(0.2)
    z = sim.render_depth()
    pts = sim.camera.backproject(z)
    on_table = np.abs(pts[:, 2]) < 1e-6
    c = sim.object_pose(0)[:3, 3]
    in_box = np.all(np.abs(pts - c) <= np.array([0.05, 0.06, 0.05]) + 1e-6, axis=1)
    assert np.all(on_table | in_box), "a depth pixel back-projects to empty space"
    assert in_box.sum() > 100 and on_table.sum() > 0.5 * len(pts)
    # The optical frame convention: z forward, y down in the image, x = y cross z.
    R = sim.camera.T_base_camera[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert R[2, 1] < 0    # image down points down in the world


def test_analytic_renderer_matches_mujoco_rays_with_arm_visible():
    scene = generate_scene(np.random.default_rng(5), density="heavy")
    cfg = TwinConfig(noise=False, camera=CameraConfig(width=160, height=120, sees_robot=True))
    sim = TwinSim(scene, cfg)
    sim.set_joint_positions(ik([0.25, 0.1, 0.2]))
    sim.settle(0.1)
    fast = sim.camera.render(sim.data, method="analytic")
    slow = sim.camera.render(sim.data, method="mujoco")
    assert np.max(np.abs(fast - slow)) < 1e-5
    assert (fast > 0).mean() > 0.5


def test_depth_noise_and_quantisation():
    cam = CameraConfig(position_m=(0.05, 0.0, 0.6), look_at_m=(0.05, 0.0, 0.0))   # only the table in view
    sim = TwinSim(Scene("empty", ()), TwinConfig(noise=True, camera=cam))
    truth = sim.camera.render(sim.data)
    assert np.all(truth > 0)
    z = sim.render_depth()
    valid = z > 0
    err = (z - truth)[valid]
    sigma = 0.0005 + 0.0015 * truth[valid] ** 2
    assert abs(err.mean()) < 2e-5
    assert np.std(err / sigma) == pytest.approx(1.0, abs=0.05)
    assert 0.0005 < (~valid).mean() < 0.005                # dropouts (p = 0.002)
    mm = sim.camera.to_uint16_mm(z)
    assert np.all(np.abs(mm[valid].astype(float) / 1000.0 - z[valid]) <= 0.0005 + 1e-6)
    assert np.all(mm[~valid] == 0)


def test_look_at_rotation_handles_a_straight_down_view():
    R = look_at_rotation((0, 0, 1), (0, 0, 0))
    np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_grasp_carries_and_release_drops_the_object():
    cube = SceneObject("cube", "box", (0.25, 0.1), (0.045, 0.045, 0.045))
    sim = TwinSim(one_object_scene(cube), TwinConfig(noise=False))
    sim.settle(0.3)
    rest = sim.object_pose(0)[:3, 3].copy()
    assert rest[2] == pytest.approx(0.0225, abs=2e-3)
    # Closing far from the object grasps nothing.
    move_to(sim, ik([0.25, 0.1, 0.15]))
    sim.command(sim.q_target, gripper=GRIPPER_CLOSE)
    assert sim.held == -1 and sim.gripper_closed
    sim.command(sim.q_target, gripper=GRIPPER_OPEN)
    # Down to the top face, close: attached.
    move_to(sim, ik([0.25, 0.1, 0.045 + 0.005]))
    sim.command(sim.q_target, gripper=GRIPPER_CLOSE)
    assert sim.held == 0 and sim.held_label == "cube"
    offset = sim.object_pose(0)[:3, 3] - sim.tcp_pose()[:3, 3]
    # Lift and carry sideways: the object follows the TCP rigidly.
    move_to(sim, ik([0.2, -0.1, 0.2]))
    np.testing.assert_allclose(sim.object_pose(0)[:3, 3] - sim.tcp_pose()[:3, 3], offset, atol=1e-6)
    assert sim.object_pose(0)[2, 3] > 0.15
    sim.step(50)
    assert sim.gripper_width_m == pytest.approx(0.045, abs=1e-6)   # closed on the cube
    assert sim.monitor.n_collisions == 0
    # Release: it falls onto the table below where it was let go.
    released = sim.object_pose(0)[:3, 3].copy()
    sim.command(sim.q_target, gripper=GRIPPER_OPEN)
    assert sim.held == -1
    sim.step(int(1.5 / sim.cfg.timestep_s))
    final = sim.object_pose(0)[:3, 3]
    assert final[2] == pytest.approx(0.0225, abs=3e-3)
    assert np.linalg.norm(final[:2] - released[:2]) < 0.02
    kinds = [e["event"] for e in sim.monitor.events]
    assert kinds == ["close_empty", "grasp", "release"]


def test_monitor_records_an_arm_object_collision():
    box = SceneObject("box", "box", (0.3, 0.0), (0.1, 0.1, 0.12))
    sim = TwinSim(one_object_scene(box), TwinConfig(noise=False))
    sim.settle(0.3)
    move_to(sim, ik([0.3, 0.0, 0.25]))
    assert sim.monitor.n_collisions == 0, "no contact while above the box"
    move_to(sim, ik([0.3, 0.0, 0.06]))     # the gripper ends inside the box
    s = sim.monitor.summary()
    assert s["collisions"]["count"] >= 1
    ev = s["collisions"]["events"][0]
    assert ev["other_body"] == "obj0_box"
    assert ev["arm_link"] in ("gripper", "link6", "link5", "link4")


def test_monitor_reports_the_closest_approach_without_touching():
    box = SceneObject("box", "box", (0.3, 0.0), (0.1, 0.1, 0.12))
    sim = TwinSim(one_object_scene(box), TwinConfig(noise=False))
    sim.settle(0.3)
    move_to(sim, ik([0.3, 0.0, 0.25]))
    assert sim.monitor.summary()["clearance"]["pairs"] == {}, "nothing within the watch band yet"
    move_to(sim, ik([0.3, 0.0, 0.11]))     # the gripper's underside ~15 mm above the box top
    s = sim.monitor.summary()
    assert s["collisions"]["count"] == 0
    c = s["clearance"]
    assert c["watch_m"] == pytest.approx(0.03)
    near = c["pairs"]["gripper|obj0_box"]["min_m"]
    assert 0.005 < near < 0.025, c
    assert c["min_m"] == pytest.approx(min(v["min_m"] for v in c["pairs"].values()), abs=1e-5)
    # Measuring does not touch the physics: the TCP still tracks its target to the millimetre.
    assert sim.tcp_pose()[2, 3] == pytest.approx(0.11, abs=2e-3)


def test_monitor_flags_limit_and_velocity_violations_and_tracking_respects_the_limits():
    sim = TwinSim(Scene("empty", ()), TwinConfig(noise=False))
    q0 = sim.q.copy()
    far = q0.copy()
    far[0] += 1.0
    sim.command(far, utime=1_000_000)
    sim.step(1)
    dt = sim.cfg.timestep_s
    assert abs(sim.q[0] - q0[0]) == pytest.approx(CHAIN.velocity_limits[0] * dt)
    # 1 rad in 10 ms implies 100 rad/s.
    sim.command(q0, utime=1_010_000)
    over = q0.copy()
    over[2] = CHAIN.upper[2] + 0.5
    sim.command(over, np.array([0, 0, 0, 0, 10.0, 0]), utime=2_000_000)
    assert sim.q_target[2] == pytest.approx(CHAIN.upper[2])            # clipped
    s = sim.monitor.summary()
    assert s["joint_limit_violations"]["per_joint"]["joint3"] == 1
    assert s["velocity_violations"]["per_joint"]["joint5"] == 1
    assert s["velocity_violations"]["implied_per_joint"]["joint1"] >= 1
    assert s["joint_limit_violations"]["count"] == 1


def test_estop_holds_the_arm_and_ignores_commands():
    sim = TwinSim(Scene("empty", ()), TwinConfig(noise=False))
    target = sim.q.copy()
    target[0] += 0.5
    sim.command(target)
    sim.step(20)
    sim.set_estop(True, "test")
    q_stop = sim.q.copy()
    sim.command(target + 0.1)
    sim.step(100)
    np.testing.assert_allclose(sim.q, q_stop)
    assert sim.monitor.rejected["joint_command"]["estop_engaged"] == 1
    sim.set_estop(False, "test")
    sim.command(target)
    sim.step(500)
    np.testing.assert_allclose(sim.q, target)


def _grasp_offset(events):
    cube = SceneObject("cube", "box", (0.25, 0.1), (0.045, 0.045, 0.045))
    sim = TwinSim(one_object_scene(cube), TwinConfig(noise=False, seed=3, inject=InjectConfig(events=events)))
    sim.settle(0.3)
    move_to(sim, ik([0.25, 0.1, 0.05]))
    sim.command(sim.q_target, gripper=GRIPPER_CLOSE)
    assert sim.held == 0
    sim.step(1)
    return sim, sim.object_pose(0)[:3, 3] - sim.tcp_pose()[:3, 3]


def test_inject_slip_shifts_the_grasped_object():
    _, ref = _grasp_offset(())
    sim, slipped = _grasp_offset(("slip",))
    shift = slipped - ref
    assert np.hypot(shift[0], shift[1]) == pytest.approx(0.03, abs=1e-3)
    assert shift[2] == pytest.approx(-0.01, abs=1e-3)
    assert any(e["event"] == "inject_slip" for e in sim.monitor.events)


def test_inject_miss_leaves_the_object_standing_once():
    cube = SceneObject("cube", "box", (0.25, 0.1), (0.045, 0.045, 0.045))
    sim = TwinSim(one_object_scene(cube), TwinConfig(noise=False, inject=InjectConfig(events=("miss",))))
    sim.settle(0.3)
    rest = sim.object_pose(0)[:3, 3].copy()
    move_to(sim, ik([0.25, 0.1, 0.05]))
    sim.command(sim.q_target, gripper=GRIPPER_CLOSE)
    # The fingers closed, nothing held, no grasp to report; the lift leaves the cube where it was.
    assert sim.gripper_closed and sim.held == -1 and sim.held_label == ""
    move_to(sim, ik([0.25, 0.1, 0.12]))
    np.testing.assert_allclose(sim.object_pose(0)[:3, 3], rest, atol=2e-3)
    # Once: the next close on it holds.
    sim.command(sim.q_target, gripper=GRIPPER_OPEN)
    move_to(sim, ik([0.25, 0.1, 0.05]))
    sim.command(sim.q_target, gripper=GRIPPER_CLOSE)
    assert sim.held == 0
    kinds = [e["event"] for e in sim.monitor.events]
    assert kinds == ["inject_miss", "close_empty", "grasp"]


def test_inject_drop_lets_the_held_object_fall_mid_carry():
    cube = SceneObject("cube", "box", (0.25, 0.1), (0.045, 0.045, 0.045))
    inject = InjectConfig(events=("drop",), trigger="grasp", delay_s=0.3)
    sim = TwinSim(one_object_scene(cube), TwinConfig(noise=False, inject=inject))
    sim.settle(0.3)
    move_to(sim, ik([0.25, 0.1, 0.05]))
    sim.command(sim.q_target, gripper=GRIPPER_CLOSE)
    assert sim.held == 0
    move_to(sim, ik([0.25, 0.0, 0.15]))      # the carry; the drop comes during it
    sim.step(int(1.0 / sim.cfg.timestep_s))
    # Fell out of the still closed gripper onto the table, off the TCP.
    assert sim.gripper_closed and sim.held == -1 and sim.held_label == ""
    p = sim.object_pose(0)[:3, 3]
    assert p[2] == pytest.approx(0.0225, abs=5e-3)
    assert np.linalg.norm(p - sim.tcp_pose()[:3, 3]) > 0.08
    assert [e["event"] for e in sim.monitor.events] == ["grasp", "inject_drop"]


def test_inject_occlusion_hides_the_target_for_a_while():
    cube = SceneObject("cube", "box", (0.25, 0.1), (0.045, 0.045, 0.045))
    inject = InjectConfig(events=("occlusion",), delay_s=0.2, duration_s=0.4)
    sim = TwinSim(one_object_scene(cube), TwinConfig(noise=False, inject=inject))
    sim.settle(0.1)
    assert [d.label for d in sim.detections()] == ["cube"]
    z_before = sim.render_depth()
    sim.command(sim.q)                      # the first command is the trigger
    sim.step(int(0.3 / sim.cfg.timestep_s))
    z_during = sim.render_depth()
    near = (z_during > 0) & (z_during < z_before - 0.2)
    assert near.sum() > 100, "the occluder shows in the depth image"
    # The oracle is the twin's truth: the hidden cube is still where it is.
    assert [d.label for d in sim.detections()] == ["cube"]
    sim.step(int(0.4 / sim.cfg.timestep_s))
    assert [d.label for d in sim.detections()] == ["cube"]
    kinds = [e["event"] for e in sim.monitor.events]
    assert kinds == ["inject_occlusion_start", "inject_occlusion_end"]


def _point_to_polyline_xy(p, w):
    best = np.inf
    for a, b in zip(w[:-1, :2], w[1:, :2]):
        t = np.clip(np.dot(p - a, b - a) / max(np.dot(b - a, b - a), 1e-12), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(p - (a + t * (b - a)))))
    return best


def test_inject_drift_slides_an_obstacle_onto_the_path_ahead_and_stays():
    inject = InjectConfig(events=("drift",), delay_s=0.1, drift_speed_m_s=0.3)
    sim = TwinSim(Scene("empty", ()), TwinConfig(noise=False, inject=inject, seed=1))
    i = sim.drift_index
    assert sim.scene.objects[i].label == "bottle"
    sim.settle(0.2)
    assert sim.object_pose(i)[2, 3] < -1.0            # parked out of sight until triggered
    assert "bottle" not in [d.label for d in sim.detections()]
    tcp = sim.tcp_pose()[:3, 3]
    # A path from the TCP out to y = 0.3 (the TCP starts at (0.2, 0, 0.2)).
    w = np.array([tcp, [0.3, 0.0, 0.1], [0.3, 0.1, 0.1], [0.3, 0.2, 0.1], [0.3, 0.3, 0.1]])
    sim.set_plan(w)
    sim.command(sim.q)                                  # the trigger ("command"); drift starts 0.1 s later
    sim.step(int(0.12 / sim.cfg.timestep_s))
    start = [e for e in sim.monitor.events if e["event"] == "inject_drift_start"]
    assert len(start) == 1
    target = np.array(start[0]["target_m"][:2])
    appeared = sim.object_pose(i)[:2, 3]
    # It appears beside the path, on the side away from the base, and slides straight onto it.
    assert np.linalg.norm(appeared - target) == pytest.approx(0.12, abs=0.01)
    assert np.linalg.norm(appeared) > np.linalg.norm(target)
    assert _point_to_polyline_xy(target, w) < 1e-3          # the event rounds to 1 mm
    assert np.linalg.norm(target - tcp[:2]) >= 0.1 and np.linalg.norm(target - w[-1, :2]) >= 0.1
    assert "bottle" in [d.label for d in sim.detections()]
    sim.step(int(0.6 / sim.cfg.timestep_s))
    np.testing.assert_allclose(sim.object_pose(i)[:2, 3], target, atol=1e-3)
    sim.step(200)
    np.testing.assert_allclose(sim.object_pose(i)[:2, 3], target, atol=1e-3)
    assert [e["event"] for e in sim.monitor.events] == ["inject_drift_start", "inject_drift_end"]
    assert sim.monitor.n_collisions == 0


def test_inject_drift_is_skipped_when_the_path_ahead_is_too_short():
    # 6 cm of path left: no point is 10 cm from both the TCP and the goal. The obstacle would be
    # driven onto the arm itself (what no planner can avoid), so it stays parked and the monitor
    # says why.
    inject = InjectConfig(events=("drift",), delay_s=0.1, drift_speed_m_s=0.3)
    sim = TwinSim(Scene("empty", ()), TwinConfig(noise=False, inject=inject, seed=1))
    i = sim.drift_index
    sim.settle(0.2)
    tcp = sim.tcp_pose()[:3, 3]
    sim.set_plan(np.array([tcp, tcp + [0.03, 0.0, 0.0], tcp + [0.06, 0.0, 0.0]]))
    sim.command(sim.q)
    sim.step(int(0.8 / sim.cfg.timestep_s))
    kinds = [e["event"] for e in sim.monitor.events]
    assert kinds == ["inject_drift_skipped"]
    assert sim.monitor.events[0]["remaining_path_m"] == pytest.approx(0.06, abs=0.005)
    assert sim.object_pose(i)[2, 3] < -1.0
    assert "bottle" not in [d.label for d in sim.detections()]
    assert sim.monitor.n_collisions == 0


def test_inject_drift_on_the_grasp_trigger_waits_for_the_grasp():
    cube = SceneObject("cube", "box", (0.25, 0.1), (0.045, 0.045, 0.045))
    inject = InjectConfig(events=("drift",), trigger="grasp", delay_s=0.0)
    sim = TwinSim(one_object_scene(cube), TwinConfig(noise=False, inject=inject))
    sim.settle(0.3)
    sim.set_plan(np.array([[0.25, 0.1, 0.05], [0.25, 0.1, 0.15], [0.25, -0.25, 0.15], [0.25, -0.25, 0.05]]))
    move_to(sim, ik([0.25, 0.1, 0.05]))
    assert not any(e["event"] == "inject_drift_start" for e in sim.monitor.events)
    sim.command(sim.q_target, gripper=GRIPPER_CLOSE)
    sim.step(2)
    assert [e["event"] for e in sim.monitor.events] == ["grasp", "inject_drift_start"]


def test_inject_nudge_moves_the_pick_target_before_the_grasp():
    cube = SceneObject("cube", "box", (0.25, 0.1), (0.045, 0.045, 0.045))
    can = SceneObject("can", "cylinder", (0.25, -0.1), (0.033, 0.115))
    inject = InjectConfig(events=("nudge",), trigger="plan", delay_s=0.2)
    sim = TwinSim(Scene("custom", (cube, can)), TwinConfig(noise=False, inject=inject))
    sim.settle(0.3)
    before = [sim.object_pose(k)[:2, 3].copy() for k in range(2)]
    # The plan's grasp cell (the last "descend" cell) is above the cube: (12, 5) * 0.02 m.
    cells = [[10, 0, 10], [12, 5, 8], [12, 5, 4], [12, 5, 3], [12, 5, 8]]
    phases = ["approach", "approach", "descend", "descend", "lift"]
    sim.set_plan(np.asarray(cells, float) * 0.02, cells=cells, phases=phases)
    sim.step(int(0.1 / sim.cfg.timestep_s))
    np.testing.assert_allclose(sim.object_pose(0)[:2, 3], before[0], atol=1e-4)   # not yet
    sim.step(int(0.3 / sim.cfg.timestep_s))
    moved = sim.object_pose(0)[:2, 3]
    assert np.linalg.norm(moved - before[0]) == pytest.approx(0.04, abs=2e-3)
    np.testing.assert_allclose(sim.object_pose(1)[:2, 3], before[1], atol=1e-3)    # the can stays
    assert sim.object_pose(0)[2, 3] == pytest.approx(0.0225, abs=3e-3)              # still on the table
    ev = [e for e in sim.monitor.events if e["event"] == "inject_nudge"]
    assert len(ev) == 1 and ev[0]["object"] == "cube"
    np.testing.assert_allclose(ev[0]["from_m"], before[0], atol=1e-3)
    np.testing.assert_allclose(ev[0]["to_m"], moved, atol=1e-3)
    det = {d.label: d for d in sim.detections()}
    assert np.linalg.norm(det["cube"].position_m[:2] - moved) < 1e-3
    final = {o["label"]: o["position_m"] for o in sim.object_positions()}
    np.testing.assert_allclose(final["cube"][:2], moved, atol=1e-3)
    sim.step(int(0.5 / sim.cfg.timestep_s))
    assert len([e for e in sim.monitor.events if e["event"].startswith("inject_nudge")]) == 1   # once


def test_inject_nudge_is_skipped_once_the_gripper_is_closed():
    cube = SceneObject("cube", "box", (0.25, 0.1), (0.045, 0.045, 0.045))
    inject = InjectConfig(events=("nudge",), trigger="command", delay_s=0.2)
    sim = TwinSim(one_object_scene(cube), TwinConfig(noise=False, inject=inject))
    sim.settle(0.3)
    sim.command(sim.q, gripper=GRIPPER_CLOSE)
    sim.step(int(0.3 / sim.cfg.timestep_s))
    assert [e["event"] for e in sim.monitor.events] == ["close_empty", "inject_nudge_skipped"]


def test_sensors_render_the_same_world_from_a_snapshot():
    scene = generate_scene(np.random.default_rng(5), density="heavy")
    sim = TwinSim(scene, TwinConfig(noise=False))
    sim.settle(0.2)
    move_to(sim, ik([0.25, 0.05, 0.15]))
    snap = sim.snapshot()
    np.testing.assert_array_equal(sim.render_depth(snap), sim.render_depth())
    live = sim.detections()
    assert [(d.label, d.position_m.tolist()) for d in sim.detections(snap)] == \
        [(d.label, d.position_m.tolist()) for d in live]
    # The snapshot is a copy: physics going on does not change it.
    before = snap.geom_xpos.copy()
    sim.command(ik([0.2, -0.1, 0.2]))
    sim.step(200)
    np.testing.assert_array_equal(snap.geom_xpos, before)


def test_oracle_detections_carry_the_painted_colour_over_lcm():
    scene = generate_scene(np.random.default_rng(11), density="medium")
    sim = TwinSim(scene, TwinConfig(noise=False, seed=4))
    dets = sim.detections()
    assert len(dets) == len(scene.objects), "every object, hidden or not"
    assert [d.colour for d in dets] == sim.object_colors
    from pathformer.sim import lcm_types, messages
    back = lcm_types.load().detections_t.decode(messages.detections(dets, utime=1).encode())
    assert [e.colour for e in back.detections] == sim.object_colors
    assert set(sim.object_colors) <= set(COLORS)


def test_detections_are_the_scene_objects_with_small_noise():
    scene = generate_scene(np.random.default_rng(11), density="light")
    sim = TwinSim(scene, TwinConfig(noise=True, seed=2))
    sim.settle(0.3)
    dets = sim.detections()
    assert 1 <= len(dets) <= len(scene.objects)
    by_label = {o.label: o for o in scene.objects}
    for d in dets:
        o = by_label[d.label]
        assert np.hypot(d.position_m[0] - o.centre_m[0], d.position_m[1] - o.centre_m[1]) < 0.02
        assert d.size_m[2] == pytest.approx(o.height_m, abs=0.01)
        assert 0.0 <= d.confidence <= 1.0


def test_twin_cli_help_and_dump_config(capsys):
    from pathformer.sim import twin
    with pytest.raises(SystemExit) as e:
        twin.main(["--help"])
    assert e.value.code == 0
    assert "--monitor-out" in capsys.readouterr().out
    assert twin.main(["--dump-config"]) == 0
    assert "PATHFORMER_JOINT_STATE" in capsys.readouterr().out


def test_monitor_records_contacts_of_the_carried_object_but_not_with_the_gripper():
    cube = SceneObject("cube", "box", (0.25, 0.12), (0.045, 0.045, 0.045))
    low_box = SceneObject("box", "box", (0.25, -0.05), (0.1, 0.1, 0.06))
    sim = TwinSim(Scene("custom", (cube, low_box)), TwinConfig(noise=False))
    sim.settle(0.3)
    move_to(sim, ik([0.25, 0.12, 0.05]))
    sim.command(sim.q_target, gripper=GRIPPER_CLOSE)
    assert sim.held == 0
    move_to(sim, ik([0.25, -0.05, 0.05]))        # drag the cube through the low box
    s = sim.monitor.summary()
    assert s["carried_object_contacts"]["count"] >= 1
    assert any("obj1_box" in k for k in s["carried_object_contacts"]["pairs"])
    assert s["collisions"]["count"] == 0, s["collisions"]   # the gripper (25 mm above the TCP) clears it
