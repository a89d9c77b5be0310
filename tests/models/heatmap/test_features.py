import numpy as np

from olistvrp.models.deepaco.gnn import cost_scale
from olistvrp.models.deepaco.graph import knn_graph
from olistvrp.models.heatmap.features import (
    EDGE_FEATURES,
    NODE_FEATURES,
    edge_features,
    feature_batch,
    node_features,
    solution_edges,
    split_edges,
)
from tests.conftest import make_random_instance


def test_edge_features_hold_costs_the_saving_and_the_neighbour_rank():
    inst = make_random_instance(15, seed=1)
    graph = knn_graph(inst.cost, 4)
    x = edge_features(inst.cost, graph)
    assert x.shape == (graph.n_edges, EDGE_FEATURES)
    c = inst.cost / cost_scale(inst.cost)
    for e in range(graph.n_edges):
        i, j = graph.src[e], graph.dst[e]
        assert np.isclose(x[e, 0], c[i, j]) and np.isclose(x[e, 1], c[j, i])
        assert np.isclose(x[e, 2], c[i, 0] + c[0, j] - c[i, j] if i and j else 0.0)
    # Ranks: each customer's out-neighbours by increasing cost get 0, 1/k, 2/k, ...
    for i in range(1, inst.size):
        mine = (graph.src == i) & (graph.dst > 0)
        by_cost = np.argsort(inst.cost[i, graph.dst[mine]], kind="stable")
        assert np.allclose(np.sort(x[mine, 3]), np.arange(mine.sum()) / 4)
        assert np.allclose(x[mine, 3][by_cost], np.arange(mine.sum()) / 4)


def test_node_features():
    inst = make_random_instance(10, seed=2)
    x = node_features(inst.cost, inst.demand, inst.capacity)
    assert x.shape == (10, NODE_FEATURES)
    assert np.allclose(x[:, 0], inst.demand / inst.capacity) and x[0, 1] == 1 and x[1:, 1].sum() == 0


def test_a_batch_of_mixed_sizes_splits_back_per_graph():
    a, b = make_random_instance(12, seed=3), make_random_instance(20, seed=4)
    batch, graphs = feature_batch([a.cost, b.cost], [a.demand, b.demand], [a.capacity, b.capacity], 5)
    assert batch.node_x.shape == (32, NODE_FEATURES) and batch.n == 20
    assert int(batch.src.max()) == 31 and int(batch.src[: graphs[0].n_edges].max()) <= 11
    parts = split_edges(np.arange(batch.edge_x.shape[0]), graphs)
    assert [len(p) for p in parts] == [g.n_edges for g in graphs]


def test_solution_edges_directed_or_both_ways():
    used = solution_edges([(1, 2), (3,)], 4, symmetric=False)
    assert {tuple(e) for e in np.argwhere(used)} == {(0, 1), (1, 2), (2, 0), (0, 3), (3, 0)}
    both = solution_edges([(1, 2), (3,)], 4, symmetric=True)
    assert both[2, 1] and both[1, 0] and (both == both.T).all()
