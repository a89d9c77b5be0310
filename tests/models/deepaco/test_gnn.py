from __future__ import annotations

import numpy as np
import torch

from olistvrp.models.deepaco.gnn import GNNConfig, uniform_heatmap
from olistvrp.models.deepaco.graph import knn_graph
from olistvrp.models.deepaco.model import graph_batch, heatmaps
from olistvrp.models.deepaco.train import init_model
from tests.conftest import make_random_instance


def _arrays(instances):
    return (
        np.stack([i.cost for i in instances]),
        np.stack([i.demand for i in instances]),
        np.array([i.capacity for i in instances]),
    )


def test_heatmap_is_dense_with_values_exactly_on_graph_edges():
    insts = [make_random_instance(25, seed=s) for s in range(3)]
    model = init_model(GNNConfig(depth=3), seed=0)
    batch = graph_batch(*_arrays(insts), k=4)
    heat = model(batch)
    assert heat.shape == (3, 25, 25)
    for b, inst in enumerate(insts):
        mask = knn_graph(inst.cost, 4).dense_mask()
        h = heat[b].detach().numpy()
        assert np.array_equal(h != 0, mask)
        assert np.all((h[mask] > 0) & (h[mask] < 1))
    assert np.array_equal(uniform_heatmap(batch)[0].numpy() != 0, knn_graph(insts[0].cost, 4).dense_mask())


def test_eval_heatmap_of_an_instance_does_not_depend_on_its_batch():
    insts = [make_random_instance(20, seed=s) for s in range(2)]
    model = init_model(GNNConfig(depth=2), seed=1)
    alone = heatmaps(model, insts[:1], k=4)[0]
    together = heatmaps(model, insts, k=4)[0]
    assert torch.allclose(alone, together, atol=1e-6)


def test_same_seed_same_weights_and_global_rng_untouched():
    before = torch.random.get_rng_state()
    a, b = init_model(GNNConfig(depth=2), 7), init_model(GNNConfig(depth=2), 7)
    assert torch.equal(torch.random.get_rng_state(), before)
    for (ka, va), (kb, vb) in zip(a.state_dict().items(), b.state_dict().items(), strict=False):
        assert ka == kb and torch.equal(va, vb)
    c = init_model(GNNConfig(depth=2), 8)
    assert not torch.equal(a.head[0].weight, c.head[0].weight)


def test_cost_units_do_not_change_the_features():
    inst = make_random_instance(15, seed=2)
    model = init_model(GNNConfig(depth=2), seed=0).eval()
    c, d, q = _arrays([inst])
    with torch.no_grad():
        h1 = model(graph_batch(c, d, q, k=4))
        h2 = model(graph_batch(c * 60, d, q, k=4))
    assert torch.allclose(h1, h2, atol=1e-5)
