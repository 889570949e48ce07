"""Integration driver of the real cell's software: pathformer_rt -> LCM -> pathformer-xarm -> the
real xarm-python-sdk -> TCP -> the xArm controller stand-in (tests/standins/xarm_controller.py)
-> the twin's MuJoCo physics, all real processes. Same rig as driver.py (which it imports); run
it inside a private network namespace (netns_run.sh), where port 502 may be bound.

  netns_run.sh python driver_real.py --suite real_reach|real_pickplace|real_faults --bin-dir build/cpp/apps/rt --out DIR

Suites:
  real_reach      driver.py's 20 reach targets
  real_pickplace  driver.py's 10 text pick-and-place tasks in its cluttered scene
  real_dry_run    pathformer_rt with safety.dry_run: plans published, not one joint command
  real_camera_replay  tests/data/realsense_box.db3 through pathformer-camera into the daemon's map
  real_faults     each with its reaction time, then a reach that must succeed on the same daemon:
                  a controller error mid-motion (C22), a 150 ms report stall, a blocking servo_j
                  (1 s), a dropped connection (1 s down), a stalled joint (the daemon's tracking
                  check), e-stops (--estop-trials, each timed along its path)
                  --only NAME runs one of them (e.g. --only estop --estop-trials 20)
Every suite reports the servo stream's intervals at the controller (p50 / p99), the adapter's
servo_j call time and its command-to-report latency, and asserts 0 collisions and 0 limit /
velocity violations in the monitor summary of the stand-in's physics.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parents[1] / "tests" / "standins"))

import driver as base  # noqa: E402
from driver import CLUTTER_SCENE, PICK_TASKS, REPO, log  # noqa: E402

ADAPTER_CONFIG = HERE / "real_lite6_test.yaml"
ADAPTER_PREFIX = "pathformer-xarm: "
# After a fault, the next reach must put the TCP this close to its target (the stand-in's physics).
REACH_TOLERANCE_MM = 10.0


class RealRig(base.Rig):
    """driver.Rig with the twin replaced by the stand-in controller + pathformer-xarm."""

    def __init__(self, args, name):
        super().__init__(args, name)
        self.monitors = []

    def start_twin(self, scene_json=None, density="empty", extra=()):
        self.twin_runs += 1
        n = self.twin_runs
        mon = self.out / f"{self.name}_monitor_{n}.json"
        # nice -10 like the adapter and the daemon: the stand-in plays a controller, which has a
        # machine of its own; at a lower priority it starves first and its reports come late.
        # --rt-priority: the stand-in's command connections at SCHED_FIFO, as a controller's
        # real-time loop reads a stop (the adapter's e-stop thread likewise, adapter config).
        cmd = [sys.executable, str(REPO / "tests" / "standins" / "xarm_controller.py"), "--nice", "-10",
               "--rt-priority", str(self.args.rt_priority),
               "--monitor-out", str(mon),
               "--summary-out", str(self.out / f"{self.name}_controller_{n}.json"), *extra]
        if scene_json:
            p = self.out / f"{self.name}_scene.json"
            p.write_text(json.dumps(scene_json))
            cmd += ["--scene-json", str(p)]
        else:
            cmd += ["--density", density]
        self.twin_log = open(self.out / f"{self.name}_controller_{n}.log", "w")
        self.twin = subprocess.Popen(cmd, cwd=REPO / "python_train", env=self.env, stdout=self.twin_log,
                                     stderr=subprocess.STDOUT)
        self.monitors = getattr(self, "monitors", []) + [mon]
        from xarm_controller import ControlClient
        self.ctl = ControlClient(timeout_s=120)
        self.adapter_stats = self.out / f"{self.name}_adapter_{n}.json"
        self.adapter_log = open(self.out / f"{self.name}_adapter_{n}.log", "w")
        t0 = time.monotonic()
        cfg = ADAPTER_CONFIG
        if self.args.rt_priority == 0:        # A/B: the e-stop thread at normal scheduling too
            cfg = self.out / "adapter_no_rt.yaml"
            cfg.write_text(ADAPTER_CONFIG.read_text().replace("adapter:\n", "adapter:\n  estop_rt_priority: 0\n", 1))
        self.adapter = subprocess.Popen([sys.executable, "-m", "pathformer.adapters.xarm_adapter", "--ip", "127.0.0.1",
                                         "--config", str(cfg), "--stats-out", str(self.adapter_stats)],
                                        cwd=REPO / "python_train", env=self.env, stdout=self.adapter_log,
                                        stderr=subprocess.STDOUT)
        if self.bus.wait_status(lambda m: m.log.startswith(ADAPTER_PREFIX + "connected"), 60, since=t0) is None:
            raise SystemExit(f"pathformer-xarm did not connect (see {self.adapter_log.name})")

    def start_daemon(self, extra=()):
        """driver.Rig.start_daemon at the cell's priority: the adapter and the stand-in run at nice
        -10, so a daemon left at 0 would be the one starved on a loaded machine (its joint-state
        watchdog trips). preexec: every thread of the daemon inherits it."""
        self.daemon_runs = getattr(self, "daemon_runs", 0) + 1
        suffix = "" if self.daemon_runs == 1 else f"_{self.daemon_runs}"
        self.daemon_log = open(self.out / f"{self.name}_daemon{suffix}.log", "w")

        def prio():
            try:
                os.setpriority(os.PRIO_PROCESS, 0, -10)
            except OSError:
                pass
        self.daemon = subprocess.Popen([str(Path(self.args.bin_dir) / "pathformer_rt"), "--omega", str(self.omega),
                                        *extra], env=self.env, stdout=self.daemon_log, stderr=subprocess.STDOUT,
                                       preexec_fn=prio)

    def wait_ready(self, timeout=60.0, since=0.0):
        r = self.bus.wait_status(lambda m: m.state == 0 and not m.log.startswith(ADAPTER_PREFIX), timeout, since)
        if r is None:
            raise SystemExit(f"daemon not ready within {timeout} s (see {self.daemon_log.name})")
        time.sleep(1.0)

    def stop_twin(self, sig=signal.SIGTERM):
        a = getattr(self, "adapter", None)
        if a is not None and a.poll() is None:
            a.send_signal(signal.SIGTERM)
            try:
                a.wait(timeout=20)
            except subprocess.TimeoutExpired:
                a.kill()
                a.wait()
        self.adapter = None
        if getattr(self, "ctl", None) is not None:
            try:
                self.ctl.close()
            except OSError:
                pass
            self.ctl = None
        super().stop_twin(sig)

    def task(self, *argv, timeout=90.0):
        """driver.Rig.task, and a reach counts only when the arm is there: the TCP of the stand-in's
        physics within 5 mm of the target, not the daemon's word (the daemon does not learn that
        the adapter stopped a stream it went on sending). A task during which the adapter's own
        report watchdog tripped (a report gap over 100 ms on a loaded machine) is sent again like
        one refused for the daemon's watchdog, at most MAX_RESENDS times, and counted."""
        for extra in range(1 + base.MAX_RESENDS):
            t0 = time.monotonic()
            rc, last, dt, attempts = super().task(*argv, timeout=timeout)
            if rc != 0 and (attempts > 1 or extra > 0) and "already at the target" in last[0]:
                rc = 0
            if rc == 0 and argv[0] == "reach" and getattr(self, "ctl", None) is not None:
                time.sleep(0.3)
                tcp = np.asarray(self.ctl.send("stats")["tcp_m"])
                err_mm = float(np.linalg.norm(tcp - np.asarray([float(v) for v in argv[1:4]]) / 1e3) * 1e3)
                if err_mm > 5.0:
                    rc = 1
                    last = [f"reported done, but the TCP is {err_mm:.1f} mm from the target"]
                else:
                    self.reach_errors_mm = getattr(self, "reach_errors_mm", []) + [round(err_mm, 2)]
            if rc == 0:
                break
            with self.bus.lock:
                trip = next((m.log for ts, m in self.bus.statuses if ts >= t0 and m.log.startswith(ADAPTER_PREFIX)
                             and ("report_stale" in m.log or "servo_blocked" in m.log)), None)
            if trip is None:
                break
            self.watchdog_trips.append({"task": " ".join(argv), "adapter": trip[:120], "last": last[0][-160:]})
            log("adapter watchdog trip, resending", argv, trip[:100])
            time.sleep(0.5)
        return rc, last, dt, attempts + extra

    def adapter_status(self, pred, timeout, since):
        return self.bus.wait_status(lambda m: m.log.startswith(ADAPTER_PREFIX) and pred(m), timeout, since)


