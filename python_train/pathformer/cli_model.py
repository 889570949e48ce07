"""Model subcommands of the `pathformer` console script: train, eval, export, import-onnx, plot, bench,
dagger."""
from __future__ import annotations

import argparse
import json


def cmd_train(a) -> int:
    from .train import train
    state = train(a.corpus, a.config, a.out, device=a.device, progress=not a.quiet)
    print(json.dumps({"out": a.out, **state}))
    return 0


def cmd_eval(a) -> int:
    from .evaluate import run_eval
    m = run_eval(a.model, a.corpus, a.split, a.decoder, a.beam, a.out, limit=a.limit,
                 baselines=not a.no_baselines, threads=a.threads, prune=a.prune,
                 value_weight=a.value_weight, turn_penalty=a.turn_penalty,
                 select=a.select, merge=a.merge, leg_stop=a.leg_stop, closed=a.closed,
                 rollout=a.rollout, rollout_tau=a.rollout_tau,
                 rollout_width=a.rollout_width, leg_best=a.leg_best)
    keys = ("n", "stepwise_accuracy", "precision", "recall", "f1", "valid_rate", "collision_free_rate",
            "success_rate", "exact_match_rate", "length_ratio")
    print(json.dumps({k: m["model"].get(k) for k in keys}))
    return 0


def cmd_export(a) -> int:
    from .export import export
    info = export(a.run, a.out, metrics=a.metrics)
    print(json.dumps(info))
    return 0


def cmd_import_onnx(a) -> int:
    from .import_onnx import import_onnx
    print(json.dumps(import_onnx(a.model, a.out)))
    return 0


def cmd_plot(a) -> int:
    from .plot import plot_run
    print(plot_run(a.run, a.out))
    return 0


def cmd_bench(a) -> int:
    from .bench import bench
    out = bench(a.model, threads=a.threads, repeats=a.repeats, greedy_runs=a.greedy_runs)
    if a.profile:
        from .ort_profile import profile
        out["profile"] = profile(a.model, calls=a.profile_calls)
    print(json.dumps(out))
    return 0


