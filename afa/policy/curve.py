"""A seed's training curve on disk: ``train_curve.csv`` (step, lr, train and validation loss) and its plot."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from afa.io import atomic_path

__all__ = ["CURVE_COLUMNS", "write_curve"]

CURVE_COLUMNS = ("step", "lr", "train_loss", "val_loss")


def write_curve(out_dir: Path, curve: list[dict[str, float]], title: str) -> None:
    """``train_curve.csv`` and ``train_curve.png`` of one seed in ``out_dir``, each written atomically."""
    with atomic_path(out_dir / "train_curve.csv") as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=CURVE_COLUMNS)
            w.writeheader()
            w.writerows(curve)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 3), dpi=100)
    steps = [r["step"] for r in curve]
    ax.plot(steps, [r["train_loss"] for r in curve], label="train")
    if any(math.isfinite(r["val_loss"]) for r in curve):
        ax.plot(steps, [r["val_loss"] for r in curve], label="validation")
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("action MSE")
    ax.set_title(title, fontsize=8)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(out_dir / "train_curve.png") as tmp:
        fig.savefig(tmp, metadata={"Software": None})
    plt.close(fig)