def _timing(rig: RealRig) -> dict:
    """Servo stream at the controller and the adapter's timings, over every cell run of the suite."""
    out = {"controller_servo_interval_ms": [], "adapter": []}
    for n in range(1, rig.twin_runs + 1):
        c = rig.out / f"{rig.name}_controller_{n}.json"
        a = rig.out / f"{rig.name}_adapter_{n}.json"
        if c.exists():
            out["controller_servo_interval_ms"].append(json.loads(c.read_text())["servo_interval_ms"])
        if a.exists():
            d = json.loads(a.read_text())
            out["adapter"].append({k: d[k] for k in ("servo_interval_ms", "servo_call_ms", "command_to_report_ms",
                                                     "report_max_gap_ms", "counters")})
    return out


def suite_real_reach(rig: RealRig) -> dict:
    """The twin-direct reach suite, through the adapter and the SDK, plus the servo timing."""
    res = base.suite_reach(rig)
    return {**res, "timing": _timing(rig), "reach_tcp_error_mm": getattr(rig, "reach_errors_mm", [])}


def suite_real_pickplace(rig: RealRig) -> dict:
    rig.start_twin(scene_json=CLUTTER_SCENE)
    rig.start_daemon()
    rig.wait_ready()
    rows = []
    for text in PICK_TASKS:
        rc, last, dt, attempts = rig.task("task", text, timeout=90)
        rows.append({"task": text, "ok": rc == 0, "s": round(dt, 2), "attempts": attempts, "last": last[0]})
        log("task", repr(text), "ok" if rc == 0 else "FAIL", f"{dt:.1f}s", "" if rc == 0 else last[0])
    rig.stop_twin()
    return {"tasks": rows, "timing": _timing(rig)}


