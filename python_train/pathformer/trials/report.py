"""Tables and figures from <out>/trials.jsonl: summary.json, summary.md and d2.png / d3.png, in the
shape of the paper's D2 table (success by task and range) and D3 tables (results, failure modes),
one column per detection source (perception, oracle) and what perception costs between them.

The summary is a pure function of the records (sorted by key; no clock in it but the measured
trial times), so a seed's trials give the same files for the same outcomes.
"""
from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import numpy as np

from . import judge, plan

SOURCES = ("perception", "oracle")
# The paper's figures (real arm): D2 success by task and range, D3 results and failure counts of 60.
PAPER_D2 = {"reach": {"range1": 97.5, "range2": 95.0, "range3": 95.0},
            "pick": {"range1": 92.5, "range2": 87.5, "range3": 90.0}}
PAPER_D3 = {"n": 60, "success": 86.7, "grasp": 90.0, "placement": 93.3,
            "failures": {"no_state": 5, "occlusion": 1, "blocked_grasp": 1, "mis_identification": 1}}
MODE_NAMES = {"no_state": "No state available (state-sync)", "occlusion": "Occlusion / tight clustering",
              "blocked_grasp": "Small object blocks grasp", "mis_identification": "Perception mis-identification",
              "language": "Instruction refused (parse)", "grasp": "Grasp failed", "placement": "Placement off target",
              "planning": "Planning failure", "collision": "Collision", "limit_violation": "Limit violation",
              "disturbed": "Other object disturbed > 20 mm", "stale_state": "Stopped: stale joint state (host load)",
              "timeout": "Timed out", "other": "Other"}
FULL_TRIALS = {"d2": 100 * len(plan.D2_TASKS) * len(plan.RANGES_MM), "d3": 120}   # per source


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (round(max(0.0, c - h), 4), round(min(1.0, c + h), 4))


def _rate(k: int, n: int) -> dict:
    return {"n": n, "k": k, "rate": round(k / n, 4) if n else None, "wilson95": list(wilson(k, n))}


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f}"


def _quantiles(v: list[float]) -> dict | None:
    v = [x for x in v if x is not None]
    if not v:
        return None
    return {"p50": round(float(np.percentile(v, 50)), 2), "p95": round(float(np.percentile(v, 95)), 2),
            "max": round(float(max(v)), 2)}


def _modes(recs: list[dict]) -> dict:
    c = Counter(r["failure_mode"] for r in recs if not r["success"])
    n = len(recs)
    return {m: {"count": c[m], "rate": round(c[m] / n, 4)} for m in judge.MODES if c[m]}


def _d2(recs: list[dict]) -> dict:
    cells = {}
    for task in plan.D2_TASKS:
        cells[task] = {}
        for rng in plan.RANGES_MM:
            rs = [r for r in recs if r["task"] == task and r["range"] == rng]
            ok = sum(r["success"] for r in rs)
            counted = [r for r in rs if r["failure_mode"] != "stale_state"]
            cells[task][rng] = {**_rate(ok, len(rs)), "without_stale": _rate(ok, len(counted)),
                                "failure_modes": _modes(rs),
                                "tcp_error_mm": _quantiles([r.get("tcp_error_mm") for r in rs]),
                                "lift_mm": _quantiles([r.get("lift_mm") for r in rs])}
    return {"cells": cells, "collisions": sum(r["collisions"] for r in recs),
            "limit_violations": sum(r["limit_violations"] for r in recs)}


