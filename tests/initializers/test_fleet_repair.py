from __future__ import annotations

from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from olistvrp.core.instance import Instance, Solution, check_solution
from olistvrp.initializers.fleet_repair import repair_fleet
from tests.initializers._instances import instances, random_instance


def singletons(instance) -> Solution:
    return Solution(tuple((c,) for c in range(1, instance.size)))


@settings(max_examples=60, deadline=None)
@given(instances(min_size=3, max_size=30))
def test_repair_keeps_customers_and_capacity(instance):
    solution = singletons(instance)
    repaired, info = repair_fleet(instance, solution)
    assert check_solution(instance, repaired, respect_fleet=False) == []
    assert info["needed"] == (solution.n_routes > instance.fleet)
    assert info["routes_before"] == solution.n_routes and info["routes_after"] == repaired.n_routes
    if not info["needed"]:
        assert info["succeeded"] is None and repaired == solution
    elif info["succeeded"]:
        assert repaired.n_routes <= instance.fleet
        assert info["cost_after"] == repaired.cost(instance)
    else:
        assert repaired == solution  # a failed repair hands back the construction unchanged


@settings(max_examples=40, deadline=None)
@given(st.integers(3, 30), st.integers(0, 2**32 - 1))
def test_repair_succeeds_when_everything_fits_in_one_route(size, seed):
    instance = random_instance(size, 9, seed)
    instance = instance.replace(capacity=int(instance.demand.sum()), fleet=1)
    repaired, info = repair_fleet(instance, singletons(instance))
    assert info["succeeded"] and repaired.n_routes == 1


def test_repair_fails_below_the_lower_bound():
    instance = random_instance(20, 10, 3)
    instance = instance.replace(fleet=instance.fleet_lower_bound - 1)
    solution = singletons(instance)
    repaired, info = repair_fleet(instance, solution)
    assert info["needed"] and info["succeeded"] is False and repaired == solution


def test_repair_uses_cheapest_insertion():
    # Customer 3 (own route, the emptiest) goes between 1 and 2 where that detour is free.
    import numpy as np

    from olistvrp.core.instance import Instance

    cost = np.full((4, 4), 10)
    np.fill_diagonal(cost, 0)
    cost[1, 3] = cost[3, 2] = 5
    instance = Instance("ins", cost, [0, 2, 2, 1], capacity=5, fleet=1, x=np.zeros(4), y=np.zeros(4))
    repaired, info = repair_fleet(instance, Solution(((1, 2), (3,))))
    assert repaired.routes == ((1, 3, 2),) and info["succeeded"]


def test_repair_swaps_when_a_customer_fits_nowhere():
    # Emptying (3,) needs 3 units; the spares are 1 and 2. Only the swap works: 3 takes the place of
    # 4 (demand 1) in the route (2, 4), and 4 moves into the route of 1.
    import numpy as np

    from olistvrp.core.instance import Instance

    cost = np.ones((5, 5), dtype=int) - np.eye(5, dtype=int)
    instance = Instance("swap", cost, [0, 4, 2, 3, 1], capacity=5, fleet=2, x=np.zeros(5), y=np.zeros(5))
    repaired, info = repair_fleet(instance, Solution(((1,), (2, 4), (3,))))
    assert info["succeeded"]
    assert sorted(sorted(r) for r in repaired.routes) == [[1, 4], [2, 3]]


# The compiled repair (the default) against the Python reference (`reference=True`).


def random_solution(instance, seed: int, split: float) -> Solution:
    """A capacity-feasible solution: the customers in random order, a new route when the next one does
    not fit (or, with probability `split`, anyway); the routes in random order."""
    rng = np.random.default_rng(seed)
    routes: list[list[int]] = [[]]
    load = 0
    for c in rng.permutation(np.arange(1, instance.size)).tolist():
        d = int(instance.demand[c])
        if routes[-1] and (load + d > instance.capacity or rng.random() < split):
            routes.append([])
            load = 0
        routes[-1].append(c)
        load += d
    return Solution(tuple(tuple(routes[i]) for i in rng.permutation(len(routes))))