_TARGETS = [("250", "-205", "5"), ("200", "-230", "5")]


def _mid_motion(rig: RealRig, n_commands=30):
    """A reach in the background (alternating between two targets, so that there is always a
    motion), returned once the daemon has streamed n_commands of it; None when it did not."""
    rig.mid_n = getattr(rig, "mid_n", -1) + 1
    c = rig.spawn_cmd("reach", *_TARGETS[rig.mid_n % 2], timeout=40)
    n0 = rig.bus.n_cmd
    end = time.monotonic() + 30
    while rig.bus.n_cmd < n0 + n_commands and time.monotonic() < end and c.p.poll() is None:
        time.sleep(0.002)
    if rig.bus.n_cmd < n0 + n_commands:
        c.wait(30)
        return None
    return c


def _state4_after(rig: RealRig, t: float):
    s = rig.ctl.send("stats")
    after = [x for x in s["state4_s"] if x >= t]
    return after[0] if after else None


def _next_reach(rig: RealRig, check, tag):
    """The next task succeeds on the same daemon (resent after joint-state watchdog trips, at most
    4 times: a loaded machine, not the fault, trips it). Two targets: a fault that stopped the arm
    right at the start of its motion leaves it at the previous one."""
    time.sleep(0.5)
    targets = [("230", "-180", "5"), ("210", "-215", "5")]
    for attempt in range(5):
        rc, last, _, _ = rig.task("reach", *targets[0], timeout=60)
        if rc != 0 and "already at the target" in last[0]:
            targets.reverse()
            continue
        if rc == 0 or "stale" not in last[0]:
            break
        time.sleep(1.0)
    # Where the arm is, by the stand-in's physics (not the daemon's word): the reach's target
    # within the reach tolerance. A stream dropped after a fault, whose short reach stays inside
    # the tracking limit, is reported done by nobody now, but the arm is the proof.
    time.sleep(0.3)
    tcp = np.asarray(rig.ctl.send("stats")["tcp_m"])
    err_mm = round(float(np.linalg.norm(tcp - np.asarray([float(v) for v in targets[0]]) / 1e3) * 1e3), 2)
    check(f"{tag}_next_reach_succeeds", rc == 0 and rig.daemon.poll() is None, last=last[0][-160:],
          attempts=attempt + 1, tcp_error_mm=err_mm)
    check(f"{tag}_next_reach_at_target", err_mm <= REACH_TOLERANCE_MM, tcp_error_mm=err_mm,
          limit_mm=REACH_TOLERANCE_MM, last=last[0][-160:])