def _d3(recs: list[dict]) -> dict:
    n = len(recs)
    grasped = [r for r in recs if r["grasp_ok"]]
    counted = [r for r in recs if r["failure_mode"] != "stale_state"]
    by = {}
    for field in ("injected", "qualifier", "density"):
        groups: dict[str, list] = {}
        for r in recs:
            key = (",".join(r[field]) or "none") if field == "injected" else str(r[field])
            groups.setdefault(key, []).append(r)
        by[field] = {k: _rate(sum(r["success"] for r in v), len(v)) for k, v in sorted(groups.items())}
    return {"success": _rate(sum(r["success"] for r in recs), n),
            "success_without_stale": _rate(sum(r["success"] for r in counted), len(counted)),
            "grasp": _rate(len(grasped), n),
            "placement_of_grasped": _rate(sum(r["placement_ok"] for r in grasped), len(grasped)),
            "placement_error_mm": _quantiles([r.get("placement_error_mm") for r in recs if r["placement_ok"]]),
            "collisions": sum(r["collisions"] for r in recs), "limit_violations": sum(r["limit_violations"] for r in recs),
            "failure_modes": _modes(recs), "by": by,
            "replans": sum(r["replans"] or 0 for r in recs), "used_fallback": sum(bool(r["used_fallback"]) for r in recs)}


def _cost(recs: list[dict]) -> dict:
    """Paired by trial key: what perception loses (and gains) against the oracle, by failure mode."""
    per = {s: {r["key"]: r for r in recs if r["detection_source"] == s} for s in SOURCES}
    keys = sorted(set(per["perception"]) & set(per["oracle"]))
    lost = Counter(per["perception"][k]["failure_mode"] for k in keys
                   if per["oracle"][k]["success"] and not per["perception"][k]["success"])
    gained = Counter(per["oracle"][k]["failure_mode"] for k in keys
                     if per["perception"][k]["success"] and not per["oracle"][k]["success"])
    both = sum(per["oracle"][k]["success"] and per["perception"][k]["success"] for k in keys)
    return {"paired_trials": len(keys), "both_ok": both,
            "perception_fails_oracle_ok": dict(sorted(lost.items())),
            "oracle_fails_perception_ok": dict(sorted(gained.items())),
            "success_rate_difference": round((sum(per["perception"][k]["success"] for k in keys) -
                                              sum(per["oracle"][k]["success"] for k in keys)) / len(keys), 4)
            if keys else None}


def summarize(records: list[dict], suite: str, seed: int) -> dict:
    recs = sorted([r for r in records if r["suite"] == suite], key=lambda r: (r["detection_source"], r["key"]))
    out: dict = {"suite": suite, "seed": seed, "full_size_per_source": FULL_TRIALS[suite], "sources": {}}
    walls = []
    for s in SOURCES:
        rs = [r for r in recs if r["detection_source"] == s]
        if not rs:
            continue
        out["sources"][s] = {"trials": len(rs), **(_d2(rs) if suite == "d2" else _d3(rs)),
                             "stale_reruns": sum(r.get("stale_reruns", 0) for r in rs)}
        walls += [r["trial_wall_s"] * (1 + r.get("stale_reruns", 0)) for r in rs]
    out["cost_of_perception"] = _cost(recs)
    if walls:
        mean = float(np.mean(walls))
        out["timing"] = {"trial_wall_s": _quantiles(walls), "mean_trial_wall_s": round(mean, 2),
                         "full_run_estimate_h_per_source": round(mean * FULL_TRIALS[suite] / 3600, 2)}
    return out


