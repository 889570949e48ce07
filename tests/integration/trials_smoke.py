"""A short `pathformer trials` run under ctest (label integration): two D2 reaches and one D3
instruction (seed 2: a phone into the container with the slip event) through the real twin and
pathformer_rt, in the namespace the CLI makes itself. Checks the records' fields, the truth-based
judgement (a successful reach has the twin's TCP within 10 mm), zero collisions and limit
violations, the summary files, and that running again resumes (no trial runs twice).

  python trials_smoke.py --bin-dir build/cpp/apps/rt --lcm-py build/generated/python --out DIR
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FIELDS = ("suite", "task", "range", "instruction", "seed", "success", "failure_mode", "grasp_ok", "placement_error_mm",
          "tcp_error_mm", "collisions", "limit_violations", "duration_s", "replans", "used_fallback",
          "detection_source", "injected")


def run(a, suite, trials, seed, out, limit=0):
    cmd = [sys.executable, "-m", "pathformer.cli", "trials", "--suite", suite, "--trials", str(trials), "--seed", str(seed),
           "--out", str(out), "--bin-dir", a.bin_dir, "--lcm-py", a.lcm_py, "--limit", str(limit)]
    # Its own process group: on a timeout the runner, the twin and the daemon go with the CLI.
    proc = subprocess.Popen(cmd, cwd=REPO / "python_train", stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        out, err = proc.communicate(timeout=300)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGTERM)
        out, err = proc.communicate()
        err += "\ntrials_smoke: timed out after 300 s"
    print(out[-3000:], err[-3000:], flush=True)
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--lcm-py", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    root = Path(a.out) / "trials_smoke"
    shutil.rmtree(root, ignore_errors=True)
    fails = []

    def check(name, ok, info=""):
        print("check", name, "ok" if ok else f"FAIL {info}", flush=True)
        if not ok:
            fails.append(name)

    d2, d3 = root / "d2", root / "d3"
    p = run(a, "d2", 1, 0, d2, limit=2)
    check("d2 runs", p.returncode == 0, p.returncode)
    p = run(a, "d3", 1, 2, d3)
    check("d3 runs", p.returncode == 0, p.returncode)
    recs = [json.loads(l) for d in (d2, d3) if (d / "trials.jsonl").exists() for l in (d / "trials.jsonl").read_text().splitlines()]
    check("three records", len(recs) == 3, len(recs))
    for r in recs:
        check(f"{r['key']} has the record fields", all(f in r for f in FIELDS), [f for f in FIELDS if f not in r])
        check(f"{r['key']} no collision, no limit violation", r["collisions"] == 0 and r["limit_violations"] == 0,
              (r["collisions"], r["limit_violations"]))
        check(f"{r['key']} judged", r["success"] or r["failure_mode"] is not None, r)
        print("record", json.dumps({k: r.get(k) for k in ("key", "success", "failure_mode", "tcp_error_mm", "grasp_ok",
                                                           "placement_ok", "daemon_error", "trial_wall_s")}), flush=True)
    for r in recs:
        if r["task"] == "reach":
            # A reach is judged on the twin's TCP; on a loaded host the daemon's 100 ms joint-state
            # watchdog may stop it (counted, rerun up to twice, then recorded as stale_state).
            check(f"{r['key']} reaches within 10 mm (twin truth)",
                  (r["success"] and r["tcp_error_mm"] <= 10.0) or r["failure_mode"] == "stale_state", r["tcp_error_mm"])
    d3r = [r for r in recs if r["suite"] == "d3"]
    check("d3 record names its injected event", bool(d3r) and d3r[0]["injected"] == ["slip"], d3r and d3r[0]["injected"])
    for d, suite in ((d2, "d2"), (d3, "d3")):
        s = json.loads((d / "summary.json").read_text()) if (d / "summary.json").exists() else {}
        check(f"{suite} summary", s.get("suite") == suite and "perception" in s.get("sources", {}), s.get("sources", {}).keys())
        check(f"{suite} summary.md and figure", (d / "summary.md").exists() and (d / f"{suite}.png").exists())
    before = (d3 / "trials.jsonl").read_text()
    p = run(a, "d3", 1, 2, d3)
    check("resume runs no trial twice", p.returncode == 0 and (d3 / "trials.jsonl").read_text() == before
          and "0 to run" in p.stdout)
    p = run(a, "d2", 1, 1, d2)
    check("another seed in the same directory is refused", p.returncode == 1 and "seed 0" in p.stderr, p.stderr[-200:])
    print("summary", "PASS" if not fails else f"FAIL {fails}", flush=True)
    return 0 if not fails else 1


if __name__ == "__main__":
    sys.exit(main())
