"""The bus contract on the Python side: channel config, generated types, message validation."""
import math

import numpy as np
import pytest

from pathformer import auth
from pathformer.sim import lcm_types, messages
from pathformer.sim.config import DEFAULT_CONFIG_PATH, LcmConfig, load_config


def test_config_file_equals_the_loader_defaults_and_keeps_traffic_on_the_host():
    cfg = load_config(DEFAULT_CONFIG_PATH)
    assert cfg == LcmConfig()
    assert cfg.lcm_url.startswith("udpm://") and "ttl=0" in cfg.lcm_url
    assert cfg.watchdog.joint_state_timeout_ms == 100.0
    assert cfg.rates.joint_state_hz >= 100.0


def test_config_rejects_typos_and_bad_values(tmp_path):
    p = tmp_path / "c.yaml"
    for text, needle in [("channels: {joint_stat: X}\n", "unknown keys"),
                         ("rates: {servo_hz: -1}\n", "servo_hz"),
                         ("queue: {length: 0}\n", "length"),
                         ("lcm_url: nowhere\n", "lcm_url"),
                         ("channels: {plan: A, status: A}\n", "share"),
                         ("bogus: 1\n", "unknown keys"),
                         ("rates: [1, 2]\n", "mapping")]:
        p.write_text(text)
        with pytest.raises(ValueError, match=needle):
            load_config(p)
    p.write_text("rates: {depth_hz: 5}\n")          # partial files take the defaults elsewhere
    cfg = load_config(p)
    assert cfg.rates.depth_hz == 5.0 and cfg.channels == LcmConfig().channels
    with pytest.raises(ValueError, match="cannot read"):
        load_config(tmp_path / "missing.yaml")


def test_every_channel_names_its_lcm_type_and_each_is_a_struct_of_proto_lcm(tmp_path):
    cfg = load_config(DEFAULT_CONFIG_PATH)
    raw = __import__("yaml").safe_load(DEFAULT_CONFIG_PATH.read_text())["channels"]
    t = lcm_types.load()
    for key, (name, type_name) in cfg.channel_types().items():
        assert raw[key] == {"name": name, "type": type_name}          # stated in the file, not derived
        f = lcm_types.PROTO_DIR / f"{type_name}.lcm"
        assert f"struct {type_name}" in f.read_text() and hasattr(t, type_name), key
    assert cfg.types.perceived == "detections_t"                       # not `<key>_t`
    p = tmp_path / "c.yaml"
    p.write_text(cfg.to_yaml())
    assert load_config(p) == cfg                                        # the dump reads back
    p.write_text("channels: {plan: MY_PLAN}\n")                        # an override's short form keeps the type
    assert load_config(p).channel_types()["plan"] == ("MY_PLAN", "plan_t")
    for text, needle in [("channels: {plan: {name: P, type: status_t}}\n", "Python codecs carry 'plan_t'"),
                         ("channels: {plan: {name: P, type: plan}}\n", "no LCM type 'plan'"),
                         ("channels: {plan: {name: P, typ: plan_t}}\n", "unknown keys"),
                         ("channels: {plan: {name: '', type: plan_t}}\n", "non-empty string"),
                         ("channels: {plann: {name: P, type: plan_t}}\n", "unknown keys")]:
        p.write_text(text)
        with pytest.raises(ValueError, match=needle):
            load_config(p)


def test_generated_types_are_importable_and_regenerate_into_a_fresh_cache(tmp_path, monkeypatch):
    t = lcm_types.load()
    names = {f.stem for f in lcm_types.lcm_files()}
    assert names == {"depth_frame_t", "joint_state_t", "joint_command_t", "task_request_t", "detection_t",
                     "detections_t", "plan_t", "status_t", "estop_t", "auth_t"}
    for n in names:
        assert hasattr(t, n)
    out = lcm_types.generate(tmp_path / "gen")
    assert (out / "pathformer_lcm" / "plan_t.py").exists()
    monkeypatch.setenv("PATHFORMER_LCM_PY", str(tmp_path / "nothing_here"))
    with pytest.raises(RuntimeError, match="PATHFORMER_LCM_PY"):
        lcm_types.types_dir()


def _command(seq=1, **over):
    t = lcm_types.load()
    c = t.joint_command_t()
    c.utime, c.seq = 10, seq
    c.position_rad, c.velocity_rad_s, c.gripper = [0.1] * 6, [0.0] * 6, t.joint_command_t.GRIPPER_CLOSE
    for k, v in over.items():
        setattr(c, k, v)
    return auth.unsigned(c).encode()


