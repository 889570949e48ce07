"""Corpus profile: counts per task and split, length distribution, detour share, clutter density."""
from __future__ import annotations

import json
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from .corpus import load_manifest, load_trajectories
from .lattice import manhattan


def detour(rec: dict) -> bool:
    """Path longer than the sum of Manhattan distances between consecutive waypoints."""
    cur, m = rec["start"], 0
    for w in rec["waypoints"]:
        m += manhattan(cur, w["cell"])
        cur = w["cell"]
    return len(rec["path"]) > m


def corpus_stats(corpus_dir) -> dict:
    manifest = load_manifest(corpus_dir)
    recs = load_trajectories(corpus_dir, "all")
    density = {}
    with open(Path(corpus_dir) / "scenes.jsonl") as f:
        for line in f:
            if line.strip():
                s = json.loads(line)
                density[s["scene"]] = (s["density"], len(s["objects"]))
    per = defaultdict(Counter)
    det = defaultdict(Counter)
    lengths = defaultdict(list)
    for r in recs:
        per[r["task"]][r["split"]] += 1
        d = detour(r)
        det[r["split"]]["detour"] += d
        det[r["split"]]["n"] += 1
        dens = density[r["scene"]][0]
        det[f"{r['split']}/{dens}"]["detour"] += d
        det[f"{r['split']}/{dens}"]["n"] += 1
        lengths[r["split"]].append(len(r["path"]))
    def dist(v):
        a = np.asarray(v)
        return {"mean": float(a.mean()), "min": int(a.min()), "p50": float(np.median(a)),
                "p90": float(np.percentile(a, 90)), "max": int(a.max())} if a.size else {}
    scenes_by_density = Counter(d for d, _ in density.values())
    return {
        "corpus": str(corpus_dir), "seed": manifest["seed"], "counts": manifest["counts"],
        "per_task": {t: dict(c) for t, c in sorted(per.items())},
        "length": {s: dist(v) for s, v in sorted(lengths.items())},
        "detour_share": {k: round(c["detour"] / c["n"], 4) for k, c in sorted(det.items())},
        "scenes_by_density": dict(sorted(scenes_by_density.items())),
        "objects_per_scene": dist([n for _, n in density.values()]),
    }


def format_stats(st: dict) -> str:
    lines = [f"corpus {st['corpus']}  seed {st['seed']}  trajectories {st['counts']['total']} "
             f"(train {st['counts']['train']}, val {st['counts']['val']})  scenes {st['counts']['scenes']}"]
    lines.append("task          train    val")
    for t, c in st["per_task"].items():
        lines.append(f"{t:<12}{c.get('train', 0):>7}{c.get('val', 0):>7}")
    for s, d in st["length"].items():
        lines.append(f"length[{s}]: mean {d['mean']:.1f}  min {d['min']}  p50 {d['p50']:.0f}  "
                     f"p90 {d['p90']:.0f}  max {d['max']}")
    lines.append("detour share (path longer than the Manhattan distance between waypoints):")
    for k, v in st["detour_share"].items():
        lines.append(f"  {k:<14} {v:.3f}")
    lines.append("scenes by clutter density: " + ", ".join(f"{k} {v}" for k, v in st["scenes_by_density"].items()))
    o = st["objects_per_scene"]
    lines.append(f"objects per scene: mean {o['mean']:.1f}  max {o['max']}")
    return "\n".join(lines)
