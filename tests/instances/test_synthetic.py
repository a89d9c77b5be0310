import numpy as np
import pytest

from olistvrp.core.instance import Solution
from olistvrp.instances import synthetic


def test_paper_settings_n100():
    insts = synthetic.generate(100, 20, seed=0)
    for inst in insts:
        assert inst.size == 100 and inst.capacity == 50
        assert inst.demand[0] == 0 and inst.demand[1:].min() >= 1 and inst.demand.max() <= 9
        assert np.all((inst.x >= 0) & (inst.x <= 1) & (inst.y >= 0) & (inst.y <= 1))
        assert inst.cost_unit == "1e-4 unit" and inst.city == "synthetic"
        assert inst.fleet >= inst.fleet_lower_bound
    xy = insts[0].coords
    assert insts[0].cost[1, 2] == round(1e4 * float(np.hypot(*(xy[1] - xy[2]))))
    np.testing.assert_array_equal(insts[0].cost, insts[0].cost.T)


def test_capacity_varies_40_to_80_above_150_nodes():
    caps = np.array([i.capacity for i in synthetic.generate(200, 64, seed=1, exact_fleet=False)])
    assert caps.min() >= 40 and caps.max() <= 80 and len(set(caps.tolist())) > 10
    assert {i.capacity for i in synthetic.generate(150, 3, seed=1)} == {50}


def test_same_seed_same_instances_different_seed_differs():
    a = synthetic.generate(50, 4, seed=7)
    b = synthetic.generate(50, 4, seed=7)
    c = synthetic.generate(50, 4, seed=8)
    assert a == b
    assert a[0] != c[0]


def test_distortion_keeps_demands_and_depot_moves_customers():
    plain = synthetic.generate(60, 2, seed=3)
    warped = synthetic.generate(60, 2, seed=3, distortion="barrel", alpha=0.4)
    for p, w in zip(plain, warped, strict=False):
        np.testing.assert_array_equal(p.demand, w.demand)
        assert (p.x[0], p.y[0]) == (w.x[0], w.y[0])
        assert not np.allclose(p.x[1:], w.x[1:])
        assert w.provenance["distortion"] == "barrel" and w.name.startswith("synthetic-barrel0.4-test-n60-")


def test_sample_batch_for_training():
    batch = synthetic.sample_batch(30, 16, np.random.default_rng(0))
    assert batch.cost.shape == (16, 30, 30) and batch.xy.shape == (16, 30, 2)
    assert np.all(batch.capacity == 50) and np.all(batch.demand[:, 0] == 0)
    with pytest.raises(TypeError):
        synthetic.sample_batch(30, 2, 0)


def test_fleet_packing_is_a_feasible_solution():
    from olistvrp.instances.fleet import fleet_budget

    inst = synthetic.generate(100, 1, seed=11)[0]
    fb = fleet_budget(inst.demand, inst.capacity)
    assert fb.fleet == inst.fleet
    assert Solution(fb.packing).is_feasible(inst)


def test_sizes_and_splits_with_one_seed_are_independent():
    a = synthetic.generate(100, 1, seed=1)[0]
    b = synthetic.generate(200, 1, seed=1)[0]
    c = synthetic.generate(100, 1, seed=1, split="train")[0]
    assert not np.allclose(a.coords[:10], b.coords[:10])
    assert not np.allclose(a.coords, c.coords)