def test_joint_command_validation():
    msg, pos, vel = messages.decode_joint_command(_command())
    assert msg.seq == 1 and np.allclose(pos, 0.1) and msg.gripper == 2
    cases = [(_command(position_rad=[math.nan] + [0.0] * 5), "not_finite"),
             (_command(velocity_rad_s=[math.inf] + [0.0] * 5), "not_finite"),
             (_command(position_rad=[50.0] + [0.0] * 5), "out_of_bounds"),
             (_command(gripper=5), "bad_enum"),
             (_command(seq=-3), "negative_time_or_seq"),
             (_command()[:-1], "malformed"),
             (_command() + b"x", "malformed"),
             (auth.unsigned(lcm_types.load().estop_t()).encode(), "wrong_type"),
             (b"", "wrong_type")]
    for data, reason in cases:
        with pytest.raises(messages.MessageRejected) as e:
            messages.decode_joint_command(data)
        assert e.value.reason == reason, (reason, str(e.value))
    with pytest.raises(messages.MessageRejected) as e:
        messages.decode_joint_command(_command(seq=4), last_seq=4)
    assert e.value.reason == "stale_seq"


def test_depth_frame_round_trip_and_invariants():
    depth = (np.arange(12, dtype=np.uint16).reshape(3, 4) * 100).astype("<u2")
    T = np.eye(4)
    T[:3, 3] = (0.5, 0.0, 1.0)
    m = messages.depth_frame(depth, 100.0, 100.0, 1.5, 1.0, T, [0, 0, 0, 1], utime=5)
    msg, z = messages.decode_depth_frame(m.encode())
    assert (msg.width, msg.height, msg.data_size) == (4, 3, 24)
    np.testing.assert_allclose(z, depth / 1000.0, atol=1e-7)
    bad = messages.depth_frame(depth, 100.0, 100.0, 1.5, 1.0, T, [0, 0, 0, 1])
    bad.data_size = 20
    bad.data = bad.data[:20]
    with pytest.raises(messages.MessageRejected):
        messages.decode_depth_frame(bad.encode())
    bad = messages.depth_frame(depth, 100.0, 100.0, 1.5, 1.0, T, [0, 0, 0, 1])
    bad.encoding = 3
    with pytest.raises(messages.MessageRejected, match="encoding"):
        messages.decode_depth_frame(bad.encode())


def test_plan_and_estop_decoding():
    t = lcm_types.load()
    p = t.plan_t()
    p.request_id, p.n_cells, p.cells, p.phases = 1, 2, [(10, 0, 5), (10, 0, 6)], ["a", "a"]
    p.n_waypoints, p.waypoints_m = 2, [(0.2, 0.0, 0.1), (0.2, 0.0, 0.12)]
    _, w = messages.decode_plan(p.encode())
    assert w.shape == (2, 3)
    p.waypoints_m = [(0.2, math.nan, 0.1), (0.2, 0.0, 0.12)]
    with pytest.raises(messages.MessageRejected, match="not_finite"):
        messages.decode_plan(p.encode())
    e = t.estop_t()
    e.engage, e.source = True, "test"
    assert messages.decode_estop(auth.unsigned(e).encode()).engage


def test_depth_frame_aligned_colour_round_trip_and_invariants():
    depth = (np.arange(12, dtype=np.uint16).reshape(3, 4) * 100).astype("<u2")
    rgb = (np.arange(36, dtype=np.uint8).reshape(3, 4, 3) * 7).astype(np.uint8)
    T = np.eye(4)
    m = messages.depth_frame(depth, 100.0, 100.0, 1.5, 1.0, T, [0, 0, 0, 1], utime=5, color_rgb8=rgb)
    msg, z = messages.decode_depth_frame(m.encode())
    assert msg.color_data_size == 36
    np.testing.assert_array_equal(messages.color_of(msg), rgb)
    none, _ = messages.decode_depth_frame(messages.depth_frame(depth, 100.0, 100.0, 1.5, 1.0, T, [0, 0, 0, 1]).encode())
    assert messages.color_of(none) is None
    with pytest.raises(ValueError, match="aligned"):
        messages.depth_frame(depth, 100.0, 100.0, 1.5, 1.0, T, [0, 0, 0, 1], color_rgb8=rgb[:2])
    bad = messages.depth_frame(depth, 100.0, 100.0, 1.5, 1.0, T, [0, 0, 0, 1], color_rgb8=rgb)
    bad.color_data = bad.color_data[:30]
    bad.color_data_size = 30
    with pytest.raises(messages.MessageRejected):
        messages.decode_depth_frame(bad.encode())
    bad = messages.depth_frame(depth, 100.0, 100.0, 1.5, 1.0, T, [0, 0, 0, 1], color_rgb8=rgb)
    bad.color_encoding = 2
    with pytest.raises(messages.MessageRejected, match="color_encoding"):
        messages.decode_depth_frame(bad.encode())
