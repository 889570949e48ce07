"""`pathformer` console script: corpus, stats, train, eval, export, plot, bench, recipe, trials, ...

Every subcommand validates its arguments and reports bad input as one line on stderr with exit
status 2 (usage) or 1 (runtime failure), never a traceback.
"""
from __future__ import annotations

import argparse
import json
import sys
import time


class CliError(Exception):
    pass


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    if v <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {v}")
    return v


def _nonneg_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {v}")
    return v


def cmd_corpus(a) -> int:
    from .corpus import generate_corpus
    t0 = time.time()
    m = generate_corpus(a.n, a.seed, a.out, workers=a.workers, force=a.force, progress=not a.quiet)
    dt = time.time() - t0
    print(json.dumps({"out": a.out, "seconds": round(dt, 1), **m["counts"]}, sort_keys=True))
    return 0


def cmd_stats(a) -> int:
    from .stats import corpus_stats, format_stats
    st = corpus_stats(a.corpus)
    print(json.dumps(st, indent=2) if a.json else format_stats(st))
    return 0


COMMANDS = {"corpus": cmd_corpus, "stats": cmd_stats}


def _optional_commands(sub):
    """Subcommands of later modules register themselves here (train/eval/export/plot)."""
    try:
        from . import cli_model
    except ImportError:
        return
    cli_model.register(sub, COMMANDS)
    from . import recipe
    recipe.register(sub, COMMANDS)
    from .trials import cli as trials_cli
    trials_cli.register(sub, COMMANDS, _positive_int, _nonneg_int)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pathformer", description="PathFormer lattice trajectory tools")
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("corpus", help="generate a corpus of scenes and expert trajectories")
    c.add_argument("--n", type=_positive_int, required=True, help="number of trajectories")
    c.add_argument("--seed", type=_nonneg_int, default=0)
    c.add_argument("--out", required=True, help="output directory (created; must be empty unless --force)")
    c.add_argument("--workers", type=_positive_int, default=1, help="worker processes")
    c.add_argument("--force", action="store_true", help="replace an existing corpus in --out")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    s = sub.add_parser("stats", help="print a corpus profile")
    s.add_argument("corpus")
    s.add_argument("--json", action="store_true")
    _optional_commands(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    a = parser.parse_args(argv)
    try:
        return COMMANDS[a.cmd](a)
    except KeyboardInterrupt:
        print("pathformer: interrupted", file=sys.stderr)
        return 130
    except (CliError, ValueError, OSError) as e:
        print(f"pathformer {a.cmd}: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
