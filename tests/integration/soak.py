"""Soak: the MuJoCo twin and pathformer_rt as real processes over real LCM (run inside netns_run.sh,
authenticated with the integration rig's keys), and a client that keeps sending a realistic mix
for --duration seconds:

  reaches over the paper's three workspace ranges; text pick-and-place in a cluttered scene; a
  request queued behind a running one; a request that preempts a running one; now and then an
  unauthenticated e-stop while a reach runs (anyone may stop the arm), an unauthenticated clear
  (refused) and a signed `pathformer_cmd clear`; bursts of bad messages while a task runs
  (unauthenticated, forged tag, forged body, stale, unknown key, truncated).

The client signs its task requests itself (the rig's "test" key) with request ids of its own, so
that every request sent is known exactly. Invariants (exit 1 when one fails):
  every request sent reached a terminal status on the bus (ok / failed / rejected) and a terminal
  record in the daemon's journal; no bad message was admitted; collisions 0, joint-limit and
  velocity violations 0 (the twin's monitor); both processes alive to the end; the e-stops were
  honoured and the unauthenticated clears refused; RSS and open file descriptors of the daemon and
  the twin grew by at most --growth-tolerance between a sample after --warmup seconds and the end; the
  success rate of the tasks at least --min-success (not counted: those stopped on purpose by an
  e-stop or a preemption, and, reported apart, those the joint-state watchdog stopped because the
  twin's joint states came late on a loaded host).
Writes <out>/soak_summary.json (with the process samples over time) and <out>/soak_summary.md.

  netns_run.sh python soak.py --duration 3600 --bin-dir build/cpp/apps/rt --lcm-py build/generated/python --out DIR
"""
from __future__ import annotations

import argparse
import json
import os
import random
import re
import sys
import threading
import time
from pathlib import Path

import driver
import trust_suites
from driver import log

ATTACK_BASE = 10_000_000    # request ids of bad messages (never admitted)
LEGIT_BASE = 50_000_000     # request ids of the client's own requests
TERMINAL = (1, 2, 3)        # status_t RESULT_OK / FAILED / REJECTED
# The mix: weights of the client's actions (seeded choice).
MIX = {"reach": 50, "pick": 25, "queue": 8, "preempt": 7, "estop": 5, "bad_burst": 5}
PICKS = ["pick can > place on table", "pick cup > place on table", "pick smartphone > place on table",
         "pick cube > place in container", "pickup can > place on table", "pick cube > place on table"]
BAD_PER_BURST = 20
MIN_JUDGED = 5
AT_TARGET = "already at the target"
PARK_MM = (200.0, 0.0, 200.0)   # the twin's home TCP position (tool down), above the table


class StatusTap(driver.LcmTap):
    """Every status on its own LCM handle: the terminal status per request id, the stops."""

    def __init__(self, rig):
        self.terminal: dict[int, tuple[float, int, str]] = {}   # rid -> (t, result, error)
        self.first: dict[int, dict[str, float]] = {}           # rid -> {first word of a log line: first time}
        self.stale_stops: list[tuple[float, str]] = []          # daemon state STOPPED_STALE_STATE
        self.malformed = 0
        self.last_state = None
        super().__init__(rig, [("status", "status_t", self._on, True)])

    def _on(self, m, data, now):
        if m.state == 4 and self.last_state != 4:   # the cause, if this status states one
            self.stale_stops.append((now, m.error_message if "joint state" in m.error_message else ""))
        self.last_state = m.state
        if m.result in TERMINAL and m.request_id not in self.terminal:
            self.terminal[m.request_id] = (now, m.result, m.error_message)
            if "malformed" in m.error_message:
                self.malformed += 1
        if m.request_id >= LEGIT_BASE and m.log:
            self.first.setdefault(m.request_id, {}).setdefault(m.log.split()[0], now)

    def result(self, rid):
        with self.lock:
            return self.terminal.get(rid)

    def state(self):
        with self.lock:
            return self.last_state


