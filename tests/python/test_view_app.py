"""pathformer-view as a server, in process (an in-memory LCM bus, real viser and foxglove servers,
real WebSocket clients): replay of a recording and of one cut short, malformed bus traffic, a
client that drops its connection mid-stream, and the Foxglove bridge's messages with schemas."""
import asyncio
import collections
import json
import socket
import struct
import threading
import time

import jsonschema
import msgspec
import numpy as np
import pytest
import websockets

from pathformer.sim import lcm_types, messages
from pathformer.sim.config import load_config
from pathformer.view import foxglove_std, lcm_json, record
from pathformer.view.app import View


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(pred, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return False


def _js(i):
    q = [0.01 * i, -0.2, 0.3, 0.0, 0.5, -0.6]
    return messages.joint_state(q, [0.0] * 6, False, 0.03, "", utime=1_000_000 + i).encode()


@pytest.fixture()
def serve():
    views = []

    def start(**kw):
        v = View("127.0.0.1", _free_port(), kw.pop("key_id", None), **kw)
        th = threading.Thread(target=v.run, daemon=True)
        th.start()
        views.append((v, th))
        return v
    yield start
    for v, th in views:
        v.stop = True
        th.join(timeout=10)


def _recording(path, n=300, cut=None):
    rec = record.Recorder(path, load_config(None), chunk_size=4096)
    for i in range(n):                                   # 3 s of joint states at 100 Hz
        rec.on_message("joint_state", _js(i), log_time_ns=10**18 + i * 10**7)
    rec.on_message("status", b"\x00garbage", log_time_ns=10**18 + n * 10**7)
    rec.close()
    if cut is not None:
        data = path.read_bytes()
        path.write_bytes(data[:int(len(data) * cut)])
    return path


def test_replay_plays_the_recording_into_the_page_and_seeks(tmp_path, serve):
    v = serve(replay=_recording(tmp_path / "r.mcap"))
    time.sleep(0.3)
    assert v.player.idx == 0 and not v.player.playing     # waits for the first page
    v.player.speed = 4.0
    v.player.start_once()
    assert _wait(lambda: v.player.at_end)
    assert v.state.js_utime == 1_000_000 + 299 and np.isclose(v.state.q_measured[0], 2.99)
    assert v.state.counters()["status"]["rejected"]       # the recorded garbage is rejected again
    assert _wait(lambda: "utime=1000299" in v.md_arm.content and "end of recording" in v.md_replay.content)
    assert v.commander is None and v.lc is None           # a replay never touches the bus
    v.player.seek(1.0)
    assert _wait(lambda: v.state.js_utime == 1_000_000 + 100)
    assert _wait(lambda: "utime=1000100" in v.md_arm.content)


def test_replay_of_a_recording_cut_short_says_so_and_plays_what_is_readable(tmp_path, serve):
    full = record.read_recording(_recording(tmp_path / "full.mcap"))
    v = serve(replay=_recording(tmp_path / "cut.mcap", cut=0.25))
    n = len(v.recording.messages)
    assert 0 < n < len(full.messages) and not v.recording.complete
    assert "**CUT SHORT**" in v.md_replay.content
    v.player.speed = 4.0
    v.player.start_once()
    assert _wait(lambda: v.player.at_end)
    assert v.state.js_utime == messages._decode(lcm_types.load().joint_state_t, v.recording.messages[-1][2]).utime


# What the page sends first: viser counts a client as connected from its first camera pose.
CAMERA = msgspec.msgpack.encode({"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [1.0, 0.0, 0.5],
                                 "fov": 1.0, "near": 0.01, "far": 100.0, "image_height": 600, "image_width": 960,
                                 "look_at": [0.0, 0.0, 0.0], "up_direction": [0.0, 0.0, 1.0]})


async def _viser_client(port, n_messages, abort):
    import viser
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"],
                                  max_size=None) as ws:
        await ws.send(CAMERA)
        got = 0
        while got < n_messages:
            await asyncio.wait_for(ws.recv(), 20)
            got += 1
        if abort:
            ws.transport.abort()       # no close handshake: a browser killed or its network gone
        return got


