"""`pathformer plot RUN`: PNG of the training curves in RUN/log.csv."""
from __future__ import annotations

import csv
from pathlib import Path


def plot_run(run, out=None) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    run = Path(run)
    path = run / "log.csv"
    if not path.exists():
        raise ValueError(f"{run} has no log.csv")
    rows = list(csv.DictReader(open(path)))
    if not rows:
        raise ValueError(f"{path} is empty")
    step = [int(r["step"]) for r in rows]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(step, [float(r["train_loss"]) for r in rows], label="train loss")
    ax[0].plot(step, [float(r["val_loss"]) for r in rows], label="val loss")
    ax[0].set_xlabel("step")
    ax[0].set_yscale("log")
    ax[0].legend()
    ax[1].plot(step, [float(r["train_acc"]) for r in rows], label="train acc (teacher forced)")
    ax[1].plot(step, [float(r["val_acc"]) for r in rows], label="val acc (teacher forced)")
    ax[1].set_xlabel("step")
    ax[1].legend()
    fig.suptitle(f"PathFormer training: {run.name}")
    fig.tight_layout()
    out = Path(out) if out else run / "curves.png"
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return str(out)
