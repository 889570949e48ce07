"""The shipped model's training recipe: every stage from a fresh corpus, run folder to run folder.

`pathformer recipe --corpus DIR --out RUNS [--stages N]` reproduces the lineage of
models/pathformer.onnx (docs/training.md, models/MODEL_CARD.md): a 4-layer teacher (imitation,
two DAgger rounds, a value-head fine-tune), then the 2-layer student started from the teacher's
first two blocks and trained in ten stages. Each stage reads a config of python_train/configs/
unchanged except for the paths it names: `init_from`, `dagger_sets` and `extra_corpora` are
replaced by folders under RUNS that earlier stages wrote (the config actually trained lives in
RUNS/<stage>/config.yaml). Every step is skipped when its output exists, so an interrupted recipe
resumes where it stopped (a half-trained run resumes from its checkpoint, as `pathformer train`).

Invariants: stages run in the order of STAGES and only read what earlier stages wrote; the extra
corpora have the main corpus's size and seeds 1-6 (never 7, 11, 21 or 97: the tuning, test and
benchmark seeds); nothing is read from git history or from models/.
"""
from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

CONFIGS = Path(__file__).resolve().parents[1] / "configs"

# The beam that ranked the states the last stage's value head is fine-tuned on: the exported beam
# of its time (the head's value at weight 0.1, no rollouts), not today's default.
BEAM_STATES_DECODE = {"rollout": False, "leg_best": False, "value_weight": 0.1}


@dataclasses.dataclass(frozen=True)
class Rollouts:
    """`pathformer dagger` of an earlier stage's model on the main corpus's train split."""
    name: str             # RUNS/rollouts/<name>
    stage: str            # whose model rolls out
    checkpoint: str       # "best" (best.pt when present) or "last" (checkpoint.pt)
    limit: int
    seed: int
    decoder: str = "greedy"


@dataclasses.dataclass(frozen=True)
class Stage:
    name: str                      # RUNS/<name>
    config: str                    # file under python_train/configs/
    init: tuple = ()               # (stage, "best" | "last") or () for random weights
    extra_seeds: tuple = ()        # generated corpora, RUNS/corpora/seed-<S>
    dagger: tuple = ()             # Rollouts this stage trains on (generated first when missing)
    what: str = ""


_T1 = Rollouts("teacher-r1", "teacher-imitation", "best", 24000, 0)
_T2 = Rollouts("teacher-r2", "teacher-dagger1", "last", 24000, 1)
_T3 = Rollouts("teacher-r3", "teacher-dagger2", "last", 24000, 2)
_S1 = Rollouts("student-r1", "student-1", "best", 24000, 0)
_S4 = Rollouts("student4-r1", "student-4", "last", 24000, 5)
_BS = Rollouts("beam-states", "student-joint2", "last", 6000, 30, decoder="beam")

STAGES = (
    Stage("teacher-imitation", "default.yaml", (), (), (), "4-layer teacher, 5 epochs of imitation"),
    Stage("teacher-dagger1", "dagger_r1.yaml", ("teacher-imitation", "best"), (), (_T1,),
          "DAgger round 1 of the teacher"),
    Stage("teacher-dagger2", "dagger_r2.yaml", ("teacher-dagger1", "last"), (), (_T1, _T2),
          "DAgger round 2 of the teacher"),
    Stage("teacher-value", "value_head.yaml", ("teacher-dagger2", "last"), (), (_T1, _T2, _T3),
          "the teacher's sub-goal value head, trunk frozen"),
    Stage("student-1", "student_2l.yaml", ("teacher-value", "best"), (), (),
          "2-layer student from the teacher's blocks 0-1, no scene prefix, 1 epoch"),
    Stage("student-2", "student_2l_dagger_r1.yaml", ("student-1", "best"), (), (_S1,),
          "one DAgger round of the student's own rollouts"),
    Stage("student-3", "student_2l_long.yaml", ("student-2", "best"), (1, 2), (_S1,),
          "3 epochs with two generated corpora of new scenes"),
    Stage("student-4", "student_2l_long4.yaml", ("student-3", "best"), (1, 2, 3, 4), (_S1,),
          "2 epochs with four generated corpora"),
    Stage("student-5", "student_2l_long5.yaml", ("student-4", "best"), (1, 2, 3, 4, 5, 6), (_S1, _S4),
          "1 epoch with six corpora and a DAgger round of stage 4"),
    Stage("student-coarse", "student_2l_coarse.yaml", ("student-5", "best"), (1, 2, 3, 4), (),
          "the coarse occupancy patch added, 1 epoch"),
    Stage("student-value", "value_turns.yaml", ("student-coarse", "last"), (), (),
          "a turn-aware value head alone, trunk frozen"),
    Stage("student-joint1", "value_turns_joint1.yaml", ("student-value", "last"), (), (),
          "everything, 1 epoch on the corpus"),
    Stage("student-joint2", "value_turns_joint4.yaml", ("student-joint1", "last"), (1, 2), (),
          "everything, 1 epoch with two generated corpora"),
    Stage("student-beamstates", "value_beamstates.yaml", ("student-joint2", "last"), (), (_BS,),
          "the value head on the states its own beam ranks: the shipped weights"),
)


def _checkpoint(runs: Path, stage: str, which: str) -> Path:
    run = runs / stage
    best, last = run / "best.pt", run / "checkpoint.pt"
    path = best if which == "best" and best.exists() else last
    if not path.exists():
        raise ValueError(f"stage {stage} has no checkpoint in {run}: run the earlier stages first")
    return path