@st.composite
def repair_cases(draw):
    """(instance, solution): integer costs with many ties (max_cost 2 or 5) or few (1000); the fleet the
    demand bound (tight: ejections and failures), a little more, or anything below the solution's routes."""
    size = draw(st.integers(3, 45))
    capacity = draw(st.integers(1, 40))
    max_cost = draw(st.sampled_from([2, 5, 1000]))
    instance = random_instance(size, capacity, draw(st.integers(0, 2**32 - 1)), draw(st.integers(0, 2)), max_cost)
    solution = random_solution(instance, draw(st.integers(0, 2**32 - 1)), draw(st.sampled_from([0.0, 0.2, 0.6])))
    if draw(st.booleans()) and solution.n_routes > 1:
        instance = instance.replace(fleet=draw(st.integers(1, solution.n_routes - 1)))
    return instance, solution


def same_repair(instance, solution) -> tuple[Solution, dict]:
    compiled = repair_fleet(instance, solution)
    reference = repair_fleet(instance, solution, reference=True)
    assert compiled[0].routes == reference[0].routes
    assert compiled[1] == reference[1]
    assert [type(v) for v in compiled[1].values()] == [type(v) for v in reference[1].values()]
    return reference


@settings(max_examples=300, deadline=None)
@given(repair_cases())
def test_compiled_repair_matches_the_reference(case):
    same_repair(*case)


def test_compiled_repair_matches_the_reference_through_ejections():
    # A fixed batch of tight cases, with the reference's ejections counted: the comparison must go through
    # successful and failed ejections, and through successful and failed repairs.
    from olistvrp.initializers import fleet_repair

    ejections = {True: 0, False: 0}
    original = fleet_repair._eject_for

    def counted(*args):
        made = original(*args)
        ejections[made] += 1
        return made

    outcomes = {True: 0, False: 0}
    with mock.patch.object(fleet_repair, "_eject_for", counted):
        for seed in range(80):
            instance = random_instance(8 + seed % 30, 10 + seed % 20, seed, 0, (2, 5, 1000)[seed % 3])
            solution = random_solution(instance, seed, 0.3)
            info = same_repair(instance, solution)[1]
            if info["needed"]:
                outcomes[info["succeeded"]] += 1
    assert ejections[True] > 0 and ejections[False] > 0, ejections
    assert outcomes[True] > 0 and outcomes[False] > 0, outcomes


def test_compiled_repair_matches_the_swap_example():
    cost = np.ones((5, 5), dtype=int) - np.eye(5, dtype=int)
    instance = Instance("swap", cost, [0, 4, 2, 3, 1], capacity=5, fleet=2, x=np.zeros(5), y=np.zeros(5))
    repaired, info = same_repair(instance, Solution(((1,), (2, 4), (3,))))
    assert repaired.routes == ((4, 1), (2, 3)) and info["succeeded"]  # 4 goes first: the first cheapest arc


def test_float_costs_take_the_reference():
    # `Instance` stores int64 costs; a float matrix (forced in here) is left to the Python reference.
    from olistvrp.initializers import fleet_repair_kernel

    instance = random_instance(20, 10, 7)
    object.__setattr__(instance, "cost", instance.cost + np.random.default_rng(7).random(instance.cost.shape))
    solution = singletons(instance)
    with mock.patch.object(fleet_repair_kernel, "repair", side_effect=AssertionError("kernel called")):
        repaired, info = repair_fleet(instance, solution)
    assert (repaired, info) == repair_fleet(instance, solution, reference=True)
    assert info["succeeded"] and repaired.n_routes <= instance.fleet


def test_kernel_refuses_float_costs():
    from olistvrp.initializers import fleet_repair_kernel

    with pytest.raises(TypeError):
        fleet_repair_kernel.repair(np.ones((3, 3)), np.array([0, 1, 1]), 2, 1, [[1], [2]], 4)
    with pytest.raises(ValueError):
        fleet_repair_kernel.repair(np.ones((3, 3), np.int64), np.array([0, 1, 1]), 2, 0, [[1], [2]], 4)


def test_warm_up_compiles_once():
    from olistvrp.initializers import fleet_repair_kernel

    fleet_repair_kernel.warm_up()
    assert fleet_repair_kernel.is_warm() and fleet_repair_kernel.warm_up() == 0.0
