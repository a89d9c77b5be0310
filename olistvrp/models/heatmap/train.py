"""Training the savings heatmap (`olistvrp train --model heat-savings`): supervised on HGS solution edges.

1. Labels: a finite set of training instances per size is solved once by HGS
   within the benchmark's fleet budget (`olistvrp.models.earli.imitation.expert_labels`,
   cached in the run folder, so a stopped run keeps what it solved); the same
   for a small validation set drawn from the validation source.
2. The network (DeepACO's GNN on this package's features) learns, per graph
   edge, whether the expert's solution drives it: binary cross-entropy,
   AdamW, cosine schedule, one pass over the labelled set per epoch in
   minibatches of `batch` instances.
3. beta is fitted on the validation set: for each value of `BETAS`, the mean
   cost of the best of the initializer's 8 starts within the fleet, relative
   to savings' own 8 (beta = 0); the best becomes the checkpoint's beta (0 if
   none beats savings, and the run says so).

The checkpoint holds no wall-clock figures (same labels, seed and epochs give
the same bytes); timings go to `<name>-history.json`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from olistvrp.core.io import sweep_temporaries, write_json_atomic
from olistvrp.core.plotting import save_figure
from olistvrp.instances.sampling import SampledBatch
from olistvrp.models.deepaco.gnn import GNNConfig, HeatmapGNN
from olistvrp.models.heatmap import model as heatmap_model
from olistvrp.models.heatmap.features import EDGE_FEATURES, NODE_FEATURES, feature_batch, solution_edges
from olistvrp.models.heatmap.options import HeatmapConfig

BETAS = (0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2)
FIT_STARTS = 8  # candidates per instance in the fit: the harness's default --n-init


@dataclass(frozen=True)
class Labelled:
    """Instances and the arcs their expert solutions drive."""

    costs: list[np.ndarray]
    demands: list[np.ndarray]
    capacities: list[int]
    used: list[np.ndarray]  # (n, n) bool per instance


def labelled_set(batch: SampledBatch, labels) -> Labelled:
    costs = [np.asarray(c) for c in batch.cost]
    used = [
        solution_edges(label.routes, c.shape[0], symmetric=bool(np.array_equal(c, c.T)))
        for label, c in zip(labels, costs, strict=True)
    ]
    return Labelled(costs, [np.asarray(d) for d in batch.demand], [int(q) for q in batch.capacity], used)


def edge_targets(data: Labelled, index: Sequence[int], graphs) -> torch.Tensor:
    return torch.from_numpy(
        np.concatenate([data.used[i][g.src, g.dst] for i, g in zip(index, graphs, strict=True)]).astype(np.float32)
    )


def loss_and_recall(model: HeatmapGNN, data: Labelled, index: Sequence[int], k: int) -> tuple[torch.Tensor, dict]:
    """Mean BCE over the graph edges of instances `index`, and how much of the expert's arcs the graph holds."""
    batch, graphs = feature_batch(
        [data.costs[i] for i in index], [data.demands[i] for i in index], [data.capacities[i] for i in index], k
    )
    target = edge_targets(data, index, graphs)
    logits = model.edge_logits(batch)
    loss = torch.nn.functional.binary_cross_entropy_with_logits(logits, target)
    held = float(target.sum())
    total = float(sum(int(data.used[i].sum()) for i in index))
    return loss, {"graph_recall": held / max(total, 1.0)}


