"""The sparse graph DeepACO's GNN runs on: k nearest neighbours plus all depot edges."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SparseGraph:
    """Directed edges `src[e] -> dst[e]` over `n` nodes (node 0 the depot).

    Each customer points to its `k` nearest customers by outgoing cost, and
    the depot is joined to every customer in both directions. Edges are
    sorted by (src, dst) and unique, so the graph of a matrix is one array.
    """

    n: int
    k: int
    src: np.ndarray  # (E,) int64
    dst: np.ndarray  # (E,) int64

    @property
    def n_edges(self) -> int:
        return int(self.src.shape[0])

    def dense_mask(self) -> np.ndarray:
        """(n, n) bool: True exactly on graph edges."""
        mask = np.zeros((self.n, self.n), dtype=bool)
        mask[self.src, self.dst] = True
        return mask


def default_k(n: int, *, training: bool) -> int:
    """The reference's neighbour count: n/10 in training, n/5 at test (at least 4)."""
    return max(n // (10 if training else 5), 4)


def knn_graph(cost: np.ndarray, k: int) -> SparseGraph:
    """Sparse graph of an (n, n) cost matrix; ties broken by node index."""
    cost = np.asarray(cost)
    if cost.ndim != 2 or cost.shape[0] != cost.shape[1]:
        raise ValueError(f"cost must be a square matrix, got shape {cost.shape}")
    n = cost.shape[0]
    if n < 2:
        raise ValueError(f"a graph needs the depot and at least one customer, got {n} node(s)")
    if k < 1:
        raise ValueError(f"k must be positive, got {k}")
    n_cust = n - 1
    k_eff = min(k, n_cust - 1)
    customers = np.arange(1, n)
    parts_src = [np.zeros(n_cust, np.int64), customers]
    parts_dst = [customers, np.zeros(n_cust, np.int64)]
    if k_eff > 0:
        sub = cost[1:, 1:].astype(np.float64, copy=True)
        # A customer is not its own neighbour; the depot edges come separately.
        np.fill_diagonal(sub, np.inf)
        # The k smallest per row, ties at the k-th value by index (the first k of a stable argsort,
        # in a partition's time: a full sort was most of the graph's cost at N=500).
        kth = np.partition(sub, k_eff - 1, axis=1)[:, k_eff - 1 : k_eff]
        tied = sub == kth
        need = k_eff - (sub < kth).sum(axis=1, keepdims=True)
        rows, cols = np.nonzero((sub < kth) | (tied & (np.cumsum(tied, axis=1) <= need)))
        parts_src.append(rows + 1)
        parts_dst.append(cols + 1)
    src = np.concatenate(parts_src)
    dst = np.concatenate(parts_dst)
    keys = np.unique(src * n + dst)
    return SparseGraph(n=n, k=k_eff, src=(keys // n).astype(np.int64), dst=(keys % n).astype(np.int64))
