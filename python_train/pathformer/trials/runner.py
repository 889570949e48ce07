"""The trials worker: runs inside a private network namespace (tests/integration/netns_run.sh) and
drives the real processes through the integration rig (tests/integration/driver.py, imported):
per trial a fresh twin with the trial's scene, noise / palette seed and injected event, a fresh
pathformer_rt (its own perception, or --oracle-detections), one authenticated request through
pathformer_cmd, then both stopped so that the twin writes its monitor summary (the truth the
trial is judged on). Each record is appended to <out>/trials.jsonl as soon as it is judged;
trials already there (same key and detection source) are skipped, so a run resumes.

  netns_run.sh python -m pathformer.trials.runner --suite d2 --trials 10 --seed 0 --out DIR \\
      --bin-dir build/cpp/apps/rt --lcm-py build/generated/python [--oracle]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from . import judge, plan

REPO = Path(__file__).resolve().parents[3]
MAX_STALE_RERUNS = 2     # a trial stopped by the joint-state watchdog (host load) runs again from scratch
KEEP_LOGS_OF_SUCCESS = False
# After the daemon reports ready: time for the camera stream and the tracker to settle (an
# operator does not speak the moment the stack comes up). The rig's own wait_ready adds 1 s.
WARM_UP_S = 2.0


def _driver():
    sys.path.insert(0, str(REPO / "tests" / "integration"))
    import driver   # the integration rig: Rig (processes, keys, bus), Bus, _final, _rid, _done_replans
    return driver


def load_records(path: Path) -> list[dict]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:   # a line cut by a kill mid-write: that trial runs again
            continue
    return out


def _append(path: Path, rec: dict) -> None:
    with open(path, "a") as f:
        f.write(json.dumps(rec, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


class _Perceived:
    """The daemon's own detections (channels.perceived): the first set after the request and the
    last one, as (label, colour, centre, size) in mm, for the failure files."""

    def __init__(self, rig):
        self.rig, self.at_task, self.last, self.armed = rig, None, None, False
        ch = rig.cfg_channels_perceived if hasattr(rig, "cfg_channels_perceived") else None
        if ch is None:
            from pathformer.sim import config as simcfg
            ch = simcfg.load_config(None).channels.perceived
            rig.cfg_channels_perceived = ch
        self.sub = rig.bus.lcm.subscribe(ch, self._on)

    def _on(self, ch, data):
        try:
            m = self.rig.types.detections_t.decode(data)
        except Exception:
            return
        boxes = [[d.label, d.colour, [round(v * 1e3, 1) for v in d.position_m], [round(v * 1e3, 1) for v in d.size_m]]
                 for d in m.detections]
        self.last = boxes
        if self.armed and self.at_task is None:
            self.at_task = boxes

    def close(self):
        try:
            self.rig.bus.lcm.unsubscribe(self.sub)
        except Exception:
            pass


def run_one(drv, rig, trial: dict, source: str, work: Path) -> tuple[dict, bool]:
    """One attempt: (record, stale) where stale says the watchdog stopped it (rerun)."""
    rig.name = f"{source}_{trial['key'].replace('/', '_')}"
    rig.twin_runs = 0
    rig.monitors = []
    t0 = time.monotonic()
    rig.start_twin(scene_json=trial["scene"], extra=("--seed", str(trial["seed"]), *trial["twin_args"]))
    rig.start_daemon()
    rc, last, err, replans, fallback, logs, plans = None, "", "", None, False, [], []
    perceived = _Perceived(rig)
    try:
        rig.wait_ready(timeout=120.0, since=t0)
        t_ready = time.monotonic()
        time.sleep(WARM_UP_S)
        perceived.armed = True
        rc, lines, dt = rig.cmd(*trial["command"], timeout=150.0)
        last = lines[0]
        rid = drv._rid(last)
        if rid is not None:
            st = rig.bus.statuses_of(rid)
            logs = [m.log for _, m in st if m.log][:40]
            _, fin = drv._final(st)
            if fin is not None and rc != 0:
                err = fin.error_message
            replans = drv._done_replans(fin.log) if fin is not None and fin.log else None
            fallback = bool(fin is not None and "fallback" in fin.log)
            plans = [{"t": round(t - t0, 3), "used_fallback": bool(m.used_fallback),
                      "waypoints_m": [[round(float(v), 4) for v in w] for w in m.waypoints_m]}
                     for t, m in rig.bus.plans_of(rid)]
        if rc != 0 and not err:
            err = last
        task_s = round(dt, 2)
    except SystemExit as e:   # not ready: the stack did not come up
        err, task_s, t_ready = f"stack not ready: {e}", None, None
    time.sleep(0.3)
    rig.stop_daemon()
    mon_path = rig.monitors[-1]
    rig.stop_twin()
    mon = json.loads(mon_path.read_text()) if mon_path.exists() else {}
    j = judge.judge(trial, mon, rc, err)
    stale = j["failure_mode"] == "stale_state"
    rec = {"suite": trial["suite"], "task": trial["task"], "key": trial["key"], "index": trial["index"],
           "range": trial.get("range"), "instruction": trial["instruction"], "seed": trial["seed"],
           "detection_source": source, "injected": trial["injected"], "qualifier": trial.get("qualifier"),
           "density": trial.get("density"), "destination": trial.get("destination"),
           "target_label": trial.get("target_label"), "daemon_rc": rc, "daemon_error": err[-240:],
           "daemon_logs": logs, "replans": replans, "used_fallback": fallback,
           "duration_s": task_s, "trial_wall_s": round(time.monotonic() - t0, 2),
           "startup_s": None if t_ready is None else round(t_ready - t0, 2),
           "placement_error_mm": j.get("placement_error_mm"), "tcp_error_mm": j.get("tcp_error_mm"), **j}
    rec.pop("goal_ok", None)
    for k in ("grasp_ok", "placement_ok"):   # one schema for every suite (None: not asked of this task)
        rec.setdefault(k, None)
    perceived.close()
    if not rec["success"]:   # what the daemon planned and saw, to read a failure by
        (work / f"{rig.name}_plans.json").write_text(json.dumps(
            {"plans": plans, "perceived_at_task": perceived.at_task, "perceived_last": perceived.last}))
    if rec["success"] and not KEEP_LOGS_OF_SUCCESS:
        for p in work.glob(f"{rig.name}_*"):
            if p.suffix == ".log":
                p.unlink(missing_ok=True)
    return rec, stale


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="pathformer.trials.runner", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", choices=("d2", "d3"), required=True)
    ap.add_argument("--trials", type=int, required=True)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--oracle", action="store_true")
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--lcm-py", required=True)
    ap.add_argument("--limit", type=int, default=0, help="stop after this many new trials (0: all)")
    ap.add_argument("--only", default="", help="only these trial indices (comma-separated)")
    a = ap.parse_args(argv)
    if os.environ.get("PATHFORMER_IN_NETNS") != "1":
        print("pathformer.trials.runner: run me through tests/integration/netns_run.sh", file=sys.stderr)
        return 2
    out = Path(a.out).resolve()   # the rig runs its helpers from python_train/
    work = out / "work"
    work.mkdir(parents=True, exist_ok=True)
    records_path = out / "trials.jsonl"
    source = "oracle" if a.oracle else "perception"
    done = {(r["key"], r["detection_source"]) for r in load_records(records_path)}
    todo = [t for t in plan.trials(a.suite, a.trials, a.seed) if (t["key"], source) not in done]
    if a.only:
        want = set(plan.parse_only(a.only))
        todo = [t for t in todo if t["index"] in want]
    if a.limit:
        todo = todo[:a.limit]
    print(f"[trials] {a.suite} {source}: {len(todo)} to run ({len(done)} records already)", flush=True)
    if not todo:
        return 0
    drv = _driver()
    rig_args = argparse.Namespace(bin_dir=a.bin_dir, lcm_py=a.lcm_py, out=str(work), oracle_detections=a.oracle)
    rig = drv.Rig(rig_args, "trials")
    # The daemon keeps one request journal per cache directory and refuses a second daemon on it:
    # the processes of each run get their own (after the rig has taken Omega from the shared cache).
    rig.env["PATHFORMER_CACHE"] = str(work / "cache")
    drv._SIGN = (rig.signer, rig.ch["task_request"])
    try:
        for n, trial in enumerate(todo):
            for attempt in range(1 + MAX_STALE_RERUNS):
                rec, stale = run_one(drv, rig, trial, source, work)
                if not stale:
                    break
            rec["stale_reruns"] = attempt
            _append(records_path, rec)
            print(f"[trials] {n + 1}/{len(todo)} {trial['key']} {source}: "
                  f"{'ok' if rec['success'] else 'FAIL ' + str(rec['failure_mode'])} "
                  f"({rec['trial_wall_s']} s) {rec['instruction']!r} {rec['daemon_error'][:120]}", flush=True)
    finally:
        rig.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
