"""Corpus generation: scenes -> requests -> expert paths, written in the interchange format.

Files in DIR (the corpus format; docs/ describes it for users):
  scenes.npz          free, occupied: bool [S, sx, sy, sz], indexed [scene, x-x_min, y-y_min, z-z_min]
  scenes.jsonl        one line per scene: {"scene", "split", "density", "objects": [...]}
  trajectories.jsonl  one line per trajectory (see `trajectory_record`)
  manifest.json       seed, counts, generator version, lattice spec, workspace config, URDF hash

Determinism: scene s of split k is generated from SeedSequence([seed, k, s]); results are gathered
in scene order, so the files are byte-identical for a seed whatever the worker count. Splits are by
scene (no val scene is ever a train scene): train scenes until n_train trajectories, then val scenes.
The output is written into a temporary folder beside DIR and renamed into place at the end, so an
interrupted run never leaves a corpus that looks whole.
"""
from __future__ import annotations

import io
import json
import multiprocessing as mp
import os
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np

from .expert import Expert
from .lattice import DEFAULT_SPEC, LatticeSpec
from .robot import load_chain
from .scenes import SceneConfig, generate_scene, rasterize
from .tasks import TaskConfig, sample_request
from .workspace import DEFAULT_WORKSPACE, free_cells, omega_mask

GENERATOR_VERSION = "1"
TRAJ_PER_SCENE = 8
TRAIN_FRACTION = 0.8
MAX_DRAWS_PER_TRAJ = 30
SPLITS = ("train", "val")
DAGGER_FORMAT = "pathformer-dagger"   # manifest.json "format" of a `pathformer dagger` set

_W: dict = {}


def _init_worker(omega: np.ndarray):
    _W["omega"] = omega
    _W["expert"] = Expert(DEFAULT_SPEC)


def expert_path(expert: Expert, free: np.ndarray, start, waypoints):
    """Concatenated expert path through the waypoints and its phase labels, or None."""
    flat = np.ascontiguousarray(free).reshape(-1)
    spec = expert.spec
    cur = tuple(start)
    path, phases = [], []
    for wp in waypoints:
        goal = tuple(wp["cell"])
        if goal == cur or not spec.in_bounds(goal):
            return None
        seg = expert.plan_flat(flat, spec.flat(cur), spec.flat(goal))
        if seg is None:
            return None
        path += [list(spec.unflat(f)) for f in seg]
        phases += [wp["phase"]] * len(seg)
        cur = goal
    return path, phases


def generate_scene_block(args):
    """One scene and up to `k` trajectories in it (pure function of its arguments)."""
    seed, split_id, scene_idx, k = args
    omega, expert = _W["omega"], _W["expert"]
    rng = np.random.default_rng(np.random.SeedSequence([seed, split_id, scene_idx]))
    scene = generate_scene(rng, SceneConfig())
    occupied = rasterize(scene, DEFAULT_SPEC)
    free = free_cells(omega, occupied, DEFAULT_WORKSPACE)
    trajs = []
    draws = 0
    while len(trajs) < k and draws < k * MAX_DRAWS_PER_TRAJ:
        draws += 1
        req = sample_request(rng, scene, free, DEFAULT_SPEC, TaskConfig())
        if req is None:
            continue
        res = expert_path(expert, free, req.start, req.waypoints)
        if res is None:
            continue
        path, phases = res
        rec = {"task": req.task, "start": list(req.start), "waypoints": req.waypoints,
               "path": path, "phases": phases, "instruction": req.instruction}
        if req.target:
            rec["target"] = req.target
        if req.destination:
            rec["destination"] = req.destination
        trajs.append(rec)
    return scene.to_dict(), occupied, free, trajs