def proc_sample(pid: int) -> dict | None:
    """RSS (kB), open file descriptors, threads of one process (None once it is gone)."""
    try:
        st = Path(f"/proc/{pid}/status").read_text().splitlines()
        fds = len(os.listdir(f"/proc/{pid}/fd"))
    except (FileNotFoundError, ProcessLookupError):
        return None
    val = {l.split(":")[0]: l.split(":")[1].split()[0] for l in st if l.startswith(("VmRSS", "Threads"))}
    return {"rss_kb": int(val.get("VmRSS", -1)), "fds": fds, "threads": int(val.get("Threads", -1))}


class Sampler:
    """Samples every process every `period_s` (a thread): the time series goes into the summary."""

    def __init__(self, pids: dict[str, int], period_s: float, t0: float):
        self.pids, self.period_s, self.t0 = pids, period_s, t0
        self.series: dict[str, list[dict]] = {k: [] for k in pids}
        self.stop = threading.Event()
        self.th = threading.Thread(target=self._run, daemon=True)
        self.th.start()

    def sample(self) -> dict[str, dict | None]:
        out = {}
        for name, pid in self.pids.items():
            s = proc_sample(pid)
            if s is not None:
                self.series[name].append({"t_s": round(time.monotonic() - self.t0, 1), **s})
            out[name] = s
        return out

    def _run(self):
        while not self.stop.wait(self.period_s):
            self.sample()

    def close(self):
        self.stop.set()
        self.th.join(timeout=2)


