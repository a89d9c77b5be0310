import numpy as np
import pytest

from olistvrp.fleet import (
    first_fit_decreasing_batch, fleet_budget, fleet_budgets, lower_bound, martello_toth_l2,
)
from olistvrp.instance import Instance, Solution, check_solution


def _nodes(demands):
    return np.array([0, *demands], dtype=np.int64)


def _assert_valid_packing(demand, capacity, fb):
    assert len(fb.packing) == fb.fleet
    items = sorted(i for b in fb.packing for i in b)
    assert items == list(range(1, len(demand)))  # every customer exactly once
    for b in fb.packing:
        assert demand[list(b)].sum() <= capacity
    # The packing is a feasible CVRP solution within the budget.
    inst = Instance(name="t", cost=np.ones((len(demand), len(demand)), dtype=np.int64) - np.eye(len(demand), dtype=np.int64),
                    demand=demand, capacity=capacity, fleet=fb.fleet, x=np.zeros(len(demand)), y=np.zeros(len(demand)))
    assert check_solution(inst, Solution(fb.packing)) == []


def test_ffd_equal_to_bound_is_proven():
    demand = _nodes([5, 5, 5, 5])
    fb = fleet_budget(demand, 10)
    assert (fb.fleet, fb.lower_bound, fb.method, fb.proven_minimal) == (2, 2, "ffd = lower bound", True)
    _assert_valid_packing(demand, 10, fb)


def test_ffd_worse_than_bound_is_solved_exactly():
    # FFD packs [5,5] [4,4] [3,3,3] [3] = 4 bins; [5,5] [4,3,3] [4,3,3] = 3 = ceil(30/10).
    demand = _nodes([3, 5, 3, 4, 3, 5, 3, 4])
    bins, _ = first_fit_decreasing_batch(demand[None], np.array([10]))
    assert bins[0] == 4
    assert lower_bound(demand, 10) == 3 and martello_toth_l2(demand, 10) == 3
    fb = fleet_budget(demand, 10)
    assert fb.ffd == 4 and fb.fleet == 3
    assert fb.method == "milp" and fb.proven_minimal
    _assert_valid_packing(demand, 10, fb)


def test_milp_proves_smaller_fleets_infeasible():
    # Five items of 4 with Q=10: volume fits 2 bins (L1 = L2 = 2) but a bin holds
    # only two items, so 3 bins are needed: FFD finds 3, the MILP proves 2 impossible.
    demand = _nodes([4, 4, 4, 4, 4])
    assert martello_toth_l2(demand, 10) == 2
    fb = fleet_budget(demand, 10)
    assert fb.lower_bound == 2 and fb.ffd == 3 and fb.fleet == 3
    assert fb.method == "ffd (milp proved smaller K infeasible)" and fb.proven_minimal
    _assert_valid_packing(demand, 10, fb)


def test_l2_bound_proves_ffd():
    # 6,6,6 each need a bin; the 5s pair up: L2 = 5 = FFD although L1 = 4.
    demand = _nodes([6, 6, 6, 5, 5, 5])
    fb = fleet_budget(demand, 10)
    assert (fb.lower_bound, fb.ffd, fb.fleet, fb.method) == (4, 5, 5, "ffd = L2 bound")


def test_l2_bound_catches_large_items():
    # Three items above Q/2 need three bins although the volume fits in two.
    demand = _nodes([6, 6, 6])
    assert lower_bound(demand, 10) == 2
    fb = fleet_budget(demand, 10)
    assert fb.fleet == 3 and fb.method == "ffd = L2 bound"


def test_no_exact_search_says_so():
    demand = _nodes([3, 5, 3, 4, 3, 5, 3, 4])
    fb = fleet_budget(demand, 10, exact=False)
    assert fb.fleet == 4 and fb.method == "ffd (no exact search)" and not fb.proven_minimal


def test_limits_hit_are_reported_and_ffd_kept():
    demand = _nodes([3, 5, 3, 4, 3, 5, 3, 4])
    fb = fleet_budget(demand, 10, node_limit=0, time_cap_s=1e-6)
    # Either HiGHS solved it in presolve (milp) or it hit the limit and kept FFD, saying so.
    if fb.method.startswith("ffd"):
        assert fb.fleet == 4 and not fb.proven_minimal
        assert fb.method.startswith("ffd (milp timed out: K=3 hit the time cap") or fb.method.startswith(
            "ffd (milp node limit: K=3 hit the node limit")
    else:
        assert fb.fleet == 3
    _assert_valid_packing(demand, 10, fb)


def test_random_batches_valid_and_at_least_bound():
    rng = np.random.default_rng(3)
    demand = rng.integers(1, 100_001, size=(40, 12))
    demand[:, 0] = 0
    budgets = fleet_budgets(demand, np.full(40, 160_000))
    for row, fb in zip(demand, budgets):
        assert fb.fleet >= fb.lower_bound == lower_bound(row, 160_000)
        assert fb.fleet <= fb.ffd
        _assert_valid_packing(row, 160_000, fb)


def test_demand_above_capacity_rejected():
    with pytest.raises(ValueError, match="exceeds capacity"):
        fleet_budget(_nodes([11]), 10)
