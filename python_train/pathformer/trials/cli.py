"""`pathformer trials --suite d2|d3 [--oracle] --trials N --seed S --out DIR`: runs the suite's
trials against the real processes in a private network namespace (the runner, through
tests/integration/netns_run.sh), then writes DIR/summary.json, DIR/summary.md and DIR/<suite>.png
from every record in DIR/trials.jsonl (both detection sources when both have run). A DIR keeps one
suite and one seed; running again resumes (records already there are kept), and a larger N
extends the run.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]


def register(sub, commands: dict, positive_int, nonneg_int) -> None:
    """The `trials` subcommand; the argument types come from the caller (pathformer.cli), which
    imports this module (no import back)."""
    p = sub.add_parser("trials", help="the paper's D2 / D3 trials on the twin (docs/trials.md)")
    p.add_argument("--suite", choices=("d2", "d3"), required=True)
    p.add_argument("--trials", type=positive_int, required=True,
                   help="d2: trials per task and range; d3: instructions")
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--out", required=True, help="results directory (resumed when it holds this suite and seed)")
    p.add_argument("--oracle", action="store_true",
                   help="the daemon plans from the twin's ground-truth detections, not its own perception")
    p.add_argument("--bin-dir", default=str(REPO / "build" / "cpp" / "apps" / "rt"),
                   help="where pathformer_rt and pathformer_cmd are (default: build/cpp/apps/rt)")
    p.add_argument("--lcm-py", default=str(REPO / "build" / "generated" / "python"),
                   help="the generated LCM Python types (default: build/generated/python)")
    p.add_argument("--report-only", action="store_true", help="only rewrite the summary from DIR's records")
    p.add_argument("--limit", type=nonneg_int, default=0, help="run at most this many new trials (0: all)")
    p.add_argument("--only", default="",
                   help="run only these trial indices (comma-separated, e.g. 7 or 7,8): one trial again, alone")
    commands["trials"] = cmd_trials


def _check_dir(out: Path, suite: str, seed: int) -> None:
    cfg = out / "config.json"
    want = {"suite": suite, "seed": seed}
    if cfg.exists():
        have = json.loads(cfg.read_text())
        if {k: have.get(k) for k in want} != want:
            raise ValueError(f"{out} holds suite {have.get('suite')} seed {have.get('seed')}, not {suite} seed {seed}: "
                             "use another --out")
    else:
        out.mkdir(parents=True, exist_ok=True)
        cfg.write_text(json.dumps(want, sort_keys=True) + "\n")


def cmd_trials(a) -> int:
    from . import report
    from .plan import parse_only
    if a.only:
        parse_only(a.only)
    out = Path(a.out).resolve()
    _check_dir(out, a.suite, a.seed)
    rc = 0
    if not a.report_only:
        bins = [Path(a.bin_dir) / b for b in ("pathformer_rt", "pathformer_cmd")]
        missing = [str(b) for b in bins if not os.access(b, os.X_OK)]
        if missing:
            raise ValueError(f"not built: {', '.join(missing)} (make build, or --bin-dir)")
        if not (Path(a.lcm_py) / "pathformer_lcm" / "__init__.py").exists():
            raise ValueError(f"--lcm-py {a.lcm_py}: no pathformer_lcm types there (make build)")
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(REPO / "python_train"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        cmd = ["bash", str(REPO / "tests" / "integration" / "netns_run.sh"), sys.executable, "-m", "pathformer.trials.runner",
               "--suite", a.suite, "--trials", str(a.trials), "--seed", str(a.seed), "--out", str(out),
               "--bin-dir", str(Path(a.bin_dir).resolve()), "--lcm-py", str(Path(a.lcm_py).resolve()),
               "--limit", str(a.limit)] + (["--oracle"] if a.oracle else []) + (["--only", a.only] if a.only else [])
        rc = subprocess.run(cmd, env=env).returncode
        if rc != 0:
            print(f"pathformer trials: the runner exited with {rc}; the summary covers the records written",
                  file=sys.stderr)
    s = report.write(out, a.suite, a.seed)
    print(json.dumps({"out": str(out), "records": {k: v["trials"] for k, v in s["sources"].items()}}, sort_keys=True))
    return 1 if rc else 0