def test_bad_bus_traffic_and_a_client_dropping_mid_stream_are_shown_and_the_view_keeps_serving(tmp_path, serve):
    v = serve(lcm_url="memq://", record=tmp_path / "live.mcap")
    ch = load_config(None).channels
    stop = []

    def stream():                   # joint states at ~200 Hz for as long as the test runs
        i = 0
        while not stop:
            v.lc.publish(ch.joint_state, _js(i % 1000))
            i += 1
            time.sleep(0.005)
    th = threading.Thread(target=stream, daemon=True)
    th.start()
    try:
        for data in (b"\x00garbage", _js(1)[:-5], b""):
            v.lc.publish(ch.status, data)
        assert _wait(lambda: v.state.rejected_total() >= 3 and "3 rejected" in v.md_status.content)
        assert asyncio.run(_viser_client(v.server.get_port(), 20, abort=True)) == 20
        assert _wait(lambda: v.clients["disconnected"] == 1 and "1 disconnected" in v.md_bus.content)
        n0 = v.state.counters()["joint_state"]["accepted"]
        assert asyncio.run(_viser_client(v.server.get_port(), 20, abort=False)) == 20   # still serving
        assert _wait(lambda: v.state.counters()["joint_state"]["accepted"] > n0 + 50)
    finally:
        stop.append(1)
        th.join(timeout=2)
    v.stop = True
    assert _wait(lambda: v.recorder.closed)
    got = record.read_recording(tmp_path / "live.mcap")
    assert got.complete and sum(1 for _, k, _d in got.messages if k == "status") == 3   # garbage kept raw


async def _foxglove_collect(port, on_subscribed, done, timeout_s=30.0):
    """A real Foxglove WebSocket client: subscribes to every advertised channel, then collects
    (channel, payload) until done(collected) or the timeout."""
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        channels, subs, got = {}, {}, []
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and not done(got):
            try:
                m = await asyncio.wait_for(ws.recv(), max(0.05, end - time.monotonic()))
            except asyncio.TimeoutError:
                break
            if isinstance(m, str):
                j = json.loads(m)
                if j.get("op") == "advertise":
                    new = [c for c in j["channels"] if c["id"] not in channels]
                    for c in new:
                        channels[c["id"]] = c
                    req = [{"id": len(subs) + i + 1, "channelId": c["id"]} for i, c in enumerate(new)]
                    subs.update({r["id"]: channels[r["channelId"]] for r in req})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": req}))
                    await asyncio.sleep(0.3)
                    await asyncio.get_running_loop().run_in_executor(None, on_subscribed)
            elif m[0] == 1:            # message data: op, subscription id, log time, payload
                sub_id, _t = struct.unpack_from("<IQ", m, 1)
                got.append((subs[sub_id], m[13:]))
        return channels, got


def test_foxglove_bridge_publishes_the_bus_with_schemas(serve):
    v = serve(lcm_url="memq://", foxglove_port=0)
    ch = load_config(None).channels
    sent = [_js(i) for i in range(5)]

    def publish():
        for d in sent:
            v.lc.publish(ch.joint_state, d)
        v.lc.publish(ch.status, b"\x00garbage")
    def done(got):
        return sum(1 for c, _ in got if c["topic"] in (ch.joint_state, ch.status + record.UNDECODABLE_SUFFIX)) >= 6
    channels, got = asyncio.run(_foxglove_collect(v.bridge.port, publish, done))
    by_topic = {c["topic"]: c for c in channels.values()}
    js = by_topic[ch.joint_state]
    assert js["encoding"] == "json" and js["schemaEncoding"] == "jsonschema"
    assert js["schemaName"] == "pathformer_lcm.joint_state_t"
    schema = json.loads(js["schema"])
    assert schema["x-lcm-fingerprint"] == lcm_types.load().joint_state_t._get_packed_fingerprint().hex()
    # each channel and its undecodable twin, and the standard topics
    assert len(by_topic) == 2 * len(record.channel_types(load_config(None))) + len(foxglove_std.topics())
    js_msgs = [json.loads(p) for c, p in got if c["topic"] == ch.joint_state]
    for d in js_msgs:
        jsonschema.validate(d, schema)
    assert [lcm_json.from_json("joint_state_t", d).encode() for d in js_msgs] == sent
    raw = [json.loads(p) for c, p in got if c["topic"] == ch.status + record.UNDECODABLE_SUFFIX]
    assert len(raw) == 1 and raw[0]["data"] and "ValueError" in raw[0]["error"]