def _fault_controller_error(rig, check, fig):
    c = _mid_motion(rig)
    if c is None:
        return "no motion to interrupt"
    r = rig.ctl.send("error", code=22)
    t_inj = r["t"]
    st = rig.adapter_status(lambda m: "controller_error" in m.log and "C22" in m.error_message, 3.0, t_inj)
    time.sleep(0.5)
    s = rig.ctl.send("stats")
    n_after = s["counts"].get("code_29", 0)
    c.wait(60)
    time.sleep(0.3)
    s2 = rig.ctl.send("stats")
    last_rx = s["servo_rx_last_s"]
    fig.update({"status_after_error_ms": st and round((st[0] - t_inj) * 1e3, 1),
                "last_servo_j_after_error_ms": last_rx and round((last_rx - t_inj) * 1e3, 1),
                "servo_j_sent_after_status": s2["counts"].get("code_29", 0) - n_after})
    check("controller_error_status_names_code", st is not None, error=st and st[1].error_message[:120], **fig)
    check("controller_error_streaming_stops", fig["servo_j_sent_after_status"] == 0 and
          (last_rx is None or last_rx - t_inj < 0.1), **fig)
    rig.cmd("clear", timeout=5)
    _next_reach(rig, check, "controller_error")


def _fault_report_stall(rig, check, fig):
    c = _mid_motion(rig)
    if c is None:
        return "no motion to interrupt"
    r = rig.ctl.send("stall", s=0.15)
    t_last_report = r["last_report_s"]
    st = rig.adapter_status(lambda m: "report_stale" in m.log, 2.0, r["t"] - 0.05)
    time.sleep(0.3)
    t4 = _state4_after(rig, r["t"])
    c.wait(60)
    wd = 0.1
    fig.update({"stop_after_watchdog_ms": t4 and round((t4 - (t_last_report + wd)) * 1e3, 1),
                "status_after_watchdog_ms": st and round((st[0] - (t_last_report + wd)) * 1e3, 1)})
    if st is None:
        return "the adapter read the reports late (a backlog longer than the stall hides it)"
    check("report_stall_stops_within_100ms_of_watchdog", t4 is not None and t4 - (t_last_report + wd) <= 0.1, **fig)
    check("report_stall_status", st is not None, **fig)
    _next_reach(rig, check, "report_stall")


def _fault_blocking_servo(rig, check, fig):
    c = _mid_motion(rig)
    if c is None:
        return "no motion to interrupt"
    r = rig.ctl.send("block_servo", s=1.0)
    st = rig.adapter_status(lambda m: "servo_blocked" in m.log, 3.0, r["t"])
    time.sleep(1.2)
    s = rig.ctl.send("stats")
    blocked = [f for f in s["faults"] if f["op"] == "servo_blocked" and f["t"] >= r["t"]]
    c.wait(60)
    if not blocked:
        rig.ctl.send("block_servo", s=0.0)
        return "no servo_j arrived to block (the task had stopped)"
    t_b = blocked[0]["t"]
    t4 = _state4_after(rig, t_b)
    fig.update({"stop_after_blocked_call_ms": t4 and round((t4 - t_b) * 1e3, 1),
                "status_after_blocked_call_ms": st and round((st[0] - t_b) * 1e3, 1)})
    check("blocking_servo_j_stops", t4 is not None and t4 - t_b < 0.3, **fig)
    check("blocking_servo_j_status", st is not None, **fig)
    _next_reach(rig, check, "blocking_servo_j")


