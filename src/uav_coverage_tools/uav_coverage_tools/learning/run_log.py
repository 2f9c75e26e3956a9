"""A training run's log: ``log.csv`` (one row per epoch), TensorBoard when it is installed,
and ``curves.png`` (loss and top-1 agreement per epoch, DAgger rounds dashed)."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .config import RUN_FILES

LOSS_TAGS = ("losses/loss", "losses/mse", "losses/rank", "losses/stay")
VAL_TAGS = ("val/loss", "val/mse", "val/rank", "val/stay", "val/top1")
CSV_FIELDS = ("round", "epoch", "global_epoch", *LOSS_TAGS, "charts/lr", "charts/epoch_s",
              "charts/rows_per_s", "charts/train_rows", "charts/train_top1", *VAL_TAGS)


class RunLog:
    """log.csv (rewritten from the history on resume, then appended) and TensorBoard."""

    def __init__(self, run: Path, history: list[dict], tensorboard: bool):
        self.path = run / RUN_FILES["log"]
        with self.path.open("w", newline="") as f:
            w = csv.DictWriter(f, CSV_FIELDS, extrasaction="ignore")
            w.writeheader()
            w.writerows(history)
        self.tb = None
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
                self.tb = SummaryWriter(str(run / "tb"))
            except ImportError:          # not in the requirements: CSV only
                self.tb = None

    def add(self, row: dict) -> None:
        with self.path.open("a", newline="") as f:
            csv.DictWriter(f, CSV_FIELDS, extrasaction="ignore").writerow(row)
        if self.tb is not None:
            for k, v in row.items():
                if "/" in k and v != "":
                    self.tb.add_scalar(k, v, row["global_epoch"])
            self.tb.flush()

    def close(self) -> None:
        if self.tb is not None:
            self.tb.close()


def plot_curves(history: list[dict], path: Path) -> None:
    """curves.png: training and validation loss, and top-1 agreement, per epoch."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [h["global_epoch"] for h in history]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    a.plot(x, [h["losses/loss"] for h in history], label="train loss")
    if any(h.get("val/loss", "") != "" for h in history):
        a.plot(x, [h.get("val/loss", np.nan) for h in history], label="val loss")
        b.plot(x, [h.get("val/top1", np.nan) for h in history], label="val top-1")
    b.plot(x, [h["charts/train_top1"] for h in history], label="train top-1", alpha=0.6)
    for h0, h1 in zip(history, history[1:]):
        if h1["round"] != h0["round"]:
            for ax in (a, b):
                ax.axvline(h1["global_epoch"] - 0.5, color="grey", ls="--", lw=0.8)
    a.set(xlabel="epoch", ylabel="loss (eq. 25)", yscale="log", title="loss")
    b.set(xlabel="epoch", ylabel="agreement with the teacher", ylim=(0, 1),
          title="top-1 agreement (dashed: DAgger rounds)")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
