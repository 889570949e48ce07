"""pathformer-xarm: its guards, config, gripper and error mapping as units, then the process against
the xArm controller stand-in through the real SDK (xarm_peer.py, inside a private network namespace)."""
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pathformer import auth, robot
from pathformer.adapters import real_config
from pathformer.adapters.xarm_errors import describe_error, describe_warning
from pathformer.adapters.xarm_freshness import Freshness, InFlight
from pathformer.adapters.xarm_gripper import GRIPPER_CLOSE, GRIPPER_OPEN, GripperModel
from pathformer.adapters.xarm_guards import CommandGuard, Rejected, make_verifiers
from pathformer.sim import config as simcfg, lcm_types

from test_sim_lcm import run_in_private_netns

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


@pytest.fixture(scope="module")
def module_keys(tmp_path_factory):
    """This module's own key dir (daemon, cmd, test), made by the key tool as an operator would."""
    import subprocess
    d = tmp_path_factory.mktemp("keys")
    subprocess.run([sys.executable, "-m", "pathformer.auth", "ensure", "daemon", "cmd", "test"],
                   cwd=REPO / "python_train", check=True, stdout=subprocess.DEVNULL,
                   env={**os.environ, "PATHFORMER_KEYS": str(d)})
    return d


@pytest.fixture(autouse=True)
def keys(module_keys, monkeypatch):
    monkeypatch.setenv("PATHFORMER_KEYS", str(module_keys))
    _SIGNERS.clear()
    return module_keys


_SIGNERS = {}


def _sign(m, channel, key_id):
    if key_id is None:
        return auth.unsigned(m).encode()
    if key_id not in _SIGNERS:
        _SIGNERS[key_id] = auth.Signer.from_key_id(key_id)
    return _SIGNERS[key_id].sign(m, channel)


def _cmd_msg(seq, q, v=None, utime=None, gripper=0, age_us=0):
    t = lcm_types.load()
    m = t.joint_command_t()
    m.utime = int(time.time() * 1e6) - age_us if utime is None else utime
    m.seq = seq
    m.position_rad = [float(x) for x in q]
    m.velocity_rad_s = [0.0] * 6 if v is None else list(v)
    m.gripper = gripper
    return m


def _cmd(seq, q, v=None, utime=None, gripper=0, age_us=0, key_id="daemon"):
    """A joint command signed as the daemon signs it (key_id None: unsigned)."""
    return _sign(_cmd_msg(seq, q, v, utime, gripper, age_us), simcfg.load_config(None).channels.joint_command, key_id)


@pytest.fixture()
def guard():
    cfg = real_config.AdapterConfig(speed_scale=0.5)
    return CommandGuard(robot.load_chain(), cfg, servo_hz=100.0)


Q_HOME = np.array([0.0, 0.2, 0.8, 0.0, 0.6, 0.0])


def _admit(g, seq, q, **kw):
    c = g.decode(_cmd(seq, q, **kw), time.monotonic())
    g.check_motion(c, Q_HOME, int(time.time() * 1e6))
    return c


def test_guard_admits_a_small_step(guard):
    _admit(guard, 1, Q_HOME)
    _admit(guard, 2, Q_HOME + 0.005)


@pytest.mark.parametrize("name,q,kw,reason", [
    ("nan", np.r_[np.nan, Q_HOME[1:]], {}, "not_finite"),
    ("far_beyond", np.r_[Q_HOME[:2], 9.0, Q_HOME[3:]], {}, "out_of_bounds"),
    ("fast_ff", Q_HOME, {"v": [2.0, 0, 0, 0, 0, 0]}, "velocity_limit"),
    ("jump", Q_HOME + np.r_[0.4, 0, 0, 0, 0, 0], {}, "start_lead_limit"),
    ("start_off_the_arm", Q_HOME + np.r_[0.08, 0, 0, 0, 0, 0], {}, "start_lead_limit"),
    ("stale", Q_HOME, {"age_us": 5_000_000}, "stale_command"),
    ("future", Q_HOME, {"age_us": -5_000_000}, "future_command"),
    ("bad_gripper", Q_HOME, {"gripper": 7}, "bad_enum"),
])
def test_guard_refuses(guard, name, q, kw, reason):
    with pytest.raises(Rejected) as e:
        _admit(guard, 1, q, **kw)
    assert e.value.reason == reason, str(e.value)


