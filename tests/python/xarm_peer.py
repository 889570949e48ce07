"""pathformer-xarm against the xArm controller stand-in, as real processes: the real SDK over TCP,
real LCM. Run inside a private network namespace (test_xarm_adapter.py does), prints one JSON line.

  python xarm_peer.py OUT_DIR
"""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "python_train"))
sys.path.insert(0, str(REPO / "tests" / "standins"))

from pathformer.sim import config as simcfg, lcm_types  # noqa: E402
from xarm_controller import ControlClient  # noqa: E402

PY = sys.executable
ADAPTER_PREFIX = "pathformer-xarm: "


class Listener:
    def __init__(self, t, cfg):
        import lcm
        self.t, self.cfg = t, cfg
        self.lc = lcm.LCM(cfg.lcm_url)
        self.js, self.st = [], []
        self.lock = threading.Lock()
        self.lc.subscribe(cfg.channels.joint_state, self._js)
        self.lc.subscribe(cfg.channels.status, self._st)
        self.stop = False
        threading.Thread(target=self._run, daemon=True).start()

    def _run(self):
        while not self.stop:
            self.lc.handle_timeout(20)

    def _js(self, c, d):
        with self.lock:
            self.js.append((time.monotonic(), self.t.joint_state_t.decode(d)))

    def _st(self, c, d):
        with self.lock:
            self.st.append((time.monotonic(), self.t.status_t.decode(d)))

    def wait_status(self, text, timeout, since=0.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                for ts, m in self.st:
                    if ts >= since and text in m.log:
                        return ts, m
            time.sleep(0.01)
        return None

    def q(self):
        with self.lock:
            return np.array(self.js[-1][1].position_rad) if self.js else None

    def publish(self, ch, data):
        self.lc.publish(ch, data)


_SIGNERS = {}   # one Signer per key id: its counter grows with every message it signs


def encode(msg, channel: str, key_id: str | None):
    """msg's bytes, signed with key_id (the daemon's key for joint commands, a command sender's
    for e-stop clears; keys in $PATHFORMER_KEYS, made by main()) or, with None, unsigned."""
    from pathformer import auth
    if key_id is None:
        return auth.unsigned(msg).encode()
    if key_id not in _SIGNERS:
        _SIGNERS[key_id] = auth.Signer.from_key_id(key_id)
    return _SIGNERS[key_id].sign(msg, channel)


def command_msg(t, seq, q, v=None, utime=None, gripper=0):
    m = t.joint_command_t()
    m.utime = int(time.time() * 1e6) if utime is None else utime
    m.seq = seq
    m.position_rad = [float(x) for x in q]
    m.velocity_rad_s = [0.0] * 6 if v is None else [float(x) for x in v]
    m.gripper = gripper
    return m


def command(t, seq, q, v=None, utime=None, gripper=0, key_id="daemon"):
    return encode(command_msg(t, seq, q, v, utime, gripper), simcfg.load_config(None).channels.joint_command, key_id)


def adapter(out, name, *extra):
    log = open(out / f"{name}.log", "w")
    return subprocess.Popen([PY, "-m", "pathformer.adapters.xarm_adapter", "--ip", "127.0.0.1",
                             "--stats-out", str(out / f"{name}.json"), *extra],
                            cwd=REPO / "python_train", stdout=log, stderr=subprocess.STDOUT)


def main():
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    t = lcm_types.load()
    # The adapter verifies: this run's own keys (a fresh dir, inherited by the adapter through
    # $PATHFORMER_KEYS) must exist before it starts.
    os.environ["PATHFORMER_KEYS"] = str(out / "keys")
    subprocess.run([PY, "-m", "pathformer.auth", "ensure", "daemon", "cmd", "test"], cwd=REPO / "python_train",
                   check=True, stdout=subprocess.DEVNULL)
    cfg = simcfg.load_config(None)
    bus = Listener(t, cfg)
    ch = cfg.channels
    res = {}
    ctl_log = open(out / "standin.log", "w")
    standin = subprocess.Popen([PY, str(REPO / "tests" / "standins" / "xarm_controller.py"), "--density", "empty",
                                "--summary-out", str(out / "standin.json")], cwd=REPO / "python_train",
                               stdout=ctl_log, stderr=subprocess.STDOUT)
    ctl = ControlClient(timeout_s=90)
    try:
        # 1. Another arm type, then garbage: refused, exit 3, a status that says why, no servo_j.
        for name, text in (("wrong_arm", "6,3,XS1305A000001,AC1303A000001,v2.6.0"), ("garbage_version", "\x01\x02zz"),
                           ("old_firmware", "6,9,LI1006A000001,AC1303A000001,v1.9.9")):
            ctl.send("version", text=text)
            t0 = time.monotonic()
            p = adapter(out, name, "--duration-s", "30")
            rc = p.wait(timeout=60)
            st = bus.wait_status("refused", 2.0, since=t0)
            res[name] = {"rc": rc, "error": st and st[1].error_message}
        res["servo_j_after_refusals"] = ctl.send("stats")["servo_j_received"]
        ctl.send("version", text="6,9,LI1006A000001,AC1303A000001,v2.6.0")

        # 2. A Lite 6: connected, joint states flow.
        t0 = time.monotonic()
        p = adapter(out, "adapter")
        res["connected"] = bus.wait_status("connected", 60, since=t0) is not None
        time.sleep(0.5)
        with bus.lock:
            n0 = len(bus.js)
        time.sleep(1.0)
        with bus.lock:
            res["joint_state_hz"] = len(bus.js) - n0
        q0 = bus.q()
        seq = 0
        last_sent = []

        def stream(n, dq, base=None, pause=0.35):
            nonlocal seq
            base = bus.q() if base is None else base
            for i in range(1, n + 1):
                seq += 1
                q = base.copy()
                q[0] += dq * i
                data = command(t, seq, q)
                bus.publish(ch.joint_command, data)
                last_sent[:] = [data]
                time.sleep(0.01)
            time.sleep(pause)

        trips = []

        def robust_stream(n, dq):
            """stream(), again (at most 3 times) when the adapter's watchdog tripped during it (a
            report gap over 100 ms on a loaded machine stops the arm by design, and so does a
            command this process sent too late); returns joint1's motion."""
            for attempt in range(3):
                t0 = time.monotonic()
                qa = bus.q()
                stream(n, dq)
                with bus.lock:
                    tripped = [m.log for ts, m in bus.st if ts >= t0 and ("report_stale" in m.log or "servo_blocked" in m.log
                                                                or "stale_command" in m.error_message)]
                if not tripped:
                    return round(float(bus.q()[0] - qa[0]), 4)
                trips.append(tripped[0])
            return round(float(bus.q()[0] - qa[0]), 4)

        res["ramp_moved_rad"] = robust_stream(60, 0.002)
        q1 = bus.q()

        # 3. Bad commands, each the first of a new stream: refused, no motion.
        bad = {}
        lim = np.array([j for j in (3.0,)])
        cases = {
            "nan": lambda s: command(t, s, np.r_[np.nan, q1[1:]]),
            "beyond_limit": lambda s: command(t, s, np.r_[q1[0], q1[1], 10.0, q1[3:]]),
            "jump": lambda s: command(t, s, np.r_[q1[0] + 0.5, q1[1:]]),
            "fast_feed_forward": lambda s: command(t, s, q1, v=[3.0, 0, 0, 0, 0, 0]),
            "stale_utime": lambda s: command(t, s, q1, utime=int(time.time() * 1e6) - 2_000_000),
            "truncated": lambda s: command(t, s, q1)[:-9],
            "wrong_type": lambda s: t.estop_t().encode() if False else _status_bytes(t),
        }
        del lim
        # Refused on the LCM thread (decode) or on the servo thread (against the measured state);
        # the latter only when the adapter can re-arm (fresh reports): sent again until the status
        # names the reason (a report gap on a loaded machine can latch the adapter meanwhile).
        servo_side = {"jump": "start_lead_limit", "fast_feed_forward": "velocity_limit", "stale_utime": "stale_command"}
        for name, make in cases.items():
            for attempt in range(4):
                t_b = time.monotonic()
                seq += 1
                bus.publish(ch.joint_command, make(seq))
                if name not in servo_side:
                    time.sleep(0.4)
                    break
                if bus.wait_status("command_rejected", 0.5, since=t_b) is not None:
                    with bus.lock:
                        if any(servo_side[name] in m.error_message for ts, m in bus.st if ts >= t_b):
                            time.sleep(0.3)
                            break
                time.sleep(0.3)
        seq_before = seq
        bus.publish(ch.joint_command, command(t, seq_before - 3, q1))   # an old seq
        time.sleep(0.1)
        q2 = bus.q()
        res["bad_commands_moved_rad"] = round(float(np.max(np.abs(q2 - q1))), 5)
        # 3b. Commands without the daemon's key, each a small step the motion guards would admit:
        # unsigned, signed by a key that is not a servo sender, a forged tag, a body changed after
        # signing, a replay of an accepted one. Refused and counted; the arm does not move. (After
        # a silence past rearm_silence_ms the adapter is armed again: these would move it.)
        time.sleep(1.0)
        q3 = bus.q()
        seq += 1
        replay = command(t, seq, q3)              # accepted (where the arm is: no motion), then replayed
        bus.publish(ch.joint_command, replay)
        time.sleep(0.05)

        def forged(kind, s, q):
            if kind == "unsigned":
                return command(t, s, q, key_id=None)
            if kind == "foreign_key":
                return command(t, s, q, key_id="cmd")
            if kind == "bad_tag":
                d = bytearray(command(t, s, q))
                d[-1] ^= 0x01                      # tag: the last field of auth_t, the last of the message
                return bytes(d)
            if kind == "changed_body":
                m = command_msg(t, s, q - np.r_[0.01, 0, 0, 0, 0, 0])
                encode(m, ch.joint_command, "daemon")
                m.position_rad = [float(x) for x in q]
                return m.encode()
            return replay
        for kind in ("unsigned", "foreign_key", "bad_tag", "changed_body", "replayed"):
            for i in range(1, 6):
                seq += 1
                bus.publish(ch.joint_command, forged(kind, seq, q3 + np.r_[0.006 * i, 0, 0, 0, 0, 0]))
                time.sleep(0.01)
        time.sleep(0.3)
        res["forged_commands_moved_rad"] = round(float(np.max(np.abs(bus.q() - q3))), 5)
        # 4. A good stream after all that still moves (nothing latched for ever).
        time.sleep(0.3)
        res["after_bad_moved_rad"] = robust_stream(30, -0.002)

        # 5. E-stop mid-stream: controller stop state (code 12, state 4) after the estop_t.
        def estop(engage):
            m = t.estop_t()
            m.utime = int(time.time() * 1e6)
            m.engage = engage
            m.source = "xarm_peer"
            return encode(m, ch.estop, None if engage else "test")   # a clear must be authenticated
        th = threading.Thread(target=stream, args=(80, 0.002), kwargs={"pause": 0.0})
        th.start()
        time.sleep(0.3)
        t_e = time.monotonic()
        bus.publish(ch.estop, estop(True))
        th.join()
        time.sleep(0.3)
        s = ctl.send("stats")
        after = [x for x in s["state4_s"] if x >= t_e]
        res["estop_to_state4_ms"] = round((after[0] - t_e) * 1e3, 2) if after else None
        q_e = bus.q()
        # Clears without a command sender's key (unsigned; the daemon's servo key) are refused.
        for key_id in (None, "daemon"):
            m = t.estop_t()
            m.utime, m.engage, m.source = int(time.time() * 1e6), False, "forger"
            bus.publish(ch.estop, encode(m, ch.estop, key_id))
        time.sleep(0.3)
        stream(20, 0.002)
        res["moved_while_estopped_rad"] = round(float(np.max(np.abs(bus.q() - q_e))), 5)
        bus.publish(ch.estop, estop(False))
        time.sleep(0.3)
        res["moved_after_clear_rad"] = robust_stream(20, 0.002)

        # 5b. A controller warning during a stream: a status with the code and the SDK's text,
        # and the stream goes on (a warning is not a stop).
        th = threading.Thread(target=stream, args=(40, 0.001), kwargs={"pause": 0.0})
        th.start()
        time.sleep(0.1)
        t_w = time.monotonic()
        ctl.send("warn", code=11)
        th.join()
        w = bus.wait_status(ADAPTER_PREFIX + "controller_warning", 3.0, since=t_w)
        res["warning_status"] = w and w[1].error_message
        res["warning_status_ms"] = w and round((w[0] - t_w) * 1e3, 1)
        ctl.send("warn", code=0)
        time.sleep(0.3)
        # 6. A controller that sends garbage reports (NaN angles): no NaN state, a stale stop.
        t_g = time.monotonic()
        ctl.send("garbage_reports", on=1)
        time.sleep(0.5)
        ctl.send("garbage_reports", on=0)
        # (the SDK replaces NaN angles by the previous ones before the report callback)
        with bus.lock:
            res["nan_joint_states"] = sum(not np.all(np.isfinite(m.position_rad)) for _, m in bus.js)
        # 7. A malformed e-stop engages the stop (fail safe).
        t_m = time.monotonic()
        bus.publish(ch.estop, b"\x00garbage")
        time.sleep(0.3)
        s = ctl.send("stats")
        res["malformed_estop_stops"] = any(x >= t_m for x in s["state4_s"])

        # 8. Dropped connection mid-stream: stop, reconnect, and then the first stream moves the
        # arm (a stop that waited on the dead connection must not stop the readied controller).
        bus.publish(ch.estop, estop(False))          # the malformed e-stop above engaged the stop
        time.sleep(0.5)
        th = threading.Thread(target=stream, args=(30, 0.001), kwargs={"pause": 0.0})
        th.start()
        time.sleep(0.1)
        t_d = time.monotonic()
        ctl.send("drop", down_s=1.0)
        th.join()
        t_join = time.monotonic()
        back = bus.wait_status(ADAPTER_PREFIX + "connected:", 20, since=t_d)
        res["reconnected_s"] = back and round(back[0] - t_d, 2)
        # This process's stream ended before the reconnect (else, on a starved machine, its late
        # commands after a pause look like a new stream, which readies the controller by design).
        res["stream_ended_before_reconnect"] = bool(back) and t_join < back[0]
        time.sleep(2.5)                  # past the SDK's 2 s timeout of a call stuck on the old connection
        res["state_before_next_stream"] = ctl.send("stats")["state"]     # stopped: nothing asked for motion
        t_s = time.monotonic()
        qa = bus.q()
        stream(30, 0.002)
        with bus.lock:
            res["trip_after_reconnect"] = [m.log for ts, m in bus.st if ts >= t_s and m.log.startswith(ADAPTER_PREFIX)
                                           and ("report_stale" in m.log or "servo_blocked" in m.log)]
        res["moved_after_reconnect_rad"] = round(float(bus.q()[0] - qa[0]), 4)
        s = ctl.send("stats")
        res["state4_during_next_stream"] = sum(x >= t_s for x in s["state4_s"])

        p.send_signal(signal.SIGTERM)
        res["adapter_rc"] = p.wait(timeout=20)
        res["watchdog_trips_retried"] = trips
        stats = json.loads((out / "adapter.json").read_text())
        res["counters"] = stats["counters"]
        res["rejected_lcm"] = stats["rejected_lcm"]
        res["auth"] = stats["auth"]
        res["standin_counts"] = ctl.send("stats")["counts"]
    finally:
        bus.stop = True
        standin.send_signal(signal.SIGTERM)
        try:
            standin.wait(timeout=20)
        except subprocess.TimeoutExpired:
            standin.kill()
    print(json.dumps(res))


def _status_bytes(t):
    m = t.status_t()
    m.utime, m.state, m.request_id, m.result, m.error_message, m.log = 1, 0, 0, 0, "", ""
    return m.encode()


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
