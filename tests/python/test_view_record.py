"""Recordings of the bus (MCAP, JSON with JSON schemas from the LCM types): lossless round trip,
readable with their schemas by the `mcap` library, cut-short files read up to the damage; the
Foxglove standard topics beside them, decoded with the protobuf schemas the file carries."""
import collections
import json

import jsonschema
import numpy as np
import pytest

from pathformer import robot
from pathformer.sim import lcm_types, messages
from pathformer.sim.config import load_config
from pathformer.view import foxglove_std, lcm_json, record
from pathformer.view.state import ViewState


CAMERA_Q = [float(np.sin(np.pi / 12)), 0.0, 0.0, float(np.cos(np.pi / 12))]


@pytest.fixture(scope="module")
def t():
    return lcm_types.load()


def _samples(t):
    """One message of every channel's type, with variable-length, nested, byte and string fields."""
    rng = np.random.default_rng(3)
    T = np.eye(4)
    T[:3, 3] = (0.31, -0.12, 0.55)              # T_base_camera: a translation and a 30 deg turn about x
    depth = rng.integers(0, 2000, (24, 32)).astype(np.uint16)
    colour = rng.integers(0, 255, (24, 32, 3)).astype(np.uint8)
    plan = t.plan_t()
    plan.utime, plan.request_id, plan.n_cells, plan.n_waypoints = 5, 9, 2, 3
    plan.cells, plan.waypoints_m, plan.phases = [[1, 2, 3], [4, 5, 6]], [[0.1, 0.2, 0.3]] * 3, ["approach", "grasp"]
    plan.used_fallback = True
    st = t.status_t()
    st.utime, st.state, st.request_id, st.result, st.error_message, st.log = 6, 2, 9, 0, "", "exécute"
    req = t.task_request_t()
    req.utime, req.request_id, req.instruction, req.target_mm, req.decoder = 7, 11, "pick cube", [1.5, 2.0, 3.0], "greedy"
    req.auth.key_id, req.auth.counter, req.auth.utime, req.auth.tag = "cmd", 4, 7, bytes(range(32))
    es = t.estop_t()
    es.utime, es.engage, es.source = 8, True, "test"
    es.auth.tag = bytes(32)
    jc = t.joint_command_t()
    jc.utime, jc.seq, jc.position_rad, jc.velocity_rad_s = 9, 3, [0.1] * 6, [0.0] * 6
    jc.auth.tag = bytes(32)
    dets = messages.detections([type("D", (), {"label": "cube", "position_m": [0.2, 0.0, 0.02], "size_m": [0.04] * 3,
                                               "confidence": 0.9})()], utime=10)
    return {
        "joint_state": messages.joint_state([0.1, -0.2, 0.3, 0, 0.5, -0.6], [0.0] * 6, True, 0.02, "cube", utime=1),
        "depth_frame": messages.depth_frame(depth, 50.0, 50.0, 16.0, 12.0, T, CAMERA_Q, utime=2,
                                            color_rgb8=colour),
        "detections": dets, "plan": plan, "status": st, "task_request": req, "estop": es, "joint_command": jc,
    }


def test_every_type_round_trips_through_json_and_validates_against_its_schema(t):
    types = load_config(None).channel_types()
    for key, m in _samples(t).items():
        name = types[key][1]
        schema = json.loads(lcm_json.json_schema(name))
        assert schema["x-lcm-fingerprint"] == getattr(t, name)._get_packed_fingerprint().hex()
        assert f"struct {name}" in schema["x-lcm-definition"]
        d = json.loads(json.dumps(lcm_json.to_json(name, m), allow_nan=False))
        jsonschema.validate(d, schema)
        assert lcm_json.from_json(name, d).encode() == m.encode(), key


def test_non_finite_numbers_are_null_and_still_rejected_on_replay(t):
    m = messages.joint_state([np.nan] * 6, [0.0] * 6, False, 0.0, "", utime=1)
    d = json.loads(json.dumps(lcm_json.to_json("joint_state_t", m), allow_nan=False))
    assert d["position_rad"] == [None] * 6
    s = ViewState()
    s.on_joint_state(lcm_json.from_json("joint_state_t", d).encode())
    assert s.counters()["joint_state"]["rejected"] == {"not_finite": 1}