def fit_beta(
    heatmap: heatmap_model.SavingsHeatmap, instances, betas: Sequence[float] = BETAS, n_solutions: int = FIT_STARTS
) -> list[dict[str, float]]:
    """For each beta, the mean over `instances` of the best start within the fleet among the initializer's
    `n_solutions` candidates (seed 0), relative to beta = 0 (plain savings' candidates), and the share of
    instances with a start within the fleet."""
    from olistvrp.initializers.heat_savings import population

    heats = [heatmap_model.dense_heat(i.cost, i.demand, i.capacity, heatmap) for i in instances]
    rows = []
    base = None
    for beta in betas:
        best: list[int] = []
        fits: list[bool] = []
        for instance, heat in zip(instances, heats, strict=True):
            solutions, _ = population(instance, heat, beta, n_solutions, 0, None, time.perf_counter())
            within = [s.cost(instance) for s in solutions if s.n_routes <= instance.fleet]
            fits.append(bool(within))
            best.append(min(within) if within else min(s.cost(instance) for s in solutions))
        costs = np.asarray(best, dtype=np.float64)
        base = costs if base is None else base
        rows.append(
            {
                "beta": float(beta),
                "mean_cost": float(costs.mean()),
                "vs_savings_pct": float(100.0 * np.mean(costs / base - 1.0)),
                "better_share": float(np.mean(costs < base)),
                "meets_fleet": float(np.mean(fits)),
            }
        )
    return rows


def labelled_sources(
    sources: Sequence[tuple[str, int, Callable[[int, np.random.Generator], SampledBatch], Callable]],
    out: Path,
    *,
    seed: int,
    config: HeatmapConfig,
    progress: bool,
    log: Callable[[str], None],
) -> tuple[Labelled, Labelled, list]:
    """The labelled training and validation sets of every source (labels cached in `out`), and the
    validation instances. Instances the expert found nothing for are left out (logged)."""
    from olistvrp.models.earli.imitation import expert_labels

    parts: dict[str, list[Labelled]] = {"train": [], "val": []}
    val_instances: list = []
    for dataset, size, draw_train, draw_val in sources:
        for split, count, draw in (
            ("train", config.train_instances, draw_train),
            ("val", config.val_instances, draw_val),
        ):
            batch = draw(count, np.random.default_rng([seed, size, 0 if split == "train" else 1]))
            labels = expert_labels(
                batch,
                out / f"labels-{dataset}-{size}-{split}.jsonl",
                expert=config.expert,
                seconds=config.expert_seconds_per_100 * size / 100.0,
                seed=seed,
                workers=config.expert_workers,
                progress=progress,
                log=log,
                skip_failed=True,
            )
            kept = [i for i, label in enumerate(labels) if label is not None]
            batch = batch.take(kept)
            parts[split].append(labelled_set(batch, [labels[i] for i in kept]))
            if split == "val":
                val_instances.extend(batch.instances(names=[f"val-{dataset}-{size}-{i}" for i in kept]))

    def join(group: list[Labelled]) -> Labelled:
        return Labelled(*(sum((getattr(p, f) for p in group), []) for f in ("costs", "demands", "capacities", "used")))

    return join(parts["train"]), join(parts["val"]), val_instances


def train(
    sources: Sequence[tuple[str, int, Callable[[int, np.random.Generator], SampledBatch], Callable]],
    out: Path,
    *,
    seed: int,
    config: HeatmapConfig = HeatmapConfig(),
    name: str = "heat-savings",
    progress: bool = True,
    log: Callable[[str], None] = print,
) -> Path:
    """Train one network over every (dataset, size, train draw, val draw) source; returns `<name>.pt` in `out`."""
    from tqdm import tqdm

    if config.expert_workers <= 1:
        torch.set_num_threads(config.threads)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sweep_temporaries(out)
    label_s = time.monotonic()
    train_set, val_set, val_instances = labelled_sources(
        sources, out, seed=seed, config=config, progress=progress, log=log
    )
    label_s = time.monotonic() - label_s
    torch.set_num_threads(config.threads)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        model = HeatmapGNN(
            GNNConfig(width=config.width, depth=config.depth, node_features=NODE_FEATURES, edge_features=EDGE_FEATURES)
        )
    n_train = len(train_set.costs)
    steps = config.epochs * -(-n_train // config.batch)
    optimizer = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=max(steps, 1))
    rng = np.random.default_rng([seed, 2])
    val_index = list(range(len(val_set.costs)))
    history: list[dict[str, Any]] = []

    def validate(epoch: int, train_loss: float | None, seconds: float) -> None:
        model.eval()
        with torch.no_grad():
            loss, info = loss_and_recall(model, val_set, val_index, config.k)
        model.train()
        history.append(
            {"epoch": epoch, "train_s": round(seconds, 3), "train_loss": train_loss, "val_loss": float(loss), **info}
        )

    validate(0, None, 0.0)
    bar = tqdm(total=steps, desc=f"heat-savings ({n_train} labelled instances)", disable=not progress)
    train_s = 0.0
    for epoch in range(1, config.epochs + 1):
        t0 = time.monotonic()
        order = rng.permutation(n_train)
        losses = []
        for a in range(0, n_train, config.batch):
            loss, _ = loss_and_recall(model, train_set, order[a : a + config.batch].tolist(), config.k)
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 3.0)
            optimizer.step()
            schedule.step()
            losses.append(float(loss.detach()))
            bar.update(1)
            bar.set_postfix(loss=f"{losses[-1]:.4f}")
        train_s += time.monotonic() - t0
        validate(epoch, float(np.mean(losses)), train_s)
    bar.close()
    meta = {
        "format_note": "olistvrp.models.heatmap (features.py, train.py)",
        "sources": [{"dataset": d, "size": s} for d, s, _, _ in sources],
        "seed": seed,
        "config": asdict(config),
        "history": [{k: v for k, v in h.items() if k != "train_s"} for h in history],
    }
    timings = {"label_s": round(label_s, 1), "train_s": round(train_s, 1)}
    return fit_and_save(model, meta, history, val_instances, out, name, timings=timings, log=log)


