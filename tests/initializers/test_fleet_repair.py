from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from olistvrp.core.instance import Solution, check_solution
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
