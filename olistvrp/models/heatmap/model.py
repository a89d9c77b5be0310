"""The savings heatmap's checkpoint, and heatmaps for instances.

A checkpoint is DeepACO's network (`olistvrp.models.deepaco.gnn.HeatmapGNN`,
with this package's features) saved in its own format, with what the
initializer needs beside the weights: `beta` (fitted on the validation
split), `k` (neighbours per customer) and `floor` (the heat of an edge the
graph does not hold). The shipped one lives in `olistvrp/checkpoints/`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from olistvrp.core.io import per_file_version
from olistvrp.models.deepaco.gnn import HeatmapGNN
from olistvrp.models.deepaco.model import load_checkpoint, save_checkpoint
from olistvrp.models.heatmap.features import feature_batch, split_edges

FORMAT = "olistvrp-heat-savings-1"
SHIPPED = Path(__file__).resolve().parents[2] / "checkpoints" / "heat-savings-synthetic.pt"
# The shipped model per instance kind (`olistvrp.models.earli.checkpoint.instance_kind`): road instances get
# the one trained on the Sao Paulo road benchmark's train split.
SHIPPED_BY_KIND = {"synthetic": SHIPPED, "road": SHIPPED.with_name("heat-savings-city-sao-paulo-geo.pt")}
# Heat of the edges outside the graph, and the least any edge gets. Measured on the validation set: a
# floor of 1e-4 pushed the 12 % of expert arcs the 10-neighbour graph misses far down the merge order
# (+1.3 % raw cost at beta 0.01); at 0.03 they stay within reach.
FLOOR = 0.03


@dataclass(frozen=True)
class SavingsHeatmap:
    """A loaded heatmap network and the settings it was fitted with."""

    model: HeatmapGNN
    path: Path
    beta: float
    k: int
    floor: float
    metadata: dict[str, Any]


def save(path: str | Path, model: HeatmapGNN, *, beta: float, k: int, floor: float, metadata: dict[str, Any]) -> None:
    """Write a checkpoint atomically (same weights and metadata give the same bytes)."""
    save_checkpoint(path, model, {**metadata, "beta": float(beta), "k": int(k), "floor": float(floor)}, FORMAT)


def load(path: str | Path) -> SavingsHeatmap:
    """Read a checkpoint (tensors and plain values only); cached per file version."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(
            f"{path}: heat-savings checkpoint not found (train one with `olistvrp train --model heat-savings`)"
        )
    return _load(path)


@per_file_version(maxsize=4)
def _load(path: Path) -> SavingsHeatmap:
    loaded = load_checkpoint(path, FORMAT, "heat-savings")
    meta = loaded.metadata
    for key in ("beta", "k", "floor"):
        if key not in meta:
            raise ValueError(f"{path}: heat-savings checkpoint without {key!r}")
    return SavingsHeatmap(loaded.model, path, float(meta["beta"]), int(meta["k"]), float(meta["floor"]), meta)


def edge_logits(model: HeatmapGNN, costs, demands, capacities, k: int) -> tuple[list[np.ndarray], list]:
    """Per-instance logits of the graph edges (no gradient), and the graphs."""
    batch, graphs = feature_batch(costs, demands, capacities, k)
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            logits = model.edge_logits(batch).numpy().astype(np.float64)
    finally:
        model.train(was_training)
    return split_edges(logits, graphs), graphs


def dense_heat(cost: np.ndarray, demand: np.ndarray, capacity: int, heatmap: SavingsHeatmap) -> np.ndarray:
    """(n, n) float64 heat in [floor, 1): the network's sigmoid on graph edges, `floor` elsewhere."""
    (logits,), (graph,) = edge_logits(heatmap.model, [cost], [demand], [capacity], heatmap.k)
    heat = np.full(cost.shape, heatmap.floor)
    heat[graph.src, graph.dst] = np.maximum(1.0 / (1.0 + np.exp(-logits)), heatmap.floor)
    return heat
