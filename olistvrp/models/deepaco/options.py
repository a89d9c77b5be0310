"""DeepACO's training settings, `DeepACOConfig` (`olistvrp train --model deepaco`).

Kept free of torch so that building the command's parser stays fast.
"""

from __future__ import annotations

from dataclasses import dataclass

LOCAL_SEARCH = ("after", "before")

# Field -> the `olistvrp train` option that sets it, so that a refusal names both.
OPTION = {
    "n_ants": "--aco-ants",
    "batch": "--aco-batch",
    "steps_per_epoch": "--aco-steps-per-epoch",
    "epochs": "--aco-epochs",
    "lr": "--aco-lr",
    "depth": "--aco-depth",
    "width": "--aco-width",
    "k": "--aco-k",
    "ls": "--aco-ls",
    "threads": "--aco-threads",
}


@dataclass(frozen=True)
class DeepACOConfig:
    """How one DeepACO heatmap network trains (REINFORCE over ant tours; olistvrp/models/deepaco/train.py).

    `k` neighbours per node in the training graph (None: n // 10, the
    reference's); `ls` is which cost REINFORCE sees: after the local search
    (the reference's) or before it (faster). Checked when made.
    """

    n_ants: int = 30
    batch: int = 20
    steps_per_epoch: int = 20
    epochs: int = 50
    lr: float = 1e-4
    weight_decay: float = 1e-2
    clip: float = 3.0
    depth: int = 12
    width: int = 32
    k: int | None = None
    ls: str = "after"
    alpha: float = 1.0
    beta: float = 1.0
    val_instances: int = 8
    threads: int = 1

    def __post_init__(self) -> None:
        for name in ("n_ants", "batch", "steps_per_epoch", "epochs", "depth", "width", "threads", "val_instances"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{_named(name)} must be at least 1, got {getattr(self, name)}")
        if self.k is not None and self.k < 1:
            raise ValueError(f"{_named('k')} must be at least 1 (or None: n // 10), got {self.k}")
        if not self.lr > 0:
            raise ValueError(f"{_named('lr')} must be positive, got {self.lr}")
        if self.ls not in LOCAL_SEARCH:
            raise ValueError(f"{_named('ls')} must be one of {', '.join(LOCAL_SEARCH)}, got {self.ls!r}")


def _named(field: str) -> str:
    option = OPTION.get(field)
    return f"{field} ({option})" if option else field