def fit_and_save(
    model: HeatmapGNN,
    meta: dict[str, Any],
    history: list[dict[str, Any]],
    val_instances,
    out: Path,
    name: str,
    *,
    timings: dict[str, float],
    log: Callable[[str], None] = print,
) -> Path:
    """Fit beta on `val_instances` (`fit_beta`), then write `<name>.pt`, its history and its curve in `out`."""
    model.eval()
    draft = out / f"{name}-unfitted.pt"
    heatmap_model.save(draft, model, beta=0.0, k=meta["config"]["k"], floor=heatmap_model.FLOOR, metadata=meta)
    fitted = fit_beta(heatmap_model.load(draft), val_instances)
    best = min(fitted, key=lambda r: (r["mean_cost"], r["beta"]))
    if best["beta"] == 0.0:
        log("heat-savings: no beta beats plain savings on the validation set; the checkpoint keeps beta = 0")
    final = out / f"{name}.pt"
    heatmap_model.save(
        final,
        model,
        beta=best["beta"],
        k=meta["config"]["k"],
        floor=heatmap_model.FLOOR,
        metadata={**meta, "beta_fit": fitted, "fit_starts": FIT_STARTS},
    )
    draft.unlink()
    write_json_atomic(out / f"{name}-history.json", {"history": history, "beta_fit": fitted, **timings})
    plot_history(history, fitted, out / f"{name}-curve.png")
    log(
        f"heat-savings: beta {best['beta']:g}: best of {FIT_STARTS} starts {best['vs_savings_pct']:+.2f} % vs "
        f"savings' on {len(val_instances)} validation instances"
    )
    return final


def plot_history(history: list[dict], fitted: list[dict], path: Path) -> None:
    from olistvrp.core.plotting import pyplot

    plt = pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(8, 3.2))
    rows = [h for h in history if h["train_loss"] is not None]
    left.plot([h["epoch"] for h in rows], [h["train_loss"] for h in rows], label="training")
    left.plot([h["epoch"] for h in history], [h["val_loss"] for h in history], marker="o", ms=3, label="validation")
    left.set_xlabel("epoch")
    left.set_ylabel("edge BCE")
    left.set_title("heatmap loss (HGS solution edges)", fontsize=9)
    left.legend(fontsize=8)
    right.plot([r["beta"] for r in fitted], [r["vs_savings_pct"] for r in fitted], marker="o", ms=3)
    right.axhline(0.0, color="black", lw=0.8, ls="--")
    right.set_xscale("symlog", linthresh=0.01)
    right.set_xlim(left=0.0)
    right.set_xlabel("beta")
    right.set_ylabel("cost vs plain savings (%)")
    right.set_title(f"validation: best of {FIT_STARTS} starts", fontsize=9)
    for ax in (left, right):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
