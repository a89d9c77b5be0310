"""`olistvrp train`: train an initializer's model (EARLI's PPO, POMO or imitation curriculum, or DeepACO's GNN).

Parsing only: `olistvrp.train` does the work and owns the checks.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import fields
from pathlib import Path

from olistvrp.cli import _compat, _values
from olistvrp.cli._lists import comma_list
from olistvrp.models.deepaco.options import LOCAL_SEARCH, OPTION, DeepACOConfig
from olistvrp.models.heatmap.options import OPTION as HS_OPTION
from olistvrp.models.heatmap.options import HeatmapConfig
from olistvrp.models.training import MODELS, TRAINERS, EarliOptions

_ints = comma_list(int, "integers")
_floats = comma_list(float, "numbers")

EXAMPLES = (
    "olistvrp train --model earli --sizes 50,100 --minutes 30 --out runs/earli",
    "olistvrp train --model earli --trainer pomo --sizes 20 --epochs 3 --seed 1",
    "olistvrp train --model deepaco --sizes 100 --epochs 5 --aco-ls before",
    "olistvrp train --model heat-savings --sizes 200,500 --epochs 40 --out runs/heat-savings",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train the EARLI agent (PPO, POMO or imitation curriculum), DeepACO's model or the savings heatmap",
    )
    model = p.add_argument("--model", choices=MODELS, default="earli", help="which initializer's model to train")
    _compat.renamed(p, "--method", model)
    p.add_argument(
        "--dataset",
        default="synthetic",
        help="`synthetic`, or a dataset folder from `olistvrp build` (its train pool; validation on its val pool)",
    )
    p.add_argument(
        "--sizes",
        type=_ints,
        default=(50, 100),
        help="sizes N (nodes incl. depot): the curriculum's "
        "stages (earli) or one network each (deepaco), e.g. 50,100,200",
    )
    p.add_argument(
        "--minutes",
        type=float,
        default=10.0,
        help="total wall-time budget, split over the sizes (deepaco: 0 is no limit)",
    )
    p.add_argument(
        "--stage-minutes", type=_floats, default=None, help="earli: per-stage minutes (overrides --minutes' even split)"
    )
    p.add_argument(
        "--epochs", type=_ints, default=None, help="per-size epoch counts instead of a time budget (deterministic runs)"
    )
    p.add_argument("--out", type=Path, default=None, help="run folder (checkpoints, log, curve; default runs/<model>)")
    p.add_argument("--seed", type=_values.seed, default=0, help="seed of every draw and of the initial weights")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its saved state")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _earli_arguments(p)
    _deepaco_arguments(p)
    _heat_savings_arguments(p)
    p.set_defaults(func=run)


def _earli_arguments(p: argparse.ArgumentParser) -> None:
    d = EarliOptions()
    g = p.add_argument_group("earli (with --model earli)")
    trainer = g.add_argument(
        "--trainer",
        choices=TRAINERS,
        default=d.trainer,
        help="ppo: clipped PPO with a value head; pomo: REINFORCE with a shared baseline, --pomo-k sampled rollouts "
        "per instance, advantage = return - mean of the instance's rollouts (batch // pomo-k instances per "
        "iteration, so both decode --batch rollouts per iteration); imitation: teacher-forced log-likelihood of "
        "--expert solutions of --train-instances instances",
    )
    _compat.renamed(g, "--algo", trainer)
    g.add_argument(
        "--init",
        type=Path,
        default=None,
        help="start from this checkpoint's weights (fine-tuning, e.g. synthetic -> city)",
    )
    g.add_argument(
        "--reg",
        choices=("capacity", "vehicle"),
        default=d.reg,
        help="capacity: lambda*(Q-load)/Q per route end; vehicle: lambda per route",
    )
    g.add_argument(
        "--lambda",
        dest="lam",
        type=_floats,
        default=d.lam,
        help="regularisation coefficient, one value or one per stage (in mean-arc-cost units)",
    )
    g.add_argument(
        "--lr", type=_floats, default=None, help="learning rate per stage (default 3e-4, 2.5e-4, 1.5e-4, 0.5e-4)"
    )
    g.add_argument(
        "--batch",
        type=_ints,
        default=None,
        help="rollout rows per iteration, per stage: PPO instances, or POMO instances x --pomo-k "
        "(default 64 / 32 above N=150)",
    )
    g.add_argument(
        "--iters-per-epoch", type=int, default=d.iters_per_epoch, help="training iterations between validations"
    )
    g.add_argument("--ppo-epochs", type=int, default=d.ppo_epochs, help="passes over each rollout batch")
    g.add_argument("--minibatches", type=int, default=d.minibatches, help="minibatches per PPO pass")
    g.add_argument("--entropy", type=float, default=d.entropy, help="entropy bonus coefficient")
    g.add_argument("--pomo-k", type=int, default=d.pomo_k, help="with --trainer pomo: rollouts per instance (>= 2)")
    g.add_argument(
        "--train-instances",
        type=int,
        default=None,
        metavar="K",
        help="train on a finite set of K instances per size, drawn once from --seed; every batch is "
        "drawn from them with replacement (default: fresh instances every iteration)",
    )
    g.add_argument(
        "--expert",
        choices=("hgs", "pyvrp"),
        default=d.expert,
        help="with --trainer imitation: the solver whose solutions are imitated",
    )
    g.add_argument(
        "--expert-seconds",
        type=float,
        default=d.expert_seconds,
        help="with --trainer imitation: the expert's time per training instance",
    )
    g.add_argument(
        "--expert-workers",
        type=int,
        default=d.expert_workers,
        help="with --trainer imitation: processes solving the training instances",
    )
    g.add_argument("--width", type=int, default=d.width, help="policy embedding width")
    g.add_argument("--heads", type=int, default=d.heads, help="attention heads")
    g.add_argument("--layers", type=int, default=d.layers, help="encoder layers")
    g.add_argument("--ff", type=int, default=d.ff, help="feed-forward width")
    g.add_argument("--val-n", type=int, default=d.val_n, help="validation instances per size")
    g.add_argument(
        "--val-seconds",
        type=float,
        default=d.val_seconds,
        help="PyVRP seconds per validation instance (best-known costs)",
    )
    g.add_argument("--threads", type=int, default=d.threads, help="torch threads (1 leaves the other core to others)")
    g.add_argument("--device", default=d.device, help="torch device for training, e.g. cuda")


def _deepaco_arguments(p: argparse.ArgumentParser) -> None:
    d = DeepACOConfig()
    g = p.add_argument_group("deepaco (with --model deepaco)")
    g.add_argument(OPTION["n_ants"], type=int, default=d.n_ants, help="ants per instance")
    g.add_argument(OPTION["batch"], type=int, default=d.batch, help="instances per step")
    g.add_argument(OPTION["steps_per_epoch"], type=int, default=d.steps_per_epoch, help="steps between validations")
    g.add_argument(OPTION["epochs"], type=int, default=d.epochs, help="epochs (--epochs replaces it)")
    g.add_argument(OPTION["lr"], type=float, default=d.lr, help="AdamW learning rate")
    g.add_argument(OPTION["depth"], type=int, default=d.depth, help="GNN layers")
    g.add_argument(OPTION["width"], type=int, default=d.width, help="GNN width")
    g.add_argument(OPTION["k"], type=int, default=None, help="neighbours per node in training (default n // 10)")
    g.add_argument(
        OPTION["ls"],
        choices=LOCAL_SEARCH,
        default=d.ls,
        help="REINFORCE on costs after local search (as the reference) or before",
    )
    g.add_argument(OPTION["threads"], type=int, default=d.threads, help="torch threads")


def _heat_savings_arguments(p: argparse.ArgumentParser) -> None:
    d = HeatmapConfig()
    g = p.add_argument_group("heat-savings (with --model heat-savings; --epochs: one count, default 40)")
    g.add_argument(
        HS_OPTION["train_instances"], type=int, default=d.train_instances, help="labelled training instances per size"
    )
    g.add_argument(
        HS_OPTION["val_instances"], type=int, default=d.val_instances, help="validation instances per size (beta's fit)"
    )
    g.add_argument(
        HS_OPTION["expert_seconds_per_100"],
        type=float,
        default=d.expert_seconds_per_100,
        help="HGS seconds per labelled instance, per 100 nodes",
    )
    g.add_argument(HS_OPTION["expert_workers"], type=int, default=d.expert_workers, help="processes solving the labels")
    g.add_argument(HS_OPTION["batch"], type=int, default=d.batch, help="instances per step")
    g.add_argument(HS_OPTION["lr"], type=float, default=d.lr, help="AdamW learning rate")
    g.add_argument(HS_OPTION["depth"], type=int, default=d.depth, help="GNN layers")
    g.add_argument(HS_OPTION["width"], type=int, default=d.width, help="GNN width")
    g.add_argument(HS_OPTION["k"], type=int, default=d.k, help="neighbours per customer in the graph")
    g.add_argument(HS_OPTION["threads"], type=int, default=d.threads, help="torch threads")


def heat_savings_config(args: argparse.Namespace) -> HeatmapConfig:
    """The heat-savings group's options, named by its `OPTION` (field -> --hs-* option)."""
    return HeatmapConfig(**{name: getattr(args, option[2:].replace("-", "_")) for name, option in HS_OPTION.items()})