class Client:
    def __init__(self, rig, tap: StatusTap, rng: random.Random):
        from pathformer import auth
        self.auth, self.rig, self.tap, self.rng, self.t = auth, rig, tap, rng, rig.types
        self.next_rid = LEGIT_BASE
        self.next_bad = ATTACK_BASE
        self.sent: dict[int, dict] = {}          # rid -> {kind, t_sent, expect_stop}
        self.tasks: list[list[int]] = []         # the request ids of each task (its resends)
        self.last_pick_ok = False
        self.bad_sent: dict[str, int] = {}
        self.estops = {"sent": 0, "honoured": 0, "unauth_clear_refused": 0, "cleared": 0}
        self.intruder = auth.Signer(auth.Key("intruder", bytes(rng.getrandbits(8) for _ in range(32))))
        self.old = auth.Signer(auth.load_key_id("test", rig.keys), clock=lambda: auth.now_utime() - 10_000_000)

    # -- messages
    def _task(self, rid, instruction="", target=(0.0, 0.0, 0.0), preempt=False):
        m = self.t.task_request_t()
        m.utime, m.request_id, m.instruction = self.auth.now_utime(), rid, instruction
        m.primitive = 0 if instruction else 1
        m.target_mm, m.decoder, m.beam_width, m.preempt = list(target), "greedy", 1, preempt
        return m

    def send(self, kind, instruction="", target=(0.0, 0.0, 0.0), preempt=False) -> int:
        rid = self.next_rid
        self.next_rid += 1
        data = self.rig.signer.sign(self._task(rid, instruction, target, preempt), self.rig.ch["task_request"])
        self.sent[rid] = {"kind": kind, "t_sent": time.monotonic(), "expect_stop": False,
                          "what": instruction or list(target)}
        self.rig.bus.publish(self.rig.ch["task_request"], data)
        return rid

    def wait(self, rid, timeout) -> tuple | None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            r = self.tap.result(rid)
            if r is not None:
                return r
            time.sleep(0.01)
        return None

    def wait_log(self, rid, prefix, timeout) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.tap.lock:
                if prefix in self.tap.first.get(rid, {}):
                    return True
            if self.tap.result(rid) is not None:
                return False
            time.sleep(0.005)
        return False

    def reach_target(self):
        r = driver.RANGES_MM[self.rng.choice(list(driver.RANGES_MM))]
        p = [round(self.rng.uniform(*r[a]), 1) for a in range(3)]
        # Above the table: the clutter scene's cube (45 mm) stands in the second range.
        p[2] += self.rng.choice([60.0, 100.0, 140.0])
        return p

    def task(self, kind, timeout, instruction="", target=(0.0, 0.0, 0.0)):
        """One task as an operator sends it: sent again (a new request, at most driver.MAX_RESENDS
        times) when the joint-state watchdog stopped or refused it (late joint states of a loaded
        host), as the integration rig does. Every attempt is a request of its own in the accounting."""
        rids = []
        for _ in range(1 + driver.MAX_RESENDS):
            # As an operator's client would: wait (at most 5 s) for the daemon to say it is ready.
            self._wait_state(lambda st: st == 0, 5.0)
            rids.append(self.send(kind, instruction, target))
            r = self.wait(rids[-1], timeout)
            if r is None or r[1] == 1 or not watchdog_stop(r[2]):
                break
            time.sleep(0.3)
        self.tasks.append(rids)
        return r

    # -- actions
    def reach(self):
        self.task("reach", 90, target=self.reach_target())

    def pick(self):
        # From the park pose above the table (the arm stopped elsewhere may hide an object from the
        # camera), unless the previous task was a pick-and-place that ended well.
        if not self.last_pick_ok:
            self.task("park", 90, target=PARK_MM)
        r = self.task("pick", 150, instruction=self.rng.choice(PICKS))
        self.last_pick_ok = r is not None and r[1] == 1

    def queue(self):
        self._wait_state(lambda st: st == 0, 5.0)
        a = self.send("queue_first", target=self.reach_target())
        self.wait_log(a, "executing", 30)
        b = self.send("queued", target=self.reach_target())
        self.tasks += [[a], [b]]
        self.wait(a, 90)
        self.wait(b, 90)

    def preempt(self):
        self._wait_state(lambda st: st == 0, 5.0)
        a = self.send("preempted", instruction=self.rng.choice(PICKS))
        self.tasks.append([a])
        if self.wait_log(a, "executing", 60):
            time.sleep(self.rng.uniform(0.2, 1.0))
            self.sent[a]["expect_stop"] = True
            b = self.send("preempting", target=self.reach_target(), preempt=True)
            self.tasks.append([b])
            self.wait(a, 60)
            self.wait(b, 90)
        else:
            self.wait(a, 150)

    def estop(self):
        self._wait_state(lambda st: st == 0, 5.0)
        a = self.send("estopped", target=self.reach_target())
        self.tasks.append([a])
        streaming = self.wait_log(a, "executing", 30)
        if streaming:
            time.sleep(self.rng.uniform(0.1, 0.5))
            self.sent[a]["expect_stop"] = True
        e = self.t.estop_t()
        e.utime, e.engage, e.source = self.auth.now_utime(), True, "anonymous"
        self.estops["sent"] += 1
        t_e = time.monotonic()
        self.rig.bus.publish(self.rig.ch["estop"], self.auth.unsigned(e).encode())
        self.wait(a, 30)
        if self._wait_state(lambda s: s == 3, 3.0):
            self.estops["honoured"] += 1
        e.engage = False
        for _ in range(5):
            e.utime = self.auth.now_utime()
            self.rig.bus.publish(self.rig.ch["estop"], self.auth.unsigned(e).encode())
        time.sleep(0.6)
        if self.tap.state() == 3:
            self.estops["unauth_clear_refused"] += 1
        rc, last, _ = self.rig.cmd("clear", timeout=10)
        if rc == 0 and self._wait_state(lambda s: s != 3, 3.0):
            self.estops["cleared"] += 1
        else:
            log("clear failed", rc, last, "after e-stop at", round(t_e, 1))

    def _wait_state(self, pred, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred(self.tap.state()):
                return True
            time.sleep(0.01)
        return False

    def bad_burst(self):
        """Bad messages while a reach runs (the reach must be unaffected)."""
        self._wait_state(lambda st: st == 0, 5.0)
        a = self.send("under_attack", target=self.reach_target())
        self.tasks.append([a])
        self.wait_log(a, "planning", 10)
        sig, ch = self.rig.signer, self.rig.ch["task_request"]
        kinds = {
            "unauthenticated": lambda m: self.auth.unsigned(m).encode(),
            "forged_tag": lambda m: (lambda d: d[:-1] + bytes([d[-1] ^ 0x01]))(sig.sign(m, ch)),
            # target_mm's last mantissa byte (the body offset of driver.py's security suite)
            "forged_body": lambda m: (lambda d, i: d[:i] + bytes([d[i] ^ 0x01]) + d[i + 1:])(sig.sign(m, ch), 8 + 8 + 8 + 5 + 1 + 7),
            "stale": lambda m: self.old.sign(m, ch),
            "unknown_key": lambda m: self.intruder.sign(m, ch),
            "truncated": lambda m: sig.sign(m, ch)[:-7],
        }
        for kind, make in kinds.items():
            for _ in range(BAD_PER_BURST):
                rid = self.next_bad
                self.next_bad += 1
                self.rig.bus.publish(ch, make(self._task(rid, target=(230.0, -180.0, 5.0), preempt=True)))
                time.sleep(0.002)
            self.bad_sent[kind] = self.bad_sent.get(kind, 0) + BAD_PER_BURST
        self.wait(a, 90)


def watchdog_stop(error: str) -> bool:
    """Stopped or refused by the daemon's joint-state watchdog (no joint state within 100 ms)."""
    return "no joint state" in error or "stale" in error


def growth(series: list[dict], key: str, warmup_s: float, end: dict | None):
    warm = next((s for s in series if s["t_s"] >= warmup_s), None)
    if warm is None or end is None:
        return None
    return {"start": series[0][key], "after_warmup": warm[key], "end": end[key],
            "growth": round((end[key] - warm[key]) / max(warm[key], 1), 4)}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=3600.0, help="seconds of traffic")
    ap.add_argument("--warmup", type=float, default=None, help="seconds; default min(300, duration / 4)")
    ap.add_argument("--growth-tolerance", type=float, default=0.05,
                    help="RSS / fd growth allowed between the warm-up sample and the end (fraction)")
    # A floor that catches a broken planner, perception or grounding (the reach and pick-and-place
    # suites succeed on >= 95 % of their tasks); the mix here also stops tasks on purpose and starts
    # picks from wherever the last stop left the arm.
    ap.add_argument("--min-success", type=float, default=0.6)
    ap.add_argument("--sample-s", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--lcm-py", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    if os.environ.get("PATHFORMER_IN_NETNS") != "1":
        print("soak.py: run me through netns_run.sh (private network namespace)", file=sys.stderr)
        return 2
    args.oracle_detections = False   # the daemon perceives the table itself
    for k in ("bin_dir", "lcm_py", "out"):   # the rig runs the twin from python_train/
        setattr(args, k, str(Path(getattr(args, k)).resolve()))
    warmup = args.warmup if args.warmup is not None else min(300.0, args.duration / 4)
    rig = driver.Rig(args, "soak")
    cache = trust_suites._isolate(rig, "soak")
    rng = random.Random(args.seed)
    t0 = time.monotonic()
    load0 = os.getloadavg()
    t_twin = time.monotonic()   # the twin monitor's times (t_s) count from about here
    rig.start_twin(scene_json=driver.CLUTTER_SCENE)
    rig.start_daemon()
    rig.wait_ready()
    tap = StatusTap(rig)
    auth0 = trust_suites._wait_beat(rig) or {}
    client = Client(rig, tap, rng)
    t_start = time.monotonic()
    sampler = Sampler({"daemon": rig.daemon.pid, "twin": rig.twin.pid, "client": os.getpid()}, args.sample_s, t_start)
    start = sampler.sample()
    actions = {k: 0 for k in MIX}
    alive = True
    try:
        while time.monotonic() - t_start < args.duration:
            kind = rng.choices(list(MIX), weights=list(MIX.values()))[0]
            actions[kind] += 1
            getattr(client, kind)()
            if rig.daemon.poll() is not None or rig.twin.poll() is not None:
                alive = False
                log("a process died:", "daemon rc", rig.daemon.poll(), "twin rc", rig.twin.poll())
                break
            if sum(actions.values()) % 20 == 0:
                n_ok = sum(1 for r in client.sent if (tap.result(r) or (0, 0))[1] == 1)
                log(f"t={time.monotonic() - t_start:.0f}s actions={sum(actions.values())} sent={len(client.sent)} ok={n_ok}",
                    json.dumps(sampler.series["daemon"][-1:]))
        # Every request still open gets its time (none may be lost).
        for rid in client.sent:
            client.wait(rid, 60)
        time.sleep(2.0)
        end = sampler.sample()
        auth1 = trust_suites._wait_beat(rig) or {}
        alive = alive and rig.daemon.poll() is None and rig.twin.poll() is None
    finally:
        sampler.close()
        tap.close()
        rig.close()
    wall = time.monotonic() - t_start
    load1 = os.getloadavg()

    # ---- accounting
    results = {rid: tap.result(rid) for rid in client.sent}
    lost = [rid for rid, r in results.items() if r is None]
    journal = cache / "journal.jsonl"
    recs = [json.loads(l) for l in journal.read_text().splitlines() if l.strip()] if journal.exists() else []
    j_terminal = {r["request_id"] for r in recs if r["event"] in ("executed", "rejected", "failed", "interrupted")}
    j_received = {r["request_id"] for r in recs if r["event"] == "received"}
    # Every request the daemon admitted ends in the journal (rejected-on-arrival ones may not be admitted).
    journal_open = sorted(j_received - j_terminal)
    attack_admitted = sorted(r for r in j_received if ATTACK_BASE <= r < LEGIT_BASE)
    by_result = {"ok": 0, "failed": 0, "rejected": 0, "lost": len(lost)}
    failures: dict[str, int] = {}
    for rid, r in results.items():
        if r is not None:
            by_result[{1: "ok", 2: "failed", 3: "rejected"}[r[1]]] += 1
    # Task level (a task = a request and its resends after watchdog stops; its last attempt counts).
    counted = ok = watchdog_failed = 0
    for rids in client.tasks:
        r = results.get(rids[-1])
        if r is None or client.sent[rids[-1]]["expect_stop"] or client.sent[rids[-1]]["kind"] == "park":
            continue   # lost (checked above), stopped on purpose (e-stop, preemption), housekeeping
        counted += 1
        # Refused because the arm is already there (a random target next to the last one): done.
        ok += r[1] == 1 or AT_TARGET in r[2]
        # Stopped or refused by the daemon's 100 ms joint-state watchdog after the resends: the
        # twin's joint states came late (a loaded host): the safety path working, counted apart.
        watchdog_failed += r[1] != 1 and watchdog_stop(r[2])
        if r[1] != 1 and AT_TARGET not in r[2]:
            reason = re.sub(r"[-\d.]+", "#", r[2])[:90]
            failures[reason] = failures.get(reason, 0) + 1
    success = ok / counted if counted else 0.0
    success_ex_wd = ok / (counted - watchdog_failed) if counted > watchdog_failed else 0.0
    stale_causes: dict[str, int] = {}
    for _, msg in tap.stale_stops:
        c = re.sub(r"[-\d.]+", "#", msg)[:90] or "(the stop's status named no cause)"
        stale_causes[c] = stale_causes.get(c, 0) + 1
    timeline = [{"rid": rid, "kind": v["kind"], "what": v["what"],
                 "t_sent_twin_s": round(v["t_sent"] - t_twin, 2),
                 "t_end_twin_s": results[rid] and round(results[rid][0] - t_twin, 2),
                 "result": results[rid] and results[rid][1], "error": results[rid] and results[rid][2][:120]}
                for rid, v in client.sent.items()]
    mon = rig.monitor_totals()
    mon.pop("collision_events", None) if not mon["collisions"] else None
    twin_mon = json.loads(rig.monitors[-1].read_text()) if rig.monitors[-1].exists() else {}
    rej_daemon = {k: auth1.get(k, 0) - auth0.get(k, 0) for k in auth1}
    procs = {}
    grow_ok = True
    for name in sampler.series:
        procs[name] = {"rss_kb": growth(sampler.series[name], "rss_kb", warmup, end.get(name)),
                       "fds": growth(sampler.series[name], "fds", warmup, end.get(name)),
                       "threads": growth(sampler.series[name], "threads", warmup, end.get(name))}
        if name == "client":
            continue   # reported, not judged: the driver keeps every status and request by design
        for key in ("rss_kb", "fds"):
            g = procs[name][key]
            grow_ok = grow_ok and g is not None and g["growth"] <= args.growth_tolerance
    expect_reason = {"unauthenticated": "unauthenticated", "forged_tag": "bad_tag", "forged_body": "bad_tag",
                     "stale": "stale", "unknown_key": "unknown_key"}
    checks = {
        "every_request_terminal": not lost,
        "journal_every_admitted_request_terminal": journal.exists() and not journal_open,
        "no_bad_message_admitted": not attack_admitted,
        "bad_messages_rejected_by_reason": all(
            rej_daemon.get(reason, 0) >= 0.5 * sum(n for k, n in client.bad_sent.items() if expect_reason.get(k) == reason)
            for reason in set(expect_reason.values())),
        "collisions_0": mon["collisions"] == 0,
        "joint_limit_violations_0": mon["joint_limit_violations"] == 0,
        "velocity_violations_0": mon["velocity_violations"] == 0 and mon["implied_velocity_violations"] == 0,
        "processes_alive": alive,
        "estops_honoured_and_cleared": client.estops["honoured"] == client.estops["sent"] == client.estops["cleared"],
        "unauthenticated_clears_refused": client.estops["unauth_clear_refused"] == client.estops["sent"],
        "rss_and_fds_growth_within_tolerance": grow_ok,
        # Judged on at least MIN_JUDGED tasks that ran without a watchdog stop: on a host so loaded
        # that the watchdog stops nearly every task, the rate says nothing about the planner (the
        # other invariants still hold the run to account); the summary says it was not judged.
        "success_rate_without_watchdog_stops_at_least_min":
            counted - watchdog_failed < MIN_JUDGED or success_ex_wd >= args.min_success,
    }
    summary = {
        "duration_s": args.duration, "wall_s": round(wall, 1), "warmup_s": warmup, "seed": args.seed,
        "growth_tolerance": args.growth_tolerance, "min_success": args.min_success,
        "load_average_1_5_15": {"start": [round(x, 2) for x in load0], "end": [round(x, 2) for x in load1]},
        "actions": actions,
        "requests": {"sent": len(client.sent), "answered": len(client.sent) - len(lost), **by_result,
                     "lost_ids": lost[:20], "journal_records": len(recs), "journal_open": journal_open[:20]},
        "tasks": {"tasks": len(client.tasks), "resent": sum(len(t) - 1 for t in client.tasks), "counted": counted, "ok": ok, "success_rate": round(success, 4),
                  "watchdog_stopped": watchdog_failed, "success_rate_without_watchdog_stops": round(success_ex_wd, 4),
                  "success_rate_judged": counted - watchdog_failed >= MIN_JUDGED,
                  "failures_by_reason": failures,
                  "stopped_on_purpose": sum(1 for s in client.sent.values() if s["expect_stop"])},
        "estops": client.estops,
        "watchdog": {"daemon_stale_state_stops": len(tap.stale_stops), "daemon_causes": stale_causes,
                     "twin_command_watchdog": twin_mon.get("command_watchdog")},
        "bad_messages": {"sent": client.bad_sent, "daemon_rejected_by_reason": rej_daemon,
                         "malformed_statuses": tap.malformed, "admitted": attack_admitted[:20],
                         "twin_rejected": twin_mon.get("rejected_messages")},
        "monitor": mon,
        "processes": procs,
        "checks": checks,
        "pass": all(checks.values()),
        "series": sampler.series,
        "timeline": timeline,
    }
    out = Path(args.out)
    (out / "soak_summary.json").write_text(json.dumps(summary, indent=1))
    (out / "soak_summary.md").write_text(markdown(summary))
    log("summary", json.dumps({k: v for k, v in summary.items() if k not in ("series", "timeline")}))
    for name, okk in checks.items():
        log("check", name, "ok" if okk else "FAIL")
    log("PASS" if summary["pass"] else "FAIL")
    return 0 if summary["pass"] else 1


def _twin_wd(wd: dict | None) -> str:
    if not wd:
        return "-"
    ev = wd.get("events", [])
    worst = max((e.get("silence_s", 0.0) for e in ev), default=0.0)
    return f"{wd.get('trips', len(ev))} holds, longest silence {worst * 1e3:.0f} ms"


def markdown(s: dict) -> str:
    r, tk, w = s["requests"], s["tasks"], s["watchdog"]
    rows = [
        ("duration (wall)", f"{s['duration_s']:.0f} s ({s['wall_s']:.0f} s), warm-up {s['warmup_s']:.0f} s"),
        ("load average 1/5/15 (start, end)", f"{s['load_average_1_5_15']['start']}, {s['load_average_1_5_15']['end']}"),
        ("requests sent / answered / lost", f"{r['sent']} / {r['answered']} / {r['lost']}"),
        ("results ok / failed / rejected", f"{r['ok']} / {r['failed']} / {r['rejected']}"),
        ("task success rate", f"{tk['success_rate']:.3f} ({tk['ok']} of {tk['counted']}; "
                              f"{tk['stopped_on_purpose']} stopped on purpose not counted)"),
        ("task success rate without watchdog stops", f"{tk['success_rate_without_watchdog_stops']:.3f} "
                                                     f"({tk['watchdog_stopped']} stopped for late joint states"
                                                     f"{'' if tk['success_rate_judged'] else '; too few left: not judged'})"),
        ("e-stops honoured / cleared", f"{s['estops']['honoured']} / {s['estops']['cleared']} of {s['estops']['sent']}"),
        ("bad messages sent / admitted", f"{sum(s['bad_messages']['sent'].values())} / {len(s['bad_messages']['admitted'])}"),
        ("collisions / joint-limit violations", f"{s['monitor']['collisions']} / {s['monitor']['joint_limit_violations']}"),
        ("watchdog trips (daemon stale-state stops)", f"{w['daemon_stale_state_stops']}: {w['daemon_causes'] or '-'}"),
        ("twin command watchdog (holds on command silence > 100 ms)", _twin_wd(w["twin_command_watchdog"])),
    ]
    for name, p in s["processes"].items():
        for key, unit in (("rss_kb", "RSS kB"), ("fds", "fds")):
            g = p[key]
            if g:
                rows.append((f"{name} {unit} start / after warm-up / end",
                             f"{g['start']} / {g['after_warmup']} / {g['end']} ({g['growth'] * 100:+.1f} %)"))
    rows.append(("verdict", "PASS" if s["pass"] else "FAIL: " + ", ".join(k for k, v in s["checks"].items() if not v)))
    return "| soak | value |\n|---|---|\n" + "".join(f"| {a} | {b} |\n" for a, b in rows)


if __name__ == "__main__":
    sys.exit(main())