def test_guard_uses_the_urdf_limits_with_margin(guard):
    chain = robot.load_chain()
    j = 2                                     # joint3 of the URDF
    inside = Q_HOME.copy()
    inside[j] = chain.upper[j] - 0.02
    outside = Q_HOME.copy()
    outside[j] = chain.upper[j] - 0.002      # inside the URDF, but within the 0.5 deg margin
    for q in (inside, outside):
        g = CommandGuard(chain, real_config.AdapterConfig(max_lead_rad=10.0), 100.0)
        c = g.decode(_cmd(1, q), time.monotonic())
        if q is inside:
            g.check_motion(c, q, int(time.time() * 1e6))
        else:
            with pytest.raises(Rejected) as e:
                g.check_motion(c, q, int(time.time() * 1e6))
            assert e.value.reason == "joint_limit"


def test_guard_implied_velocity_between_commands(guard):
    now = int(time.time() * 1e6)
    c = guard.decode(_cmd(1, Q_HOME, utime=now), time.monotonic())
    guard.check_motion(c, Q_HOME, now)
    # 0.1 rad in 10 ms = 10 rad/s >> 0.5 x the URDF limit
    c = guard.decode(_cmd(2, Q_HOME + np.r_[0.1, 0, 0, 0, 0, 0], utime=now + 10_000), time.monotonic())
    with pytest.raises(Rejected) as e:
        guard.check_motion(c, Q_HOME, now)
    assert e.value.reason == "step_limit"


def test_guard_sequence(guard):
    _admit(guard, 5, Q_HOME)
    with pytest.raises(Rejected) as e:
        _admit(guard, 5, Q_HOME)
    assert e.value.reason == "stale_seq"
    guard.last_seq_s -= 10.0                  # a long silence: a restarted sender is a new stream
    _admit(guard, 1, Q_HOME)


def test_guard_fence():
    g = CommandGuard(robot.load_chain(), real_config.AdapterConfig(fence_upper_m=(0.45, 0.45, 0.05)), 100.0)
    with pytest.raises(Rejected) as e:
        _admit(g, 1, Q_HOME)                  # TCP well above 5 cm
    assert e.value.reason == "workspace_fence"


def test_guard_verify_hook_is_one_place():
    calls = []

    def verify(data, msg):
        calls.append(msg.seq)
        if msg.seq == 2:
            raise Rejected("bad_tag", "HMAC mismatch")
    g = CommandGuard(robot.load_chain(), real_config.AdapterConfig(), 100.0, verify=verify)
    g.decode(_cmd(1, Q_HOME), time.monotonic())
    with pytest.raises(Rejected) as e:
        g.decode(_cmd(2, Q_HOME), time.monotonic())
    assert e.value.reason == "bad_tag" and calls == [1, 2]


def test_guard_refuses_and_counts_commands_without_the_daemon_key():
    lcm_cfg = simcfg.load_config(None)
    ch = lcm_cfg.channels
    verify, verify_clear, verifiers = make_verifiers(lcm_cfg, ch.joint_command, ch.estop)
    g = CommandGuard(robot.load_chain(), real_config.AdapterConfig(), 100.0, verify=verify)
    ok = _cmd(1, Q_HOME)
    g.decode(ok, time.monotonic())
    changed = _cmd_msg(50, Q_HOME)
    _sign(changed, ch.joint_command, "daemon")
    changed.position_rad = [float(x) for x in Q_HOME + 0.01]      # changed after signing
    bad_tag = bytearray(_cmd(60, Q_HOME))
    bad_tag[-1] ^= 1                                                 # the tag is the message's last field
    other_channel = _sign(_cmd_msg(70, Q_HOME), ch.task_request, "daemon")   # signed for another channel
    cases = [(_cmd(30, Q_HOME, key_id=None), "auth_unauthenticated"),
             (_cmd(40, Q_HOME, key_id="cmd"), "auth_unknown_key"),     # a command sender, not a servo sender
             (changed.encode(), "auth_bad_tag"), (bytes(bad_tag), "auth_bad_tag"), (other_channel, "auth_bad_tag"),
             (auth.Signer(auth.load_key_id("daemon"), clock=lambda: auth.now_utime() - 5_000_000)
              .sign(_cmd_msg(80, Q_HOME), ch.joint_command), "auth_stale"),          # signed 5 s ago
             (ok, "auth_replayed")]
    for data, reason in cases:
        with pytest.raises(Rejected) as e:
            g.decode(data, time.monotonic())
        assert e.value.reason == reason, str(e.value)
    # Nothing refused changed the stream: the forged seqs (30..80) did not advance it.
    assert g.last_seq == 1
    g.decode(_cmd(2, Q_HOME), time.monotonic())
    s = verifiers[0].summary()
    assert s["accepted"] == 2 and s["rejected_total"] == len(cases), s
    assert s["rejected"] == {"unauthenticated": 1, "unknown_key": 1, "bad_tag": 3, "stale": 1, "replayed": 1}, s
    # E-stop clears: only a command sender's key; the daemon's servo key does not clear.
    t = lcm_types.load()

    def clear(key_id):
        m = t.estop_t()
        m.utime, m.engage, m.source = int(time.time() * 1e6), False, "test"
        return _sign(m, ch.estop, key_id)
    for key_id, reason in ((None, "auth_unauthenticated"), ("daemon", "auth_unknown_key")):
        data = clear(key_id)
        with pytest.raises(Rejected) as e:
            verify_clear(data, t.estop_t.decode(data))
        assert e.value.reason == reason
    data = clear("test")
    verify_clear(data, t.estop_t.decode(data))
    assert verifiers[1].summary()["accepted"] == 1


