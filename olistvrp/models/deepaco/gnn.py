"""The heatmap network: an edge-embedding GNN in plain torch (no graph library).

Shape of the network (after the published DeepACO design, written from its
description): node and edge embeddings of width 32, `depth` residual layers
with SiLU and batch norm, where a node aggregates the mean over its outgoing
edges of sigmoid(edge) * (a linear map of the neighbour), and an edge is
updated from itself and both end nodes. A 3-layer MLP with a sigmoid turns
each edge embedding into a heatmap value in (0, 1).

Features (our choices, because our costs are asymmetric road times and not
unit-square distances): edge = (c_ij, c_ji) divided by the instance's mean
off-diagonal cost; node = (demand / capacity, is_depot).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from olistvrp.models.deepaco.graph import SparseGraph


@dataclass(frozen=True)
class GNNConfig:
    width: int = 32
    depth: int = 12
    node_features: int = 2
    edge_features: int = 2

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class GraphBatch:
    """B graphs of n nodes each, concatenated: node b*n + i is node i of graph b."""

    n_graphs: int
    n: int
    node_x: torch.Tensor  # (B*n, node_features) float32
    edge_x: torch.Tensor  # (E_total, edge_features) float32
    src: torch.Tensor  # (E_total,) int64, global node index
    dst: torch.Tensor  # (E_total,) int64
    graph_of_edge: torch.Tensor  # (E_total,) int64
    local_src: torch.Tensor  # (E_total,) int64, index within the graph
    local_dst: torch.Tensor  # (E_total,) int64


def cost_scale(cost: np.ndarray) -> float:
    """Mean off-diagonal cost: makes the features unit-free (seconds, metres, ...)."""
    n = cost.shape[0]
    total = float(np.asarray(cost, dtype=np.float64).sum() - np.trace(cost))
    scale = total / max(n * (n - 1), 1)
    return scale if scale > 0 else 1.0


def build_batch(
    costs: np.ndarray, demands: np.ndarray, capacities: np.ndarray, graphs: list[SparseGraph]
) -> GraphBatch:
    """Features of B same-size instances: costs (B,n,n), demands (B,n), capacities (B,)."""
    costs = np.asarray(costs)
    b, n, _ = costs.shape
    if len(graphs) != b:
        raise ValueError(f"{len(graphs)} graphs for {b} instances")
    node_x = np.zeros((b, n, 2), dtype=np.float64)
    node_x[:, :, 0] = np.asarray(demands, dtype=np.float64) / np.asarray(capacities, dtype=np.float64)[:, None]
    node_x[:, 0, 1] = 1.0
    edge_x = []
    for g, graph in enumerate(graphs):
        if graph.n != n:
            raise ValueError(f"graph {g} has {graph.n} nodes, its cost matrix {n}")
        c = costs[g].astype(np.float64) / cost_scale(costs[g])
        edge_x.append(np.stack([c[graph.src, graph.dst], c[graph.dst, graph.src]], axis=1))
    return concat_graphs(list(node_x), edge_x, graphs)


def concat_graphs(node_x: list[np.ndarray], edge_x: list[np.ndarray], graphs: list[SparseGraph]) -> GraphBatch:
    """One `GraphBatch` of graphs of any sizes with their node and edge features: graph g's nodes follow
    graph g-1's (`n` is the largest size; the local indices stay per graph)."""
    offsets = np.cumsum([0] + [g.n for g in graphs])[:-1]
    cat = np.concatenate
    return GraphBatch(
        n_graphs=len(graphs),
        n=max(g.n for g in graphs),
        node_x=torch.from_numpy(cat(node_x).astype(np.float32)),
        edge_x=torch.from_numpy(cat(edge_x).astype(np.float32)),
        src=torch.from_numpy(cat([g.src + o for g, o in zip(graphs, offsets, strict=True)])),
        dst=torch.from_numpy(cat([g.dst + o for g, o in zip(graphs, offsets, strict=True)])),
        graph_of_edge=torch.from_numpy(cat([np.full(g.n_edges, k, dtype=np.int64) for k, g in enumerate(graphs)])),
        local_src=torch.from_numpy(cat([g.src for g in graphs])),
        local_dst=torch.from_numpy(cat([g.dst for g in graphs])),
    )


