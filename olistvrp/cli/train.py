"""`olistvrp train`: train an initializer's model (EARLI's PPO or POMO curriculum, or DeepACO's GNN)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from olistvrp.cli import CommandError
from olistvrp.cli._lists import comma_list

_ints = comma_list(int, "integers")
_floats = comma_list(float, "numbers")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train the EARLI agent (PPO or POMO curriculum) or the DeepACO heatmap model")
    p.add_argument("--method", choices=("earli", "deepaco"), default="earli")
    p.add_argument(
        "--dataset",
        default="synthetic",
        help="`synthetic`, or a dataset folder from `olistvrp build` (its train pool; validation on its val pool)",
    )
    p.add_argument(
        "--sizes", type=_ints, default=[50, 100], help="curriculum sizes N (nodes incl. depot), e.g. 50,100,200"
    )
    p.add_argument("--minutes", type=float, default=10.0, help="total wall-time budget, split over the stages")
    p.add_argument(
        "--stage-minutes", type=_floats, default=None, help="per-stage minutes (overrides --minutes' even split)"
    )
    p.add_argument(
        "--epochs",
        type=_ints,
        default=None,
        help="per-stage epoch counts instead of a time budget (deterministic runs)",
    )
    p.add_argument("--out", type=Path, default=None, help="run folder (checkpoints, log, curve; default runs/<method>)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its state.pt")
    p.add_argument(
        "--init",
        type=Path,
        default=None,
        help="earli: start from this checkpoint's weights (fine-tuning, e.g. synthetic -> city)",
    )
    g = p.add_argument_group("earli (with --method earli)")
    g.add_argument(
        "--reg",
        choices=("capacity", "vehicle"),
        default="capacity",
        help="capacity: lambda*(Q-load)/Q per route end; vehicle: lambda per route",
    )
    g.add_argument(
        "--lambda",
        dest="lam",
        type=_floats,
        default=[0.0],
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
    g.add_argument("--iters-per-epoch", type=int, default=10, help="training iterations between validations")
    g.add_argument("--ppo-epochs", type=int, default=2, help="passes over each rollout batch")
    g.add_argument("--minibatches", type=int, default=2)
    g.add_argument("--entropy", type=float, default=0.01, help="entropy bonus coefficient")
    g.add_argument(
        "--algo",
        choices=("ppo", "pomo", "imitation"),
        default="ppo",
        help="ppo: clipped PPO with a value head (default); pomo: REINFORCE with a shared baseline, "
        "--pomo-k sampled rollouts per instance, advantage = return - mean of the instance's rollouts "
        "(batch // pomo-k instances per iteration, so both decode --batch rollouts per iteration); "
        "imitation: teacher-forced log-likelihood of --expert solutions of --train-instances instances",
    )
    g.add_argument("--pomo-k", type=int, default=8, help="with --algo pomo: rollouts per instance (>= 2, default 8)")
    g.add_argument(
        "--train-instances",
        type=int,
        default=None,
        metavar="K",
        help="train on a finite set of K instances per size, drawn once from --seed; every batch is drawn "
        "from them with replacement (default: fresh instances every iteration)",
    )
    g.add_argument(
        "--expert",
        choices=("hgs", "pyvrp"),
        default="hgs",
        help="with --algo imitation: the solver whose solutions are imitated (default hgs)",
    )
    g.add_argument(
        "--expert-seconds",
        type=float,
        default=2.0,
        help="with --algo imitation: the expert's time per training instance (default 2)",
    )
    g.add_argument(
        "--expert-workers",
        type=int,
        default=1,
        help="with --algo imitation: processes solving the training instances (default 1)",
    )
    g.add_argument("--width", type=int, default=128)
    g.add_argument("--heads", type=int, default=8)
    g.add_argument("--layers", type=int, default=3)
    g.add_argument("--ff", type=int, default=512)
    g.add_argument("--val-n", type=int, default=32, help="validation instances per size")
    g.add_argument(
        "--val-seconds", type=float, default=3.0, help="PyVRP seconds per validation instance (best-known costs)"
    )
    g.add_argument("--threads", type=int, default=1, help="torch threads (1 leaves the other core to others)")
    g.add_argument("--device", default="cpu", help="torch device for training, e.g. cuda (default cpu)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _deepaco_arguments(p)
    p.set_defaults(func=run)


def _deepaco_arguments(p: argparse.ArgumentParser) -> None:
    try:
        from olistvrp.models.deepaco.options import add_arguments
    except ImportError:
        return  # reported when --method deepaco is run
    add_arguments(p)


DEFAULT_LR = (3e-4, 2.5e-4, 1.5e-4, 0.5e-4)


def _per_stage(values: list, n: int, name: str) -> list:
    if len(values) == 1:
        return values * n
    if len(values) != n:
        raise CommandError(f"--{name}: {len(values)} values for {n} stages (give one, or one per stage)")
    return values


def earli_config(args: argparse.Namespace):
    from olistvrp.models.earli.policy import PolicyConfig
    from olistvrp.models.earli.ppo import PPOConfig
    from olistvrp.models.earli.train import Stage, TrainConfig

    sizes = args.sizes
    n = len(sizes)
    if any(s < 3 for s in sizes):
        raise CommandError(f"--sizes: every size needs a depot and at least 2 customers, got {sizes}")
    if args.epochs is not None:
        epochs = _per_stage(args.epochs, n, "epochs")
        minutes = [None] * n
    else:
        minutes = _per_stage(args.stage_minutes, n, "stage-minutes") if args.stage_minutes else [args.minutes / n] * n
        if any(m <= 0 for m in minutes):
            raise CommandError("--minutes / --stage-minutes must be positive")
        epochs = [None] * n
    lrs = _per_stage(args.lr, n, "lr") if args.lr else [DEFAULT_LR[min(i, len(DEFAULT_LR) - 1)] for i in range(n)]
    lams = _per_stage(args.lam, n, "lambda")
    if args.pomo_k < 2:
        raise CommandError(
            f"--pomo-k must be at least 2 (the baseline is the mean of an instance's rollouts), got {args.pomo_k}"
        )
    if args.train_instances is not None and args.train_instances < 1:
        raise CommandError(f"--train-instances must be at least 1, got {args.train_instances}")
    if args.algo == "imitation" and args.train_instances is None:
        raise CommandError("--algo imitation learns from a finite set of solved instances: give --train-instances K")
    if args.expert_seconds <= 0 or args.expert_workers < 1:
        raise CommandError(
            f"--expert-seconds must be positive and --expert-workers at least 1, "
            f"got {args.expert_seconds} and {args.expert_workers}"
        )
    batches = _per_stage(args.batch, n, "batch") if args.batch else [64 if s <= 150 else 32 for s in sizes]
    stages = tuple(
        Stage(size=s, minutes=m, epochs=e, lr=lr, lam=lam, batch=b)
        for s, m, e, lr, lam, b in zip(sizes, minutes, epochs, lrs, lams, batches, strict=False)
    )
    return TrainConfig(
        dataset=str(args.dataset),
        stages=stages,
        seed=args.seed,
        iters_per_epoch=args.iters_per_epoch,
        reg=args.reg,
        policy=PolicyConfig(width=args.width, heads=args.heads, layers=args.layers, ff=args.ff),
        ppo=PPOConfig(epochs=args.ppo_epochs, minibatches=args.minibatches, entropy_coef=args.entropy, reg=args.reg),
        val_n=args.val_n,
        val_seconds=args.val_seconds,
        threads=args.threads,
        device=args.device,
        init_from=str(args.init) if args.init else None,
        algo=args.algo,
        pomo_k=args.pomo_k,
        train_instances=args.train_instances,
        expert=args.expert,
        expert_seconds=args.expert_seconds,
        expert_workers=args.expert_workers,
    )


def run(args: argparse.Namespace) -> int:
    if args.out is None:
        args.out = Path("runs") / args.method
    if args.method == "deepaco":
        try:
            from olistvrp.models.deepaco.train import run as deepaco_run
        except ImportError as error:
            raise CommandError(
                f"--method deepaco is unavailable: cannot import olistvrp.models.deepaco.train ({error})"
            ) from error
        return int(deepaco_run(args) or 0)
    from olistvrp.models.earli.train import train

    cfg = earli_config(args)
    paths = train(
        cfg, args.out, resume=args.resume, log=lambda m: print(m, file=sys.stderr), progress=not args.no_progress
    )
    for path in paths:
        print(f"earli: wrote {path}")
    return 0