def _write_npz_deterministic(path: Path, arrays: dict[str, np.ndarray]):
    """Like np.savez_compressed, but with fixed zip timestamps so the bytes depend only on data."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in arrays.items():
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(arr), allow_pickle=False)
            zf.writestr(info, buf.getvalue(), compress_type=zipfile.ZIP_DEFLATED, compresslevel=6)


class CorpusError(ValueError):
    pass


def _prepare_out(out: Path, force: bool) -> Path:
    out = Path(out)
    if out.exists():
        if not out.is_dir():
            raise CorpusError(f"--out {out} exists and is not a directory")
        if any(out.iterdir()) and not force:
            raise CorpusError(f"--out {out} is not empty (use --force to replace it)")
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = parent / f".{out.name}.tmp-{os.getpid()}"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir()
    except OSError as e:
        raise CorpusError(f"cannot write to --out {out}: {e.strerror or e}") from e
    return tmp


def generate_corpus(n: int, seed: int, out, workers: int = 1, force: bool = False,
                    progress: bool = True) -> dict:
    if not isinstance(n, int) or n <= 0:
        raise CorpusError(f"--n must be a positive integer, got {n}")
    if seed < 0:
        raise CorpusError(f"--seed must be >= 0, got {seed}")
    if workers <= 0:
        raise CorpusError(f"--workers must be >= 1, got {workers}")
    out = Path(out)
    tmp = _prepare_out(out, force)
    try:
        manifest = _generate_into(tmp, n, seed, workers, progress)
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return manifest


def _generate_into(tmp: Path, n: int, seed: int, workers: int, progress: bool) -> dict:
    spec = DEFAULT_SPEC
    omega = omega_mask(spec, DEFAULT_WORKSPACE)
    n_train = int(round(n * TRAIN_FRACTION)) if n > 1 else n
    targets = {"train": n_train, "val": n - n_train}
    frees, occs, scene_lines, traj_lines = [], [], [], []
    counts = {"train": 0, "val": 0}
    bar = None
    if progress:
        try:
            from tqdm import tqdm
            bar = tqdm(total=n, desc="corpus", unit="traj", file=sys.stderr, mininterval=1.0)
        except ImportError:
            bar = None
    ctx = mp.get_context("fork")
    pool = ctx.Pool(workers, initializer=_init_worker, initargs=(omega,)) if workers > 1 else None
    if pool is None:
        _init_worker(omega)
    try:
        for split_id, split in enumerate(SPLITS):
            need = targets[split]
            scene_idx = 0
            while counts[split] < need:
                # Enough scene blocks for what is left (+ slack for scenes with fewer trajectories).
                left = need - counts[split]
                n_blocks = max(1, -(-left // TRAJ_PER_SCENE)) + 2
                jobs = [(seed, split_id, scene_idx + i, TRAJ_PER_SCENE) for i in range(n_blocks)]
                scene_idx += n_blocks
                it = (pool.imap(generate_scene_block, jobs, chunksize=8) if pool
                      else map(generate_scene_block, jobs))
                for scene, occ, free, trajs in it:
                    if counts[split] >= need or not trajs:
                        continue
                    trajs = trajs[: need - counts[split]]
                    s = len(frees)
                    frees.append(free)
                    occs.append(occ)
                    scene_lines.append(json.dumps({"scene": s, "split": split, **scene}, sort_keys=True))
                    for rec in trajs:
                        tid = len(traj_lines)
                        full = {"id": tid, "scene": s, "split": split, **rec}
                        traj_lines.append(json.dumps(full, sort_keys=True, separators=(",", ":")))
                    counts[split] += len(trajs)
                    if bar:
                        bar.update(len(trajs))
    finally:
        if pool:
            pool.terminate()
            pool.join()
        if bar:
            bar.close()
    (tmp / "trajectories.jsonl").write_text("\n".join(traj_lines) + "\n")
    (tmp / "scenes.jsonl").write_text("\n".join(scene_lines) + "\n")
    _write_npz_deterministic(tmp / "scenes.npz", {"free": np.stack(frees), "occupied": np.stack(occs)})
    task_counts: dict[str, dict[str, int]] = {}
    for line in traj_lines:
        r = json.loads(line)
        task_counts.setdefault(r["task"], {"train": 0, "val": 0})[r["split"]] += 1
    chain = load_chain()
    manifest = {
        "format": "pathformer-corpus",
        "generator_version": GENERATOR_VERSION,
        "seed": seed,
        "n": n,
        "counts": {"total": len(traj_lines), **counts, "scenes": len(frees),
                   "scenes_train": sum(1 for l in scene_lines if '"split": "train"' in l),
                   "per_task": dict(sorted(task_counts.items()))},
        "lattice": spec.to_dict(),
        "workspace": DEFAULT_WORKSPACE.to_dict(),
        "urdf_sha256": chain.urdf_sha256,
        "omega_cells": int(omega.sum()),
        "files": ["manifest.json", "scenes.jsonl", "scenes.npz", "trajectories.jsonl"],
    }
    (tmp / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return manifest


def load_manifest(corpus_dir) -> dict:
    path = Path(corpus_dir) / "manifest.json"
    try:
        m = json.loads(path.read_text())
    except FileNotFoundError as e:
        raise CorpusError(f"{corpus_dir} is not a corpus: no manifest.json") from e
    except json.JSONDecodeError as e:
        raise CorpusError(f"{path} is not valid JSON: {e}") from e
    if m.get("format") != "pathformer-corpus":
        raise CorpusError(f"{path} is not a PathFormer corpus manifest")
    return m


def check_spec(manifest: dict, spec: LatticeSpec = DEFAULT_SPEC) -> None:
    try:
        other = LatticeSpec.from_dict(manifest["lattice"])
    except (KeyError, TypeError, ValueError) as e:
        raise CorpusError(f"corpus manifest has no usable lattice spec: {e}") from e
    if other != spec:
        raise CorpusError(f"corpus lattice {other} differs from the expected {spec}")


def load_trajectories(corpus_dir, split: str = "all") -> list[dict]:
    if split not in ("train", "val", "all"):
        raise CorpusError(f"split must be train, val or all, got {split!r}")
    out = []
    with open(Path(corpus_dir) / "trajectories.jsonl") as f:
        for line in f:
            if line.strip():
                r = json.loads(line)
                if split == "all" or r["split"] == split:
                    out.append(r)
    return out


def load_scenes(corpus_dir):
    """(free, occupied) bool arrays [S, sx, sy, sz]."""
    with np.load(Path(corpus_dir) / "scenes.npz") as z:
        return z["free"], z["occupied"]


def load_dagger(path, corpus_manifest: dict, train_scenes: set) -> list[dict]:
    """Records of a `pathformer dagger` directory (its writer: pathformer.dagger), checked against
    the corpus they were rolled out on."""
    p = Path(path)
    try:
        m = json.loads((p / "manifest.json").read_text())
    except FileNotFoundError as e:
        raise CorpusError(f"{p} is not a dagger set: no manifest.json") from e
    except json.JSONDecodeError as e:
        raise CorpusError(f"{p / 'manifest.json'} is not valid JSON: {e}") from e
    if m.get("format") != DAGGER_FORMAT:
        raise CorpusError(f"{p / 'manifest.json'} is not a {DAGGER_FORMAT} manifest")
    if m.get("corpus_seed") != corpus_manifest.get("seed") or m.get("lattice") != corpus_manifest.get("lattice"):
        raise CorpusError(f"dagger set {p} was rolled out on another corpus (seed {m.get('corpus_seed')})")
    recs = []
    with open(p / "records.jsonl") as f:
        for line in f:
            if line.strip():
                r = json.loads(line)
                if r.get("split") != "train" or r["scene"] not in train_scenes:
                    raise CorpusError(f"dagger record {r.get('id')} is not on a training scene")
                n = len(r["path"]) + 1
                if not (len(r["labels"]) == len(r["remaining"]) == len(r["onpath_bits"]) == n) or (
                        "turns_to_goal" in r and len(r["turns_to_goal"]) != n):
                    raise CorpusError(f"dagger record {r.get('id')} has labels of the wrong length")
                recs.append(r)
    return recs
