"""Integration driver: the MuJoCo twin, pathformer_rt and pathformer_cmd as real processes over real
LCM. Run it inside a private network namespace (netns_run.sh) so the bus stays on this machine.

  netns_run.sh python driver.py --suite reach|pickplace|faults|events --bin-dir build/cpp/apps/rt --out DIR

Suites:
  reach      20 millimetre reach targets over the paper's three workspace ranges (empty scene)
  pickplace  10 text pick-and-place tasks in a cluttered scene
  faults     twin killed mid-motion (stop within 100 ms, stale status, ready again after a restart),
             malformed messages, unknown objects, unreachable targets, a 1,000 req/s flood (RSS bounded)
  events     a request queued behind a running one; a --preempt request stopping one; the pick
             target nudged 4 cm before the grasp (re-grounding: target_moved); an obstacle sliding
             into the path of a carry (re-grounding: path_blocked); a grasp that misses, with no
             grasp signal from the twin (judged from perception, grasped again); the held object
             dropped mid-carry (seen fallen, picked up again where it fell)
Every suite runs the daemon with the real joint-state watchdog of config/lcm_channels.yaml (100 ms)
and asserts zero collisions and zero joint-limit / velocity violations in the twin's monitor
summary. A task refused because the watchdog tripped (stale joint states on a loaded machine) is
sent again at most MAX_RESENDS times; the trips are counted in the results. Results go to
<out>/integration_<suite>.json.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
MAX_RESENDS = 2            # after a watchdog trip (never by raising the watchdog)
RANGES_MM = {  # the paper's reach ranges (x, y, z), millimetres
    "range1": ((190, 210), (-235, -225), (0, 10)),
    "range2": ((220, 235), (-185, -170), (0, 10)),
    "range3": ((240, 255), (-215, -200), (0, 10)),
}
CLUTTER_SCENE = {
    "density": "custom",
    "objects": [
        {"label": "cube", "shape": "box", "centre_m": [0.22, -0.20], "size_m": [0.045, 0.045, 0.045]},
        {"label": "can", "shape": "cylinder", "centre_m": [0.30, -0.08], "size_m": [0.033, 0.115]},
        {"label": "cup", "shape": "cylinder", "centre_m": [0.17, 0.10], "size_m": [0.04, 0.09]},
        {"label": "smartphone", "shape": "box", "centre_m": [0.34, 0.02], "size_m": [0.075, 0.15, 0.01]},
        {"label": "container", "shape": "container", "centre_m": [0.22, 0.32], "size_m": [0.22, 0.18, 0.09]},
        {"label": "bottle", "shape": "cylinder", "centre_m": [0.12, -0.30], "size_m": [0.035, 0.24]},
        {"label": "cereal", "shape": "box", "centre_m": [-0.20, 0.25], "size_m": [0.07, 0.19, 0.25]},
    ],
}
PICK_TASKS = [
    "pick cube > place in container",
    "pick can > place on table",
    "pickup cup > place on table",
    "pick smartphone > place on table",
    "pick can > place on table",
    "pick cup > place in container",
    "pick smartphone > place on table",
    "pickup can > place on table",
    "pick smartphone > place on table",
    "pick can > place on table",
]
# The events suite: few objects, so that a nudged cube and a sliding obstacle have room.
EVENTS_SCENE = {
    "density": "custom",
    "objects": [
        {"label": "cube", "shape": "box", "centre_m": [0.22, -0.20], "size_m": [0.045, 0.045, 0.045]},
        {"label": "can", "shape": "cylinder", "centre_m": [0.30, -0.06], "size_m": [0.033, 0.115]},
        {"label": "container", "shape": "container", "centre_m": [0.22, 0.32], "size_m": [0.22, 0.18, 0.09]},
        {"label": "cereal", "shape": "box", "centre_m": [-0.20, 0.25], "size_m": [0.07, 0.19, 0.25]},
    ],
}


def log(*a):
    print("[driver %.1f]" % time.monotonic(), *a, flush=True)


class LcmTap:
    """Some channels on a separate LCM handle, decoded and handled on its own thread, so that a
    suite's observers never share a queue with the rig's Bus. A message that does not decode is
    dropped: a tap watches, it does not judge. Handlers run under self.lock; a subclass sets up
    its fields before calling this constructor (the thread starts here)."""

    def __init__(self, rig, subscriptions):
        """subscriptions: (channel key, LCM type name, handler(msg, data, t_monotonic),
        unlimited_queue): True lifts LCM's queue limit (a burst of joint states is not dropped)."""
        import lcm
        self.t = rig.types
        self.lc = lcm.LCM(rig.url)
        self.lock = threading.Lock()
        for key, type_name, handler, unlimited_queue in subscriptions:
            sub = self.lc.subscribe(rig.ch[key], self._handler(getattr(self.t, type_name).decode, handler))
            if unlimited_queue:
                sub.set_queue_capacity(0)
        self.stop = False
        self.th = threading.Thread(target=self._run, daemon=True)
        self.th.start()

    def _handler(self, decode, handler):
        def on(ch, data):
            try:
                m = decode(data)
            except Exception:
                return
            now = time.monotonic()
            with self.lock:
                handler(m, data, now)
        return on

    def _run(self):
        while not self.stop:
            self.lc.handle_timeout(20)

    def close(self):
        self.stop = True
        self.th.join(timeout=1)


