from __future__ import annotations

import numpy as np
import pytest

from olistvrp.models.deepaco.graph import default_k, knn_graph
from tests.initializers._instances import random_instance


def test_knn_edges_match_brute_force_and_depot_edges_go_both_ways():
    inst = random_instance(30, 20, seed=3)
    graph = knn_graph(inst.cost, 5)
    edges = set(zip(graph.src.tolist(), graph.dst.tolist(), strict=False))
    for i in range(1, inst.size):
        others = [j for j in range(1, inst.size) if j != i]
        by_cost = sorted(others, key=lambda j: (inst.cost[i, j], j))[:5]
        assert {j for (s, j) in edges if s == i and j != 0} == set(by_cost)
        assert (0, i) in edges and (i, 0) in edges
    assert all(s != d for s, d in edges)
    assert graph.n_edges == len(edges) == 2 * 29 + 29 * 5
    assert np.array_equal(graph.dense_mask().sum(), graph.n_edges)


def test_ties_at_the_kth_cost_go_to_the_smaller_index():
    rng = np.random.default_rng(5)
    for n, k in ((12, 3), (40, 10), (60, 7)):
        cost = rng.integers(0, 4, (n, n))  # few distinct values: many ties at the k-th
        graph = knn_graph(cost, k)
        edges = set(zip(graph.src.tolist(), graph.dst.tolist(), strict=True))
        for i in range(1, n):
            others = [j for j in range(1, n) if j != i]
            expected = set(sorted(others, key=lambda j: (cost[i, j], j))[:k])
            assert {j for (s, j) in edges if s == i and j != 0} == expected


def test_k_larger_than_customers_is_capped_and_tiny_graphs_work():
    cost = np.array([[0, 3, 4], [3, 0, 5], [4, 5, 0]])
    graph = knn_graph(cost, 10)
    assert graph.k == 1
    assert set(zip(graph.src.tolist(), graph.dst.tolist(), strict=False)) == {
        (0, 1),
        (0, 2),
        (1, 0),
        (2, 0),
        (1, 2),
        (2, 1),
    }
    single = knn_graph(np.array([[0, 1], [1, 0]]), 3)
    assert set(zip(single.src.tolist(), single.dst.tolist(), strict=False)) == {(0, 1), (1, 0)}


def test_bad_input_is_rejected_with_a_reason():
    with pytest.raises(ValueError, match="square"):
        knn_graph(np.zeros((3, 4)), 2)
    with pytest.raises(ValueError, match="k must be positive"):
        knn_graph(np.zeros((3, 3)), 0)


def test_default_k_follows_the_reference():
    assert default_k(100, training=True) == 10
    assert default_k(100, training=False) == 20
    assert default_k(20, training=True) == 4
