"""Training the heatmap GNN with REINFORCE (`olistvrp train --model deepaco`, `olistvrp.train(model="deepaco")`).

Per step: a batch of instances, `n_ants` tours each sampled from the current
heatmap, every tour improved by the local search, and the gradient of

    mean over (instance, ant) of  (cost - mean cost of the instance's ants) / that mean * log p(tour)

The baseline is the mean over ants (the reference's); dividing by it makes the
advantage unit-free, so road seconds and unit-square distances train alike.
Costs are taken AFTER local search by default (as the reference does):
the heatmap is then rewarded for tours that the local search turns into good
solutions, which is how it is used at solve time. `--aco-ls before` trains on
raw tour costs (faster, used by the tests).

AdamW, cosine learning-rate schedule over the planned steps, gradient norm
clipped at 3. A checkpoint (model, optimiser, schedule, generator states,
history) is written atomically after every epoch; `--resume` continues from
it and reaches the same weights as an uninterrupted run.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from olistvrp.core.instance import Solution
from olistvrp.core.io import sweep_temporaries, write_bytes_atomic, write_json_atomic
from olistvrp.core.plotting import save_figure
from olistvrp.instances.sampling import PoolSampler, SampledBatch
from olistvrp.models.deepaco.ants import AntParams, construct, log_weights, tour_costs
from olistvrp.models.deepaco.gnn import GNNConfig, HeatmapGNN
from olistvrp.models.deepaco.graph import default_k
from olistvrp.models.deepaco.model import graph_batch, save_checkpoint
from olistvrp.models.deepaco.options import DeepACOConfig
from olistvrp.models.local_search import DEEPACO_POLISH, PolishSearch

STATE_FILE = "deepaco-state.pt"


# --------------------------------------------------------------------------- one step


def init_model(config: GNNConfig, seed: int) -> HeatmapGNN:
    """Initial weights from `seed` without touching torch's global generator."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return HeatmapGNN(config)


def sample_and_score(
    model: HeatmapGNN, batch: SampledBatch, config: DeepACOConfig, generator: torch.Generator, *, use_ls: bool
) -> tuple[torch.Tensor, np.ndarray]:
    """Log-probabilities (B, A) with gradient, and the costs (B, A) they are judged by."""
    # int64 whatever the pool stores: torch's ant constructor and the summed tour costs need it.
    cost, demand, capacity = (np.asarray(a, dtype=np.int64) for a in (batch.cost, batch.demand, batch.capacity))
    n = cost.shape[1]
    k = config.k if config.k is not None else default_k(n, training=True)
    graphs = graph_batch(cost, demand, capacity, k)
    heat = model(graphs)
    cost_t = torch.from_numpy(cost.astype(np.float32))
    weights = log_weights(heat, cost_t, AntParams(config.alpha, config.beta))
    ants = construct(weights, torch.from_numpy(demand), torch.from_numpy(capacity), config.n_ants, generator)
    if not use_ls:
        return ants.log_prob, tour_costs(cost, ants.tours).astype(np.float64)
    costs = np.zeros(ants.tours.shape[:2], dtype=np.float64)
    # The fleet plays no part in training: n - 1 vehicles, no fleet search.
    for b, inst in enumerate(batch.instances(fleet=[n - 1] * len(batch))):
        search = PolishSearch(inst, DEEPACO_POLISH)
        for a, tour in enumerate(ants.tours[b]):
            costs[b, a] = search.improve(Solution.from_giant_tour(tour)).cost(inst)
    return ants.log_prob, costs


def reinforce_loss(log_prob: torch.Tensor, costs: np.ndarray) -> torch.Tensor:
    """REINFORCE with the mean over ants as baseline, advantage relative to that mean."""
    c = torch.from_numpy(costs)
    mean = c.mean(dim=1, keepdim=True)
    advantage = ((c - mean) / mean.clamp_min(1e-12)).to(log_prob.dtype)
    return (advantage * log_prob).mean()


def train_step(
    model: HeatmapGNN,
    optimizer: torch.optim.Optimizer,
    batch: SampledBatch,
    config: DeepACOConfig,
    generator: torch.Generator,
) -> dict[str, float]:
    model.train()
    log_prob, costs = sample_and_score(model, batch, config, generator, use_ls=config.ls == "after")
    loss = reinforce_loss(log_prob, costs)
    optimizer.zero_grad()
    loss.backward()
    grad_norm = torch.nn.utils.clip_grad_norm_(model.parameters(), config.clip)
    optimizer.step()
    return {"loss": float(loss.detach()), "mean_cost": float(costs.mean()), "grad_norm": float(grad_norm)}