def test_verifiers_refuse_a_missing_or_exposed_key(tmp_path, monkeypatch):
    keys = tmp_path / "keys"
    auth.ensure_keys(["daemon", "cmd", "test"], keys)
    monkeypatch.setenv("PATHFORMER_KEYS", str(keys))
    lcm_cfg = simcfg.load_config(None)
    make_verifiers(lcm_cfg, lcm_cfg.channels.joint_command, lcm_cfg.channels.estop)   # sound keys: loads
    (keys / "daemon.key").chmod(0o644)
    with pytest.raises(auth.KeyFileError):
        make_verifiers(lcm_cfg, lcm_cfg.channels.joint_command, lcm_cfg.channels.estop)
    (keys / "daemon.key").unlink()
    with pytest.raises(auth.KeyFileError):
        make_verifiers(lcm_cfg, lcm_cfg.channels.joint_command, lcm_cfg.channels.estop)


def test_guard_rejects_malformed_bytes(guard):
    for data, reason in ((_cmd(1, Q_HOME)[:-5], "malformed"), (b"\x00" * 8, "wrong_type")):
        with pytest.raises(Rejected) as e:
            guard.decode(data, time.monotonic())
        assert e.value.reason == reason


def test_config_file_loads_and_is_conservative():
    cfg = real_config.load(REPO / "config" / "real_lite6.yaml")
    assert cfg.adapter.speed_scale <= 0.3
    assert cfg.adapter.report == "real"
    assert Path(cfg.lcm_channels).name == "lcm_channels.yaml"


@pytest.mark.parametrize("text,err", [
    ("adapter: {speed_scael: 0.2}", "unknown keys"),
    ("adapter: {speed_scale: 1.5}", "speed_scale"),
    ("adapter: {report: fast}", "report"),
    ("adapter: {fence_lower_m: [0, 0, 1], fence_upper_m: [1, 1, 0.5]}", "fence"),
    ("camera: {width: -3}", "integer"),
    ("[1, 2]", "mapping"),
])
def test_config_errors(tmp_path, text, err):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ValueError, match=err):
        real_config.load(p)


def test_error_text_comes_from_the_sdk():
    assert "C22" in describe_error(22) and "Self-Collision" in describe_error(22)
    assert describe_warning(11).startswith("controller warning W11")


def test_gripper_maps_to_tool_outputs_and_never_names_a_held_object():
    # The Lite 6 gripper senses nothing: gripper_closed is the command written, holding_label is
    # always "" (the daemon judges the grasp from its camera), whatever is under the TCP.
    g = GripperModel()
    assert g.outputs_for(GRIPPER_OPEN) is None            # already open
    out = g.outputs_for(GRIPPER_CLOSE)
    assert out == (0, 1)
    assert g.state() == (False, 0.08, "")                 # not written yet: still open
    g.written(out)
    assert g.state() == (True, 0.0, "")
    assert g.outputs_for(GRIPPER_CLOSE) is None            # already closed
    out = g.outputs_for(GRIPPER_OPEN)
    assert out == (1, 0)
    g.written(out)
    assert g.state() == (False, 0.08, "")
    assert not hasattr(g, "set_detections")


