"""Heatmaps for instances, and checkpoints (save / load / find the shipped one)."""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from olistvrp.core.instance import Instance
from olistvrp.core.io import per_file_version, write_bytes_atomic
from olistvrp.models.deepaco.gnn import GNNConfig, HeatmapGNN, build_batch, uniform_heatmap
from olistvrp.models.deepaco.graph import default_k, knn_graph

CHECKPOINT_DIR = Path(__file__).resolve().parent / "checkpoints"
CHECKPOINT_FORMAT = "olistvrp-deepaco-1"


@dataclass(frozen=True)
class Checkpoint:
    model: HeatmapGNN
    path: Path
    metadata: dict[str, Any]


def graph_batch(costs: np.ndarray, demands: np.ndarray, capacities: np.ndarray, k: int):
    graphs = [knn_graph(c, k) for c in costs]
    return build_batch(costs, demands, capacities, graphs)


def heatmaps(model: HeatmapGNN | None, instances: list[Instance], *, k: int | None = None) -> torch.Tensor:
    """(B, n, n) heatmaps of same-size instances, no gradient; `model=None`: uniform on the graph."""
    n = instances[0].size
    k = default_k(n, training=False) if k is None else k
    batch = graph_batch(
        np.stack([i.cost for i in instances]),
        np.stack([i.demand for i in instances]),
        np.array([i.capacity for i in instances]),
        k,
    )
    if model is None:
        return uniform_heatmap(batch)
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            return model(batch)
    finally:
        model.train(was_training)


def checkpoint_bytes(model: HeatmapGNN, metadata: dict[str, Any], fmt: str = CHECKPOINT_FORMAT) -> bytes:
    # A JSON round trip makes equal metadata pickle to equal bytes (pickle's
    # memo depends on object identity, e.g. of strings loaded on resume).
    metadata = json.loads(json.dumps(metadata, sort_keys=True))
    buffer = io.BytesIO()
    torch.save(
        {
            "format": fmt,
            "config": model.config.to_dict(),
            "state_dict": model.state_dict(),
            "metadata": metadata,
        },
        buffer,
    )
    return buffer.getvalue()


def save_checkpoint(
    path: str | Path, model: HeatmapGNN, metadata: dict[str, Any], fmt: str = CHECKPOINT_FORMAT
) -> None:
    write_bytes_atomic(path, checkpoint_bytes(model, metadata, fmt))


def cached_checkpoint(path: str | Path) -> Checkpoint:
    """`load_checkpoint` of a DeepACO checkpoint, cached per file version (its path, modification time and size),
    for the solver and the start alike."""
    path = Path(path)
    if not path.exists():
        return load_checkpoint(path)  # raises, naming the file
    return _cached_checkpoint(path)


@per_file_version(maxsize=8)
def _cached_checkpoint(path: Path) -> Checkpoint:
    return load_checkpoint(path)


def load_checkpoint(path: str | Path, fmt: str = CHECKPOINT_FORMAT, what: str = "DeepACO") -> Checkpoint:
    """A heatmap network saved by `save_checkpoint` in format `fmt` (`what` names it in errors)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: {what} checkpoint not found")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises many types for a corrupt file
        raise ValueError(f"{path}: not a readable {what} checkpoint ({error})") from error
    if not isinstance(payload, dict) or payload.get("format") != fmt:
        raise ValueError(f"{path}: not a {what} checkpoint (expected format {fmt!r})")
    model = HeatmapGNN(GNNConfig(**payload["config"]))
    try:
        model.load_state_dict(payload["state_dict"])
    except RuntimeError as error:
        raise ValueError(f"{path}: weights do not match the stored config ({error})") from error
    model.eval()
    return Checkpoint(model=model, path=path, metadata=dict(payload.get("metadata", {})))


def shipped_checkpoints(folder: Path = CHECKPOINT_DIR) -> dict[int, Path]:
    """size -> path of the shipped `<dataset>-<size>.pt` files."""
    found: dict[int, Path] = {}
    for path in sorted(folder.glob("*-*.pt")):
        tail = path.stem.rsplit("-", 1)[-1]
        if tail.isdigit():
            found.setdefault(int(tail), path)
    return found


def nearest_checkpoint(size: int, folder: Path = CHECKPOINT_DIR) -> Path:
    found = shipped_checkpoints(folder)
    if not found:
        raise FileNotFoundError(
            f"{folder}: no DeepACO checkpoint shipped (train one with `olistvrp train --model deepaco`)"
        )
    return found[min(found, key=lambda s: (abs(s - size), s))]