class Bus:
    """Listens to status / joint command / joint state with arrival times (monotonic)."""

    def __init__(self, types, url, channels):
        import lcm
        self.lcm = lcm.LCM(url)
        self.t = types
        self.ch = channels
        self.lock = threading.Lock()
        self.statuses: list[tuple[float, object]] = []
        self.plans: list[tuple[float, object]] = []
        self.detections: list[tuple[float, dict]] = []   # (t, {label: [x, y, z]}), bounded
        self.last_cmd_t = 0.0
        self.n_cmd = 0
        self.last_js_t = 0.0
        self.lcm.subscribe(channels["status"], self._on_status)
        self.lcm.subscribe(channels["joint_command"], self._on_cmd)
        self.lcm.subscribe(channels["joint_state"], self._on_js)
        self.lcm.subscribe(channels["plan"], self._on_plan)
        self.lcm.subscribe(channels["detections"], self._on_det)
        self.stop = False
        self.th = threading.Thread(target=self._run, daemon=True)
        self.th.start()

    def _run(self):
        while not self.stop:
            self.lcm.handle_timeout(50)

    def _on_status(self, ch, data):
        try:
            m = self.t.status_t.decode(data)
        except Exception:
            return
        with self.lock:
            self.statuses.append((time.monotonic(), m))
            if len(self.statuses) > 200000:
                del self.statuses[:100000]

    def _on_plan(self, ch, data):
        try:
            m = self.t.plan_t.decode(data)
        except Exception:
            return
        with self.lock:
            self.plans.append((time.monotonic(), m))
            del self.plans[:-200]

    def _on_det(self, ch, data):
        try:
            m = self.t.detections_t.decode(data)
        except Exception:
            return
        seen = {d.label: list(d.position_m) for d in m.detections}
        with self.lock:
            self.detections.append((time.monotonic(), seen))
            del self.detections[:-3000]

    def statuses_of(self, rid):
        with self.lock:
            return [(t, m) for t, m in self.statuses if m.request_id == rid]

    def plans_of(self, rid):
        with self.lock:
            return [(t, m) for t, m in self.plans if m.request_id == rid]

    def _on_cmd(self, ch, data):
        with self.lock:
            self.last_cmd_t = time.monotonic()
            self.n_cmd += 1

    def _on_js(self, ch, data):
        with self.lock:
            self.last_js_t = time.monotonic()

    def publish(self, channel, data: bytes):
        self.lcm.publish(channel, data)

    def wait_status(self, pred, timeout, since=0.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                for t, m in self.statuses:
                    if t >= since and pred(m):
                        return t, m
            time.sleep(0.01)
        return None

    def close(self):
        self.stop = True
        self.th.join(timeout=1)


class Rig:
    def __init__(self, args, name):
        self.args = args
        self.out = Path(args.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.env = dict(os.environ)
        self.env["PATHFORMER_LCM_PY"] = args.lcm_py
        self.env["PYTHONUNBUFFERED"] = "1"
        # Every suite runs with the watchdog of config/lcm_channels.yaml (100 ms): no override.
        self.env.pop("PATHFORMER_LCM_CONFIG", None)
        os.environ.pop("PATHFORMER_LCM_CONFIG", None)
        self.watchdog_trips: list[dict] = []   # tasks refused for stale joint states, then resent
        sys.path.insert(0, str(REPO / "python_train"))
        os.environ["PATHFORMER_LCM_PY"] = args.lcm_py
        from pathformer import auth
        from pathformer.sim import config as simcfg, lcm_types
        self.types = lcm_types.load()
        # Authenticated commands: the suite's own keys (daemon, cmd, test), created on first use.
        self.keys = self.out / "keys"
        auth.ensure_keys(["daemon", "cmd", "test"], self.keys)
        self.env["PATHFORMER_KEYS"] = os.environ["PATHFORMER_KEYS"] = str(self.keys)
        self.signer = auth.Signer.from_key_id("test", self.keys)
        cfg = simcfg.load_config(None)
        self.url = cfg.lcm_url
        self.ch = {k: getattr(cfg.channels, k) for k in ("status", "joint_command", "joint_state", "task_request",
                                                          "depth_frame", "detections", "estop", "plan")}
        self.omega = self.out / "omega.bin"
        if not self.omega.exists():
            subprocess.run([sys.executable, "-m", "pathformer.workspace", "--dump-omega", str(self.omega)],
                           cwd=REPO / "python_train", check=True, stdout=subprocess.DEVNULL, env=self.env)
        self.twin = None
        self.daemon = None
        self.bus = Bus(self.types, self.url, self.ch)
        self.twin_runs = 0

    def start_twin(self, scene_json=None, density="empty", extra=()):
        self.twin_runs += 1
        mon = self.out / f"{self.name}_monitor_{self.twin_runs}.json"
        # The twin publishes its ground truth for this driver's own checks (where did the object
        # go); the daemon reads it only with --oracle-detections, else it perceives the table itself.
        cmd = [sys.executable, "-m", "pathformer.sim.twin", "--monitor-out", str(mon), "--oracle-detections", *extra]
        if scene_json:
            p = self.out / f"{self.name}_scene.json"
            p.write_text(json.dumps(scene_json))
            cmd += ["--scene-json", str(p)]
        else:
            cmd += ["--density", density]
        self.twin_log = open(self.out / f"{self.name}_twin_{self.twin_runs}.log", "w")
        self.twin = subprocess.Popen(cmd, cwd=REPO / "python_train", env=self.env, stdout=self.twin_log,
                                     stderr=subprocess.STDOUT)
        self.monitors = getattr(self, "monitors", []) + [mon]

    def start_daemon(self):
        self.daemon_runs = getattr(self, "daemon_runs", 0) + 1
        suffix = "" if self.daemon_runs == 1 else f"_{self.daemon_runs}"
        self.daemon_log = open(self.out / f"{self.name}_daemon{suffix}.log", "w")
        oracle = ["--oracle-detections"] if getattr(self.args, "oracle_detections", False) else []
        self.daemon_started = time.monotonic()
        self.daemon = subprocess.Popen([str(Path(self.args.bin_dir) / "pathformer_rt"), "--omega", str(self.omega), *oracle],
                                       env=self.env, stdout=self.daemon_log, stderr=subprocess.STDOUT)

    def wait_ready(self, timeout=60.0, since=None):
        # Ready means this daemon: a status of one stopped earlier (a scenario run again after a
        # watchdog trip) does not count, or the task goes out before anyone listens.
        since = getattr(self, "daemon_started", 0.0) if since is None else since
        r = self.bus.wait_status(lambda m: m.state == 0, timeout, since)
        if r is None:
            raise SystemExit(f"daemon not ready within {timeout} s (see {self.daemon_log.name})")
        time.sleep(1.0)  # a few depth frames into the map

    def cmd(self, *argv, timeout=90.0):
        t0 = time.monotonic()
        p = subprocess.run([str(Path(self.args.bin_dir) / "pathformer_cmd"), "--timeout", str(timeout), *argv],
                           env=self.env, capture_output=True, text=True)
        return p.returncode, (p.stdout + p.stderr).strip().splitlines()[-1:] or [""], time.monotonic() - t0

    def task(self, *argv, timeout=90.0):
        """cmd() for a task, sent again (at most MAX_RESENDS times) when the daemon refused or
        stopped it because the joint-state watchdog tripped; each trip is recorded. Returns
        rc, last line, seconds of the last attempt, attempts."""
        for attempt in range(1 + MAX_RESENDS):
            rc, last, dt = self.cmd(*argv, timeout=timeout)
            if rc == 0 or "stale" not in last[0]:
                break
            self.watchdog_trips.append({"task": " ".join(argv), "attempt": attempt + 1, "last": last[0][-160:]})
            log("watchdog trip, resending", argv, last[0][-120:])
            time.sleep(0.5)
        return rc, last, dt, attempt + 1

    def spawn_cmd(self, *argv, timeout=90.0) -> "Cmd":
        return Cmd(self, argv, timeout)

    def stop_twin(self, sig=signal.SIGTERM):
        if self.twin and self.twin.poll() is None:
            self.twin.send_signal(sig)
            try:
                self.twin.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.twin.kill()
                self.twin.wait()
        self.twin = None

    def rss_kb(self):
        for line in Path(f"/proc/{self.daemon.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
        return -1

    def monitor_totals(self):
        tot = {"collisions": 0, "joint_limit_violations": 0, "velocity_violations": 0, "implied_velocity_violations": 0,
               "commands_accepted": 0, "max_joint_state_gap_s": 0.0, "joint_state_gaps_over_100ms": 0,
               "min_clearance_m": None, "carried_object_contacts": 0, "collision_events": []}
        for m in self.monitors:
            if not m.exists():
                continue
            d = json.loads(m.read_text())
            tot["collisions"] += d["collisions"]["count"]
            tot["joint_limit_violations"] += d["joint_limit_violations"]["count"]
            tot["velocity_violations"] += d["velocity_violations"]["count"]
            tot["implied_velocity_violations"] += d["velocity_violations"]["implied_count"]
            tot["commands_accepted"] += d.get("commands_accepted", 0)
            tot["max_joint_state_gap_s"] = max(tot["max_joint_state_gap_s"], d.get("max_joint_state_gap_s", 0.0))
            tot["joint_state_gaps_over_100ms"] += d.get("joint_state_gaps", {}).get("over_100ms", 0)
            tot["carried_object_contacts"] += d.get("carried_object_contacts", {}).get("count", 0)
            # What was hit, when, how deep: printed with the summary so that a failed CI run says why.
            tot["collision_events"] += [{"twin_run": m.name, **e} for e in d["collisions"]["events"]]
            c = d.get("clearance", {}).get("min_m")
            if c is not None:
                tot["min_clearance_m"] = c if tot["min_clearance_m"] is None else min(tot["min_clearance_m"], c)
        return tot

    def stop_daemon(self):
        if self.daemon and self.daemon.poll() is None:
            self.daemon.send_signal(signal.SIGINT)
            try:
                self.daemon.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.daemon.kill()
                self.daemon.wait()
        self.daemon = None

    def close(self):
        self.stop_twin()
        self.stop_daemon()
        self.bus.close()


class Cmd:
    """pathformer_cmd running in the background (for requests that overlap). Its first output
    line names the request id; the statuses themselves are taken from the driver's bus."""

    def __init__(self, rig: Rig, argv, timeout):
        self.argv = argv
        self.t_sent = time.monotonic()
        self.p = subprocess.Popen([str(Path(rig.args.bin_dir) / "pathformer_cmd"), "--timeout", str(timeout), *argv],
                                  env=rig.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self.rid: int | None = None
        self.th = threading.Thread(target=self._read, daemon=True)
        self.th.start()

    def _read(self):
        for line in self.p.stdout:
            self.lines.append(line.rstrip())
            if self.rid is None and "request=" in line:
                self.rid = int(line.split("request=")[1].split()[0])

    def wait_rid(self, timeout=10.0) -> int | None:
        end = time.monotonic() + timeout
        while self.rid is None and time.monotonic() < end and (self.p.poll() is None or self.th.is_alive()):
            time.sleep(0.005)
        return self.rid

    def wait(self, timeout=120.0) -> tuple[int, str]:
        try:
            rc = self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            rc = self.p.wait()
        self.th.join(timeout=2)
        return rc, (self.lines[-1] if self.lines else "")


def reach_targets(n=20, seed=7):
    rng = np.random.default_rng(seed)
    names = list(RANGES_MM)
    out = []
    for i in range(n):
        r = RANGES_MM[names[i % 3]]
        out.append((names[i % 3], [round(float(rng.uniform(*r[a])), 1) for a in range(3)]))
    return out


def suite_reach(rig: Rig) -> dict:
    rig.start_twin(density="empty")
    rig.start_daemon()
    rig.wait_ready()
    rows = []
    for i, (name, p) in enumerate(reach_targets()):
        # pathformer_cmd sends the wide beam by default; every fourth reach asks for greedy.
        flags = ["--greedy"] if i % 4 == 3 else []
        rc, last, dt, attempts = rig.task(*flags, "reach", *map(str, p), timeout=60)
        rows.append({"range": name, "target_mm": p, "ok": rc == 0, "s": round(dt, 2), "attempts": attempts,
                     "decoder": "greedy" if flags else "wide_beam", "last": last[0]})
        log("reach", name, p, rows[-1]["decoder"], "ok" if rc == 0 else "FAIL", f"{dt:.1f}s", "" if rc == 0 else last[0])
    rig.stop_twin()
    return {"tasks": rows}


def suite_pickplace(rig: Rig) -> dict:
    rig.start_twin(scene_json=CLUTTER_SCENE)
    rig.start_daemon()
    rig.wait_ready()
    rows = []
    for text in PICK_TASKS:
        rc, last, dt, attempts = rig.task("task", text, timeout=90)
        rows.append({"task": text, "ok": rc == 0, "s": round(dt, 2), "attempts": attempts, "last": last[0]})
        log("task", repr(text), "ok" if rc == 0 else "FAIL", f"{dt:.1f}s", "" if rc == 0 else last[0])
    rig.stop_twin()
    return {"tasks": rows}


_SIGN = None   # (signer of the test key, task channel), set by main(); None = unsigned


def _task_bytes(t, rid, instruction="", primitive=0, target=(0.0, 0.0, 0.0)):
    from pathformer import auth
    m = t.task_request_t()
    m.utime = int(time.time() * 1e6)
    m.request_id = rid
    m.instruction = instruction
    m.primitive = primitive
    m.target_mm = list(target)
    m.decoder = "greedy"
    m.beam_width = 1
    m.preempt = False
    return _SIGN[0].sign(m, _SIGN[1]) if _SIGN is not None else auth.unsigned(m).encode()


def suite_faults(rig: Rig) -> dict:
    t = rig.types
    res: dict = {"checks": []}

    def check(name, ok, **info):
        res["checks"].append({"name": name, "ok": bool(ok), **info})
        log("check", name, "ok" if ok else "FAIL", info)

    rig.start_twin(density="empty")
    rig.start_daemon()
    rig.wait_ready()

    # 1. The twin dies mid-motion.
    proc = subprocess.Popen([str(Path(rig.args.bin_dir) / "pathformer_cmd"), "--timeout", "30", "reach", "250", "-205", "5"],
                            env=rig.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    n0 = rig.bus.n_cmd
    end = time.monotonic() + 20
    while rig.bus.n_cmd < n0 + 40 and time.monotonic() < end:
        time.sleep(0.005)
    t_kill = time.monotonic()
    rig.twin.kill()
    rig.twin.wait()
    rig.twin = None
    time.sleep(0.6)
    with rig.bus.lock:
        last_js, last_cmd = rig.bus.last_js_t, rig.bus.last_cmd_t
    stale = rig.bus.wait_status(lambda m: m.state == 4, 2.0, since=t_kill - 0.05)
    stop_ms = (last_cmd - last_js) * 1e3
    stale_ms = (stale[0] - last_js) * 1e3 if stale else None
    out = proc.communicate(timeout=30)[0].strip()
    check("kill_twin_stops_streaming", stop_ms <= 110.0, stop_after_last_state_ms=round(stop_ms, 1))
    check("kill_twin_reports_stale", stale is not None and stale_ms <= 130.0, status_after_last_state_ms=stale_ms and round(stale_ms, 1))
    check("kill_twin_request_fails", proc.returncode == 1 and "stale" in out, cmd_output=out[-200:])
    # 2. The twin comes back: ready without a daemon restart.
    t_restart = time.monotonic()
    rig.start_twin(density="empty")
    r = rig.bus.wait_status(lambda m: m.state == 0, 60.0, since=t_restart)
    check("ready_after_twin_restart", r is not None and rig.daemon.poll() is None,
          ready_after_s=r and round(r[0] - t_restart, 2))
    time.sleep(1.0)
    rc, last, _, attempts = rig.task("reach", "200", "-230", "5", timeout=60)
    check("reach_after_restart", rc == 0, last=last[0], attempts=attempts)

    # 3. Malformed messages: each gets a status, the daemon lives on.
    js = t.joint_state_t()
    js.utime = 1
    js.position_rad = [0.0] * 6
    js.velocity_rad_s = [0.0] * 6
    js.gripper_width_m = 0.0
    js.holding_label = ""
    good_js = js.encode()
    js.position_rad = [float("nan")] * 6
    nan_js = js.encode()
    depth = t.depth_frame_t()
    # Oversize: a header beyond the 1280x720 frame cap (a real multi-MB datagram would already be
    # dropped by the kernel's socket buffer before LCM sees it).
    depth.width, depth.height, depth.encoding = 5000, 5000, 1
    depth.fx = depth.fy = 500.0
    depth.cx, depth.cy = 700.0, 400.0
    depth.T_base_camera_position_m = [0.0, 0.0, 1.0]
    depth.T_base_camera_quaternion_xyzw = [1.0, 0.0, 0.0, 0.0]
    depth.data = bytes(4096)
    depth.data_size = len(depth.data)
    depth.color_data = b""  # COLOR_NONE (lcm-gen's Python default for a byte array is a str)
    # A colour image that is not aligned (not width * height * 3 bytes): rejected as a whole.
    bad_color = t.depth_frame_t()
    bad_color.width, bad_color.height, bad_color.encoding = 4, 3, 0
    bad_color.fx = bad_color.fy = 500.0
    bad_color.cx, bad_color.cy = 1.5, 1.0
    bad_color.T_base_camera_position_m = [0.0, 0.0, 1.0]
    bad_color.T_base_camera_quaternion_xyzw = [1.0, 0.0, 0.0, 0.0]
    bad_color.data = bytes(24)
    bad_color.data_size = 24
    bad_color.color_encoding = 1
    bad_color.color_data = bytes(30)
    bad_color.color_data_size = 30
    cases = {
        "truncated_task": (rig.ch["task_request"], _task_bytes(t, 77, "reach 200 -230 5")[:-7]),
        "wrong_type_on_task_channel": (rig.ch["task_request"], good_js),
        "nan_joint_state": (rig.ch["joint_state"], nan_js),
        "oversize_depth_frame": (rig.ch["depth_frame"], depth.encode()),
        "misaligned_colour_depth_frame": (rig.ch["depth_frame"], bad_color.encode()),
        "garbage_estop": (rig.ch["estop"], b"\x00\x01garbage"),
    }
    for name, (ch, data) in cases.items():
        t0 = time.monotonic()
        rig.bus.publish(ch, data)
        st = rig.bus.wait_status(lambda m: m.result == 3 and "malformed" in m.error_message, 2.0, since=t0)
        check("malformed_" + name, st is not None and rig.daemon.poll() is None, error=st and st[1].error_message[:120])
    rc, last, _ = rig.cmd("task", "pick banana > place in container", timeout=30)
    check("unknown_object", rc == 1 and "banana" in last[0], last=last[0][-160:])
    rc, last, _ = rig.cmd("reach", "600", "0", "0", timeout=30)
    check("unreachable_target", rc == 1 and "failed" in last[0], last=last[0][-160:])
    rc, last, _ = rig.cmd("reach", "50", "0", "100", timeout=30)
    check("keepout_target", rc == 1, last=last[0][-160:])

    # 4. A flood: >= 1,000 requests/s for 5 s. Requests that arrive are answered, memory stays bounded.
    rss0 = rig.rss_kb()
    t0 = time.monotonic()
    sent = 0
    base = 10_000_000
    period = 1.0 / 1200.0
    while time.monotonic() - t0 < 5.0:
        rig.bus.publish(rig.ch["task_request"], _task_bytes(t, base + sent, primitive=1, target=(200.0, -230.0, 5.0)))
        sent += 1
        target = t0 + sent * period
        delay = target - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    rate = sent / (time.monotonic() - t0)
    time.sleep(1.0)
    rss1 = rig.rss_kb()
    with rig.bus.lock:
        answered = {m.request_id for ts, m in rig.bus.statuses if ts >= t0 and base <= m.request_id < base + sent}
    rig.cmd("estop", timeout=5)
    rig.cmd("clear", timeout=5)
    alive = rig.daemon.poll() is None
    check("flood_rate", rate >= 1000.0, rate_per_s=round(rate))
    # UDP multicast: under a 1,200/s flood some datagrams are lost in the kernel socket buffers
    # (of the daemon or of this driver) before any process sees them; measured 94-99.9 %.
    check("flood_answered", len(answered) >= 0.90 * sent, sent=sent, answered=len(answered))
    check("flood_daemon_alive", alive)
    check("flood_rss_bounded", rss1 - rss0 < 50_000, rss_before_kb=rss0, rss_after_kb=rss1)
    rc, last, _, attempts = rig.task("reach", "230", "-180", "5", timeout=60)
    check("reach_after_flood", rc == 0, last=last[0], attempts=attempts)
    rig.stop_twin()
    return res


def _done_replans(line: str) -> int | None:
    """N of the daemon's final 'done in X s, N re-plans' log."""
    try:
        return int(line.split(" re-plans")[0].rsplit(",", 1)[1])
    except (IndexError, ValueError):
        return None


def _first(statuses, pred):
    return next(((t, m) for t, m in statuses if pred(m)), (None, None))


def _final(statuses):
    return _first(statuses, lambda m: m.result != 0)   # RESULT_PENDING = 0


def _in_container(pos, scene) -> bool:
    box = next(o for o in scene["objects"] if o["label"] == "container")
    (cx, cy), (sx, sy, h) = box["centre_m"], box["size_m"]
    return abs(pos[0] - cx) < sx / 2 and abs(pos[1] - cy) < sy / 2 and pos[2] < h


def _monitor(path: Path) -> dict:
    return json.loads(path.read_text()) if path.exists() else {}


def _polyline_distance_xy(p, w) -> float:
    p = np.asarray(p[:2], float)
    best = float("inf")
    for a, b in zip(w[:-1, :2], w[1:, :2]):
        t = np.clip(np.dot(p - a, b - a) / max(float(np.dot(b - a, b - a)), 1e-12), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(p - (a + t * (b - a)))))
    return best


def _first_detection_change(bus: Bus, label: str, since: float, ref, min_move_m: float):
    """Monotonic time of the first detection of `label` after `since` that is min_move_m or more
    (xy) from ref (ref None: the first time it is seen at all)."""
    with bus.lock:
        dets = list(bus.detections)
    for t, seen in dets:
        if t < since or label not in seen:
            continue
        if ref is None or np.hypot(seen[label][0] - ref[0], seen[label][1] - ref[1]) >= min_move_m:
            return t, seen[label]
    return None, None


def _stale(*finals) -> str:
    """The error of the first final status that says the watchdog tripped, else ''. The safety
    thread's own status reads error "no joint state for N ms", log "stopped_stale_state"; a task
    refused or stopped for it reads "stopped_stale_state: ..."."""
    for m in finals:
        if m is not None and ("stale" in m.error_message or "stale" in m.log):
            return f"{m.error_message} ({m.log})"
    return ""


def _rid(line: str) -> int | None:
    return int(line.split("request=")[1].split()[0]) if "request=" in line else None


def _events_queue_preempt(rig: Rig):
    """a. a request sent while another executes waits in the queue and runs after it;
    b. a --preempt request stops the running one and runs instead."""
    checks, fig = [], {}

    def check(name, ok, **info):
        checks.append({"name": name, "ok": bool(ok), **info})

    def wait_log(rid, text, timeout):
        return rig.bus.wait_status(lambda m: m.request_id == rid and text in m.log, timeout)

    rig.start_twin(scene_json=EVENTS_SCENE)
    rig.start_daemon()
    rig.wait_ready()
    # a. A pick-and-place (~4 s of motion), then a reach 0.5 s into it.
    a = rig.spawn_cmd("task", "pick cube > place in container", timeout=90)
    a_rid = a.wait_rid()
    ex = wait_log(a_rid, "executing", 30) if a_rid else None
    time.sleep(0.5)
    b = rig.spawn_cmd("reach", "250", "100", "5", timeout=120)
    b_rid = b.wait_rid()
    a_rc, a_last = a.wait()
    b_rc, b_last = b.wait()
    sa, sb = rig.bus.statuses_of(a_rid), rig.bus.statuses_of(b_rid)
    a_done, a_msg = _final(sa)
    b_queued, _ = _first(sb, lambda m: m.log == "queued")
    b_planning, _ = _first(sb, lambda m: m.log == "planning")
    b_done, b_msg = _final(sb)
    stale = _stale(a_msg, b_msg)
    check("queue_second_request_queued_while_first_executes",
          ex is not None and None not in (b_queued, a_done) and ex[0] < b_queued < a_done,
          b_queued_after_a_executing_s=ex and b_queued and round(b_queued - ex[0], 3))
    check("queue_runs_after_the_first", None not in (a_done, b_planning) and b_planning >= a_done,
          b_planning_after_a_done_ms=None if None in (a_done, b_planning) else round((b_planning - a_done) * 1e3, 1))
    check("queue_both_succeed", a_rc == 0 and b_rc == 0, a=a_last[-160:], b=b_last[-160:])
    if None not in (a_done, b_queued, b_done):
        fig["queue"] = {"a_s": round(a_done - a.t_sent, 2), "b_waited_in_queue_s": round(a_done - b_queued, 2),
                        "b_s_after_a": round(b_done - a_done, 2)}
    # b. A pick-and-place, preempted 0.3 s into its motion (on the way to the can) by a reach.
    a = rig.spawn_cmd("task", "pick can > place on table", timeout=90)
    a_rid = a.wait_rid()
    ex = wait_log(a_rid, "executing", 30) if a_rid else None
    time.sleep(0.3)
    b = rig.spawn_cmd("--preempt", "reach", "180", "60", "5", timeout=60)
    b_rid = b.wait_rid()
    a_rc, a_last = a.wait()
    b_rc, b_last = b.wait()
    sa, sb = rig.bus.statuses_of(a_rid), rig.bus.statuses_of(b_rid)
    a_done, a_msg = _final(sa)
    b_planning, _ = _first(sb, lambda m: m.log == "planning")
    b_done, b_msg = _final(sb)
    stale = stale or _stale(a_msg, b_msg)
    check("preempt_stops_the_running_request",
          ex is not None and a_rc == 1 and a_msg is not None and a_msg.error_message == "preempted by a newer request",
          a_error=a_msg and a_msg.error_message, a_rc=a_rc)
    check("preempt_new_request_succeeds", b_rc == 0 and None not in (b_planning, a_done) and b_planning >= a_done,
          b=b_last[-160:])
    if None not in (a_done, b_done):
        fig["preempt"] = {"a_stopped_after_b_sent_ms": round((a_done - b.t_sent) * 1e3, 1),
                          "b_planning_after_a_stopped_ms": b_planning and round((b_planning - a_done) * 1e3, 1),
                          "b_s": round(b_done - b.t_sent, 2)}
    rig.stop_daemon()
    rig.stop_twin()
    return checks, fig, stale


def _events_target_moved(rig: Rig):
    """c. The twin pushes the cube 4 cm, 0.4 s after the plan arrives (before the grasp)."""
    checks, fig = [], {}

    def check(name, ok, **info):
        checks.append({"name": name, "ok": bool(ok), **info})

    rig.start_twin(scene_json=EVENTS_SCENE, extra=("--inject", "nudge", "--inject-trigger", "plan",
                                                   "--inject-delay-s", "0.4"))
    rig.start_daemon()
    rig.wait_ready()
    ref = _first_detection_change(rig.bus, "cube", time.monotonic() - 0.5, None, 0.0)[1]
    t0 = time.monotonic()
    rc, last, dt = rig.cmd("task", "pick cube > place in container", timeout=90)
    st = rig.bus.statuses_of(_rid(last[0]))
    t_re, _ = _first(st, lambda m: m.log == "re-grounding: target_moved")
    _, final = _final(st)
    t_moved, _ = _first_detection_change(rig.bus, "cube", t0, ref, 0.03) if ref else (None, None)
    rig.stop_daemon()
    mon_path = rig.monitors[-1]
    rig.stop_twin()
    mon = _monitor(mon_path)
    nudges = [e for e in mon.get("events", []) if e["event"] == "inject_nudge"]
    cube = next((o["position_m"] for o in mon.get("objects_final", []) if o["label"] == "cube"), None)
    react_ms = None if None in (t_re, t_moved) else round((t_re - t_moved) * 1e3, 1)
    check("nudge_injected_before_the_grasp", len(nudges) == 1 and nudges[0]["object"] == "cube",
          nudge=nudges and nudges[0])
    check("target_moved_reported", t_re is not None, after_detection_moved_ms=react_ms)
    check("target_moved_task_succeeds", rc == 0, last=last[0][-160:])
    check("target_moved_cube_in_container", cube is not None and _in_container(cube, EVENTS_SCENE), cube_final_m=cube)
    fig["target_moved"] = {"task_s": round(dt, 2), "replans": _done_replans(last[0]),
                           "reground_after_detection_moved_ms": react_ms,
                           "nudge_from_to_m": nudges and [nudges[0]["from_m"], nudges[0]["to_m"]], "cube_final_m": cube}
    return checks, fig, _stale(final)


def _events_path_blocked(rig: Rig):
    """d. An obstacle slides into the carry's path 0.6 s after the grasp (the daemon has closed the
    gripper and backed off the cube, and lifts it)."""
    checks, fig = [], {}

    def check(name, ok, **info):
        checks.append({"name": name, "ok": bool(ok), **info})

    rig.start_twin(scene_json=EVENTS_SCENE, extra=("--inject", "drift", "--inject-trigger", "grasp",
                                                   "--inject-delay-s", "0.6"))
    rig.start_daemon()
    rig.wait_ready()
    t0 = time.monotonic()
    rc, last, dt = rig.cmd("task", "pick cube > place in container", timeout=90)
    rid = _rid(last[0])
    st, plans = rig.bus.statuses_of(rid), rig.bus.plans_of(rid)
    t_re, _ = _first(st, lambda m: m.log == "re-grounding: path_blocked")
    _, final = _final(st)
    t_seen, _ = _first_detection_change(rig.bus, "bottle", t0, None, 0.0)
    rig.stop_daemon()
    mon_path = rig.monitors[-1]
    rig.stop_twin()
    mon = _monitor(mon_path)
    drift = [e for e in mon.get("events", []) if e["event"] == "inject_drift_start"]
    grasp = [e for e in mon.get("events", []) if e["event"] == "grasp"]
    cube = next((o["position_m"] for o in mon.get("objects_final", []) if o["label"] == "cube"), None)
    # The re-plan starts where the arm was stopped: its first TCP waypoint is on the first plan's
    # path, away from where that plan started.
    info = {}
    from_here = False
    after = [(t, m) for t, m in plans if t_re is not None and t >= t_re]
    if plans and after:
        w0 = np.asarray(plans[0][1].waypoints_m, float).reshape(-1, 3)
        w1 = np.asarray(after[0][1].waypoints_m, float).reshape(-1, 3)
        cube0 = next(o["centre_m"] for o in EVENTS_SCENE["objects"] if o["label"] == "cube")
        info = {"replan_first_waypoint_m": w1[0].round(3).tolist(),
                "from_first_plan_start_m": round(float(np.linalg.norm(w1[0] - w0[0])), 3),
                "off_first_plan_path_m": round(_polyline_distance_xy(w1[0], w0), 3),
                # above the grasp and higher than it: stopped during the lift of the carry
                "replan_start_from_grasp_xy_m": round(float(np.hypot(w1[0][0] - cube0[0], w1[0][1] - cube0[1])), 3),
                "replan_start_height_m": round(float(w1[0][2]), 3),
                "replan_after_status_ms": round((after[0][0] - t_re) * 1e3, 1),
                "replan_used_astar_fallback": bool(after[0][1].used_fallback)}
        from_here = info["from_first_plan_start_m"] > 0.05 and info["off_first_plan_path_m"] < 0.03
    react_ms = None if None in (t_re, t_seen) else round((t_re - t_seen) * 1e3, 1)
    check("drift_injected_during_the_carry", len(drift) == 1 and len(grasp) >= 1 and drift[0]["t_s"] > grasp[0]["t_s"],
          drift=drift and drift[0])
    check("path_blocked_reported", t_re is not None, after_obstacle_first_detected_ms=react_ms)
    check("path_blocked_replans_from_the_current_cell", from_here, **info)
    check("path_blocked_task_succeeds", rc == 0, last=last[0][-160:])
    check("path_blocked_cube_in_container", cube is not None and _in_container(cube, EVENTS_SCENE), cube_final_m=cube)
    check("path_blocked_no_collision", mon.get("collisions", {}).get("count", -1) == 0,
          collisions=mon.get("collisions", {}).get("count"),
          carried_object_contacts=mon.get("carried_object_contacts", {}).get("count"))
    fig["path_blocked"] = {"task_s": round(dt, 2), "replans": _done_replans(last[0]),
                           "reground_after_obstacle_detected_ms": react_ms, **info}
    return checks, fig, _stale(final)


def _grasp_event_task(rig: Rig, inject: tuple):
    """One pick-and-place of the events scene on a fresh twin (inject: its --inject arguments;
    without the oracle the twin publishes no grasp signal, as the real Lite 6) and daemon:
    (rc, last, dt, statuses, final status, daemon log lines, monitor summary, oracle)."""
    oracle = getattr(rig.args, "oracle_detections", False)
    # The oracle reads holding_label: there the twin keeps its grasp signal.
    rig.start_twin(scene_json=EVENTS_SCENE, extra=(*inject, *(() if oracle else ("--no-grasp-signal",))))
    rig.start_daemon()
    rig.wait_ready()
    rc, last, dt = rig.cmd("task", "pick cube > place in container", timeout=120)
    st = rig.bus.statuses_of(_rid(last[0]))
    _, final = _final(st)
    rig.stop_daemon()
    daemon_log = Path(rig.daemon_log.name).read_text(errors="replace").splitlines()
    mon_path = rig.monitors[-1]
    rig.stop_twin()
    return rc, last, dt, st, final, daemon_log, _monitor(mon_path), oracle


def _events_grasp_missed(rig: Rig):
    """e. The twin's first grasp misses (the fingers close beside the cube, which stays) and it
    publishes no grasp signal (holding_label always "", as the real Lite 6): the daemon sees the
    cube still standing once the carry has lifted, opens, grasps again and finishes the task."""
    checks, fig = [], {}

    def check(name, ok, **info):
        checks.append({"name": name, "ok": bool(ok), **info})

    rc, last, dt, st, final, daemon_log, mon, oracle = _grasp_event_task(rig, ("--inject", "miss"))
    _, again = _first(st, lambda m: m.log.startswith("grasp missed (") and m.log.endswith("grasping again"))
    events = mon.get("events", [])
    misses = [e for e in events if e["event"] == "inject_miss"]
    grasps = [e for e in events if e["event"] == "grasp"]
    seen = [ln for ln in daemon_log if "event=grasp_missed" in ln]
    source = "oracle" if oracle else "perception"
    cube = next((o["position_m"] for o in mon.get("objects_final", []) if o["label"] == "cube"), None)
    check("grasp_miss_injected_first", len(misses) == 1 and len(grasps) == 1 and misses[0]["t_s"] < grasps[0]["t_s"],
          misses=len(misses), grasps=len(grasps))
    check("grasp_missed_detected_from_" + source, len(seen) == 1 and f'source="{source}"' in seen[0]
          and (oracle or "still standing" in seen[0]), log=seen[:2])
    check("grasp_missed_grasps_again", again is not None, log=again and again.log[-160:])
    check("grasp_missed_task_succeeds", rc == 0, last=last[0][-160:])
    check("grasp_missed_cube_in_container", cube is not None and _in_container(cube, EVENTS_SCENE), cube_final_m=cube)
    check("grasp_missed_no_collision", mon.get("collisions", {}).get("count", -1) == 0,
          collisions=mon.get("collisions", {}).get("count"))
    fig["grasp_missed"] = {"task_s": round(dt, 2), "replans": _done_replans(last[0]), "source": source,
                           "grasp_signal": oracle, "cube_final_m": cube}
    # The miss happens once per twin: a watchdog trip runs the scenario again from the start.
    return checks, fig, _stale(final) or (last[0] if "stale" in last[0] else "")


def _events_grasp_dropped(rig: Rig):
    """f. The cube falls out of the closed gripper 1 s after the grasp, with no grasp signal from
    the twin: the daemon sees it away from the gripper (or back at its spot, if it fell before the
    camera confirmed the grasp), stops the carry, opens, picks it up again and finishes the task."""
    checks, fig = [], {}

    def check(name, ok, **info):
        checks.append({"name": name, "ok": bool(ok), **info})

    rc, last, dt, st, final, daemon_log, mon, oracle = _grasp_event_task(
        rig, ("--inject", "drop", "--inject-trigger", "grasp", "--inject-delay-s", "1.0"))
    # Fallen after the camera confirmed the grasp: lost; before (a loaded machine perceives late),
    # it stands at its spot again: missed. Either way the camera must catch it and pick again.
    _, again = _first(st, lambda m: m.log.startswith(("grasp lost (", "grasp missed (")) and m.log.endswith("grasping again"))
    events = mon.get("events", [])
    drops = [e for e in events if e["event"] == "inject_drop"]
    grasps = [e for e in events if e["event"] == "grasp"]
    lost = [ln for ln in daemon_log if "event=grasp_lost" in ln or ("event=grasp_missed" in ln and "perception" in ln)]
    cube = next((o["position_m"] for o in mon.get("objects_final", []) if o["label"] == "cube"), None)
    check("grasp_drop_injected" if oracle else "grasp_drop_injected_then_grasped_again",
          len(drops) == 1 and len(grasps) == (1 if oracle else 2), drops=drops[:1], grasps=len(grasps))
    if oracle:   # the oracle's holding_label is checked at the close only: the drop goes unseen
        check("grasp_dropped_oracle_unseen", not lost, log=lost[:1])
    else:
        check("grasp_lost_seen_by_the_camera", bool(lost) and again is not None, log=lost[:1],
              status=again and again.log[-200:])
        check("grasp_lost_task_succeeds", rc == 0, last=last[0][-160:])
        check("grasp_lost_cube_in_container", cube is not None and _in_container(cube, EVENTS_SCENE), cube_final_m=cube)
    check("grasp_lost_no_collision", mon.get("collisions", {}).get("count", -1) == 0,
          collisions=mon.get("collisions", {}).get("count"))
    fig["grasp_dropped"] = {"task_s": round(dt, 2), "replans": _done_replans(last[0]), "cube_final_m": cube,
                            "seen_as": again and again.log.split(" (")[0]}
    return checks, fig, _stale(final) or (last[0] if "stale" in last[0] else "")


def suite_events(rig: Rig) -> dict:
    """Queueing, preemption and the two re-grounding events, each scenario on a fresh twin and
    daemon. A scenario in which a request was stopped by the joint-state watchdog (load) is run
    again from the start (a fresh world), at most MAX_RESENDS times; the trips are counted."""
    res: dict = {"checks": [], "figures": {}, "attempts": {}}
    for name, fn in (("queue_preempt", _events_queue_preempt), ("target_moved", _events_target_moved),
                     ("path_blocked", _events_path_blocked), ("grasp_missed", _events_grasp_missed),
                     ("grasp_dropped", _events_grasp_dropped)):
        if rig.args.scenario and name not in rig.args.scenario:
            continue
        for attempt in range(1 + MAX_RESENDS):
            checks, fig, stale = fn(rig)
            if not stale or attempt == MAX_RESENDS:
                break
            rig.watchdog_trips.append({"task": name, "attempt": attempt + 1, "last": stale})
            log("watchdog trip in", name, "- running it again:", stale)
        for c in checks:
            log("check", c["name"], "ok" if c["ok"] else "FAIL", {k: v for k, v in c.items() if k not in ("name", "ok")})
        res["checks"] += checks
        res["figures"].update(fig)
        res["attempts"][name] = attempt + 1
    return res


TILTED_COLLECT_VIEWS = 12   # solve needs 10; two to spare for a pose the daemon refuses


def suite_calibcollect(rig: Rig) -> dict:
    """pathformer_calibrate collect through the daemon: reach requests, the twin's joint states, and
    images rendered at those states by calib_render snapshot (eye-in-hand: the camera on the flange,
    the board on the table). Reach poses are tool-down, so the set turns about one axis only:
    collect must warn and solve must refuse it, writing nothing."""
    import shutil
    import yaml
    from pathformer import robot
    from pathformer.sim import calib_render
    from pathformer.sim.depth_camera import CameraConfig
    res: dict = {"checks": []}

    def check(name, ok, **info):
        res["checks"].append({"name": name, "ok": bool(ok), **info})
        log("check", name, "ok" if ok else "FAIL", info)

    cal = Path(rig.args.bin_dir).parent / "calibrate" / "pathformer_calibrate"
    out = rig.out / "calibcollect"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    subprocess.run([str(cal), "board", "--out", str(out / "board.png"), "--px-per-square", "200", "--margin-px", "100"],
                   check=True, stdout=subprocess.DEVNULL)
    # Poses whose camera sees most of the board (checked offline with the renderer's camera model).
    targets = [[300.0, -60.0, 350.0], [250.0, -60.0, 380.0], [280.0, -80.0, 330.0], [260.0, -20.0, 400.0]]
    (out / "poses.yaml").write_text(json.dumps({"targets_mm": targets}))
    cfg = calib_render.RenderConfig(setup="eye_in_hand")
    fx = (cfg.width / 2.0) / math.tan(math.radians(CameraConfig.hfov_deg) / 2.0)
    capture = (f"env PYTHONPATH={REPO / 'python_train'} MUJOCO_GL=egl {sys.executable} -m pathformer.sim.calib_render "
               f"snapshot --board {out / 'board.png'} --setup eye_in_hand --width {cfg.width} --height {cfg.height} "
               f"--lcm-url '{rig.url}' --channel {rig.ch['joint_state']}")
    rig.start_twin(density="empty", extra=("--no-color",))  # collect renders its own images: spare the CPU
    rig.start_daemon()
    rig.wait_ready()
    t0 = time.monotonic()
    p = subprocess.run([str(cal), "collect", "--poses", str(out / "poses.yaml"), "--out", str(out / "run"),
                        "--capture-cmd", capture, "--camera-serial", "twin", "--setup", "eye_in_hand",
                        "--width", str(cfg.width), "--height", str(cfg.height), "--fx", repr(fx), "--fy", repr(fx),
                        "--cx", repr((cfg.width - 1) / 2.0), "--cy", repr((cfg.height - 1) / 2.0), "--timeout-s", "90",
                        "--retries", "3"],  # a reach stopped on a late joint state (a loaded CI machine) is sent again
                       env=rig.env, capture_output=True, text=True, timeout=600)
    log("collect", f"exit {p.returncode} in {time.monotonic() - t0:.1f}s", p.stdout.strip(), p.stderr.strip()[-2000:])
    views_path = out / "run" / "views.yaml"
    views = yaml.safe_load(views_path.read_text())["views"] if views_path.exists() else []
    check("collect captured every pose with the board visible", len(views) == len(targets), views=len(views))
    chain = robot.load_chain(tip="tcp")
    errs = []
    for v in views:  # a skipped pose shifts the order: compare with the nearest target
        T, _, _ = robot.forward_kinematics(chain, np.array(v["joints_rad"]))
        errs.append(min(float(np.linalg.norm(T[0, :3, 3] * 1000.0 - np.array(t))) for t in targets))
    check("each view's joint state puts the TCP at its reach target (<= 3 mm)", bool(errs) and max(errs) <= 3.0,
          tcp_error_mm=[round(e, 2) for e in errs])
    check("collect warns that tool-down reach poses cannot be solved (exit 1)",
          p.returncode == 1 and "solve will refuse this set" in p.stderr, rc=p.returncode)
    s = subprocess.run([str(cal), "solve", "--views", str(views_path), "--out", str(out / "ext.yaml"), "--min-views", "3"],
                       capture_output=True, text=True, timeout=120)
    check("solve refuses the set as too similar and writes nothing",
          s.returncode == 1 and "too similar" in s.stderr and not (out / "ext.yaml").exists(), stderr=s.stderr.strip())
    # Tilted poses (tests/data/calib_poses_eye_in_hand.yaml, made by pathformer.sim.calib_poses):
    # the daemon's tilted reach ("reach X Y Z tilt A B"); this set solves and recovers the flange
    # camera of the twin.
    tilted = yaml.safe_load((REPO / "tests" / "data" / "calib_poses_eye_in_hand.yaml").read_text())["targets_mm"]
    tilted = tilted[:TILTED_COLLECT_VIEWS]
    (out / "tilted.yaml").write_text(json.dumps({"targets_mm": tilted}))
    t0 = time.monotonic()
    p2 = subprocess.run([str(cal), "collect", "--poses", str(out / "tilted.yaml"), "--out", str(out / "run_tilted"),
                         *p.args[6:]], env=rig.env, capture_output=True, text=True, timeout=900)
    log("collect tilted", f"exit {p2.returncode} in {time.monotonic() - t0:.1f}s", p2.stdout.strip(),
        p2.stderr.strip()[-2000:])
    vpath = out / "run_tilted" / "views.yaml"
    views2 = yaml.safe_load(vpath.read_text())["views"] if vpath.exists() else []
    tilt_err = []
    for v in views2:   # the tool axis of each view's joint state against its pose's tilted "down"
        T, _, _ = robot.forward_kinematics(chain, np.array(v["joints_rad"]))
        best = min(tilted, key=lambda t: float(np.linalg.norm(T[0, :3, 3] * 1000.0 - np.array(t[:3]))))
        a, b = np.radians(best[3]), np.radians(best[4])
        want = np.array([-np.sin(b) * np.cos(a), np.sin(a), -np.cos(b) * np.cos(a)])   # Ry(b) Rx(a) (0, 0, -1)
        tilt_err.append(float(np.degrees(np.arccos(np.clip(np.dot(T[0, :3, 2], want), -1.0, 1.0)))))
    check("collect captured the tilted poses (>= 10 views, exit 0)", len(views2) >= 10 and p2.returncode == 0,
          views=len(views2), rc=p2.returncode, stdout=p2.stdout.strip()[-300:])
    check("each tilted view's tool axis is its pose's tilt (<= 1 deg)", bool(tilt_err) and max(tilt_err) <= 1.0,
          tool_axis_error_deg=[round(e, 2) for e in tilt_err])
    s2 = subprocess.run([str(cal), "solve", "--views", str(vpath), "--out", str(out / "ext_tilted.yaml")],
                        capture_output=True, text=True, timeout=300)
    truth = out / "truth_eye_in_hand.yaml"
    truth.write_text(yaml.safe_dump({"setup": "eye_in_hand",
                                     "T_flange_camera": calib_render._pose_dict(calib_render.flange_camera_pose(cfg))}))
    cmp_ = calib_render.compare(truth, out / "ext_tilted.yaml") if s2.returncode == 0 else {}
    check("solve accepts the tilted set and recovers the flange camera (2 mm, 0.2 deg)",
          s2.returncode == 0 and cmp_.get("translation_error_mm", 1e9) <= 2.0 and cmp_.get("rotation_error_deg", 1e9) <= 0.2,
          rc=s2.returncode, stderr=s2.stderr.strip()[-300:], compare=cmp_)
    res["figures"] = {"tilted_views": len(views2), "tilted_compare": cmp_, "tilted_collect_s": round(time.monotonic() - t0, 1)}
    rig.stop_twin()
    return res


def main() -> int:
    ap = argparse.ArgumentParser()
    import trust_suites
    ap.add_argument("--suite", choices=["reach", "pickplace", "faults", "events", "calibcollect", *trust_suites.SUITES], required=True)
    ap.add_argument("--attempts", type=int, default=300, help="security: attack messages per kind")
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--lcm-py", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--oracle-detections", action="store_true",
                    help="the daemon plans from the twin's ground-truth detections instead of its own perception")
    ap.add_argument("--scenario", action="append", default=[],
                    help="events: run only this scenario (repeatable: queue_preempt, target_moved, path_blocked, "
                         "grasp_missed)")
    args = ap.parse_args()
    if os.environ.get("PATHFORMER_IN_NETNS") != "1":
        print("driver.py: run me through netns_run.sh (private network namespace)", file=sys.stderr)
        return 2
    rig = Rig(args, args.suite)
    global _SIGN
    _SIGN = (rig.signer, rig.ch["task_request"])
    t0 = time.monotonic()
    try:
        res = {"reach": suite_reach, "pickplace": suite_pickplace, "faults": suite_faults,
               "events": suite_events, "calibcollect": suite_calibcollect, **trust_suites.SUITES}[args.suite](rig)
    finally:
        rig.close()
    res["monitor"] = rig.monitor_totals()
    res["watchdog_trips_resent"] = len(rig.watchdog_trips)
    res["watchdog_trips"] = rig.watchdog_trips
    res["wall_s"] = round(time.monotonic() - t0, 1)
    ok = True
    if "tasks" in res:
        n_ok = sum(r["ok"] for r in res["tasks"])
        res["success_rate"] = n_ok / len(res["tasks"])
        ok = res["success_rate"] >= 0.95
    if "checks" in res:
        ok = ok and all(c["ok"] for c in res["checks"])
    mon = res["monitor"]
    ok = ok and mon["collisions"] == 0 and mon["joint_limit_violations"] == 0 and mon["velocity_violations"] == 0 \
        and mon["implied_velocity_violations"] == 0
    Path(args.out, f"integration_{args.suite}.json").write_text(json.dumps(res, indent=1))
    log("summary", json.dumps({k: v for k, v in res.items() if k not in ("tasks", "checks")}),
        "success_rate=%s" % res.get("success_rate"), "PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