def test_foxglove_bridge_publishes_the_standard_schemas_a_client_decodes_with_what_is_advertised(serve):
    """SceneUpdate (arm, detections, plan, TCP trail), PointCloud, FrameTransform and Log, each
    decoded with the protobuf schema the server advertised, and checked against what went on the bus."""
    import base64

    from pathformer import robot
    v = serve(lcm_url="memq://", foxglove_port=0)
    cfg = load_config(None)
    ch = cfg.channels
    t = lcm_types.load()
    qs = [np.array([0.1 + 0.05 * i, -0.2, 0.3, 0.0, 0.5, -0.6]) for i in range(12)]
    T_cam = np.eye(4)
    T_cam[:3, 3] = (0.42, 0.05, 0.61)
    q_cam = [0.0, float(np.sin(0.3)), 0.0, float(np.cos(0.3))]
    depth = np.full((48, 64), 900, np.uint16)
    found = [type("D", (), {"label": lbl, "position_m": [0.2 + 0.1 * i, 0.0, 0.02], "size_m": [0.04, 0.05, 0.06],
                            "confidence": c})() for i, (lbl, c) in enumerate((("cube", 0.91), ("phone", 0.77),
                                                                             ("box", 0.55)))]
    plan = t.plan_t()
    plan.utime, plan.request_id, plan.n_cells, plan.n_waypoints = 5, 9, 0, 3
    plan.cells, plan.waypoints_m, plan.phases = [], [[0.2, 0.0, 0.1], [0.25, 0.05, 0.1], [0.3, 0.1, 0.05]], []
    st = t.status_t()
    st.utime, st.state, st.request_id, st.result, st.error_message, st.log = 6, 2, 9, 0, "", "executing: 3 waypoints"
    es = t.estop_t()
    es.utime, es.engage, es.source = 8, True, "operator"
    es.auth.tag = bytes(32)

    def publish():
        for i, q in enumerate(qs):                 # 0.6 s of motion: several arm updates, a trail
            v.lc.publish(ch.joint_state, messages.joint_state(q, [0.0] * 6, False, 0.03, "", utime=2_000_000 + i).encode())
            time.sleep(0.06)
        v.lc.publish(ch.depth_frame, messages.depth_frame(depth, 60.0, 60.0, 32.0, 24.0, T_cam, q_cam, utime=7).encode())
        v.lc.publish(ch.detections, messages.detections(found, utime=8).encode())
        v.lc.publish(ch.plan, plan.encode())
        v.lc.publish(ch.status, st.encode())
        v.lc.publish(ch.status, st.encode())       # a repeated line: logged once
        v.lc.publish(ch.estop, es.encode())
        v.lc.publish(ch.detections, b"\x00garbage")  # rejected: nothing converted, counted

    def done(got):
        return {c["topic"] for c, _ in got} >= set(foxglove_std.topics()) and \
            sum(1 for c, _ in got if c["topic"] == foxglove_std.LOG_TOPIC) >= 2
    channels, got = asyncio.run(_foxglove_collect(v.bridge.port, publish, done))
    std = {c["topic"]: c for c in channels.values() if c["topic"] in foxglove_std.topics()}
    assert set(std) == set(foxglove_std.topics())
    decoded = collections.defaultdict(list)
    for c, payload in got:
        if c["topic"] in std:
            assert c["encoding"] == "protobuf" and c["schemaEncoding"] == "protobuf"
            cls = foxglove_std.protobuf_class(c["schemaName"], base64.b64decode(c["schema"]))
            decoded[c["topic"]].append(cls.FromString(payload))
    assert set(decoded) == set(foxglove_std.topics())
    chain = robot.load_chain()
    # The arm at a joint state that was on the bus (its utime in the entity's metadata), the TCP
    # transform at the forward kinematics of that state.
    arm = decoded[foxglove_std.ARM_TOPIC][-1].entities[0]
    meta = {kv.key: kv.value for kv in arm.metadata}
    q = qs[int(meta["utime"]) - 2_000_000]
    assert (len(arm.cylinders), len(arm.cubes)) == (8, 1) and len(decoded[foxglove_std.ARM_TOPIC]) >= 2
    T_tcp = robot.forward_kinematics(chain, q[None])[0][0]
    box = arm.cubes[0].pose.position
    assert np.allclose([box.x, box.y, box.z], T_tcp[:3, :3] @ [0, 0, 0.0225 - 0.07] + T_tcp[:3, 3], atol=1e-9)
    tcp = [m for m in decoded[foxglove_std.TF_TOPIC] if m.child_frame_id == "tcp"]
    by_utime = {m.timestamp.seconds * 10**6 + m.timestamp.nanos // 1000: m for m in tcp}
    for utime, m in by_utime.items():
        T = robot.forward_kinematics(chain, qs[utime - 2_000_000][None])[0][0]
        assert np.allclose([m.translation.x, m.translation.y, m.translation.z], T[:3, 3], atol=1e-12)
    # The camera transform equals the frame's extrinsics; the cloud has every 4th pixel, in base.
    cam = [m for m in decoded[foxglove_std.TF_TOPIC] if m.child_frame_id == "camera"][-1]
    assert cam.parent_frame_id == "base"
    assert np.allclose([cam.translation.x, cam.translation.y, cam.translation.z], T_cam[:3, 3], atol=1e-12)
    assert np.allclose([cam.rotation.x, cam.rotation.y, cam.rotation.z, cam.rotation.w], q_cam, atol=1e-12)
    cloud = decoded[foxglove_std.CLOUD_TOPIC][-1]
    assert cloud.frame_id == "base" and len(cloud.data) == cloud.point_stride * (48 // 4) * (64 // 4)
    p = np.frombuffer(cloud.data, dtype=[("p", "<f4", 3), ("c", "u1", 4)])["p"]
    # A pixel at the principal point, 0.9 m deep, lies 0.9 m along the camera's z axis from it.
    R_cam = _rot_xyzw(q_cam)
    assert np.allclose(p[(24 // 4) * (64 // 4) + 32 // 4], T_cam[:3, 3] + R_cam[:, 2] * 0.9, atol=1e-5)
    # Detections: as many boxes (and labels) as detections on the bus, the garbage after them ignored.
    dets = decoded[foxglove_std.DETECTIONS_TOPIC][-1].entities[0]
    assert len(dets.cubes) == len(found) and [x.text for x in dets.texts] == ["cube 0.91", "phone 0.77", "box 0.55"]
    assert [(c.pose.position.x, c.size.z) for c in dets.cubes] == [(pytest.approx(0.2 + 0.1 * i), pytest.approx(0.06))
                                                                   for i in range(3)]
    # The plan as a line strip through its waypoints; the trail through the TCP positions.
    line = decoded[foxglove_std.PLAN_TOPIC][-1].entities[0].lines[0]
    assert line.type == 0 and [[pt.x, pt.y, pt.z] for pt in line.points] == plan.waypoints_m   # 0 = LINE_STRIP
    trail = max((m.entities[0] for m in decoded[foxglove_std.TRAIL_TOPIC]),
                key=lambda e: len(e.lines[0].points) if e.lines else 0)
    tcps = robot.forward_kinematics(chain, np.array(qs))[0][:, :3, 3]
    assert trail.lines and len(trail.lines[0].points) >= 2
    for pt in trail.lines[0].points:       # each trail point is the TCP of a joint state on the bus
        assert np.min(np.linalg.norm(tcps - [pt.x, pt.y, pt.z], axis=1)) < 1e-9
    # The status line as a log line (once), with its level; the e-stop as a warning.
    logs = [(m.level, m.message, m.name) for m in decoded[foxglove_std.LOG_TOPIC]]
    Log = type(decoded[foxglove_std.LOG_TOPIC][0])
    assert logs == [(Log.INFO, "executing: 3 waypoints", "pathformer_rt"), (Log.WARNING, "e-stop engage from operator", "estop")]
    assert _wait(lambda: v.bridge.std.errors == {"detections: wrong_type": 1}), v.bridge.std.errors


def _rot_xyzw(q_xyzw):
    x, y, z, w = q_xyzw
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
