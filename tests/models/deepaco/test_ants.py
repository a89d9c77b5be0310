from __future__ import annotations

import numpy as np
import pytest
import torch

from olistvrp.core.instance import Solution, check_solution
from olistvrp.models.deepaco.ants import (
    AntParams,
    construct,
    instance_tensors,
    log_weights,
    tour_costs,
    update_pheromone,
)
from olistvrp.models.deepaco.model import heatmaps
from tests.conftest import make_random_instance
from tests.initializers._instances import random_instance


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ants_produce_feasible_solutions_with_matching_costs(seed):
    # Non-metric integer costs with zeros, tight random capacities.
    insts = [random_instance(18, capacity=12 + 5 * s, seed=10 * seed + s) for s in range(3)]
    cost, demand, capacity = instance_tensors(insts)
    weights = log_weights(heatmaps(None, insts, k=4), cost, AntParams(1.0, 2.0))
    ants = construct(weights, demand, capacity, 16, torch.Generator().manual_seed(seed))
    costs = tour_costs(np.stack([i.cost for i in insts]), ants.tours)
    for b, inst in enumerate(insts):
        for a, sol in enumerate(ants.solutions(b)):
            assert check_solution(inst, sol, respect_fleet=False) == []
            assert sol.cost(inst) == costs[b, a]
    assert torch.all(torch.isfinite(ants.log_prob)) and torch.all(ants.log_prob <= 0)


def test_same_seed_same_tours_other_seed_other_tours():
    inst = make_random_instance(30, seed=4)
    cost, demand, capacity = instance_tensors([inst])
    w = log_weights(heatmaps(None, [inst]), cost, AntParams())
    run = lambda s: construct(w, demand, capacity, 8, torch.Generator().manual_seed(s)).tours  # noqa: E731
    assert np.array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_log_prob_is_differentiable_in_the_heatmap():
    inst = make_random_instance(12, seed=5)
    cost, demand, capacity = instance_tensors([inst])
    heat = heatmaps(None, [inst], k=4).clone().requires_grad_(True)
    ants = construct(log_weights(heat, cost, AntParams()), demand, capacity, 4, torch.Generator().manual_seed(0))
    ants.log_prob.sum().backward()
    assert heat.grad is not None and torch.count_nonzero(heat.grad) > 0


def test_strong_heatmap_is_followed():
    inst = make_random_instance(10, seed=6, capacity=1000)
    order = [0, 4, 2, 9, 1, 7, 3, 8, 5, 6, 0]
    heat = torch.full((1, 10, 10), 1e-6)
    for i, j in zip(order[:-1], order[1:], strict=False):
        heat[0, i, j] = 1.0
    cost, demand, capacity = instance_tensors([inst])
    ants = construct(
        log_weights(heat, cost, AntParams(alpha=5.0, beta=0.0)), demand, capacity, 5, torch.Generator().manual_seed(0)
    )
    assert all(s == Solution.from_giant_tour(order) for s in ants.solutions(0))


def test_impossible_demand_is_reported():
    cost = torch.ones((1, 3, 3))
    with pytest.raises(ValueError, match="exceeds the capacity"):
        construct(cost, torch.tensor([[0, 5, 1]]), torch.tensor([4]), 2, torch.Generator())


def test_pheromone_evaporates_deposits_on_solution_edges_and_stays_bounded():
    tau = np.ones((4, 4))
    sol = Solution(((1, 2), (3,)))
    new = update_pheromone(tau, [sol], [10.0], rho=0.5, reference_cost=10.0, bounds=(0.1, 5.0))
    on = {(0, 1), (1, 2), (2, 0), (0, 3), (3, 0)}
    for i in range(4):
        for j in range(4):
            assert new[i, j] == pytest.approx(1.5 if (i, j) in on else 0.5)
    for _ in range(50):
        new = update_pheromone(new, [], [], rho=0.5, reference_cost=1.0, bounds=(0.1, 5.0))
    assert new.min() == pytest.approx(0.1)
    with pytest.raises(ValueError, match="rho"):
        update_pheromone(tau, [], [], rho=0.0, reference_cost=1.0)
