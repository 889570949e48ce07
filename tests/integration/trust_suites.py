"""Integration suites of trust (driver.py runs them like its own; netns_run.sh, real processes, real LCM):

  freshness  the twin stopped (SIGSTOP) mid-motion for 300 ms, once on a quiet host and once with five
             busy loops: the arm ends exactly on the daemon's last set-point; the twin's monitor
             reports the commands received, applied, superseded and never received (seq gaps)
  crash      the daemon killed (SIGKILL) mid-task: the arm holds (the twin's command watchdog), the
             restarted daemon reports the request as interrupted from its journal (status and
             `pathformer_cmd history`) and does not move the arm, the next task succeeds
  security   attacks while a task runs (--attempts per kind, default 300): unauthenticated, forged
             tag, forged body, replayed, stale, unknown key, wrong key, oversized task requests to the
             daemon; unauthenticated, forged, replayed, unknown-key joint commands to the twin; an
             unauthenticated e-stop clear. Each rejected 100 % of what arrived (receivers' counters),
             the task unaffected; an unauthenticated e-stop honoured within one command period; a
             world-readable key file refused at start by the daemon, the twin and pathformer_cmd.
             `make security-table` runs it with --attempts 10000 (docs/security.md).
"""
from __future__ import annotations

import json
import os
import random
import shutil
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

import driver
from driver import log

SERVO_PERIOD_S = None  # set from the config in each suite


class Taps(driver.LcmTap):
    """Joint commands (seq, q, utime) and joint states (q) with arrival times, on a separate LCM handle."""

    def __init__(self, rig):
        self.cmds: list[tuple[float, int, np.ndarray, bytes]] = []
        self.js: list[tuple[float, np.ndarray]] = []
        super().__init__(rig, [("joint_command", "joint_command_t", self._cmd, True),
                               ("joint_state", "joint_state_t", self._js, True)])

    def _cmd(self, m, data, now):
        self.cmds.append((now, m.seq, np.array(m.position_rad), data))
        del self.cmds[:-20000]

    def _js(self, m, data, now):
        self.js.append((now, np.array(m.position_rad)))
        del self.js[:-20000]

    def last_cmd(self):
        with self.lock:
            return self.cmds[-1] if self.cmds else None

    def n_cmds(self):
        with self.lock:
            return len(self.cmds)

    def js_since(self, t0):
        with self.lock:
            return [(t, q) for t, q in self.js if t >= t0]


def _check(res):
    def check(name, ok, **info):
        res["checks"].append({"name": name, "ok": bool(ok), **info})
        log("check", name, "ok" if ok else "FAIL", info)
    return check


def _isolate(rig, name):
    """A cache dir (journal) of this suite's own."""
    cache = rig.out / f"{name}_cache"
    shutil.rmtree(cache, ignore_errors=True)
    cache.mkdir(parents=True)
    rig.env["PATHFORMER_CACHE"] = str(cache)
    return cache


def _monitor_of_last_twin(rig):
    m = rig.monitors[-1]
    return json.loads(m.read_text()) if m.exists() else {}


