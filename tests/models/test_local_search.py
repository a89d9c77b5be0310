from __future__ import annotations

import json

import numpy as np
import pytest
import pyvrp
import torch
from pyvrp import search

from olistvrp.core.instance import Solution, check_solution
from olistvrp.core.pyvrp_data import from_pyvrp, problem_data, to_pyvrp
from olistvrp.instances.synthetic import generate
from olistvrp.models.deepaco.ants import AntParams, construct, instance_tensors, log_weights
from olistvrp.models.deepaco.model import heatmaps
from olistvrp.models.local_search import DEEPACO_POLISH, EARLI_POLISH, PolishSearch, SearchParams
from tests.conftest import make_random_instance
from tests.initializers._instances import random_instance


def _ant_solutions(inst, n_ants, seed=0):
    cost, demand, capacity = instance_tensors([inst])
    w = log_weights(heatmaps(None, [inst]), cost, AntParams())
    return construct(w, demand, capacity, n_ants, torch.Generator().manual_seed(seed)).solutions(0)


def _shuffled_within_routes(inst, solution, seed):
    """Same routes and loads, visits reordered: a start that is no local optimum and fits the fleet."""
    rng = np.random.default_rng(seed)
    return Solution(tuple(tuple(int(c) for c in rng.permutation(r)) for r in solution.routes))


# The two searches the presets replace, as they were written before (olistvrp/rl/pyvrp_bridge.py's
# InstanceSearch and olistvrp/models/deepaco/local_search.py's LocalSearch), in raw PyVRP calls:
# stored EARLI and DeepACO results and checkpoints were made with these.
def _search_before(data, seed, k, operators, perturbation):
    neighbours = search.compute_neighbours(data, search.NeighbourhoodParams(num_neighbours=k))
    rng = pyvrp.RandomNumberGenerator(seed=seed)
    if perturbation:
        ls = search.LocalSearch(data, rng, neighbours)
    else:
        ls = search.LocalSearch(data, rng, neighbours, search.PerturbationManager(search.PerturbationParams(0, 0)))
    for op in operators:
        if op.supports(data):
            ls.add_operator(op(data))
    return ls


def _earli_before(inst, seed):
    data = problem_data(inst, inst.fleet, durations=False)
    ls = _search_before(data, seed, min(20, inst.size - 2), search.OPERATORS, True)
    evaluator = pyvrp.CostEvaluator([1_000_000], 0, 0)

    def improve(sol):
        better = ls(to_pyvrp(data, sol), evaluator, exhaustive=True)
        return from_pyvrp(better) if better.is_feasible() else sol

    return improve


def _deepaco_before(inst, seed):
    hgs = (search.Relocate1, search.Relocate2, search.Swap11, search.Swap21, search.Swap22, search.SwapTails)
    n = inst.size
    k = max(1, min(20, n - 2))
    data = problem_data(inst, max(n - 1, 1), durations=False)
    ls = _search_before(data, seed, k, hgs, False)
    fleet_data = problem_data(inst, inst.fleet, durations=False)
    fleet_ls = None
    evaluator = pyvrp.CostEvaluator([float(inst.cost.max()) * n + 1.0], 0.0, 0.0)

    def improve(sol):
        nonlocal fleet_ls
        out = from_pyvrp(ls(to_pyvrp(data, sol), evaluator, exhaustive=True))
        if out.loads(inst).max(initial=0) > inst.capacity:
            out = sol
        if out.n_routes <= inst.fleet:
            return out
        fleet_ls = fleet_ls or _search_before(fleet_data, seed, k, hgs, False)
        routes = sorted((list(r) for r in out.routes), key=lambda r: int(inst.demand[r].sum()))
        while len(routes) > inst.fleet:
            routes = sorted([routes[0] + routes[1]] + routes[2:], key=lambda r: int(inst.demand[r].sum()))
        start = Solution(tuple(tuple(r) for r in routes))
        found = from_pyvrp(fleet_ls(to_pyvrp(fleet_data, start), evaluator, exhaustive=True))
        return None if found.loads(inst).max(initial=0) > inst.capacity else found

    return improve


_CASES = [
    *generate(60, 2, seed=11),
    make_random_instance(40, seed=2, capacity=30),
    random_instance(25, 30, seed=8, fleet_slack=2),
]


