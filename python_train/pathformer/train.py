"""`pathformer train --corpus DIR --config CONFIG --out RUN`: deterministic training with
checkpoints, resume, a per-epoch CSV log, optional DDP (torchrun, gloo on CPU).

RUN/ holds config.json (the effective config), checkpoint.pt (latest, atomically replaced),
best.pt (best val teacher-forced accuracy), log.csv (one row per evaluation), train_meta.json.
Resume: running the same command again continues from RUN/checkpoint.pt (same seed, same data
order: the epoch permutation is a function of (seed, epoch)).
"""
from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import random
import sys
import time
from pathlib import Path

import numpy as np
import torch

from .corpus import check_spec, load_dagger, load_manifest, load_scenes, load_trajectories
from .data import collate, pack_by_scene, waypoint_tails
from .losses import LossWeights, composite_loss
from .model import ModelConfig, PathFormer, count_parameters
from .model_io import load_checkpoint


@dataclasses.dataclass
class TrainConfig:
    seed: int = 0
    epochs: int = 10
    batch_packs: int = 8             # scene packs per step
    max_pack_tokens: int = 512
    lr: float = 1e-3
    min_lr: float = 5e-5
    warmup_steps: int = 200
    weight_decay: float = 0.01
    grad_clip: float = 1.0
    eval_every: int = 500            # steps between val evaluations + checkpoints
    val_packs: int = 128
    max_minutes: float = 0.0         # 0 = no time budget
    threads: int = 0                 # 0 = torch default
    extra_corpora: tuple = ()        # more training corpora (train+val splits used for training)
    dagger_sets: tuple = ()          # `pathformer dagger` outputs on this corpus's train scenes
    init_from: str = ""              # checkpoint whose weights start a fresh run (fine-tuning)
    init_blocks: tuple = ()          # with init_from: block i starts from the source's block
                                     # init_blocks[i] (a shallower network from a deeper one; the
                                     # model may also drop the scene prefix); every other weight
                                     # this model has is copied by name
    train_only: tuple = ()           # parameter-name prefixes to train, all others frozen (empty =
                                     # train everything); ("len_head",) = the value-head fine-tune:
                                     # the policy logits stay bit-identical, best.pt is then chosen
                                     # by the val L_len instead of the (unchanged) val accuracy

    @classmethod
    def from_dict(cls, d):
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items() if k in names})


def load_config(path) -> tuple[ModelConfig, TrainConfig, LossWeights]:
    text = Path(path).read_text()
    try:
        if str(path).endswith((".yaml", ".yml")):
            import yaml
            d = yaml.safe_load(text)
        else:
            d = json.loads(text)
    except Exception as e:  # yaml/json errors
        raise ValueError(f"cannot parse config {path}: {e}") from e
    if not isinstance(d, dict):
        raise ValueError(f"config {path} must be a mapping")
    return (ModelConfig.from_dict(d.get("model", {})), TrainConfig.from_dict(d.get("train", {})),
            LossWeights(**d.get("loss", {})))


def seed_everything(seed: int):
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def lr_at(step: int, total: int, tc: TrainConfig) -> float:
    if step < tc.warmup_steps:
        return tc.lr * (step + 1) / tc.warmup_steps
    p = min(1.0, (step - tc.warmup_steps) / max(1, total - tc.warmup_steps))
    return tc.min_lr + 0.5 * (tc.lr - tc.min_lr) * (1 + math.cos(math.pi * p))


def _load_packs(corpus_dir, splits, tc, offset_scenes=0):
    free, _ = load_scenes(corpus_dir)
    recs = [r for r in load_trajectories(corpus_dir, "all") if r["split"] in splits]
    return pack_by_scene(recs, free, tc.max_pack_tokens), free


def save_atomic(obj, path: Path):
    tmp = path.with_suffix(path.suffix + f".tmp{os.getpid()}")
    torch.save(obj, tmp)
    os.replace(tmp, path)


@torch.no_grad()
def evaluate_tf(model, packs, free, n_prefix, batch_packs, weights):
    model.eval()
    tot, stats = 0, {}
    for i in range(0, len(packs), batch_packs):
        b = collate(packs[i:i + batch_packs], free, n_prefix)
        logits, rem = model(b["free"], b["cell"], b["goal"], b["phase"], b["task"], b["final"],
                            b["prev_move"], b["t"], b["attn_mask"])
        _, s = composite_loss(logits, rem, b, weights, model.cfg.value_target, model.cfg.value_turn_cost)
        k = int(b["valid"].sum())
        for key, v in s.items():
            stats[key] = stats.get(key, 0.0) + v * k
        tot += k
    model.train()
    return {k: v / max(tot, 1) for k, v in stats.items()}


