"""pathformer-view as a server, in process (an in-memory LCM bus, real viser and foxglove servers,
real WebSocket clients): replay of a recording and of one cut short, malformed bus traffic, a
client that drops its connection mid-stream, and the Foxglove bridge's messages with schemas."""
import asyncio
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
from pathformer.view import lcm_json, record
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
    ch = load_config(None).channels
    rec = record.Recorder(path, ch, chunk_size=4096)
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


async def _foxglove_client(port, on_subscribed, want):
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        channels, got = {}, []
        end = time.monotonic() + 20
        while time.monotonic() < end and len(got) < want:
            m = await asyncio.wait_for(ws.recv(), 20)
            if isinstance(m, str):
                j = json.loads(m)
                if j.get("op") == "advertise":
                    for c in j["channels"]:
                        channels[c["id"]] = c
                    subs = [{"id": i + 1, "channelId": cid} for i, cid in enumerate(sorted(channels))]
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                    await asyncio.sleep(0.3)
                    on_subscribed()
            elif m[0] == 1:            # message data: op, subscription id, log time, payload
                sub_id, _t = struct.unpack_from("<IQ", m, 1)
                got.append((sub_id, m[13:]))
        return channels, got


def test_foxglove_bridge_publishes_the_bus_with_schemas(serve):
    v = serve(lcm_url="memq://", foxglove_port=0)
    ch = load_config(None).channels
    sent = [_js(i) for i in range(5)]

    def publish():
        for d in sent:
            v.lc.publish(ch.joint_state, d)
        v.lc.publish(ch.status, b"\x00garbage")
    channels, got = asyncio.run(_foxglove_client(v.bridge.port, publish, want=6))
    by_topic = {c["topic"]: c for c in channels.values()}
    js = by_topic[ch.joint_state]
    assert js["encoding"] == "json" and js["schemaEncoding"] == "jsonschema"
    assert js["schemaName"] == "pathformer_lcm.joint_state_t"
    schema = json.loads(js["schema"])
    assert schema["x-lcm-fingerprint"] == lcm_types.load().joint_state_t._get_packed_fingerprint().hex()
    assert len(by_topic) == 2 * len(record.channel_types(ch))   # each channel and its undecodable twin
    subs = {i + 1: channels[cid] for i, cid in enumerate(sorted(channels))}
    js_msgs = [json.loads(p) for s, p in got if subs[s]["topic"] == ch.joint_state]
    for d in js_msgs:
        jsonschema.validate(d, schema)
    assert [lcm_json.from_json("joint_state_t", d).encode() for d in js_msgs] == sent
    raw = [json.loads(p) for s, p in got if subs[s]["topic"] == ch.status + record.UNDECODABLE_SUFFIX]
    assert len(raw) == 1 and raw[0]["data"] and "ValueError" in raw[0]["error"]