def _counts(index: torch.Tensor, size: int, dtype: torch.dtype) -> torch.Tensor:
    """(size, 1): how many entries of `index` name each row, at least 1 (the divisor of `_mean_by_index`)."""
    count = torch.zeros(size, dtype=dtype).index_add_(0, index, torch.ones_like(index, dtype=dtype))
    return count.clamp_min(1.0)[:, None]


def _mean_by_index(values: torch.Tensor, index: torch.Tensor, counts: torch.Tensor) -> torch.Tensor:
    total = torch.zeros((counts.shape[0], values.shape[1]), dtype=values.dtype).index_add_(0, index, values)
    return total / counts


class HeatmapGNN(nn.Module):
    def __init__(self, config: GNNConfig = GNNConfig()):
        super().__init__()
        self.config = config
        w, depth = config.width, config.depth
        self.node_in = nn.Linear(config.node_features, w)
        self.edge_in = nn.Linear(config.edge_features, w)
        self.node_self = nn.ModuleList(nn.Linear(w, w) for _ in range(depth))
        self.node_msg = nn.ModuleList(nn.Linear(w, w) for _ in range(depth))
        self.edge_from_src = nn.ModuleList(nn.Linear(w, w) for _ in range(depth))
        self.edge_from_dst = nn.ModuleList(nn.Linear(w, w) for _ in range(depth))
        self.edge_self = nn.ModuleList(nn.Linear(w, w) for _ in range(depth))
        self.node_norm = nn.ModuleList(nn.BatchNorm1d(w) for _ in range(depth))
        self.edge_norm = nn.ModuleList(nn.BatchNorm1d(w) for _ in range(depth))
        self.head = nn.Sequential(nn.Linear(w, w), nn.SiLU(), nn.Linear(w, w), nn.SiLU(), nn.Linear(w, 1))

    def edge_logits(self, batch: GraphBatch) -> torch.Tensor:
        """(E_total,) pre-sigmoid heatmap values, one per graph edge."""
        act = nn.functional.silu
        h = act(self.node_in(batch.node_x))
        e = act(self.edge_in(batch.edge_x))
        counts = _counts(batch.src, h.shape[0], h.dtype)  # the same for every layer
        # Row gathers by index_select: the same values as x[index], several times faster on the CPU.
        src, dst = batch.src, batch.dst
        for layer in range(self.config.depth):
            message = torch.sigmoid(e) * self.node_msg[layer](h).index_select(0, dst)
            aggregated = _mean_by_index(message, src, counts)
            h_new = h + act(self.node_norm[layer](self.node_self[layer](h) + aggregated))
            e = e + act(
                self.edge_norm[layer](
                    self.edge_self[layer](e)
                    + self.edge_from_src[layer](h).index_select(0, src)
                    + self.edge_from_dst[layer](h).index_select(0, dst)
                )
            )
            h = h_new
        return self.head(e).squeeze(-1)

    def forward(self, batch: GraphBatch) -> torch.Tensor:
        """(B, n, n) heatmaps: sigmoid values on graph edges, exactly 0 elsewhere."""
        return dense_heatmap(torch.sigmoid(self.edge_logits(batch)), batch)


def dense_heatmap(edge_values: torch.Tensor, batch: GraphBatch) -> torch.Tensor:
    """Scatter per-edge values into (B, n, n) zeros (differentiable)."""
    flat = torch.zeros(batch.n_graphs * batch.n * batch.n, dtype=edge_values.dtype)
    index = (batch.graph_of_edge * batch.n + batch.local_src) * batch.n + batch.local_dst
    flat = flat.index_put((index,), edge_values)
    return flat.view(batch.n_graphs, batch.n, batch.n)


def uniform_heatmap(batch: GraphBatch) -> torch.Tensor:
    """The ablation: ones on the same graph edges, so only the learnt values differ."""
    return dense_heatmap(torch.ones(batch.src.shape[0]), batch)