def train(corpus, config, out, device="cpu", progress=True) -> dict:
    mc, tc, lw = load_config(config)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ddp = int(os.environ.get("WORLD_SIZE", "1")) > 1
    rank = 0
    if ddp:
        import torch.distributed as dist
        dist.init_process_group("gloo" if device == "cpu" else "nccl")
        rank = dist.get_rank()
    if tc.threads:
        torch.set_num_threads(tc.threads)
    seed_everything(tc.seed)
    manifest = load_manifest(corpus)
    check_spec(manifest)
    train_packs, free = _load_packs(corpus, ("train",), tc)
    val_packs, _ = _load_packs(corpus, ("val",), tc)
    train_scenes = {p.scene for p in train_packs}   # dagger records must be on these
    rng = np.random.default_rng(tc.seed)
    val_packs = [val_packs[i] for i in sorted(rng.choice(len(val_packs), min(tc.val_packs, len(val_packs)), replace=False))]
    # Extra corpora: all their scenes are training scenes (disjoint seeds from the D1 corpus).
    frees = [free]
    n_trajs = sum(1 for _ in train_packs)
    for extra in tc.extra_corpora:
        m2 = load_manifest(extra)
        check_spec(m2)
        if m2["seed"] == manifest["seed"]:
            raise ValueError(f"extra corpus {extra} has the same seed as the D1 corpus")
        packs2, free2 = _load_packs(extra, ("train", "val"), tc)
        base = sum(f.shape[0] for f in frees)
        for p in packs2:
            p.scene += base
        frees.append(free2)
        train_packs += packs2
    # Dagger records: the model's own states on training scenes of this corpus, expert-labelled.
    n_dagger = 0
    by_id = {r["id"]: r for r in load_trajectories(corpus, "train")} if tc.dagger_sets else {}
    for ds in tc.dagger_sets:
        recs = load_dagger(ds, manifest, train_scenes)
        for r in recs:   # sets written before wp_tail existed: take it from the corpus record
            if "wp_tail" not in r:
                if r["id"] not in by_id:
                    raise ValueError(f"dagger record {r['id']} of {ds} is not a train record of {corpus}")
                r["wp_tail"] = waypoint_tails(by_id[r["id"]])
        train_packs += pack_by_scene(recs, free, tc.max_pack_tokens)
        n_dagger += len(recs)
    free_all = np.concatenate(frees) if len(frees) > 1 else free
    model = PathFormer(mc).to(device)
    if tc.init_from and not (out / "checkpoint.pt").exists():
        _init_weights(model, tc.init_from, config, device, tc.init_blocks)
    params = _trainable(model, tc.train_only)
    opt = torch.optim.AdamW(params, lr=tc.lr, weight_decay=tc.weight_decay, betas=(0.9, 0.98))
    steps_per_epoch = len(train_packs) // tc.batch_packs
    total_steps = steps_per_epoch * tc.epochs
    state = {"step": 0, "epoch": 0, "best_acc": float("-inf"), "elapsed_s": 0.0}   # best_acc: best score
    ckpt = out / "checkpoint.pt"
    if ckpt.exists():
        c = torch.load(ckpt, map_location=device, weights_only=False)
        model.load_state_dict(c["model"])
        opt.load_state_dict(c["opt"])
        state = c["state"]
        print(f"[train] resumed from {ckpt} at step {state['step']}", file=sys.stderr)
    meta = {"model": mc.to_dict(), "train": dataclasses.asdict(tc), "loss": lw.to_dict(),
            "corpus": str(corpus), "corpus_seed": manifest["seed"], "lattice": manifest["lattice"],
            "n_train_packs": len(train_packs), "n_dagger_records": n_dagger, "n_params": count_parameters(model),
            "torch": torch.__version__, "threads": torch.get_num_threads()}
    (out / "config.json").write_text(json.dumps(meta, indent=2))
    net = model
    if ddp:
        from torch.nn.parallel import DistributedDataParallel
        net = DistributedDataParallel(model)
    log_path = out / "log.csv"
    new_log = not log_path.exists()
    logf = open(log_path, "a", newline="")
    writer = csv.writer(logf)
    if new_log:
        writer.writerow(["step", "epoch", "elapsed_s", "lr", "train_loss", "train_acc", "val_loss", "val_acc",
                         "val_seq", "val_coord", "val_valid", "val_cov", "val_len"])
    bar = None
    if progress and rank == 0:
        try:
            from tqdm import tqdm
            bar = tqdm(total=total_steps, initial=state["step"], desc="train", file=sys.stderr, mininterval=5)
        except ImportError:
            pass
    t_start = time.time() - state["elapsed_s"]
    run_acc, run_loss, run_n = 0.0, 0.0, 0
    world = int(os.environ.get("WORLD_SIZE", "1"))
    stop = False
    model.train()
    while state["step"] < total_steps and not stop:
        epoch = state["step"] // steps_per_epoch
        perm = np.random.default_rng([tc.seed, epoch]).permutation(len(train_packs))
        k0 = state["step"] - epoch * steps_per_epoch
        for k in range(k0, steps_per_epoch):
            idx = perm[k * tc.batch_packs:(k + 1) * tc.batch_packs][rank::world]
            b = collate([train_packs[i] for i in idx], free_all, mc.n_prefix)
            lr = lr_at(state["step"], total_steps, tc)
            for g in opt.param_groups:
                g["lr"] = lr
            logits, rem = net(b["free"], b["cell"], b["goal"], b["phase"], b["task"], b["final"],
                              b["prev_move"], b["t"], b["attn_mask"])
            loss, s = composite_loss(logits, rem, b, lw, mc.value_target, mc.value_turn_cost)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(params, tc.grad_clip)
            opt.step()
            state["step"] += 1
            state["epoch"] = state["step"] / steps_per_epoch
            run_acc += s["acc"]
            run_loss += s["loss"]
            run_n += 1
            if bar:
                bar.update(1)
                bar.set_postfix(loss=f"{s['loss']:.3f}", acc=f"{s['acc']:.4f}")
            timeout = tc.max_minutes and (time.time() - t_start) > tc.max_minutes * 60
            if state["step"] % tc.eval_every == 0 or state["step"] == total_steps or timeout:
                state["elapsed_s"] = time.time() - t_start
                if rank == 0:
                    v = evaluate_tf(model, val_packs, free, mc.n_prefix, tc.batch_packs, lw)
                    writer.writerow([state["step"], f"{state['epoch']:.3f}", f"{state['elapsed_s']:.0f}", f"{lr:.2e}",
                                     f"{run_loss / max(run_n, 1):.4f}", f"{run_acc / max(run_n, 1):.5f}",
                                     f"{v['loss']:.4f}", f"{v['acc']:.5f}", f"{v['seq']:.4f}", f"{v['coord']:.4f}",
                                     f"{v['valid']:.4f}", f"{v['cov']:.4f}", f"{v['len']:.4f}"])
                    logf.flush()
                    run_acc, run_loss, run_n = 0.0, 0.0, 0
                    payload = {"model": model.state_dict(), "opt": opt.state_dict(), "state": state,
                               "model_config": mc.to_dict(), "meta": meta}
                    score = -v["len"] if tc.train_only else v["acc"]
                    if score > state["best_acc"]:
                        state["best_acc"] = score
                        save_atomic({"model": model.state_dict(), "model_config": mc.to_dict(), "meta": meta,
                                     "state": dict(state)}, out / "best.pt")
                    save_atomic(payload, ckpt)
            if timeout:
                stop = True
                break
    if bar:
        bar.close()
    logf.close()
    if ddp:
        import torch.distributed as dist
        dist.destroy_process_group()
    return state