def validation_cost(model: HeatmapGNN, batch: SampledBatch, config: DeepACOConfig, seed: int) -> float:
    """Mean over instances of the best ant cost after local search (fixed seed), eval mode."""
    model.eval()
    with torch.no_grad():
        _, costs = sample_and_score(
            model, batch, replace(config, k=None), torch.Generator().manual_seed(seed), use_ls=True
        )
    model.train()
    return float(costs.min(axis=1).mean())


# --------------------------------------------------------------------------- data


def training_source(
    dataset: str, size: int, split: str = "train"
) -> tuple[Callable[[int, np.random.Generator], SampledBatch], dict]:
    """A sampler of batches for `dataset` ("synthetic" or a dataset folder / city name).

    For a dataset folder, `split` picks its pool (train for training, val for
    the validation curve); synthetic batches are independent draws either way.
    """
    if dataset == "synthetic":
        from olistvrp.instances import synthetic

        def draw(n: int, rng: np.random.Generator) -> SampledBatch:
            return synthetic.sample_batch(size, n, rng)

        return draw, {"dataset": "synthetic", "source": "olistvrp.instances.synthetic.sample_batch"}
    folder = Path(dataset)
    if not folder.is_dir():
        folder = Path("datasets") / dataset
    if not folder.is_dir():
        raise FileNotFoundError(
            f"{dataset}: neither 'synthetic' nor a dataset folder (looked in ./{dataset} and ./datasets/{dataset})"
        )
    sampler = PoolSampler.from_dataset(folder, split)

    def draw_pool(n: int, rng: np.random.Generator) -> SampledBatch:
        return sampler.sample(n, size, rng)

    return draw_pool, {"dataset": folder.name, "source": str(folder / f"cost-{split}.npy")}


# --------------------------------------------------------------------------- loop


def _rng_state(rng: np.random.Generator) -> str:
    return json.dumps(rng.bit_generator.state)