def test_freshness_and_inflight_timers():
    f = Freshness(0.1)
    assert not f.fresh(0.0)
    f.tick(1.0)
    assert f.fresh(1.05) and not f.fresh(1.2)
    f.tick(1.3)
    assert f.gaps_over == 1 and math.isclose(f.max_gap_s, 0.3)
    b = InFlight(0.1)
    assert not b.blocked()
    b.start()
    b.since_s -= 0.2
    assert b.blocked()
    b.end()
    assert not b.blocked()


def test_adapter_against_the_standin_through_the_sdk(tmp_path):
    r = run_in_private_netns([sys.executable, str(HERE / "xarm_peer.py"), str(tmp_path)], 400)
    assert r.returncode == 0, f"peer failed:\n{r.stderr[-4000:]}\n{r.stdout[-2000:]}"
    res = json.loads(r.stdout.strip().splitlines()[-1])
    # Another arm type and garbage: refused with a reason, exit 3, not one servo_j.
    assert res["wrong_arm"]["rc"] == 3 and "not a Lite 6" in res["wrong_arm"]["error"], res
    assert res["garbage_version"]["rc"] == 3, res
    assert res["old_firmware"]["rc"] == 3 and "older than the required 2.0.0" in res["old_firmware"]["error"], res
    assert res["servo_j_after_refusals"] == 0
    assert res["connected"]
    assert res["joint_state_hz"] >= 20, res                 # 100 Hz report; a loaded 2-core machine halves it
    assert res["ramp_moved_rad"] == pytest.approx(0.12, abs=0.01), res
    # Bad commands: none moved the arm; each was counted; good commands still move it afterwards.
    assert res["bad_commands_moved_rad"] < 1e-4, res
    for reason in ("not_finite", "out_of_bounds", "start_lead_limit", "velocity_limit", "stale_command", "malformed",
                   "wrong_type"):
        assert res["counters"].get(f"rejected:{reason}", 0) >= 1, (reason, res["counters"])
    assert res["after_bad_moved_rad"] == pytest.approx(-0.06, abs=0.01), res
    # LCM silence while streaming (every stream here pauses for 0.35 s): a hold, not a stop.
    assert res["counters"].get("holds", 0) >= 3, res["counters"]
    # Commands without the daemon's key: none moved the arm, each kind counted by its reason.
    assert res["forged_commands_moved_rad"] < 1e-4, res
    for reason in ("unauthenticated", "unknown_key", "bad_tag", "replayed"):
        assert res["counters"].get(f"rejected:auth_{reason}", 0) >= 1, (reason, res["counters"])
    assert res["auth"][0]["rejected"]["bad_tag"] >= 10 and res["auth"][0]["rejected"]["replayed"] >= 5, res["auth"]
    # Clears without a command sender's key were refused (the arm stayed stopped, see below).
    assert res["rejected_lcm"].get("estop_clear:auth_unauthenticated", 0) >= 1, res["rejected_lcm"]
    assert res["rejected_lcm"].get("estop_clear:auth_unknown_key", 0) >= 1, res["rejected_lcm"]
    # E-stop: the controller's stop state, no motion until cleared, motion after the clear.
    # (within one command period is measured by the integration suite real_faults)
    assert res["estop_to_state4_ms"] is not None and res["estop_to_state4_ms"] < 100.0, res
    assert res["moved_while_estopped_rad"] < 1e-4, res
    assert res["moved_after_clear_rad"] == pytest.approx(0.04, abs=0.01), res
    # A dropped connection: reconnected, the controller left stopped until a new stream starts,
    # and that first stream moves the arm (unless a report gap of the loaded machine stopped it,
    # which the trip list shows); no stop reached the controller during it.
    assert res["reconnected_s"] is not None and res["reconnected_s"] < 10, res
    if res["stream_ended_before_reconnect"]:
        assert res["state_before_next_stream"] == 4, res
    if not res["trip_after_reconnect"]:
        assert res["moved_after_reconnect_rad"] == pytest.approx(0.06, abs=0.01), res
        assert res["state4_during_next_stream"] == 0, res
        assert res["counters"].get("rearmed_on_stream_start", 0) >= 1, res["counters"]
    assert res["warning_status"] and res["warning_status"].startswith("controller warning W11"), res
    assert res["nan_joint_states"] == 0
    assert res["malformed_estop_stops"]
    assert res["adapter_rc"] == 0
