import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from olistvrp.core.instance import Instance, Solution, check_solution
from olistvrp.instances.fleet import (
    first_fit_decreasing_batch,
    fleet_budget,
    fleet_budgets,
    lower_bound,
    martello_toth_l2,
)


def _nodes(demands):
    return np.array([0, *demands], dtype=np.int64)


def _assert_valid_packing(demand, capacity, fb):
    assert len(fb.packing) == fb.fleet
    items = sorted(i for b in fb.packing for i in b)
    assert items == list(range(1, len(demand)))  # every customer exactly once
    for b in fb.packing:
        assert demand[list(b)].sum() <= capacity
    # The packing is a feasible CVRP solution within the budget.
    inst = Instance(
        name="t",
        cost=np.ones((len(demand), len(demand)), dtype=np.int64) - np.eye(len(demand), dtype=np.int64),
        demand=demand,
        capacity=capacity,
        fleet=fb.fleet,
        x=np.zeros(len(demand)),
        y=np.zeros(len(demand)),
    )
    assert check_solution(inst, Solution(fb.packing)) == []


def test_ffd_equal_to_bound_is_proven():
    demand = _nodes([5, 5, 5, 5])
    fb = fleet_budget(demand, 10)
    assert (fb.fleet, fb.lower_bound, fb.method, fb.proven_minimal) == (2, 2, "ffd = lower bound", True)
    _assert_valid_packing(demand, 10, fb)


@pytest.mark.parametrize("exact", ["bnb", "milp"])
def test_ffd_worse_than_bound_is_solved_exactly(exact):
    # FFD packs [5,5] [4,4] [3,3,3] [3] = 4 bins; [5,5] [4,3,3] [4,3,3] = 3 = ceil(30/10).
    demand = _nodes([3, 5, 3, 4, 3, 5, 3, 4])
    bins, _ = first_fit_decreasing_batch(demand[None], np.array([10]))
    assert bins[0] == 4
    assert lower_bound(demand, 10) == 3 and martello_toth_l2(demand, 10) == 3
    fb = fleet_budget(demand, 10, exact=exact)
    assert fb.ffd == 4 and fb.fleet == 3
    assert fb.method == exact and fb.proven_minimal
    _assert_valid_packing(demand, 10, fb)


@pytest.mark.parametrize("exact", ["bnb", "milp"])
def test_exact_search_proves_smaller_fleets_infeasible(exact):
    # Five items of 4 with Q=10: volume fits 2 bins (L1 = L2 = 2) but a bin holds
    # only two items, so 3 bins are needed: FFD finds 3, the MILP proves 2 impossible.
    demand = _nodes([4, 4, 4, 4, 4])
    assert martello_toth_l2(demand, 10) == 2
    fb = fleet_budget(demand, 10, exact=exact)
    assert fb.lower_bound == 2 and fb.ffd == 3 and fb.fleet == 3
    assert fb.method == f"ffd ({exact} proved smaller K infeasible)" and fb.proven_minimal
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


def test_node_limit_is_reported_and_ffd_kept():
    demand = _nodes([3, 5, 3, 4, 3, 5, 3, 4])
    fb = fleet_budget(demand, 10, node_limit=3)
    assert fb.fleet == 4 and not fb.proven_minimal
    assert fb.method == "ffd (bnb node limit: K=3 hit the node limit)"
    _assert_valid_packing(demand, 10, fb)


def test_milp_time_cap_is_reported():
    demand = _nodes([3, 5, 3, 4, 3, 5, 3, 4])
    fb = fleet_budget(demand, 10, exact="milp", time_cap_s=1e-9)
    # HiGHS may still solve this tiny case in presolve; otherwise the cap must be named.
    assert fb.method in {"milp", "ffd (milp timed out: K=3 hit the time cap)"}
    _assert_valid_packing(demand, 10, fb)


def test_bnb_agrees_with_milp_on_random_hard_cases():
    # Items of 25..59 in bins of 100: FFD often misses the bound here.
    rng = np.random.default_rng(11)
    searched = 0
    for _ in range(25):
        demand = _nodes(rng.integers(25, 60, size=16))
        fb = fleet_budget(demand, 100)
        if fb.ffd == fb.lower_bound:
            continue
        searched += 1
        ref = fleet_budget(demand, 100, exact="milp")
        assert fb.fleet == ref.fleet and fb.proven_minimal and ref.proven_minimal
        _assert_valid_packing(demand, 100, fb)
    assert searched >= 3


def test_unknown_exact_method_rejected():
    with pytest.raises(ValueError, match="exact search must be one of"):
        fleet_budget(_nodes([1]), 10, exact="cplex")


def test_random_batches_valid_and_at_least_bound():
    rng = np.random.default_rng(3)
    demand = rng.integers(1, 100_001, size=(40, 12))
    demand[:, 0] = 0
    budgets = fleet_budgets(demand, np.full(40, 160_000))
    for row, fb in zip(demand, budgets, strict=False):
        assert fb.fleet >= fb.lower_bound == lower_bound(row, 160_000)
        assert fb.fleet <= fb.ffd
        _assert_valid_packing(row, 160_000, fb)


def test_demand_above_capacity_rejected():
    with pytest.raises(ValueError, match="exceeds capacity"):
        fleet_budget(_nodes([11]), 10)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(1, 40), min_size=1, max_size=12), st.integers(40, 60))
def test_property_budget_is_minimal_and_packing_valid(items, capacity):
    demand = _nodes(items)
    fb = fleet_budget(demand, capacity)
    _assert_valid_packing(demand, capacity, fb)
    assert fb.lower_bound <= fb.fleet <= fb.ffd
    assert fb.proven_minimal  # tiny cases never hit the node limit
    # Minimality: a brute-force check that fleet - 1 bins cannot hold the items.
    if fb.fleet > fb.lower_bound:
        assert not _fits(sorted(items, reverse=True), [capacity] * (fb.fleet - 1))


def _fits(items, residual):
    if not items:
        return True
    head, rest = items[0], items[1:]
    tried = set()
    for b, r in enumerate(residual):
        if r >= head and r not in tried:
            tried.add(r)
            residual[b] -= head
            if _fits(rest, residual):
                residual[b] += head
                return True
            residual[b] += head
    return False