def register(sub, commands: dict) -> None:
    t = sub.add_parser("train", help="train a model on a corpus")
    t.add_argument("--corpus", required=True)
    t.add_argument("--config", required=True, help="YAML/JSON with model, train and loss sections")
    t.add_argument("--out", required=True, help="run directory (resumes from its checkpoint)")
    t.add_argument("--device", default="cpu", help="cpu | cuda")
    t.add_argument("--quiet", action="store_true")
    e = sub.add_parser("eval", help="evaluate a model (ONNX or checkpoint) with the paper's metrics")
    e.add_argument("--model", required=True, help="models/pathformer.onnx or RUN/best.pt")
    e.add_argument("--corpus", required=True)
    e.add_argument("--split", default="val", choices=["val", "train", "all"])
    e.add_argument("--decoder", default="beam", choices=["greedy", "beam"])
    e.add_argument("--beam", type=int, default=5)
    e.add_argument("--prune", type=float, default=0.0,
                   help="beam: drop hypotheses more than this many nats below the best live one (0 = exact beam)")
    e.add_argument("--value-weight", type=float, default=None,
                   help="beam: rank by logp - W * the model's remaining-steps estimate (default: the model's exported value; 0 = logp alone)")
    e.add_argument("--turn-penalty", type=float, default=None,
                   help="beam: nats charged per change of direction (default: the model's exported value)")
    e.add_argument("--select", default=None, choices=["score", "shortest"],
                   help="beam: return the best-scoring finished hypothesis, or the shortest, fewest-turn one "
                        "(default: the model's exported choice)")
    e.add_argument("--merge", default=None, action=argparse.BooleanOptionalAction,
                   help="beam (select shortest): keep one hypothesis per state (cell, arriving move, sub-goal), "
                        "the dominant path (default: the model's exported choice)")
    e.add_argument("--leg-stop", default=None, action=argparse.BooleanOptionalAction,
                   help="beam (select shortest): a candidate reaching a waypoint drops that step's candidates "
                        "still on the leg (default: the model's exported choice)")
    e.add_argument("--closed", default=None, action=argparse.BooleanOptionalAction,
                   help="beam (with leg stop): drop a candidate that reaches a cell later than the beam first "
                        "reached it on the same leg (default: the model's exported choice)")
    e.add_argument("--rollout", default=None, action=argparse.BooleanOptionalAction,
                   help="value-guided beam: rank by the cost of the model's own greedy rollout from each "
                        "hypothesis to its sub-goal instead of the value head (default: the model's exported choice)")
    e.add_argument("--rollout-tau", type=float, default=None,
                   help="rollout: logits charged per change of direction (default: the model's exported value)")
    e.add_argument("--rollout-width", type=int, default=None,
                   help="rollout: rollouts per state, the r-th starting with the r-th best move; the cheapest "
                        "is the value (default: the model's exported value)")
    e.add_argument("--leg-best", default=None, action=argparse.BooleanOptionalAction,
                   help="rollout beam: when a leg finishes, restart from the best completion of the leg that "
                        "any rollout found, if it beats every finisher (default: the model's exported choice)")
    e.add_argument("--out", required=True)
    e.add_argument("--limit", type=int, default=0, help="evaluate only the first N trajectories")
    e.add_argument("--threads", type=int, default=1)
    e.add_argument("--no-baselines", action="store_true")
    x = sub.add_parser("export", help="export a run to ONNX with a KV cache and metadata")
    x.add_argument("run")
    x.add_argument("--out", required=True)
    x.add_argument("--metrics", help="metrics.json files to record in the metadata", nargs="*", default=[])
    im = sub.add_parser("import-onnx", help="a training checkpoint with an exported graph's weights (to fine-tune it)")
    im.add_argument("model", help="models/pathformer.onnx")
    im.add_argument("--out", required=True, help="RUN/checkpoint.pt (a train config's init_from)")
    p = sub.add_parser("plot", help="PNG of a run's training curves")
    p.add_argument("run")
    p.add_argument("--out")
    bn = sub.add_parser("bench", help="CPU latency of an exported step graph (one JSON object)")
    bn.add_argument("--model", required=True, help="models/pathformer.onnx")
    bn.add_argument("--threads", type=int, default=1, help="onnxruntime intra-op threads")
    bn.add_argument("--repeats", type=int, default=200, help="timed calls per step configuration")
    bn.add_argument("--greedy-runs", type=int, default=10, help="timed 60-step greedy decodes")
    bn.add_argument("--profile", action="store_true",
                    help="add ONNX Runtime's op-by-op profile of the runtime's call shapes")
    bn.add_argument("--profile-calls", type=int, default=200, help="profiled calls per call shape")
    mi = sub.add_parser("misses", help="classify where decoded paths leave the expert's (one JSON object)")
    mi.add_argument("--corpus", required=True)
    mi.add_argument("--predictions", required=True, help="OUT/predictions.jsonl of pathformer eval")
    commands.update({"train": cmd_train, "eval": cmd_eval, "export": cmd_export, "plot": cmd_plot,
                     "import-onnx": cmd_import_onnx,
                     "bench": cmd_bench, "misses": cmd_misses})
    register_dagger(sub, commands)


def cmd_misses(a) -> int:
    from pathlib import Path
    from .misses import miss_profile
    if not Path(a.predictions).is_file():
        raise ValueError(f"no predictions file {a.predictions}")
    out = miss_profile(a.corpus, a.predictions)
    print(json.dumps(out))
    return 0


def cmd_dagger(a) -> int:
    from .dagger import run_dagger
    info = run_dagger(a.model, a.corpus, a.out, limit=a.limit, seed=a.seed, workers=a.workers,
                      max_extra=a.max_extra, decoder=a.decoder, beam=a.beam)
    print(json.dumps(info))
    return 0


def register_dagger(sub, commands: dict) -> None:
    d = sub.add_parser("dagger", help="roll the model out on training requests, label its states with the expert")
    d.add_argument("--model", required=True, help="an exported .onnx (or a checkpoint)")
    d.add_argument("--corpus", required=True, help="the training corpus (its train split is rolled out)")
    d.add_argument("--out", required=True, help="output directory (records.jsonl, manifest.json)")
    d.add_argument("--limit", type=int, default=0, help="roll out a seeded subset of N train trajectories")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--workers", type=int, default=1)
    d.add_argument("--max-extra", type=int, default=30, help="states kept beyond the expert path's length")
    d.add_argument("--decoder", choices=["greedy", "beam"], default="greedy",
                   help="greedy: one rollout per request; beam: every hypothesis the exported beam ranks")
    d.add_argument("--beam", type=int, default=5, help="beam width for --decoder beam")
    commands["dagger"] = cmd_dagger