def _log(msg: str, quiet: bool) -> None:
    if not quiet:
        print(f"[recipe {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def _extra_corpus(runs: Path, seed: int, n: int, workers: int, quiet: bool) -> Path:
    from .corpus import generate_corpus
    out = runs / "corpora" / f"seed-{seed}"
    if not (out / "manifest.json").exists():
        _log(f"corpus seed {seed} ({n} trajectories) -> {out}", quiet)
        generate_corpus(n, seed, out, workers=workers, force=out.exists(), progress=False)
    return out


def _with_decode(src: Path, dst: Path, overrides: dict) -> None:
    """A copy of an exported graph whose `decode` metadata has the given rules replaced."""
    import onnx
    m = onnx.load(str(src))
    for p in m.metadata_props:
        if p.key == "decode":
            d = json.loads(p.value)
            d.update(overrides)
            p.value = json.dumps(d, sort_keys=True)
    onnx.save(m, str(dst))


def _rollouts(runs: Path, corpus: Path, r: Rollouts, workers: int, quiet: bool) -> Path:
    from .dagger import run_dagger
    from .export import export
    out = runs / "rollouts" / r.name
    if (out / "manifest.json").exists():
        return out
    model = runs / r.stage / f"model-{r.checkpoint}.onnx"
    if not model.exists():
        export(_checkpoint(runs, r.stage, r.checkpoint), model)
    if r.decoder == "beam":
        head_beam = runs / r.stage / f"model-{r.checkpoint}-head-beam.onnx"
        _with_decode(model, head_beam, BEAM_STATES_DECODE)
        model = head_beam
    _log(f"rollouts {r.name}: {r.decoder} decodes of {r.stage} on {r.limit} train requests", quiet)
    run_dagger(model, corpus, out, limit=r.limit, seed=r.seed, workers=workers, decoder=r.decoder)
    return out


def stage_config(stage: Stage, runs: Path, extra: list, dagger: list) -> dict:
    """The stage's config with its paths pointing into RUNS (every other key unchanged)."""
    import yaml
    d = yaml.safe_load((CONFIGS / stage.config).read_text())
    tr = d.setdefault("train", {})
    tr["init_from"] = str(_checkpoint(runs, *stage.init)) if stage.init else ""
    tr["extra_corpora"] = [str(p) for p in extra]
    tr["dagger_sets"] = [str(p) for p in dagger]
    return d


def run_recipe(corpus, runs, stages: int = 0, workers: int = 1, quiet: bool = False) -> dict:
    """Runs the first `stages` stages (0 = all), then exports the last one run to
    RUNS/<stage>/model.onnx. Returns {stage: run folder} for the stages run or found."""
    import yaml
    from .corpus import load_manifest
    from .export import export
    from .train import train
    if stages < 0 or stages > len(STAGES):
        raise ValueError(f"--stages must be 0..{len(STAGES)}, got {stages}")
    corpus, runs = Path(corpus), Path(runs)
    n = int(load_manifest(corpus)["counts"]["total"])
    todo = STAGES[:stages] if stages else STAGES
    runs.mkdir(parents=True, exist_ok=True)
    done = {}
    for st in todo:
        out = runs / st.name
        if (out / "done.json").exists():
            done[st.name] = str(out)
            continue
        extra = [_extra_corpus(runs, s, n, workers, quiet) for s in st.extra_seeds]
        dagger = [_rollouts(runs, corpus, r, workers, quiet) for r in st.dagger]
        out.mkdir(parents=True, exist_ok=True)
        cfg_path = out / "config.yaml"
        cfg_path.write_text(yaml.safe_dump(stage_config(st, runs, extra, dagger), sort_keys=False))
        _log(f"stage {st.name} ({st.config}): {st.what}", quiet)
        t0 = time.time()
        train(corpus, cfg_path, out, progress=not quiet)
        if not (out / "checkpoint.pt").exists():
            raise ValueError(f"stage {st.name} trained no step: {corpus} has fewer train scenes "
                             "than the config's batch_packs")
        (out / "done.json").write_text(json.dumps(
            {"stage": st.name, "config": st.config, "seconds": round(time.time() - t0, 1)}) + "\n")
        done[st.name] = str(out)
    last = todo[-1].name
    model = runs / last / "model.onnx"
    export(_checkpoint(runs, last, "last"), model)
    _log(f"exported {model}", quiet)
    return {"stages": done, "model": str(model)}


def register(sub, commands: dict) -> None:
    r = sub.add_parser("recipe", help="train the shipped model's lineage from a corpus, stage by stage")
    r.add_argument("--corpus", help="the main corpus (pathformer corpus --seed 0); required unless --list")
    r.add_argument("--out", help="RUNS: one folder per stage, corpora/, rollouts/; required unless --list")
    r.add_argument("--stages", type=int, default=0, help=f"run the first N of {len(STAGES)} stages (0 = all)")
    r.add_argument("--workers", type=int, default=1, help="processes for corpora and rollouts")
    r.add_argument("--quiet", action="store_true")
    r.add_argument("--list", action="store_true", help="print the stages and exit")

    def cmd(a) -> int:
        if a.list:
            for i, st in enumerate(STAGES, 1):
                init = f"{st.init[0]} ({st.init[1]})" if st.init else "random"
                print(f"{i:2d} {st.name:20s} {st.config:28s} init {init}; {st.what}")
            return 0
        if not a.corpus or not a.out:
            raise ValueError("--corpus and --out are required (or --list)")
        print(json.dumps(run_recipe(a.corpus, a.out, a.stages, a.workers, a.quiet)))
        return 0
    commands["recipe"] = cmd
