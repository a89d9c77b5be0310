"""The inputs of the savings heatmap: a sparse graph per instance and what savings already knows about it.

The graph is DeepACO's (`olistvrp.models.deepaco.graph.knn_graph`): each
customer's `k` nearest customers by outgoing cost, plus every depot edge.
The features are unit-free (costs divided by the instance's mean
off-diagonal cost), so road seconds and unit-square distances look alike:

- edge i -> j: c_ij, c_ji and the Clarke-Wright saving s_ij = c_i0 + c_0j - c_ij
  (0 on depot edges), and the rank of j among i's neighbours over k;
- node i: demand / capacity, is-depot, c_0i and c_i0.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from olistvrp.models.deepaco.gnn import GraphBatch, concat_graphs, cost_scale
from olistvrp.models.deepaco.graph import SparseGraph, knn_graph

NODE_FEATURES = 4
EDGE_FEATURES = 4


def unit_free(cost: np.ndarray) -> np.ndarray:
    """The costs over their mean off-diagonal cost, float64."""
    return np.asarray(cost, dtype=np.float64) / cost_scale(cost)


def edge_features(cost: np.ndarray, graph: SparseGraph, *, unit: np.ndarray | None = None) -> np.ndarray:
    """(E, 4) float64 features of the graph's edges (see the module doc); `unit` is `unit_free(cost)` when the
    caller has it."""
    c = unit_free(cost) if unit is None else unit
    src, dst = graph.src, graph.dst
    customers = (src > 0) & (dst > 0)
    saving = np.where(customers, c[src, 0] + c[0, dst] - c[src, dst], 0.0)
    # Rank of dst among src's out-neighbours by cost (0 = nearest); depot edges get 0.
    rank = np.zeros(graph.n_edges)
    sub = c[src[customers], dst[customers]]
    order = np.lexsort((sub, src[customers]))
    first = np.searchsorted(src[customers][order], src[customers][order], side="left")
    ranks = np.empty(order.size)
    ranks[order] = np.arange(order.size) - first
    rank[customers] = ranks / max(graph.k, 1)
    return np.stack([c[src, dst], c[dst, src], saving, rank], axis=1)


def node_features(cost: np.ndarray, demand: np.ndarray, capacity: int, *, unit: np.ndarray | None = None) -> np.ndarray:
    """(n, 4) float64 node features (see the module doc); `unit` as for `edge_features`."""
    c = unit_free(cost) if unit is None else unit
    x = np.zeros((c.shape[0], NODE_FEATURES))
    x[:, 0] = np.asarray(demand, dtype=np.float64) / float(capacity)
    x[0, 1] = 1.0
    x[:, 2] = c[0, :]
    x[:, 3] = c[:, 0]
    return x


def feature_batch(
    costs: Sequence[np.ndarray], demands: Sequence[np.ndarray], capacities: Sequence[int], k: int
) -> tuple[GraphBatch, list[SparseGraph]]:
    """The graphs and features of instances of any sizes, concatenated (node offset per graph).

    `GraphBatch.n` is the largest size; local indices stay per graph, so
    heatmaps are read back per graph with `split_edges`."""
    graphs = [knn_graph(c, k) for c in costs]
    units = [unit_free(c) for c in costs]
    nodes = [node_features(c, d, q, unit=u) for c, d, q, u in zip(costs, demands, capacities, units, strict=True)]
    edges = [edge_features(c, g, unit=u) for c, g, u in zip(costs, graphs, units, strict=True)]
    return concat_graphs(nodes, edges, graphs), graphs


def split_edges(values: np.ndarray, graphs: Sequence[SparseGraph]) -> list[np.ndarray]:
    """Per-graph slices of a concatenated per-edge array."""
    bounds = np.cumsum([0] + [g.n_edges for g in graphs])
    return [values[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def solution_edges(routes: Sequence[Sequence[int]], n: int, symmetric: bool) -> np.ndarray:
    """(n, n) bool: the arcs a solution drives (depot legs included); both directions when `symmetric`
    (a route on a symmetric matrix may be driven either way at the same cost)."""
    used = np.zeros((n, n), dtype=bool)
    for route in routes:
        nodes = [0, *route, 0]
        used[nodes[:-1], nodes[1:]] = True
    if symmetric:
        used |= used.T
    return used