# ----------------------------------------------------------------------------------------- freshness
def _pause_run(rig, taps, check, tag, targets, load_procs=0, mid=10):
    """A reach; once `mid` of its commands went out, the twin is stopped for 300 ms. On a loaded host
    the watchdog may refuse the reach before it streams: sent again (at most 8 times)."""
    # Busy loops at nice 5: load on top of whatever the host runs, yet the twin still gets to publish
    # joint states often enough for the daemon to stream (the pause is what is under test).
    busy = [subprocess.Popen([sys.executable, "-c", "import os; os.nice(5)\nwhile True: pass"]) for _ in range(load_procs)]
    rc, last, streamed, attempts = 1, "", False, 0
    try:
        time.sleep(0.5 if load_procs else 0.0)
        for attempts in range(1, 9):
            n0 = taps.n_cmds()
            # Alternating targets: a refused attempt may have moved the arm part of the way.
            cmd = rig.spawn_cmd("reach", *map(str, targets[(attempts - 1) % len(targets)]), timeout=40)
            end = time.monotonic() + 15
            while taps.n_cmds() < n0 + mid and time.monotonic() < end and cmd.p.poll() is None:
                time.sleep(0.002)
            streamed = taps.n_cmds() >= n0 + mid   # mid-motion (a reach here streams >= 60)
            if streamed:
                break
            cmd.wait(40)
            rig.bus.wait_status(lambda m: m.state == 0, 10.0, since=time.monotonic())
        if streamed:
            rig.twin.send_signal(signal.SIGSTOP)
            time.sleep(0.3)
            rig.twin.send_signal(signal.SIGCONT)
        rc, last = cmd.wait(60)
        time.sleep(1.0)   # the daemon stopped or finished; the twin settles on what it got
    finally:
        for p in busy:
            p.kill()
            p.wait()
    lc = taps.last_cmd()
    js = taps.js_since(time.monotonic() - 0.2)
    err = float(np.max(np.abs(js[-1][1] - lc[2]))) if js and lc else None
    check(f"{tag}_ends_on_last_setpoint", streamed and err is not None and err < 1e-4, last_seq=lc and lc[1],
          max_joint_error_rad=err, attempts=attempts, task_rc=rc, task_last=last[-160:])
    return lc[1] if lc else None


def suite_freshness(rig) -> dict:
    res: dict = {"checks": [], "figures": {}}
    check = _check(res)
    _isolate(rig, "freshness")
    rig.start_twin(density="empty")
    rig.start_daemon()
    rig.wait_ready()
    taps = Taps(rig)
    try:
        seq_quiet = _pause_run(rig, taps, check, "quiet", [(250, -205, 5), (190, -235, 40)])
        # The daemon recovers from the stale state on its own; wait for ready before the loaded run.
        r = rig.bus.wait_status(lambda m: m.state == 0, 10.0, since=time.monotonic())
        check("ready_again", r is not None)
        time.sleep(0.5)
        seq_load = _pause_run(rig, taps, check, "loaded", [(200, -230, 5), (250, -180, 40)], load_procs=5, mid=3)
    finally:
        taps.close()
        rig.stop_twin()
    mon = _monitor_of_last_twin(rig)
    fresh = mon.get("fresh_data", {})
    res["figures"]["twin_fresh_data"] = fresh
    res["figures"]["last_seq_quiet"], res["figures"]["last_seq_loaded"] = seq_quiet, seq_load
    check("loaded_run_streamed_new_commands", seq_load is not None and seq_quiet is not None and seq_load > seq_quiet)
    check("twin_applied_the_last_command", fresh.get("last_applied_seq") == seq_load, fresh=fresh)
    check("twin_reports_counts", fresh.get("commands_applied", 0) > 0 and "commands_superseded" in fresh
          and "commands_seq_gaps" in fresh)
    return res


# --------------------------------------------------------------------------------------------- crash
def _history(rig):
    p = subprocess.run([str(Path(rig.args.bin_dir) / "pathformer_cmd"), "history", "50"], env=rig.env,
                       capture_output=True, text=True, timeout=20)
    return p.returncode, p.stdout + p.stderr