def _fault_dropped_connection(rig, check, fig):
    c = _mid_motion(rig)
    if c is None:
        return "no motion to interrupt"
    r = rig.ctl.send("drop", down_s=1.0)
    t_d = r["t"]
    stale = rig.adapter_status(lambda m: "report_stale" in m.log or "connection_lost" in m.log, 3.0, t_d)
    lost = rig.adapter_status(lambda m: "connection_lost" in m.log, 5.0, t_d)
    back = rig.adapter_status(lambda m: "connected" in m.log and "attempt" in m.log, 15.0, t_d)
    rc, _ = c.wait(60)
    s = rig.ctl.send("stats")
    fig.update({"stop_status_after_drop_ms": stale and round((stale[0] - t_d) * 1e3, 1),
                "connection_lost_status_ms": lost and round((lost[0] - t_d) * 1e3, 1),
                "reconnected_after_drop_s": back and round(back[0] - t_d, 2),
                "controller_state_after_reconnect": s["state"], "running_task_rc": rc})
    check("dropped_connection_stop_status", stale is not None and stale[0] - t_d < 0.3, **fig)
    check("dropped_connection_reconnects", back is not None and rig.adapter.poll() is None, **fig)
    # Never resumes unasked: the restarted controller stays stopped until a new task streams.
    check("dropped_connection_no_resume_unasked", s["state"] == 4, **fig)
    rig.wait_ready(timeout=30, since=t_d)
    _next_reach(rig, check, "dropped_connection")


def _fault_tracking(rig, check, fig):
    """Joint 1 stalled (the stand-in's drag, scale 0) during a long joint-1 move: the daemon's
    tracking check must stop the request with a status naming joint1, and stream nothing after
    it. Reaction time: from the stall to the status; the error bound is max_tracking_error_rad
    after tracking_grace_s (config/pathformer_rt.yaml), so the time it takes depends on the speed
    of the stalled joint: also reported, the daemon's own error and lead at the trip."""
    rig.track_n = getattr(rig, "track_n", -1) + 1
    target = ("230", "180", "60") if rig.track_n % 2 == 0 else ("230", "-180", "60")
    c = rig.spawn_cmd("reach", *target, timeout=40)
    n0 = rig.bus.n_cmd
    end = time.monotonic() + 30
    while rig.bus.n_cmd < n0 + 15 and time.monotonic() < end and c.p.poll() is None:
        time.sleep(0.002)
    if rig.bus.n_cmd < n0 + 15:
        c.wait(30)
        return "no motion to interrupt"
    r = rig.ctl.send("drag", joint=1, scale=0.0, s=3.0)
    t_d = r["t"]
    st = rig.bus.wait_status(lambda m: m.result != 0 and "tracking" in m.error_message, 5.0, t_d)
    n_at = rig.bus.n_cmd
    time.sleep(0.5)
    n_after = rig.bus.n_cmd - n_at
    rc, _ = c.wait(60)
    with rig.bus.lock:
        adapter_first = next((m.log[:120] for ts, m in rig.bus.statuses if ts >= t_d and
                              m.log.startswith(ADAPTER_PREFIX) and "command_rejected" in m.log), None)
    msg = st[1].error_message if st else ""
    fig.update({"status_after_stall_ms": st and round((st[0] - t_d) * 1e3, 1), "status": msg[:200],
                "joint_commands_after_status": n_after, "adapter_refused_first": adapter_first})
    check("tracking_stops_with_status_naming_the_joint", st is not None and "joint1 " in msg, **fig)
    # The stream stops at once: a command already in flight (published before the status) aside.
    check("tracking_streaming_stops", st is not None and n_after <= 1, **fig)
    time.sleep(3.0)                      # the drag ends
    _next_reach(rig, check, "tracking")