def markdown(s: dict) -> str:
    src = [x for x in SOURCES if x in s["sources"]]
    L = [f"# Trials {s['suite'].upper()} (seed {s['seed']})", ""]
    if s["suite"] == "d2":
        L += ["Success rate (%) by task and workspace range (x, y, z mm), Wilson 95 % interval; n per cell.", "",
              "| Task | Range | " + " | ".join(f"{x} SR (n) [95 % CI]" for x in src) + " | "
              + " | ".join(f"{x} without stale (n)" for x in src) + " | paper (real arm) |",
              "|---|---|" + "---|" * (2 * len(src)) + "---|"]
        for task in plan.D2_TASKS:
            for rng, (x, y, z) in plan.RANGES_MM.items():
                cells = []
                for x_ in src:
                    c = s["sources"][x_]["cells"][task][rng]
                    cells.append(f"{_pct(c['rate'])} ({c['n']}) [{_pct(c['wilson95'][0])}, {_pct(c['wilson95'][1])}]")
                area = f"{rng}: x {x[0]:.0f} to {x[1]:.0f}, y {y[0]:.0f} to {y[1]:.0f}, z {z[0]:.0f} to {z[1]:.0f}"
                for x_ in src:
                    c = s["sources"][x_]["cells"][task][rng]["without_stale"]
                    cells.append(f"{_pct(c['rate'])} ({c['n']})")
                L.append(f"| {task.capitalize()} | {area} | " + " | ".join(cells) + f" | {PAPER_D2[task][rng]} |")
        L += ["", "Failure modes per cell:", ""]
        for x_ in src:
            for task in plan.D2_TASKS:
                for rng in plan.RANGES_MM:
                    m = s["sources"][x_]["cells"][task][rng]["failure_modes"]
                    if m:
                        L.append(f"- {x_} {task} {rng}: " + ", ".join(f"{k} {v['count']}" for k, v in m.items()))
        L += ["", "| | " + " | ".join(src) + " |", "|---|" + "---|" * len(src),
              "| collisions | " + " | ".join(str(s["sources"][x]["collisions"]) for x in src) + " |",
              "| limit violations | " + " | ".join(str(s["sources"][x]["limit_violations"]) for x in src) + " |"]
    else:
        L += ["| Metric | " + " | ".join(src) + " | paper (60, real arm) |", "|---|" + "---|" * len(src) + "---|"]
        rows = [("Successful executions", "success", "success"), ("Grasp success rate", "grasp", "grasp"),
                ("Placement accuracy (of grasped)", "placement_of_grasped", "placement")]
        for name, key, pk in rows:
            L.append(f"| {name} | " + " | ".join(
                f"{_pct(s['sources'][x][key]['rate'])} ({s['sources'][x][key]['k']}/{s['sources'][x][key]['n']})"
                for x in src) + f" | {PAPER_D3[pk]} |")
        L.append("| Success without stale-state trials | " + " | ".join(
            f"{_pct(s['sources'][x]['success_without_stale']['rate'])} ({s['sources'][x]['success_without_stale']['k']}/"
            f"{s['sources'][x]['success_without_stale']['n']})" for x in src) + " | |")
        L.append("| Collisions / limit violations | " + " | ".join(
            f"{s['sources'][x]['collisions']} / {s['sources'][x]['limit_violations']}" for x in src) + " | |")
        L += ["", "| Failure mode | " + " | ".join(f"{x} count (%)" for x in src) + " | paper count (%) |",
              "|---|" + "---|" * len(src) + "---|"]
        for m in judge.MODES:
            vals = [s["sources"][x]["failure_modes"].get(m) for x in src]
            pc = PAPER_D3["failures"].get(m)
            if not any(vals) and not pc:
                continue
            L.append(f"| {MODE_NAMES[m]} | " + " | ".join("0" if v is None else f"{v['count']} ({100 * v['rate']:.1f})"
                                                         for v in vals)
                     + (f" | {pc} ({100 * pc / PAPER_D3['n']:.1f}) |" if pc else " | 0 |"))
        for field in ("injected", "qualifier", "density"):
            L += ["", f"Success by {field}: " + "; ".join(
                f"{x}: " + ", ".join(f"{k} {v['k']}/{v['n']}" for k, v in s["sources"][x]["by"][field].items())
                for x in src)]
    c = s["cost_of_perception"]
    if c["paired_trials"]:
        L += ["", f"What perception costs (paired by trial, {c['paired_trials']} trials): both succeed {c['both_ok']}; "
              f"perception fails where the oracle succeeds: {c['perception_fails_oracle_ok'] or 'none'}; "
              f"the oracle fails where perception succeeds: {c['oracle_fails_perception_ok'] or 'none'}; "
              f"success-rate difference (perception - oracle) {c['success_rate_difference']}."]
    if "timing" in s:
        t = s["timing"]
        L += ["", f"Time per trial (fresh twin + daemon, stale reruns included): mean {t['mean_trial_wall_s']} s, "
              f"p50 {t['trial_wall_s']['p50']} s, p95 {t['trial_wall_s']['p95']} s; the full size "
              f"({s['full_size_per_source']} trials per source) takes about {t['full_run_estimate_h_per_source']} h per source."]
    return "\n".join(L) + "\n"