def _init_weights(model: PathFormer, path, config, device, blocks=()):
    """Start from a checkpoint's weights. Without `blocks` its config must equal this one, except
    that the value head may differ (value_hidden, value_target, value_turn_cost: then that head
    starts fresh) and a coarse patch may be added (its projection starts at zero); everything else
    is copied. With `blocks` (len = this model's n_layers), block i is the source's block
    blocks[i], the depth and the scene prefix may differ too, and every other weight is copied by
    name (the scene-prefix weights only when both have a prefix)."""
    src = load_checkpoint(path, device)
    mc = model.cfg
    head_keys = ("value_hidden", "value_target", "value_turn_cost")
    head = {k: getattr(mc, k) for k in head_keys}
    if not src.cfg.coarse_patch:   # a coarse patch added: its projection starts at zero
        head.update(coarse_patch=mc.coarse_patch, coarse_block=mc.coarse_block)
    if blocks:
        head.update(n_layers=mc.n_layers, scene_tokens=mc.scene_tokens)
        if len(blocks) != mc.n_layers or any(not 0 <= b < src.cfg.n_layers for b in blocks):
            raise ValueError(f"init_blocks {list(blocks)}: need {mc.n_layers} indices of the source's "
                             f"{src.cfg.n_layers} blocks")
    if dataclasses.replace(src.cfg, **head) != mc:
        raise ValueError(f"init_from {path} has another model config than {config}")
    state = src.state_dict()
    own = model.state_dict()
    if blocks:
        mapped = {k: v for k, v in state.items() if not k.startswith("blocks.")}
        for i, b in enumerate(blocks):
            pre = f"blocks.{b}."
            mapped.update({f"blocks.{i}." + k[len(pre):]: v for k, v in state.items() if k.startswith(pre)})
        state = mapped
    if src.cfg != mc:   # only the head, the coarse patch, the depth or the prefix differ (checked above)
        fresh = ("len_head.",) if any(getattr(src.cfg, k) != getattr(mc, k) for k in head_keys) else ()
        state = {k: v for k, v in state.items() if k in own and not k.startswith(fresh)}
        missing, _ = model.load_state_dict(state, strict=False)
        if any(not k.startswith(("len_head.", "w_coarse.")) for k in missing):
            raise ValueError(f"init_from {path}: weights missing for {missing}")
    else:
        model.load_state_dict(state)
    print(f"[train] weights from {path}" + (f" (blocks {list(blocks)})" if blocks else ""), file=sys.stderr)


def _trainable(model: PathFormer, prefixes) -> list:
    """Parameters to optimise: all, or those named with one of `prefixes` (the rest frozen)."""
    if not prefixes:
        return list(model.parameters())
    keep = [p for n, p in model.named_parameters() if n.startswith(tuple(prefixes))]
    if not keep:
        raise ValueError(f"train_only {list(prefixes)} matches no parameter of the model")
    for n, p in model.named_parameters():
        p.requires_grad_(n.startswith(tuple(prefixes)))
    return keep