def earli_options(args: argparse.Namespace) -> EarliOptions:
    """The earli group's options: each option's destination is the field's name."""
    return EarliOptions(**{f.name: getattr(args, f.name) for f in fields(EarliOptions)})


def deepaco_config(args: argparse.Namespace) -> DeepACOConfig:
    """The deepaco group's options, named by `OPTION` (field -> --aco-* option)."""
    return DeepACOConfig(**{name: getattr(args, option[2:].replace("-", "_")) for name, option in OPTION.items()})


def run(args: argparse.Namespace) -> int:
    from olistvrp.api import train
    from olistvrp.cli import CommandError

    try:
        made = train(
            args.out,
            model=args.model,
            dataset=args.dataset,
            sizes=args.sizes,
            minutes=args.minutes,
            stage_minutes=args.stage_minutes,
            epochs=args.epochs,
            seed=args.seed,
            resume=args.resume,
            earli=earli_options(args) if args.model == "earli" else EarliOptions(),
            deepaco=deepaco_config(args) if args.model == "deepaco" else DeepACOConfig(),
            heat_savings=heat_savings_config(args) if args.model == "heat-savings" else HeatmapConfig(),
            progress=not args.no_progress,
            log=lambda m: print(m, file=sys.stderr),
        )
    except ImportError as error:  # e.g. torch missing: one line naming the model, not a traceback
        raise CommandError(f"--model {args.model} is unavailable: {error}") from error
    for path in made.checkpoints:
        print(f"{made.model}: wrote {path}")
    return 0