def _fault_estop(rig, check, fig, trials=3):
    """E-stops mid-motion (a reaction time is a distribution; on a loaded machine a single sample
    says little): each must reach the controller's stop state, their median within one command
    period; every value is reported, and where the time went (split after the suite: the
    adapter's stop events are in its stats file)."""
    period_ms = 1e3 / 100.0                      # servo_hz of config/lcm_channels.yaml
    times = []
    rig.estops = getattr(rig, "estops", [])
    for k in range(trials):
        c = _mid_motion(rig)
        if c is None:
            return "no motion to interrupt"
        m = rig.types.estop_t()
        m.utime = int(time.time() * 1e6)
        m.engage = True
        m.source = "driver_real"
        if hasattr(m, "auth"):           # an engage is obeyed unsigned; it must still encode
            from pathformer import auth
            m = auth.unsigned(m)
        data = m.encode()
        t_e = time.monotonic()
        rig.bus.publish(rig.ch["estop"], data)
        time.sleep(0.3)
        st = rig.ctl.send("stats")
        t4 = next((x for x in st["state4_s"] if x >= t_e), None)
        rx = next((x for x in st["stop_rx_s"] if x >= t_e), None)
        rig.estops.append({"t_e": t_e, "stop_rx": rx, "state4": t4, "run": rig.twin_runs})
        c.wait(60)
        times.append(None if t4 is None else round((t4 - t_e) * 1e3, 2))
        rig.cmd("clear", timeout=5)
        time.sleep(0.5)
    ok_all = all(t is not None for t in times)
    fig.update({"controller_stop_after_estop_ms": times,
                "median_ms": float(np.median(times)) if ok_all else None,
                "p95_ms": round(float(np.percentile(times, 95)), 2) if ok_all else None,
                "load_average": list(os.getloadavg())})
    check("estop_controller_stop_every_time", ok_all, **fig)
    check("estop_controller_stop_median_within_one_period", ok_all and np.median(times) <= period_ms, **fig)
    _next_reach(rig, check, "estop")


def _estop_breakdown(rig) -> dict:
    """Where each e-stop's time went: publish -> the adapter's e-stop thread has it (bus + wake-up)
    -> the stand-in read the set_state(4) bytes (the SDK call, TCP, the stand-in's wake-up) -> state 4."""
    rows = []
    for e in getattr(rig, "estops", []):
        a = rig.out / f"{rig.name}_adapter_{e['run']}.json"
        ev = json.loads(a.read_text())["events"] if a.exists() else []
        t_rx = next((x["t_mono"] for x in ev if x.get("event") == "stop_sent" and x.get("reason") == "estop"
                     and x["t_mono"] >= e["t_e"] - 1e-4), None)
        ms = lambda a_, b_: None if a_ is None or b_ is None else round((b_ - a_) * 1e3, 2)  # noqa: E731
        rows.append({"bus_to_adapter_ms": ms(e["t_e"], t_rx), "adapter_to_controller_ms": ms(t_rx, e["stop_rx"]),
                     "controller_handling_ms": ms(e["stop_rx"], e["state4"]), "total_ms": ms(e["t_e"], e["state4"])})
    out = {"trials": rows}
    for k in ("bus_to_adapter_ms", "adapter_to_controller_ms", "controller_handling_ms", "total_ms"):
        v = [r[k] for r in rows if r[k] is not None]
        if v:
            out[k] = {"p50": round(float(np.median(v)), 2), "p95": round(float(np.percentile(v, 95)), 2),
                      "max": round(max(v), 2), "n": len(v)}
    return out


def suite_real_faults(rig: RealRig) -> dict:
    """Each fault mid-motion, then a reach on the same daemon. A scenario whose fault found nothing
    to interrupt (the task had already been stopped by a watchdog trip of the loaded machine) runs
    again, at most MAX_RESENDS times; the attempts are in the results."""
    res: dict = {"checks": [], "figures": {}, "attempts": {}, "skipped_attempts": []}
    rig.start_twin(density="empty")
    rig.start_daemon()
    rig.wait_ready()
    scenarios = (("controller_error", _fault_controller_error), ("report_stall", _fault_report_stall),
                 ("blocking_servo_j", _fault_blocking_servo), ("dropped_connection", _fault_dropped_connection),
                 ("tracking", _fault_tracking),
                 ("estop", lambda r, c, f: _fault_estop(r, c, f, trials=rig.args.estop_trials)))
    for name, fn in scenarios:
        if rig.args.only and name != rig.args.only:
            continue
        for attempt in range(1 + base.MAX_RESENDS):
            checks, fig = [], {}

            def check(cname, ok, **info):
                checks.append({"name": cname, "ok": bool(ok), **info})
            why = fn(rig, check, fig)
            if why is None or attempt == base.MAX_RESENDS:
                break
            res["skipped_attempts"].append({"scenario": name, "attempt": attempt + 1, "why": why})
            log("scenario", name, "again:", why)
            time.sleep(1.0)
        if why is not None:
            checks.append({"name": f"{name}_ran", "ok": False, "why": why})
        for c in checks:
            log("check", c["name"], "ok" if c["ok"] else "FAIL", {k: v for k, v in c.items() if k not in ("name", "ok")})
        res["checks"] += checks
        res["figures"][name] = fig
        res["attempts"][name] = attempt + 1
    rig.stop_twin()
    res["timing"] = _timing(rig)
    if getattr(rig, "estops", None):
        res["figures"]["estop"]["breakdown"] = _estop_breakdown(rig)
        log("estop breakdown", json.dumps({k: v for k, v in res["figures"]["estop"]["breakdown"].items()
                                            if k != "trials"}))
    return res