def plot(s: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    src = [x for x in SOURCES if x in s["sources"]]
    colours = {"perception": "#1f77b4", "oracle": "#999999"}
    if s["suite"] == "d2":
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
        for ax, task in zip(axes, plan.D2_TASKS):
            xs = np.arange(len(plan.RANGES_MM))
            w = 0.8 / (len(src) + 1)
            for k, x_ in enumerate(src):
                cells = [s["sources"][x_]["cells"][task][r] for r in plan.RANGES_MM]
                v = np.array([100 * (c["rate"] or 0) for c in cells])
                lo = v - np.array([100 * c["wilson95"][0] for c in cells])
                hi = np.array([100 * c["wilson95"][1] for c in cells]) - v
                ax.bar(xs + k * w, v, w, yerr=[lo, hi], capsize=3, color=colours[x_],
                       label=f"{x_} (n={cells[0]['n']})")
            ax.bar(xs + len(src) * w, [PAPER_D2[task][r] for r in plan.RANGES_MM], w, color="#ff7f0e",
                   label="paper (real arm)")
            ax.set_xticks(xs + w * len(src) / 2, [r.replace("range", "Range ") for r in plan.RANGES_MM])
            ax.set_title(task.capitalize())
            ax.set_ylim(0, 105)
        axes[0].set_ylabel("success rate (%), Wilson 95 %")
        axes[1].legend(loc="lower right", fontsize=8)
        fig.suptitle(f"D2 on the twin, seed {s['seed']}")
    else:
        modes = [m for m in judge.MODES if any(m in s["sources"][x]["failure_modes"] for x in src)
                 or m in PAPER_D3["failures"]]
        fig, ax = plt.subplots(figsize=(8, 0.45 * len(modes) + 1.6))
        ys = np.arange(len(modes))
        h = 0.8 / (len(src) + 1)
        for k, x_ in enumerate(src):
            n = s["sources"][x_]["trials"]
            ax.barh(ys + k * h, [100 * s["sources"][x_]["failure_modes"].get(m, {"rate": 0})["rate"] for m in modes], h,
                    color=colours[x_], label=f"{x_} (n={n}, success {_pct(s['sources'][x_]['success']['rate'])} %)")
        ax.barh(ys + len(src) * h, [100 * PAPER_D3["failures"].get(m, 0) / PAPER_D3["n"] for m in modes], h,
                color="#ff7f0e", label=f"paper (n=60, success {PAPER_D3['success']} %)")
        ax.set_yticks(ys + h * len(src) / 2, [MODE_NAMES[m] for m in modes], fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel("share of trials (%)")
        ax.legend(fontsize=8, loc="lower right")
        ax.set_title(f"D3 failure modes on the twin, seed {s['seed']}")
    fig.tight_layout()
    # A fixed creation date in the metadata: the file depends on the summary only.
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


def write(out: Path, suite: str, seed: int) -> dict:
    from .runner import load_records
    recs = load_records(out / "trials.jsonl")
    s = summarize(recs, suite, seed)
    (out / "summary.json").write_text(json.dumps(s, indent=1, sort_keys=True) + "\n")
    (out / "summary.md").write_text(markdown(s))
    if s["sources"]:
        plot(s, out / f"{suite}.png")
    return s
