"""`make demo` until the daemon lands: corpus -> stats -> paper metrics on a small corpus.

Generates a small corpus (seed 1), prints its profile, then scores the baselines that need no
trained model (expert, masked greedy heuristic) with the paper's metrics, and prints the table.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from .baselines import greedy_heuristic
from .corpus import generate_corpus, load_scenes, load_trajectories
from .metrics import aggregate, score_trajectory
from .stats import corpus_stats, format_stats


def main(argv=None) -> int:
    out = Path("out/demo-corpus")
    t0 = time.time()
    generate_corpus(2000, 1, out, workers=2, force=True, progress=False)
    print(f"[demo] corpus of 2000 trajectories (seed 1) in {time.time() - t0:.1f} s -> {out}")
    print(format_stats(corpus_stats(out)))
    free, _ = load_scenes(out)
    val = load_trajectories(out, "val")
    rows = {}
    for name in ("expert", "masked greedy heuristic"):
        scores = []
        for r in val:
            wps = [w["cell"] for w in r["waypoints"]]
            pred = r["path"] if name == "expert" else greedy_heuristic(free[r["scene"]], r["start"], r["waypoints"])
            scores.append(score_trajectory(r["start"], wps, pred, r["path"], free[r["scene"]]))
        rows[name] = aggregate(scores)
    print(f"\n[demo] paper metrics on the {len(val)} val trajectories")
    keys = ("stepwise_accuracy", "precision", "recall", "f1", "valid_rate", "collision_free_rate",
            "success_rate", "length_ratio")
    print(f"{'planner':<26}" + "".join(f"{k[:12]:>13}" for k in keys))
    for name, m in rows.items():
        print(f"{name:<26}" + "".join(f"{(m[k] if m[k] is not None else float('nan')):>13.4f}" for k in keys))
    Path("out").mkdir(exist_ok=True)
    Path("out/demo-metrics.json").write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
