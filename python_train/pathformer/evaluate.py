"""`pathformer eval`: the paper's D1 evaluation of a model, with baselines in the same run.

Writes OUT/metrics.json and OUT/predictions.jsonl. metrics.json: {"model": metrics of the model
with the chosen decoder (fractions in [0, 1]), "model_by_density": per clutter level, "baselines":
{"expert", "masked_greedy_heuristic", "model_no_mask"}, "n", "decoder", "beam", "timing"}.
predictions.jsonl: {"id", "scene", "pred", "gt", "success", "terminated"} per trajectory.
The model is evaluated through onnxruntime when --model is an .onnx file (the graph the C++
runtime runs) or through torch for a checkpoint.
"""
from __future__ import annotations

import json
import multiprocessing as mp
import time
from pathlib import Path

import numpy as np

from .baselines import greedy_heuristic
from .corpus import CorpusError, load_manifest, load_scenes, load_trajectories
from .decode import DecodeConfig, Request, beam_search, check_request, greedy
from .metrics import aggregate, score_trajectory
from .model_io import check_lattice, exported_beam, load_runner

_W: dict = {}


def _init(model_path, threads, corpus):
    _W["runner"], _W["meta"] = load_runner(model_path, threads)
    _W["free"], _ = load_scenes(corpus)


def _decode_one(args):
    rec, decoder, cfg, no_mask = args
    free = _W["free"][rec["scene"]]
    req = Request.from_record(rec, free)
    check_request(req)
    t0 = time.perf_counter()
    if decoder == "beam":
        pred, term = beam_search(_W["runner"], req, cfg)
    else:
        pred, term = greedy(_W["runner"], req, cfg)
    dt = time.perf_counter() - t0
    out = {"pred": pred, "term": term, "dt": dt}
    if no_mask:
        nm, _ = greedy(_W["runner"], req, DecodeConfig(t_max=cfg.t_max, use_mask=False))
        out["no_mask"] = nm
    return out


def run_eval(model_path, corpus, split="val", decoder="beam", beam=5, out="out/eval", limit=0,
             baselines=True, threads=1, decode_cfg: DecodeConfig | None = None, prune: float = 0.0,
             value_weight: float | None = None, turn_penalty: float | None = None,
             select: str | None = None, merge: bool | None = None, leg_stop: bool | None = None,
             closed: bool | None = None,
             rollout: bool | None = None, rollout_tau: float | None = None,
             rollout_width: int | None = None, leg_best: bool | None = None) -> dict:
    """value_weight: the value-guided beam's weight; turn_penalty: nats per change of direction;
    select: which finished hypothesis the beam returns; merge: one hypothesis per state; leg_stop:
    each leg stops at its first finish; closed: a closed set per leg; rollout: the value from the
    model's own greedy rollouts, rollout_tau their turn aversion, rollout_width how many per
    state, leg_best the best rollout completion of each leg (DecodeConfig); None = the
    model's exported default."""
    if decoder not in ("greedy", "beam"):
        raise ValueError(f"decoder must be greedy or beam, got {decoder!r}")
    if beam < 1:
        raise ValueError(f"--beam must be >= 1, got {beam}")
    if not prune >= 0.0:
        raise ValueError(f"--prune must be >= 0, got {prune}")
    if value_weight is not None and not value_weight >= 0.0:
        raise ValueError(f"--value-weight must be >= 0, got {value_weight}")
    if turn_penalty is not None and not (turn_penalty >= 0.0 and np.isfinite(turn_penalty)):
        raise ValueError(f"--turn-penalty must be a finite number >= 0, got {turn_penalty}")
    manifest = load_manifest(corpus)
    runner, meta = load_runner(model_path, 1)
    check_lattice(meta, manifest["lattice"], f"corpus {corpus}")
    try:
        rules = exported_beam(meta, runner, value_weight=value_weight, turn_penalty=turn_penalty,
                              select=select, merge=merge, leg_stop=leg_stop, closed=closed,
                              rollout=rollout, rollout_tau=rollout_tau,
                              rollout_width=rollout_width, leg_best=leg_best)
    except ValueError as e:
        raise ValueError(f"model {model_path}: {e}") from None
    del runner
    recs = load_trajectories(corpus, split)
    if limit:
        recs = recs[:limit]
    if not recs:
        raise CorpusError(f"corpus {corpus} has no {split} trajectories")
    free, _ = load_scenes(corpus)
    density = {}
    with open(Path(corpus) / "scenes.jsonl") as f:
        for line in f:
            if line.strip():
                s = json.loads(line)
                density[s["scene"]] = s["density"]
    cfg = decode_cfg or DecodeConfig(beam=beam, prune=prune, **rules)
    jobs = [(r, decoder, cfg, baselines) for r in recs]
    t0 = time.time()
    if threads > 1:
        with mp.get_context("fork").Pool(threads, initializer=_init, initargs=(model_path, 1, corpus)) as pool:
            results = pool.map(_decode_one, jobs, chunksize=16)
    else:
        _init(model_path, 1, corpus)
        results = [_decode_one(j) for j in jobs]
    wall = time.time() - t0
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scores, by_density = [], {}
    base = {"expert": [], "masked_greedy_heuristic": [], "model_no_mask": []}
    base_density = {"masked_greedy_heuristic": {}}
    with open(out / "predictions.jsonl", "w") as f:
        for r, res in zip(recs, results):
            fr = free[r["scene"]]
            wps = [w["cell"] for w in r["waypoints"]]
            s = score_trajectory(r["start"], wps, res["pred"], r["path"], fr)
            scores.append(s)
            by_density.setdefault(density[r["scene"]], []).append(s)
            f.write(json.dumps({"id": r["id"], "scene": r["scene"], "pred": res["pred"], "gt": r["path"],
                                "success": s["success"], "terminated": res["term"]}) + "\n")
            if baselines:
                base["expert"].append(score_trajectory(r["start"], wps, r["path"], r["path"], fr))
                h = greedy_heuristic(fr, r["start"], r["waypoints"], rules["t_max"])
                hs = score_trajectory(r["start"], wps, h, r["path"], fr)
                base["masked_greedy_heuristic"].append(hs)
                base_density["masked_greedy_heuristic"].setdefault(density[r["scene"]], []).append(hs)
                base["model_no_mask"].append(score_trajectory(r["start"], wps, res["no_mask"], r["path"], fr))
    dts = np.array([res["dt"] for res in results])
    lens = np.array([max(1, len(res["pred"])) for res in results])
    metrics = {
        "n": len(recs), "split": split, "decoder": decoder, "beam": beam if decoder == "beam" else 1,
        "decode_config": cfg.__dict__ if hasattr(cfg, "__dict__") else {},
        "model_path": str(model_path), "corpus": str(corpus), "corpus_seed": manifest["seed"],
        "model": aggregate(scores),
        "model_by_density": {k: aggregate(v) for k, v in sorted(by_density.items())},
        "timing": {"wall_s": wall, "workers": threads, "per_trajectory_ms_p50": float(np.median(dts) * 1e3),
                   "per_step_ms_mean": float((dts / lens).mean() * 1e3)},
    }
    if baselines:
        metrics["baselines"] = {k: aggregate(v) for k, v in base.items()}
        metrics["baselines_by_density"] = {k: {d: aggregate(v) for d, v in sorted(dd.items())}
                                           for k, dd in base_density.items()}
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    return metrics
