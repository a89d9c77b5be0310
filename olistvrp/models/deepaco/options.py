"""DeepACO's training settings and its `olistvrp train --method deepaco` options.

Kept free of torch so that building the CLI parser stays fast.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass


@dataclass(frozen=True)
class TrainConfig:
    n_ants: int = 30
    batch: int = 20
    steps_per_epoch: int = 20
    epochs: int = 50
    lr: float = 1e-4
    weight_decay: float = 1e-2
    clip: float = 3.0
    depth: int = 12
    width: int = 32
    k: int | None = None  # None: n // 10 (the reference's training graph)
    ls: str = "after"  # "after" | "before": which cost REINFORCE sees
    alpha: float = 1.0
    beta: float = 1.0
    val_instances: int = 8
    threads: int = 1


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """DeepACO's options for `olistvrp train` (the common ones belong to the train command)."""
    d = TrainConfig()
    g = parser.add_argument_group("deepaco (with --method deepaco)")
    g.add_argument("--aco-ants", type=int, default=d.n_ants, help=f"ants per instance (default {d.n_ants})")
    g.add_argument("--aco-batch", type=int, default=d.batch, help=f"instances per step (default {d.batch})")
    g.add_argument("--aco-steps-per-epoch", type=int, default=d.steps_per_epoch, help=f"default {d.steps_per_epoch}")
    g.add_argument("--aco-epochs", type=int, default=d.epochs, help=f"default {d.epochs}")
    g.add_argument("--aco-lr", type=float, default=d.lr, help=f"AdamW learning rate (default {d.lr})")
    g.add_argument("--aco-depth", type=int, default=d.depth, help=f"GNN layers (default {d.depth})")
    g.add_argument("--aco-width", type=int, default=d.width, help=f"GNN width (default {d.width})")
    g.add_argument("--aco-k", type=int, default=None, help="neighbours per node in training (default n // 10)")
    g.add_argument(
        "--aco-ls",
        choices=("after", "before"),
        default=d.ls,
        help="REINFORCE on costs after local search (default, as the reference) or before",
    )
    g.add_argument("--aco-threads", type=int, default=d.threads, help=f"torch threads (default {d.threads})")


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    config = TrainConfig(
        n_ants=args.aco_ants,
        batch=args.aco_batch,
        steps_per_epoch=args.aco_steps_per_epoch,
        epochs=args.aco_epochs,
        lr=args.aco_lr,
        depth=args.aco_depth,
        width=args.aco_width,
        k=args.aco_k,
        ls=args.aco_ls,
        threads=args.aco_threads,
    )
    for field in ("n_ants", "batch", "steps_per_epoch", "epochs", "depth", "width", "threads"):
        if getattr(config, field) < 1:
            option = "ants" if field == "n_ants" else field.replace("_", "-")
            raise ValueError(f"--aco-{option} must be at least 1, got {getattr(config, field)}")
    if config.lr <= 0:
        raise ValueError(f"--aco-lr must be positive, got {config.lr}")
    return config
