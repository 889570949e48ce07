"""Peer process of test_sim_lcm.py: starts the twin as a second process and talks to it over LCM.

Run it only inside a private network namespace (the test does: unshare -n, loopback up, multicast
route on lo). Prints one JSON line with what it measured; exits 1 with a message on failure.
Usage: sim_lcm_peer.py OUT_DIR
"""
from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python_train"))

import lcm  # noqa: E402

from pathformer import auth  # noqa: E402
from pathformer.sim import lcm_types, messages  # noqa: E402
from pathformer.sim.config import load_config  # noqa: E402


def fail(msg: str) -> None:
    print(f"sim_lcm_peer: FAIL: {msg}", file=sys.stderr, flush=True)
    sys.exit(1)


def main() -> None:
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    t = lcm_types.load()
    cfg = load_config()
    ch = cfg.channels
    lc = lcm.LCM(cfg.lcm_url)
    got = {"js": [], "depth": [], "det": []}
    lc.subscribe(ch.joint_state, lambda c, d: got["js"].append((time.monotonic(), d)))
    lc.subscribe(ch.depth_frame, lambda c, d: got["depth"].append(d))
    lc.subscribe(ch.detections, lambda c, d: got["det"].append(d))

    def spin(seconds: float) -> None:
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            r, _, _ = select.select([lc.fileno()], [], [], left)
            if r:
                lc.handle()

    monitor = out / "monitor.json"
    # Own key dir: the twin trusts the "daemon" key for joint commands; this peer signs with it.
    keys = out / "keys"
    auth.ensure_keys(["daemon", "cmd", "test"], keys)
    signer = auth.Signer.from_key_id("daemon", keys)
    env = dict(os.environ, PYTHONPATH=str(ROOT / "python_train"), PATHFORMER_KEYS=str(keys))
    twin = subprocess.Popen([sys.executable, "-m", "pathformer.sim.twin", "--scene-seed", "1", "--density", "light",
                             "--monitor-out", str(monitor), "--duration-s", "60"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    result = {}
    try:
        deadline = time.monotonic() + 60
        while not got["js"] and time.monotonic() < deadline and twin.poll() is None:
            spin(0.1)
        if not got["js"]:
            fail(f"no joint state from the twin (exit code {twin.poll()}): {twin.stdout.read() if twin.poll() is not None else ''}")
        # Joint-state rate over 2 s.
        got["js"].clear()
        spin(2.0)
        stamps = [s for s, _ in got["js"]]
        result["joint_state_hz"] = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        result["joint_state_max_gap_s"] = float(np.max(np.diff(stamps)))
        js0 = t.joint_state_t.decode(got["js"][-1][1])
        q0 = np.array(js0.position_rad)

        # Malformed traffic on the command channel: must be ignored and counted.
        good = t.joint_command_t()
        good.utime, good.seq = messages.now_utime(), 1
        good.position_rad, good.velocity_rad_s, good.gripper = list(q0), [0.0] * 6, 0
        raw = signer.sign(good, ch.joint_command)
        nan = t.joint_command_t.decode(raw)
        nan.position_rad = [float("nan")] + list(q0[1:])
        bad_enum = t.joint_command_t.decode(raw)
        bad_enum.gripper = 7
        estop_bytes = auth.unsigned(t.estop_t()).encode()
        unsigned = auth.unsigned(t.joint_command_t.decode(raw)).encode()
        forged = bytearray(raw)
        forged[20] ^= 0x04                       # a bit of position_rad[0]: decodes, tag no longer matches
        other_key = auth.Signer(auth.Key("mallory", bytes(32))).sign(t.joint_command_t.decode(raw), ch.joint_command)
        # Spaced out so that each one is judged on its own (in one drain the twin would judge all of them too).
        for junk in (raw[:-5], raw + b"\0", signer.sign(nan, ch.joint_command), signer.sign(bad_enum, ch.joint_command),
                     estop_bytes, b"\x00" * 3, unsigned, bytes(forged), other_key):
            lc.publish(ch.joint_command, junk)
            spin(0.03)
        lc.publish(ch.estop, b"garbage")
        spin(0.03)
        clear = t.estop_t()
        clear.utime, clear.engage, clear.source = messages.now_utime(), False, "peer"
        lc.publish(ch.estop, auth.unsigned(clear).encode())   # an unsigned clear: refused and counted
        spin(0.03)

        # A valid motion: joint1 +0.3 rad in 0.6 s at the servo rate (0.5 rad/s, below the limit).
        n_cmd = 60
        for k in range(1, n_cmd + 1):
            c = t.joint_command_t()
            c.utime, c.seq = messages.now_utime(), k
            q = q0.copy()
            q[0] += 0.3 * k / n_cmd
            c.position_rad, c.velocity_rad_s, c.gripper = list(q), [0.5] + [0.0] * 5, 0
            lc.publish(ch.joint_command, signer.sign(c, ch.joint_command))
            spin(0.015)
        spin(0.5)
        js = t.joint_state_t.decode(got["js"][-1][1])
        result["joint1_moved_rad"] = js.position_rad[0] - q0[0]
        result["other_joints_max_change_rad"] = float(np.max(np.abs(np.array(js.position_rad[1:]) - q0[1:])))

        if not got["depth"]:
            fail("no depth frame")
        msg, z = messages.decode_depth_frame(got["depth"][-1])
        result["depth_shape"] = list(z.shape)
        result["depth_valid_fraction"] = float((z > 0).mean())
        result["depth_quat_norm"] = float(np.linalg.norm(msg.T_base_camera_quaternion_xyzw))
        result["depth_frames"] = len(got["depth"])
        det = t.detections_t.decode(got["det"][-1])
        result["n_detections"] = det.n_detections
        result["detection_labels"] = sorted(d.label for d in det.detections)
    finally:
        if twin.poll() is None:
            twin.send_signal(signal.SIGTERM)
        try:
            log, _ = twin.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            twin.kill()
            log, _ = twin.communicate()
        result["twin_exit_code"] = twin.returncode
        result["twin_log_tail"] = log[-2000:]
    if not monitor.exists():
        fail(f"the twin wrote no monitor summary; log: {log[-2000:]}")
    result["monitor"] = json.loads(monitor.read_text())
    print(json.dumps(result))


if __name__ == "__main__":
    main()