def train(
    dataset: str,
    size: int,
    out: Path,
    *,
    seed: int,
    minutes: float,
    config: DeepACOConfig,
    resume: bool = False,
    progress: bool = True,
    stop_after: int | None = None,
) -> Path:
    """Train one heatmap network for `size`; returns the path of `<dataset>-<size>.pt` in `out`.

    `stop_after` ends this run after that many epochs as if it had been
    killed there (the state file stays; used to test `resume`).
    """
    from tqdm import tqdm

    torch.set_num_threads(config.threads)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sweep_temporaries(out)  # half-written files of a killed earlier run
    draw, source = training_source(dataset, size)
    name = f"{source['dataset']}-{size}"
    state_path = out / f"{name}-{STATE_FILE}"

    model = init_model(GNNConfig(width=config.width, depth=config.depth), seed)
    total_steps = config.epochs * config.steps_per_epoch
    optimizer = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=max(total_steps, 1))
    rng = np.random.default_rng(seed)
    generator = torch.Generator().manual_seed(seed)
    draw_val, _ = training_source(dataset, size, "val")
    val_batch = draw_val(config.val_instances, np.random.default_rng([seed, 1]))
    history: list[dict[str, Any]] = []
    epoch = 0
    train_s = 0.0
    if resume and state_path.exists():
        state = _read_state(state_path)
        if state["config"] != asdict(config) or state["seed"] != seed:
            raise ValueError(f"{state_path}: was written with another config or seed; remove it or drop --resume")
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        schedule.load_state_dict(state["schedule"])
        rng.bit_generator.state = json.loads(state["rng"])
        generator.set_state(state["generator"])
        history, epoch, train_s = state["history"], state["epoch"], state["train_s"]
        print(f"deepaco: resuming {name} at epoch {epoch} ({train_s:.0f} s trained)", file=sys.stderr)
    elif resume:
        print(f"deepaco: --resume given but {state_path} does not exist; starting fresh", file=sys.stderr)
    if not history:
        history.append(
            {"epoch": 0, "step": 0, "train_s": 0.0, "val_cost": validation_cost(model, val_batch, config, seed)}
        )

    deadline = time.monotonic() + minutes * 60.0 - train_s if minutes > 0 else float("inf")
    stopped_early = False
    bar = tqdm(
        total=total_steps,
        initial=epoch * config.steps_per_epoch,
        desc=f"deepaco {name}",
        file=sys.stderr,
        disable=not progress,
    )
    epochs_this_run = 0
    while epoch < config.epochs:
        if stop_after is not None and epochs_this_run >= stop_after:
            bar.close()
            return state_path
        if time.monotonic() >= deadline:
            stopped_early = True
            break
        t0 = time.monotonic()
        stats = []
        for _ in range(config.steps_per_epoch):
            stats.append(train_step(model, optimizer, draw(config.batch, rng), config, generator))
            schedule.step()
            bar.update(1)
            bar.set_postfix(cost=f"{stats[-1]['mean_cost']:.4g}")
        epoch += 1
        epochs_this_run += 1
        train_s += time.monotonic() - t0
        history.append(
            {
                "epoch": epoch,
                "step": epoch * config.steps_per_epoch,
                "train_s": round(train_s, 3),
                "loss": float(np.mean([s["loss"] for s in stats])),
                "train_cost": float(np.mean([s["mean_cost"] for s in stats])),
                "val_cost": validation_cost(model, val_batch, config, seed),
                "lr": float(schedule.get_last_lr()[0]),
            }
        )
        _write_state(state_path, model, optimizer, schedule, rng, generator, history, epoch, train_s, config, seed)
        write_json_atomic(out / f"{name}-history.json", history)
    bar.close()
    # No wall-clock figures in the checkpoint: same seed and epochs give the
    # same bytes. Timings live in <name>-history.json.
    metadata = {
        "dataset": source["dataset"],
        "source": source["source"],
        "size": size,
        "seed": seed,
        "epochs_done": epoch,
        "epochs_planned": config.epochs,
        "stopped_by_time_limit": stopped_early,
        "config": asdict(config),
        "k_train": config.k if config.k is not None else default_k(size, training=True),
        "history": [{k: v for k, v in h.items() if k != "train_s"} for h in history],
    }
    if stopped_early:
        print(
            f"deepaco: time limit reached after {epoch}/{config.epochs} epochs (recorded in the checkpoint)",
            file=sys.stderr,
        )
    final = out / f"{name}.pt"
    save_checkpoint(final, model, metadata)
    write_json_atomic(out / f"{name}-history.json", history)
    plot_history(history, out / f"{name}-curve.png", title=f"DeepACO training, {name}", ls=config.ls)
    return final


def _read_state(path: Path) -> dict[str, Any]:
    """The resume state, read as tensors and plain containers only: a crafted file runs no code."""
    import pickle

    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, OSError) as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise ValueError(
            f"{path}: not a DeepACO resume state of tensors and plain values ({first}); remove it or drop --resume"
        ) from None


def _write_state(path, model, optimizer, schedule, rng, generator, history, epoch, train_s, config, seed) -> None:
    import io

    buffer = io.BytesIO()
    torch.save(
        {
            "model": model.state_dict(),
            "optimizer": optimizer.state_dict(),
            "schedule": schedule.state_dict(),
            "rng": _rng_state(rng),
            "generator": generator.get_state(),
            "history": history,
            "epoch": epoch,
            "train_s": train_s,
            "config": asdict(config),
            "seed": seed,
        },
        buffer,
    )
    write_bytes_atomic(path, buffer.getvalue())


def plot_history(history: list[dict], path: Path, *, title: str, ls: str = "after") -> None:
    from olistvrp.core.plotting import pyplot

    plt = pyplot()

    fig, (left, right) = plt.subplots(1, 2, figsize=(8, 3.2))
    train_rows = [h for h in history if "train_cost" in h]
    left.plot([h["epoch"] for h in train_rows], [h["train_cost"] for h in train_rows], color="tab:orange")
    left.set_title(f"training: mean ant cost ({ls} local search)", fontsize=9)
    right.plot([h["epoch"] for h in history], [h["val_cost"] for h in history], marker="o", ms=3)
    right.set_title("validation: best of the ants after local search", fontsize=9)
    for ax in (left, right):
        ax.set_xlabel("epoch")
        ax.set_ylabel("cost")
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