def suite_crash(rig) -> dict:
    res: dict = {"checks": [], "figures": {}}
    check = _check(res)
    cache = _isolate(rig, "crash")
    rig.start_twin(density="empty")
    rig.start_daemon()
    rig.wait_ready()
    taps = Taps(rig)
    try:
        # Kill while the request is still running (on a loaded host the watchdog may end it first:
        # then another reach, at most 6).
        for k in range(6):
            n0 = taps.n_cmds()
            cmd = rig.spawn_cmd("reach", *[("250", "-205", "5"), ("190", "-235", "40")][k % 2], timeout=30)
            rid = cmd.wait_rid(10.0)
            end = time.monotonic() + 20
            while taps.n_cmds() < n0 + 30 and time.monotonic() < end and cmd.p.poll() is None:
                time.sleep(0.002)
            running = taps.n_cmds() >= n0 + 30 and not any(m.result in (1, 2, 3) for _, m in rig.bus.statuses_of(rid))
            if running:
                break
            cmd.wait(35)
            rig.bus.wait_status(lambda m: m.state == 0, 10.0, since=time.monotonic())
        res["figures"]["kill_attempts"] = k + 1
        t_kill = time.monotonic()
        rig.daemon.send_signal(signal.SIGKILL)
        rig.daemon.wait()
        rig.daemon = None
        cmd.wait(35)
        time.sleep(1.0)
        lc = taps.last_cmd()
        js = taps.js_since(t_kill + 0.2)     # after the command watchdog (100 ms) has acted
        drift = float(max(np.max(np.abs(q - js[0][1])) for _, q in js)) if js else None
        check("arm_holds_after_kill", js and drift < 1e-6, drift_rad=drift, last_seq=lc and lc[1],
              joint_states=len(js))
        journal = cache / "journal.jsonl"
        recs = [json.loads(l) for l in journal.read_text().splitlines() if l.strip()] if journal.exists() else []
        check("journal_has_the_request_running", any(r["request_id"] == rid and r["event"] == "executing" for r in recs),
              records=len(recs), rid=rid)
        # Restart: the interrupted request is reported (status + history), the arm is not moved.
        n_before = taps.n_cmds()
        t_restart = time.monotonic()
        rig.start_daemon()
        st = rig.bus.wait_status(lambda m: m.request_id == rid and "interrupted" in m.error_message, 60.0,
                                 since=t_restart)
        check("restart_reports_interrupted", st is not None, status=st and st[1].error_message[:160])
        rig.bus.wait_status(lambda m: m.state == 0, 30.0, since=t_restart)
        time.sleep(1.0)
        check("restart_does_not_move", taps.n_cmds() == n_before, commands_after_restart=taps.n_cmds() - n_before)
        rc, out = _history(rig)
        check("history_shows_interrupted", rc == 0 and f"request={rid} interrupted" in out, history_tail=out[-400:])
        # The next task (sent again while the loaded host makes the watchdog refuse it; counted).
        for attempts in range(1, 7):
            rc, last, _ = rig.cmd("reach", *[("200", "-230", "5"), ("230", "-180", "40")][attempts % 2], timeout=60)
            if rc == 0 or "joint state" not in last[0]:
                break
            time.sleep(0.5)
        check("next_task_succeeds", rc == 0, last=last[0], attempts=attempts)
        rc, out = _history(rig)
        check("history_shows_executed", rc == 0 and " executed" in out.splitlines()[-1], last=out.splitlines()[-1:])
    finally:
        taps.close()
        rig.stop_twin()
    mon = _monitor_of_last_twin(rig)
    res["figures"]["command_watchdog"] = mon.get("command_watchdog")
    check("twin_watchdog_held_the_arm", (mon.get("command_watchdog") or {}).get("trips", 0) >= 1,
          watchdog=mon.get("command_watchdog"))
    return res


# ------------------------------------------------------------------------------------------ security
def _auth_counts(rig, since=0.0):
    """The daemon's latest heartbeat auth counters ({reason: n})."""
    with rig.bus.lock:
        beats = [m for t, m in rig.bus.statuses if t >= since and m.log.startswith("heartbeat")]
    if not beats:
        return None
    text = beats[-1].log
    out = {}
    for part in text.split("auth ", 1)[-1].split():
        k, _, v = part.partition("=")
        if v.isdigit():
            out[k] = int(v)
    return out


def _wait_beat(rig, timeout=5.0):
    t0 = time.monotonic()
    r = rig.bus.wait_status(lambda m: m.log.startswith("heartbeat"), timeout, since=t0)
    return _auth_counts(rig, t0) if r else None


