"""The savings heatmap's training settings, `HeatmapConfig` (`olistvrp train --model heat-savings`).

Kept free of torch so that building the command's parser stays fast.
"""

from __future__ import annotations

from dataclasses import dataclass

# Field -> the `olistvrp train` option that sets it (epochs and seed are the command's own).
OPTION = {
    "train_instances": "--hs-train-instances",
    "val_instances": "--hs-val-instances",
    "expert_seconds_per_100": "--hs-expert-seconds",
    "expert_workers": "--hs-expert-workers",
    "batch": "--hs-batch",
    "lr": "--hs-lr",
    "depth": "--hs-depth",
    "width": "--hs-width",
    "k": "--hs-k",
    "threads": "--hs-threads",
}


@dataclass(frozen=True)
class HeatmapConfig:
    """How the savings heatmap trains (olistvrp/models/heatmap/train.py): labelled instances per size, the
    expert's time (seconds per 100 nodes), the network (DeepACO's GNN: `depth`, `width`, `k` neighbours)
    and its optimiser. Checked when made."""

    train_instances: int = 160  # per size
    val_instances: int = 32  # per size
    expert: str = "hgs"
    expert_seconds_per_100: float = 1.0  # the expert's time per instance, per 100 nodes (N=500: 5 s)
    expert_workers: int = 1
    epochs: int = 40
    batch: int = 8
    lr: float = 1e-3
    weight_decay: float = 1e-4
    depth: int = 6
    width: int = 32
    k: int = 10
    threads: int = 1

    def __post_init__(self) -> None:
        for name in ("train_instances", "val_instances", "epochs", "batch", "depth", "width", "k", "threads"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{OPTION.get(name, name)} must be at least 1, got {getattr(self, name)}")
        if not self.expert_seconds_per_100 > 0 or not self.lr > 0:
            raise ValueError("--hs-expert-seconds and --hs-lr must be positive")