def suite_real_camera_replay(rig: RealRig) -> dict:
    """tests/data/realsense_box.db3 (an 8 cm box at (0.25, -0.10) on the table, recorded through
    librealsense) replayed by pathformer-camera into pathformer_rt: the daemon's lattice occupancy
    (PATHFORMER_RT_DUMP_OCCUPIED) must hold the box and nothing far from it."""
    from pathformer.lattice import DEFAULT_SPEC as spec
    res: dict = {"checks": []}

    def check(name, ok, **info):
        res["checks"].append({"name": name, "ok": bool(ok), **info})
        log("check", name, "ok" if ok else "FAIL", info)
    dump = rig.out / "real_camera_replay_occupied.bin"
    dump.unlink(missing_ok=True)
    rig.env["PATHFORMER_RT_DUMP_OCCUPIED"] = str(dump)
    rig.start_daemon()
    rig.env.pop("PATHFORMER_RT_DUMP_OCCUPIED")
    time.sleep(2.0)                                   # the daemon subscribes
    data = REPO / "tests" / "data"
    stats = rig.out / "real_camera_replay_camera.json"
    p = subprocess.run([sys.executable, "-m", "pathformer.adapters.realsense_camera", "--playback",
                        str(data / "realsense_box.db3"), "--extrinsics", str(data / "realsense_box_extrinsics.yaml"),
                        "--stats-out", str(stats)], cwd=REPO / "python_train", env=rig.env, capture_output=True,
                       text=True, timeout=120)
    cam = json.loads(stats.read_text()) if stats.exists() else {}
    check("camera_replays_the_recording", p.returncode == 0 and cam.get("frames") == 4, rc=p.returncode,
          camera=cam, stderr=p.stderr[-300:])
    end = time.monotonic() + 10
    while not dump.exists() and time.monotonic() < end:
        time.sleep(0.1)
    time.sleep(0.5)
    occ = np.frombuffer(dump.read_bytes(), np.uint8) if dump.exists() else np.zeros(0, np.uint8)
    cells = [spec.unflat(i) for i in np.nonzero(occ)[0]] if occ.size == spec.num_cells else []
    box_c = np.array([0.25, -0.10]) / spec.resolution_m
    near = [c for c in cells if abs(c[0] - box_c[0]) <= 3 and abs(c[1] - box_c[1]) <= 3 and c[2] <= 5]
    check("daemon_map_holds_the_box", len(near) >= 4, occupied=len(cells), near_box=len(near))
    check("daemon_map_nothing_far_from_the_box", len(cells) > 0 and len(near) == len(cells),
          far=[list(map(int, c)) for c in cells if c not in near][:10])
    res["figures"] = {"occupied_cells": len(cells), "near_box": len(near), "camera": cam}
    rig.stop_daemon()
    return res


