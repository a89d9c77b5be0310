import numpy as np
import pytest
import torch

from olistvrp.initializers import get_initializer, verify_result
from olistvrp.initializers.heat_savings import construct, guided_savings, heat_savings_initializer, warm_up
from olistvrp.initializers.savings import savings_initializer
from olistvrp.models.deepaco.gnn import GNNConfig, HeatmapGNN
from olistvrp.models.heatmap import model as heatmap_model
from olistvrp.models.heatmap.features import EDGE_FEATURES, NODE_FEATURES
from tests.conftest import make_random_instance


@pytest.fixture
def checkpoint(tmp_path):
    torch.manual_seed(0)
    net = HeatmapGNN(GNNConfig(width=8, depth=2, node_features=NODE_FEATURES, edge_features=EDGE_FEATURES))
    path = tmp_path / "heat.pt"
    heatmap_model.save(path, net, beta=0.1, k=5, floor=heatmap_model.FLOOR, metadata={"note": "untrained"})
    return path


def test_beta_zero_is_the_plain_savings_matrix():
    from olistvrp.initializers.savings import savings_matrix

    inst = make_random_instance(20, seed=5)
    parts = guided_savings(inst.cost, np.full((20, 20), 0.5), beta=0.0)
    for lam in (1.0, 1.17):
        assert np.array_equal(parts.matrix(lam), savings_matrix(inst.cost, lam))


def test_beta_zero_is_plain_savings(checkpoint):
    inst = make_random_instance(30, seed=1, capacity=40)
    guided = heat_savings_initializer(inst, 6, seed=4, checkpoint=checkpoint, beta=0.0)
    plain = savings_initializer(inst, 6, seed=4)
    assert [s.routes for s in guided.solutions] == [s.routes for s in plain.solutions]


def test_a_strong_heatmap_merges_only_along_its_edges():
    inst = make_random_instance(25, seed=2, capacity=30, asymmetric=False)
    target = savings_initializer(inst, 1, seed=0).solutions[0]
    hot = np.zeros((inst.size, inst.size), dtype=bool)
    for route in target.routes:
        nodes = [0, *route, 0]
        hot[nodes[:-1], nodes[1:]] = True
    heat = np.where(hot, 0.999, 1e-4)
    # Reversed routes: the saving of i -> j no longer matches, so the heat alone decides.
    got = construct(inst, guided_savings(inst.cost, heat.T.copy(), beta=50.0))
    for route in got.routes:
        for i, j in zip(route[:-1], route[1:], strict=False):
            assert hot.T[i, j], f"merged {i} -> {j}, an edge the heatmap gives no heat"


def test_the_initializer_runs_charges_the_network_and_names_its_checkpoint(checkpoint):
    inst = make_random_instance(40, seed=3, capacity=40).replace(fleet=40)
    res = heat_savings_initializer(inst, 5, seed=1, checkpoint=checkpoint)
    verify_result(inst, res)
    assert res.name == "heat-savings" and res.fallback is None and 1 <= res.n_solutions <= 5
    assert res.extra["beta"] == 0.1 and res.extra["k"] == 5
    assert 0 < res.extra["network_s"] <= res.wall_s
    assert res.extra["checkpoint_name"] == "heat.pt" and len(res.extra["checkpoint_sha256"]) == 64
    again = heat_savings_initializer(inst, 5, seed=1, checkpoint=checkpoint)
    assert [s.routes for s in again.solutions] == [s.routes for s in res.solutions]


def test_a_missing_checkpoint_is_named(tmp_path):
    inst = make_random_instance(10, seed=4)
    with pytest.raises(FileNotFoundError, match="nothere.pt"):
        heat_savings_initializer(inst, 2, checkpoint=tmp_path / "nothere.pt")
    warm_up([inst], tmp_path / "nothere.pt")  # the call says so; the warm-up just skips


def test_registered():
    assert get_initializer("heat-savings") is heat_savings_initializer


def test_the_shipped_checkpoints_load():
    for path in heatmap_model.SHIPPED_BY_KIND.values():
        loaded = heatmap_model.load(path)
        assert loaded.beta >= 0 and loaded.k >= 1 and "beta_fit" in loaded.metadata


def test_the_default_model_follows_the_instance_kind():
    from olistvrp import load

    synthetic = make_random_instance(12, seed=2)
    road = load("sample-roads-50")[0]
    for inst, kind in ((synthetic, "synthetic"), (road, "road")):
        res = heat_savings_initializer(inst, 2)
        assert res.extra["checkpoint_name"] == heatmap_model.SHIPPED_BY_KIND[kind].name