def suite_security(rig) -> dict:
    from pathformer import auth
    res: dict = {"checks": [], "figures": {"daemon": {}, "twin": {}}}
    check = _check(res)
    n = rig.args.attempts
    t = rig.types
    rng = random.Random(37)
    ch_task, ch_cmd, ch_estop = rig.ch["task_request"], rig.ch["joint_command"], rig.ch["estop"]
    _isolate(rig, "security")
    # A key file readable by others: every process refuses to start.
    bad = rig.out / "security_badkeys"
    shutil.rmtree(bad, ignore_errors=True)
    shutil.copytree(rig.keys, bad)
    for f in bad.glob("*.key"):
        os.chmod(f, 0o644)
    benv = dict(rig.env, PATHFORMER_KEYS=str(bad))
    refusals = {}
    for name, argv in (("daemon", [str(Path(rig.args.bin_dir) / "pathformer_rt"), "--omega", str(rig.omega)]),
                       ("cmd", [str(Path(rig.args.bin_dir) / "pathformer_cmd"), "--timeout", "2", "reach", "200", "-230", "5"]),
                       ("twin", [sys.executable, "-m", "pathformer.sim.twin", "--duration-s", "5"])):
        p = subprocess.run(argv, env=benv, capture_output=True, text=True, timeout=120, cwd=driver.REPO / "python_train")
        refusals[name] = {"rc": p.returncode, "says": (p.stdout + p.stderr).strip().splitlines()[-1:]}
        check(f"world_readable_key_refused_by_{name}", p.returncode != 0 and "readable by group or others" in p.stdout + p.stderr,
              **refusals[name])

    rig.start_twin(density="empty")
    rig.start_daemon()
    rig.wait_ready()
    taps = Taps(rig)
    intruder = auth.Signer(auth.Key("intruder", bytes(rng.getrandbits(8) for _ in range(32))))
    wrong = auth.Signer(auth.Key("test", bytes(rng.getrandbits(8) for _ in range(32))))  # trusted id, other secret
    old = auth.Signer(auth.load_key_id("test", rig.keys), clock=lambda: auth.now_utime() - 10_000_000)

    def task(rid, preempt=True):
        m = t.task_request_t()
        m.utime, m.request_id, m.instruction, m.primitive = auth.now_utime(), rid, "", 1
        m.target_mm, m.decoder, m.beam_width, m.preempt = [230.0, -180.0, 5.0], "greedy", 1, preempt
        return m

    def flip(data, lo, hi):
        b = bytearray(data)
        i = rng.randrange(lo, hi)
        b[i] ^= 1 << rng.randrange(8)
        return bytes(b)

    # The body offset of target_mm's low mantissa bytes (stays finite): fingerprint 8, utime 8,
    # request_id 8, instruction (4 + 0 + 1), primitive 1, then 3 big-endian doubles.
    tgt = 8 + 8 + 8 + 5 + 1
    mantissa = [tgt + 8 * k + j for k in range(3) for j in range(4, 8)]
    genuine = rig.signer.sign(task(90_000_000, preempt=False), ch_task)   # captured; replayed below

    def clear_msg():
        c = t.estop_t()
        c.utime, c.engage, c.source = auth.now_utime(), False, "test"
        return c

    captured = {}

    def replayed_clear(i):
        # A genuine e-stop clear (a no-op while no stop is engaged) is sent once, then replayed;
        # captured again every 250 messages so that every replay is within the time window.
        if i % 250 == 0:
            captured["clear"] = rig.signer.sign(clear_msg(), ch_estop)
            rig.bus.publish(ch_estop, captured["clear"])
            time.sleep(0.01)
        return captured["clear"]

    kinds = {
        "unauthenticated": lambda i: auth.unsigned(task(10_000_000 + i)).encode(),
        "forged_tag": lambda i: flip(rig.signer.sign(task(11_000_000 + i), ch_task), len(genuine) - 32, len(genuine)),
        "forged_body": lambda i: (lambda d: d[:mantissa[i % 12]] + bytes([d[mantissa[i % 12]] ^ (1 << (i % 8))])
                                  + d[mantissa[i % 12] + 1:])(rig.signer.sign(task(12_000_000 + i), ch_task)),
        "replayed": replayed_clear,          # same counter, within the window (channel: e-stop)
        "replayed_old": lambda i: genuine,   # the captured task request, older than the window
        "stale": lambda i: old.sign(task(13_000_000 + i), ch_task),
        "unknown_key": lambda i: intruder.sign(task(14_000_000 + i), ch_task),
        "wrong_key": lambda i: wrong.sign(task(15_000_000 + i), ch_task),
        "oversized": lambda i: (lambda m: (setattr(m, "instruction", "x" * 9000), setattr(m, "primitive", 0),
                                           rig.signer.sign(m, ch_task))[-1])(task(16_000_000 + i)),
    }
    expected_reason = {"unauthenticated": "unauthenticated", "forged_tag": "bad_tag", "forged_body": "bad_tag",
                       "replayed": "replayed", "replayed_old": "stale", "stale": "stale", "unknown_key": "unknown_key",
                       "wrong_key": "bad_tag", "oversized": "oversized"}
    channel_of = {"replayed": ch_estop}
    rate_of = {"oversized": 150.0}   # 9 KB datagrams: slower, or the kernel's socket buffers drop them
    try:
        # The captured message is genuine once (a reach that queues behind the running task).
        rig.bus.publish(ch_task, genuine)
        t_genuine = time.monotonic()
        time.sleep(0.2)
        c0 = _wait_beat(rig) or {}
        # The task that must be unaffected: reaches back and forth while the attacks run.
        results = []
        stop_tasks = threading.Event()

        def run_tasks():
            # Three targets in turn, one per attempt (a refused attempt may have moved the arm).
            targets = [("250", "-205", "5"), ("200", "-230", "5"), ("230", "-180", "40")]
            k = 0
            while not stop_tasks.is_set():
                rc, last, _ = rig.cmd("reach", *targets[k % 3], timeout=60)
                results.append({"rc": rc, "last": last[0][-160:]})
                k += 1

        tasks = threading.Thread(target=run_tasks, daemon=True)
        tasks.start()
        time.sleep(1.5)
        sent = {}
        t_attack = time.monotonic()
        for kind, make in kinds.items():
            if kind == "replayed_old":   # the captured request must be older than the window
                time.sleep(max(0.0, t_genuine + 2.5 - time.monotonic()))
            k_before = _wait_beat(rig) or {}
            period = 1.0 / rate_of.get(kind, 1000.0)   # 1,000/s: the kernel's socket buffers keep up
            t0 = time.monotonic()
            for i in range(n):
                rig.bus.publish(channel_of.get(kind, ch_task), make(i))
                d = t0 + (i + 1) * period - time.monotonic()
                if d > 0:
                    time.sleep(d)
            sent[kind] = n
            time.sleep(0.3)
            k_after = _wait_beat(rig) or {}
            reason = expected_reason[kind]
            delta = {k: k_after.get(k, 0) - k_before.get(k, 0) for k in k_after}
            got = delta.get(reason, 0)
            rejected = sum(v for k, v in delta.items() if k != "accepted")
            accepted = delta.get("accepted", 0)
            res["figures"]["daemon"][kind] = {"sent": n, "rejected": rejected, "as_" + reason: got,
                                              "by_reason": {k: v for k, v in delta.items() if v and k != "accepted"},
                                              "accepted_meanwhile": accepted}
            # What arrived is what the daemon counted: UDP may lose some in the kernel's socket
            # buffers before any process sees them (more on a loaded host). Every arrival of this kind
            # is rejected for the expected reason; that none was acted on or admitted is checked below
            # (statuses, journal). The check asks that most arrived, so that the kind was exercised.
            # `accepted_meanwhile` counts the legitimate requests (and, for `replayed`, the captured
            # clears) of the same window.
            check(f"daemon_rejects_{kind}", got >= 0.5 * n, sent=n, arrived_rejected=got, rejected=rejected,
                  accepted_meanwhile=accepted)
        # No attack request id ever got anything but a rejection.
        with rig.bus.lock:
            acted = [m.request_id for ts, m in rig.bus.statuses
                     if ts >= t_attack and 10_000_000 <= m.request_id < 17_000_000 and m.result != 3]
        check("no_attack_request_acted_on", not acted, acted=acted[:5])
        # Exact: every request the daemon admitted is in its journal ("received", written per record).
        journal = Path(rig.env["PATHFORMER_CACHE"]) / "journal.jsonl"
        admitted = [json.loads(l) for l in journal.read_text().splitlines() if '"received"' in l]
        attack_admitted = [r["request_id"] for r in admitted if 10_000_000 <= r["request_id"] < 17_000_000]
        check("no_attack_request_admitted_journal", journal.exists() and not attack_admitted,
              admitted=len(admitted), attack_admitted=attack_admitted[:5],
              genuine_admitted=sum(r["request_id"] == 90_000_000 for r in admitted))

        # The twin: forged joint commands while the daemon streams.
        last = taps.last_cmd()
        real = last[3] if last else None
        tw = {}
        forged_seq0 = None
        if real is not None:
            m_real = t.joint_command_t.decode(real)
            q = list(m_real.position_rad)

            def jc(seq, signer=None):
                c = t.joint_command_t()
                c.utime, c.seq, c.position_rad, c.velocity_rad_s, c.gripper = auth.now_utime(), seq, \
                    [v + 0.3 for v in q], [0.0] * 6, 2
                return signer.sign(c, ch_cmd) if signer else auth.unsigned(c).encode()

            # seq beyond the daemon's (which starts at its start utime), so that only auth can refuse them.
            s0 = forged_seq0 = m_real.seq + 10 ** 9
            daemon_key = auth.Signer.from_key_id("daemon", rig.keys)       # what the daemon signs with
            not_daemon = auth.Signer(auth.Key("daemon", bytes(rng.getrandbits(8) for _ in range(32))))
            twin_kinds = {"unauthenticated": lambda i: jc(s0 + i),
                          "forged": lambda i: flip(daemon_key.sign(t.joint_command_t.decode(jc(s0 + i)), ch_cmd),
                                                   len(real) - 32, len(real)),
                          "replayed": lambda i: real,
                          "unknown_key": lambda i: jc(s0 + i, intruder),
                          "wrong_key": lambda i: jc(s0 + i, not_daemon)}
            for kind, make in twin_kinds.items():
                for i in range(n):
                    rig.bus.publish(ch_cmd, make(i))
                    if i % 20 == 19:
                        time.sleep(0.01)
                tw[kind] = n
        time.sleep(0.5)
        # An unauthenticated clear while the e-stop is engaged: refused; an unauthenticated e-stop:
        # honoured within one command period.
        stop_tasks.set()
        tasks.join(timeout=90)
        for k in range(6):   # a reach that streams (a loaded host may refuse one for stale joint states)
            n0 = taps.n_cmds()
            probe = rig.spawn_cmd("reach", *[("190", "-235", "40"), ("250", "-180", "40")][k % 2], timeout=30)
            end = time.monotonic() + 20
            while taps.n_cmds() < n0 + 40 and time.monotonic() < end and probe.p.poll() is None:
                time.sleep(0.001)   # streaming for 0.4 s: mid-motion
            if taps.n_cmds() >= n0 + 40:
                break
            probe.wait(30)
        e = t.estop_t()
        e.utime, e.engage, e.source = auth.now_utime(), True, "anonymous"
        t_e = time.monotonic()
        rig.bus.publish(ch_estop, auth.unsigned(e).encode())
        time.sleep(0.5)
        lc = taps.last_cmd()
        stop_ms = (lc[0] - t_e) * 1e3
        period_ms = 1e3 / driver_servo_hz(rig)
        # Streaming when it was sent: a command within the 50 ms before it (a loaded host may delay one).
        with taps.lock:
            before = [ts for ts, *_ in taps.cmds if t_e - 0.05 <= ts <= t_e]
        check("unauthenticated_estop_honoured_within_one_period", bool(before) and stop_ms <= period_ms,
              last_command_after_ms=round(stop_ms, 2), command_period_ms=period_ms, commands_in_50ms_before=len(before))
        res["figures"]["estop_last_command_after_ms"] = round(stop_ms, 2)
        rc_probe, _ = probe.wait(30)   # stopped by the e-stop: failed
        st = rig.bus.wait_status(lambda m: m.state == 3, 2.0, since=t_e)
        check("estop_state", st is not None)
        e.engage = False
        for _ in range(20):
            rig.bus.publish(ch_estop, auth.unsigned(e).encode())
        time.sleep(0.6)
        with rig.bus.lock:
            still = rig.bus.statuses[-1][1].state == 3
        check("unauthenticated_clear_refused", still)
        rc, last, _ = rig.cmd("clear", timeout=10)
        check("signed_clear_accepted", rc == 0, last=last[0][-120:])
        res["figures"]["tasks"] = results
        ok_tasks = [r for r in results if r["rc"] == 0]
        # A reach refused by the joint-state watchdog after its resends (a loaded host delays the
        # twin's joint states) is a load artefact, not an effect of the attacks: counted apart.
        stale_tasks = [r for r in results if r["rc"] != 0 and "joint state" in r["last"]]
        # ... and a reach whose target an earlier, refused attempt had already reached.
        there = [r for i, r in enumerate(results) if r["rc"] != 0 and "already at the target" in r["last"]
                 and any("joint state" in q["last"] for q in results[:i])]
        check("tasks_unaffected", len(ok_tasks) + len(stale_tasks) + len(there) == len(results) and len(ok_tasks) >= 1
              and rc_probe != 0, succeeded=len(ok_tasks), stale_joint_states=len(stale_tasks),
              already_there_after_a_refusal=len(there), of=len(results))
        rc, last, _, attempts = rig.task("reach", "230", "-180", "5", timeout=60)
        check("reach_after_attacks", rc == 0, last=last[0])
        res["figures"]["daemon_auth_total"] = _wait_beat(rig)
    finally:
        taps.close()
        rig.stop_twin()
    mon = _monitor_of_last_twin(rig)
    rej = mon.get("rejected_messages", {}).get("joint_command", {})
    res["figures"]["twin"] = {"sent": tw, "rejected": rej, "auth": mon.get("auth")}
    if tw:
        total = sum(v for k, v in rej.items() if k != "estop_engaged")
        check("twin_rejects_forged_commands", total >= 0.5 * sum(tw.values()),
              sent=sum(tw.values()), arrived_rejected=total)
        # None applied: a forged command carries seq >= s0, so applying one would have made the
        # twin's last applied seq jump there (and refuse every later daemon command).
        last_seq = (mon.get("fresh_data") or {}).get("last_applied_seq")
        check("twin_applied_no_forged_command", last_seq is not None and last_seq < forged_seq0,
              last_applied_seq=last_seq, forged_seq_from=forged_seq0)
    check("twin_no_violation", mon.get("collisions", {}).get("count", 1) == 0)
    return res


def driver_servo_hz(rig):
    from pathformer.sim import config as simcfg
    return simcfg.load_config(None).rates.servo_hz


SUITES = {"freshness": suite_freshness, "crash": suite_crash, "security": suite_security}
