"""Training an initializer's model: `olistvrp.train`, which `olistvrp train` calls.

`model="earli"` runs the EARLI agent's size curriculum (PPO, POMO or
imitation: `EarliOptions.trainer`), `model="deepaco"` one DeepACO heatmap
network per size (`DeepACOConfig`), `model="heat-savings"` one savings
heatmap over all the sizes (`HeatmapConfig`). The options common to both (dataset,
sizes, time or epochs, seed, resume) are parameters of `train`; each
model's own options are one frozen dataclass, checked when it is made.

Torch is imported only when a model trains, so `import olistvrp` stays quick.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

from olistvrp.models.deepaco.options import DeepACOConfig
from olistvrp.models.heatmap.options import HeatmapConfig

if TYPE_CHECKING:  # only for annotations: importing these costs torch
    from olistvrp.models.earli.train import TrainConfig

MODELS = ("earli", "deepaco", "heat-savings")
# TrainConfig.algo's choices, here so that the command's parser needs no torch (earli/train.py uses this tuple).
TRAINERS = ("ppo", "pomo", "imitation")
DEFAULT_LR = (3e-4, 2.5e-4, 1.5e-4, 0.5e-4)  # per curriculum stage; the last repeats


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


@dataclass(frozen=True)
class EarliOptions:
    """The EARLI agent's training options (`olistvrp train` group "earli").

    Per-stage values (`lam`, `lr`, `batch`) are one value for every stage or
    one per size; `None` takes the defaults: the learning rates of
    `DEFAULT_LR`, and 64 rollout rows per iteration (32 above N=150).
    `trainer` is ppo (clipped PPO with a value head), pomo (REINFORCE with
    the mean of `pomo_k` rollouts per instance as the baseline) or
    imitation (teacher-forced log-likelihood of `expert` solutions of
    `train_instances` instances). `init` fine-tunes from a checkpoint's weights.
    """

    trainer: str = "ppo"
    reg: str = "capacity"
    lam: tuple[float, ...] = (0.0,)
    lr: tuple[float, ...] | None = None
    batch: tuple[int, ...] | None = None
    iters_per_epoch: int = 10
    ppo_epochs: int = 2
    minibatches: int = 2
    entropy: float = 0.01
    pomo_k: int = 8
    train_instances: int | None = None
    expert: str = "hgs"
    expert_seconds: float = 2.0
    expert_workers: int = 1
    width: int = 128
    heads: int = 8
    layers: int = 3
    ff: int = 512
    val_n: int = 32
    val_seconds: float = 3.0
    threads: int = 1
    device: str = "cpu"
    init: Path | None = None

    def __post_init__(self) -> None:
        # The fields' own rules (trainer, pomo_k, expert, ...) are TrainConfig's, checked when it is made.
        set_ = object.__setattr__
        set_(self, "lam", tuple(float(v) for v in self.lam))
        for name in ("lr", "batch"):
            if getattr(self, name) is not None:
                set_(self, name, tuple(getattr(self, name)))
        if self.init is not None:
            set_(self, "init", Path(self.init))


@dataclass(frozen=True)
class TrainResult:
    """What `train` wrote: the model trained, its run folder and the checkpoints (one per stage or size)."""

    model: str
    out: Path
    checkpoints: tuple[Path, ...]


def per_stage(values: Sequence, n: int, name: str) -> list:
    """`values` for `n` stages: one value repeated, or exactly one per stage.

    Parameters
    ----------
    values
        One value, or one per stage.
    n
        The number of stages.
    name
        The option's name, for the refusal.

    Returns
    -------
    list
        `n` values.
    """
    values = list(values)
    if len(values) == 1:
        return values * n
    if len(values) != n:
        raise ValueError(f"{name}: {len(values)} values for {n} stages (give one, or one per stage)")
    return values


def _check_sizes(sizes: Sequence[int]) -> tuple[int, ...]:
    sizes = tuple(int(s) for s in sizes)
    if not sizes or min(sizes) < 3:
        raise ValueError(f"sizes: every size needs a depot and at least 2 customers, got {list(sizes)}")
    return sizes


def earli_config(
    dataset: str,
    sizes: Sequence[int],
    *,
    minutes: float = 10.0,
    stage_minutes: Sequence[float] | None = None,
    epochs: Sequence[int] | None = None,
    seed: int = 0,
    options: EarliOptions = EarliOptions(),
) -> TrainConfig:
    """The EARLI curriculum as a `TrainConfig`: one stage per size, `minutes` split evenly (or
    `stage_minutes`), or fixed `epochs` per stage for deterministic runs.

    Parameters
    ----------
    dataset
        "synthetic", or a dataset folder built by `olistvrp build` (its train pool; validation on its val pool).
    sizes
        Curriculum sizes N (nodes including the depot), in order.
    minutes, stage_minutes, epochs
        The time budget (split over the stages), per-stage minutes, or per-stage epoch counts.
    seed
        Seed of every draw of the run.
    options
        The EARLI options.

    Returns
    -------
    TrainConfig
        The checked configuration (`TrainConfig.__post_init__` owns the checks of its own fields).
    """
    from olistvrp.models.earli.policy import PolicyConfig
    from olistvrp.models.earli.ppo import PPOConfig
    from olistvrp.models.earli.train import Stage, TrainConfig

    sizes = _check_sizes(sizes)
    n = len(sizes)
    stage_epochs: list[int | None] = [None] * n
    stage_time: list[float | None] = [None] * n
    if epochs is not None:
        counts = [int(e) for e in per_stage(epochs, n, "epochs")]
        if min(counts) < 1:
            raise ValueError(f"epochs must be at least 1, got {list(epochs)}")
        stage_epochs = list(counts)
    else:
        times = [float(m) for m in per_stage(stage_minutes, n, "stage_minutes")] if stage_minutes else [minutes / n] * n
        if any(not m > 0 for m in times):
            raise ValueError("minutes / stage_minutes must be positive")
        stage_time = list(times)
    o = options
    lrs = per_stage(o.lr, n, "lr") if o.lr else [DEFAULT_LR[min(i, len(DEFAULT_LR) - 1)] for i in range(n)]
    lams = per_stage(o.lam, n, "lambda")
    batches = per_stage(o.batch, n, "batch") if o.batch else [64 if s <= 150 else 32 for s in sizes]
    stages = tuple(
        Stage(size=s, minutes=m, epochs=e, lr=lr, lam=lam, batch=b)
        for s, m, e, lr, lam, b in zip(sizes, stage_time, stage_epochs, lrs, lams, batches, strict=True)
    )
    return TrainConfig(
        dataset=str(dataset),
        stages=stages,
        seed=int(seed),
        iters_per_epoch=o.iters_per_epoch,
        reg=o.reg,
        policy=PolicyConfig(width=o.width, heads=o.heads, layers=o.layers, ff=o.ff),
        ppo=PPOConfig(epochs=o.ppo_epochs, minibatches=o.minibatches, entropy_coef=o.entropy, reg=o.reg),
        val_n=o.val_n,
        val_seconds=o.val_seconds,
        threads=o.threads,
        device=o.device,
        init_from=str(o.init) if o.init else None,
        algo=o.trainer,
        pomo_k=o.pomo_k,
        train_instances=o.train_instances,
        expert=o.expert,
        expert_seconds=o.expert_seconds,
        expert_workers=o.expert_workers,
    )


def train(
    out: str | Path | None = None,
    *,
    model: str = "earli",
    dataset: str | Path = "synthetic",
    sizes: Sequence[int] = (50, 100),
    minutes: float = 10.0,
    stage_minutes: Sequence[float] | None = None,
    epochs: Sequence[int] | None = None,
    seed: int = 0,
    resume: bool = False,
    earli: EarliOptions = EarliOptions(),
    deepaco: DeepACOConfig = DeepACOConfig(),
    heat_savings: HeatmapConfig = HeatmapConfig(),
    progress: bool = True,
    log: Callable[[str], None] = _say,
) -> TrainResult:
    """Train an initializer's model into `out`, as `olistvrp train` does.

    Parameters
    ----------
    out
        Run folder (checkpoints, log, curve); default `runs/<model>`.
    model
        "earli" (the RL agent's curriculum, one checkpoint per stage), "deepaco" (one heatmap network per size)
        or "heat-savings" (one savings heatmap for all the sizes, supervised on HGS solutions).
    dataset
        "synthetic", or a dataset folder built by `olistvrp build`.
    sizes
        Sizes N (nodes including the depot): EARLI's curriculum stages, or DeepACO's networks.
    minutes, stage_minutes, epochs
        Total wall time split over the sizes, per-size minutes (EARLI), or per-size epoch counts instead of a
        time budget (deterministic runs). For DeepACO, `minutes=0` means no time limit. heat-savings trains
        for its epochs (one value: `epochs` or `heat_savings.epochs`); `minutes` does not apply to it.
    seed
        Seed of every random draw and of the initial weights.
    resume
        Continue the run in `out` from its saved state (the same configuration reaches the same weights).
    earli, deepaco, heat_savings
        Each model's own options; only the named model's are used.
    progress
        Show progress bars on stderr.
    log
        Where progress messages go (default: stderr).

    Returns
    -------
    TrainResult
        The model, the run folder and the checkpoints written.
    """
    if model not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS)}; got {model!r}")
    folder = Path(out) if out is not None else Path("runs") / model
    if model == "heat-savings":
        paths = [
            _train_heat_savings(folder, str(dataset), _check_sizes(sizes), epochs, seed, heat_savings, progress, log)
        ]
    elif model == "deepaco":
        paths = _train_deepaco(
            folder, str(dataset), _check_sizes(sizes), minutes, epochs, seed, resume, deepaco, progress
        )
    else:
        from olistvrp.models.earli.train import train as train_earli

        config = earli_config(
            str(dataset), sizes, minutes=minutes, stage_minutes=stage_minutes, epochs=epochs, seed=seed, options=earli
        )
        paths = train_earli(config, folder, resume=resume, log=log, progress=progress)
    return TrainResult(model=model, out=folder, checkpoints=tuple(Path(p) for p in paths))


def _train_deepaco(
    out: Path,
    dataset: str,
    sizes: tuple[int, ...],
    minutes: float,
    epochs: Sequence[int] | None,
    seed: int,
    resume: bool,
    config: DeepACOConfig,
    progress: bool,
) -> list[Path]:
    """One network per size: `minutes` split evenly (0: no limit), or `epochs` per size (no time limit)."""
    from olistvrp.models.deepaco.train import train as train_one

    if minutes < 0:
        raise ValueError(f"minutes must be non-negative (0: no time limit), got {minutes}")
    per_size = per_stage(epochs, len(sizes), "epochs") if epochs is not None else None
    if per_size is not None and min(per_size) < 1:
        raise ValueError(f"epochs must be at least 1, got {list(epochs or ())}")
    share = 0.0 if per_size is not None or minutes == 0 else minutes / len(sizes)
    paths = []
    for i, size in enumerate(sizes):
        cfg = replace(config, epochs=int(per_size[i])) if per_size is not None else config
        paths.append(
            train_one(dataset, size, out, seed=int(seed), minutes=share, config=cfg, resume=resume, progress=progress)
        )
    return paths


def _train_heat_savings(
    out: Path,
    dataset: str,
    sizes: tuple[int, ...],
    epochs: Sequence[int] | None,
    seed: int,
    config: HeatmapConfig,
    progress: bool,
    log: Callable[[str], None],
) -> Path:
    """One network over `sizes` of `dataset` (train draws for labels, val draws for beta).

    Writes `<out>/heat-savings-<dataset>.pt`."""
    from olistvrp.models.deepaco.train import training_source
    from olistvrp.models.heatmap.train import train as train_heatmap

    if epochs is not None:
        if len(epochs) != 1 or int(epochs[0]) < 1:
            raise ValueError(f"heat-savings trains one network: give one epoch count of at least 1, got {list(epochs)}")
        config = replace(config, epochs=int(epochs[0]))
    sources = []
    for size in sizes:
        draw_train, source = training_source(dataset, size, "train")
        draw_val, _ = training_source(dataset, size, "val")
        sources.append((source["dataset"], size, draw_train, draw_val))
    name = f"heat-savings-{sources[0][0]}"
    return train_heatmap(sources, out, seed=int(seed), config=config, name=name, progress=progress, log=log)