@pytest.mark.parametrize("inst", _CASES, ids=lambda i: i.name)
def test_presets_give_the_solutions_the_searches_they_replace_gave(inst):
    for seed in (0, 3):
        ants = _ant_solutions(inst, 6, seed)
        before, now = _deepaco_before(inst, seed), PolishSearch(inst, DEEPACO_POLISH, seed=seed)
        repaired = [now.improve_within_fleet(s) for s in ants]
        assert [before(s) for s in ants] == repaired
        # EARLI polishes starts within the fleet: repaired ants, reordered so that there is work to do.
        starts = [_shuffled_within_routes(inst, s, i) for i, s in enumerate(repaired) if s is not None]
        assert starts, "the check needs at least one start within the fleet"
        before, now = _earli_before(inst, seed), PolishSearch(inst, EARLI_POLISH, seed=seed)
        polished = [now.improve(s) for s in starts]
        assert [before(s) for s in starts] == polished
        assert sum(p.cost(inst) for p in polished) < sum(s.cost(inst) for s in starts)


@pytest.mark.parametrize("params", [EARLI_POLISH, DEEPACO_POLISH], ids=["earli", "deepaco"])
def test_improves_ant_solutions_within_capacity_and_costs_agree_with_pyvrp(params):
    inst = make_random_instance(60, seed=1, capacity=40).replace(fleet=59)
    ls = PolishSearch(inst, params)
    for sol in _ant_solutions(inst, 6):
        better = ls.improve(sol)
        assert check_solution(inst, better, respect_fleet=False) == []
        assert better.cost(inst) <= sol.cost(inst)
        assert ls.to_pyvrp(better).distance() == better.cost(inst)
    singles = Solution(tuple((i,) for i in range(1, inst.size)))
    assert ls.improve(singles).cost(inst) < singles.cost(inst)


def test_non_metric_costs_with_zeros():
    inst = random_instance(25, capacity=30, seed=8)
    ls = PolishSearch(inst, DEEPACO_POLISH)
    for sol in _ant_solutions(inst, 4):
        better = ls.improve(sol)
        assert check_solution(inst, better, respect_fleet=False) == []
        assert better.cost(inst) <= sol.cost(inst)


def test_fleet_repair_meets_a_tight_budget_or_says_none():
    # Synthetic fleets are the lower bound ceil(sum d / Q): ants usually open more routes.
    repaired = 0
    for inst in generate(60, 4, seed=11):
        ls = PolishSearch(inst, DEEPACO_POLISH)
        for sol in _ant_solutions(inst, 5):
            assert sol.n_routes > inst.fleet  # the ants ignore the fleet budget
            out = ls.improve_within_fleet(sol)
            if out is not None:
                assert check_solution(inst, out) == []
                repaired += 1
        assert ls.repairs >= ls.failed_repairs
    assert repaired >= 15  # most starts reach the budget (measured: all but ~1 in 20)


def test_same_seed_same_result():
    inst = make_random_instance(40, seed=2)
    sol = _ant_solutions(inst, 1)[0]
    for params in (EARLI_POLISH, DEEPACO_POLISH):
        inst_p = inst.replace(fleet=inst.size - 1)
        assert PolishSearch(inst_p, params, seed=3).improve(sol) == PolishSearch(inst_p, params, seed=3).improve(sol)


def test_tiny_instances():
    for size in (2, 3):
        inst = make_random_instance(size, seed=1)
        sol = Solution(tuple((i,) for i in range(1, size)))
        for params in (EARLI_POLISH, DEEPACO_POLISH):
            assert check_solution(inst, PolishSearch(inst, params).improve(sol), respect_fleet=False) == []


def test_presets_record_their_parameters_and_bad_ones_are_refused():
    assert json.loads(json.dumps(EARLI_POLISH.record())) == {
        "operators": "all",
        "neighbours": 20,
        "perturbation": True,
        "load_penalty": 1_000_000,
        "vehicles": "fleet",
    }
    assert DEEPACO_POLISH.record()["operators"] == "hgs" and DEEPACO_POLISH.record()["load_penalty"] == "max_cost_x_n"
    with pytest.raises(ValueError, match="operators"):
        SearchParams(operators="some")
    with pytest.raises(ValueError, match="load_penalty"):
        SearchParams(load_penalty="huge")
    with pytest.raises(ValueError, match="vehicles"):
        SearchParams(vehicles="two")
    with pytest.raises(ValueError, match="neighbours"):
        SearchParams(neighbours=0)