def _write(tmp_path, t, n=200, depth_max_hz=1.0):
    rec = record.Recorder(tmp_path / "r.mcap", load_config(None), depth_max_hz=depth_max_hz, chunk_size=16 * 1024)
    samples = _samples(t)
    sent = []
    for i in range(n):
        key = list(samples)[i % len(samples)]
        data = samples[key].encode()
        rec.on_message(key, data, log_time_ns=1_000_000_000 + i * 10_000_000)   # 100 Hz
        sent.append((key, data))
    rec.on_message("status", b"\x00garbage", log_time_ns=1_000_000_000 + n * 10_000_000)
    sent.append(("status", b"\x00garbage"))
    rec.close()
    return rec, sent


def test_recording_round_trips_and_the_mcap_library_reads_every_channel_with_its_schema(tmp_path, t):
    from mcap.reader import make_reader
    rec, sent = _write(tmp_path, t)
    got = record.read_recording(tmp_path / "r.mcap")
    assert got.complete and got.problem == "" and got.bad_messages == 0
    # Depth decimated to 1 Hz over 2 s of traffic; everything else, garbage included, byte for byte.
    expect = [(k, d) for k, d in sent if k != "depth_frame"]
    assert [(k, d) for _, k, d in got.messages if k != "depth_frame"] == expect
    depth = [d for _, k, d in got.messages if k == "depth_frame"]
    assert len(depth) == 2 and depth[0] == _samples(t)["depth_frame"].encode()
    assert rec.counts["depth_frame"]["skipped"] == 25 - 2 and rec.counts["status"]["undecodable"] == 1
    counts = json.loads(got.metadata[record.RECORDING_METADATA]["counts"])
    assert counts == rec.counts
    with open(tmp_path / "r.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert len(summary.channels) == 2 * len(record.channel_types(load_config(None))) + len(foxglove_std.topics())
        assert all(c.schema_id in summary.schemas for c in summary.channels.values())
        n = 0
        for schema, channel, msg in reader.iter_messages():
            if channel.topic in foxglove_std.topics():
                continue                     # protobuf: the next test
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            jsonschema.validate(json.loads(msg.data), json.loads(schema.data))
            n += 1
        assert n == len(got.messages)
    topics = {c.topic for c in summary.channels.values()}
    assert load_config(None).channels.joint_state in topics


def test_recording_carries_the_foxglove_standard_topics_each_read_back_with_its_schema(tmp_path, t):
    from mcap.reader import make_reader
    rec, _sent = _write(tmp_path, t)
    samples = _samples(t)
    got = collections.defaultdict(list)
    with open(tmp_path / "r.mcap", "rb") as f:
        for schema, channel, msg in make_reader(f).iter_messages():
            if channel.topic not in foxglove_std.topics():
                continue
            assert schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
            assert schema.name == foxglove_std.topics()[channel.topic].get_schema().name
            got[channel.topic].append(foxglove_std.protobuf_class(schema.name, schema.data).FromString(msg.data))
    assert set(got) == set(foxglove_std.topics()) and sum(map(len, got.values())) == sum(rec.std_counts.values())
    # The arm: every <visual> of the URDF (8 cylinders, the gripper's box) at the recorded joint state;
    # the gripper box sits 22.5 mm above the gripper flange, i.e. 47.5 mm behind the TCP along its z.
    q = np.array(samples["joint_state"].position_rad)
    T_tcp = robot.forward_kinematics(robot.load_chain(), q[None])[0][0]
    arm = got[foxglove_std.ARM_TOPIC][0].entities[0]
    assert arm.frame_id == "base" and (len(arm.cylinders), len(arm.cubes)) == (8, 1)
    box = arm.cubes[0].pose.position
    assert np.allclose([box.x, box.y, box.z], T_tcp[:3, :3] @ [0, 0, 0.0225 - 0.07] + T_tcp[:3, 3], atol=1e-9)
    tfs = {m.child_frame_id: m for m in got[foxglove_std.TF_TOPIC]}
    tcp = tfs["tcp"].translation
    assert np.allclose([tcp.x, tcp.y, tcp.z], T_tcp[:3, 3], atol=1e-12)
    # The camera frame is the depth frame's extrinsics; its cloud is in the base frame.
    cam = tfs["camera"]
    assert cam.parent_frame_id == "base"
    assert [cam.translation.x, cam.translation.y, cam.translation.z] == samples["depth_frame"].T_base_camera_position_m
    assert np.allclose([cam.rotation.x, cam.rotation.y, cam.rotation.z, cam.rotation.w], CAMERA_Q)
    cloud = got[foxglove_std.CLOUD_TOPIC][0]
    assert cloud.frame_id == "base" and cloud.point_stride == 16 and [f.name for f in cloud.fields][:3] == ["x", "y", "z"]
    m, z = messages.decode_depth_frame(samples["depth_frame"].encode())
    from pathformer.view.state import ViewConfig, depth_points
    pts, rgb = depth_points(m, z, messages.color_of(m), foxglove_std.RECORDING_CLOUD_STRIDE_PX,
                            ViewConfig().depth_max_range_m)
    packed = np.frombuffer(cloud.data, dtype=[("p", "<f4", 3), ("c", "u1", 4)])
    assert len(packed) == len(pts) > 0 and np.array_equal(packed["p"], pts) and np.array_equal(packed["c"][:, :3], rgb)
    assert len(got[foxglove_std.CLOUD_TOPIC]) == rec.counts["depth_frame"]["recorded"]   # one cloud per frame kept
    # Detections: one box and one label per detection.
    dets = got[foxglove_std.DETECTIONS_TOPIC][0].entities[0]
    assert len(dets.cubes) == len(dets.texts) == samples["detections"].n_detections == 1
    assert dets.texts[0].text == "cube 0.90" and dets.cubes[0].size.x == pytest.approx(0.04)
    # The plan's waypoints as a line strip; the status line as a log line; the e-stop.
    line = got[foxglove_std.PLAN_TOPIC][0].entities[0].lines[0]
    assert [[p.x, p.y, p.z] for p in line.points] == samples["plan"].waypoints_m
    logs = [(lg.level, lg.message) for lg in got[foxglove_std.LOG_TOPIC]]
    info = foxglove_std.protobuf_class("foxglove.Log", foxglove_std.topics()[foxglove_std.LOG_TOPIC].get_schema().data)
    assert (info.INFO, "exécute") in logs and (info.WARNING, "e-stop engage from test") in logs
    assert sum(1 for _, text in logs if text == "exécute") == 1      # a repeated status line is logged once
    back = record.read_recording(tmp_path / "r.mcap")      # the page's replay skips the derived topics
    assert back.unknown_topics == 0 and json.loads(back.metadata[record.RECORDING_METADATA]["standard_counts"]) == rec.std_counts


@pytest.mark.parametrize("keep", [0.97, 0.6, 0.3, 0.05])
def test_a_recording_cut_short_reads_up_to_the_damage_and_says_so(tmp_path, t, keep):
    _write(tmp_path, t, n=600)
    full = record.read_recording(tmp_path / "r.mcap")
    data = (tmp_path / "r.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:int(len(data) * keep)])
    got = record.read_recording(cut)                              # never raises
    assert not got.complete and got.problem and "CUT SHORT" in got.summary()
    assert got.messages == full.messages[:len(got.messages)]      # a prefix, nothing invented
    if keep >= 0.6:
        assert len(got.messages) > 0.3 * len(full.messages)      # the completed chunks still play


def test_garbage_and_an_empty_file_are_reported_not_raised(tmp_path):
    for name, data in (("empty.mcap", b""), ("junk.mcap", b"not an mcap file at all" * 10)):
        p = tmp_path / name
        p.write_bytes(data)
        got = record.read_recording(p)
        assert not got.complete and got.messages == [] and got.problem