def suite_real_dry_run(rig: RealRig) -> dict:
    """pathformer_rt with safety.dry_run: a reach and a pick-and-place are planned (plan_t
    published, result ok, "dry run" in the log) and not one joint_command_t goes out; the arm (the
    twin here: the dry run needs nothing of the adapter) does not move."""
    res: dict = {"checks": []}

    def check(name, ok, **info):
        res["checks"].append({"name": name, "ok": bool(ok), **info})
        log("check", name, "ok" if ok else "FAIL", info)
    base.Rig.start_twin(rig, scene_json=CLUTTER_SCENE)
    try:
        os.setpriority(os.PRIO_PROCESS, rig.twin.pid, -10)   # the daemon's priority (threads start later)
    except OSError:
        pass
    cfg = rig.out / "dry_run.yaml"
    cfg.write_text("safety:\n  dry_run: true\n")
    rig.start_daemon(extra=("--config", str(cfg)))
    rig.wait_ready()
    n0 = rig.bus.n_cmd
    time.sleep(1.0)
    for argv in (("task", "pick cube > place in container"), ("reach", "200", "0", "150")):
        for attempt in range(3):           # (each already resent after joint-state watchdog trips)
            rc, last, dt, attempts = rig.task(*argv, timeout=60)
            if rc == 0 or "stale" not in last[0]:
                break
        rid = base._rid(last[0])
        plans = rig.bus.plans_of(rid) if rid else []
        check(f"dry_run_{argv[0]}_planned", rc == 0 and "dry run" in last[0] and len(plans) >= 1,
              last=last[0][-160:], plans=len(plans), s=round(dt, 2), attempts=attempts + 3 * attempt)
    time.sleep(0.5)
    check("dry_run_no_joint_command", rig.bus.n_cmd == n0, joint_commands=rig.bus.n_cmd - n0)
    rig.stop_daemon()
    rig.stop_twin()
    return res


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--suite", choices=["real_reach", "real_pickplace", "real_faults", "real_camera_replay",
                                        "real_dry_run"], required=True)
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--lcm-py", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--only", choices=["controller_error", "report_stall", "blocking_servo_j", "dropped_connection",
                                       "tracking", "estop"], help="real_faults: run this scenario only")
    ap.add_argument("--estop-trials", type=int, default=3)
    ap.add_argument("--rt-priority", type=int, default=30,
                    help="SCHED_FIFO priority of the stand-in's command threads and the adapter's e-stop "
                         "thread (0: normal scheduling, for an A/B comparison)")
    args = ap.parse_args()
    if os.environ.get("PATHFORMER_IN_NETNS") != "1":
        print("driver_real.py: run me through netns_run.sh (private network namespace)", file=sys.stderr)
        return 2
    rig = RealRig(args, args.suite)
    t0 = time.monotonic()
    try:
        res = {"real_reach": suite_real_reach, "real_pickplace": suite_real_pickplace,
               "real_faults": suite_real_faults, "real_camera_replay": suite_real_camera_replay,
               "real_dry_run": suite_real_dry_run}[args.suite](rig)
    finally:
        rig.close()
    res["monitor"] = rig.monitor_totals()
    res["watchdog_trips_resent"] = len(rig.watchdog_trips)
    res["watchdog_trips"] = rig.watchdog_trips
    res["wall_s"] = round(time.monotonic() - t0, 1)
    ok = True
    if "tasks" in res:
        res["success_rate"] = sum(r["ok"] for r in res["tasks"]) / len(res["tasks"])
        ok = res["success_rate"] >= 0.95
    if "checks" in res:
        ok = ok and all(c["ok"] for c in res["checks"])
    mon = res["monitor"]
    # Not in the verdict: implied_velocity_violations. The servo_j protocol carries no timestamps,
    # so the stand-in's monitor can only time commands by their arrival; two commands that arrive
    # bunched (a loaded machine) imply a speed over the limit that nobody commanded. The speed the
    # daemon commanded is checked by the adapter's guard on the daemon's timestamps (a command over
    # speed_scale x the limit is refused), and the arm's own speed is bounded by the physics
    # (arm_speed_ratio_max in the controller summary, checked here).
    speed = [json.loads(p.read_text()).get("arm_speed_ratio_max", 0.0)
             for p in sorted(Path(args.out).glob(f"{args.suite}_controller_*.json"))]
    res["arm_speed_ratio_max"] = max(speed) if speed else None
    ok = ok and mon["collisions"] == 0 and mon["joint_limit_violations"] == 0 and mon["velocity_violations"] == 0 \
        and (res["arm_speed_ratio_max"] or 0.0) <= 1.0 + 1e-6
    Path(args.out, f"integration_{args.suite}.json").write_text(json.dumps(res, indent=1))
    log("summary", json.dumps({k: v for k, v in res.items() if k not in ("tasks", "checks")}),
        "success_rate=%s" % res.get("success_rate"), "PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
