from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from olistvrp.core.instance import Instance, check_solution
from olistvrp.initializers import verify_result
from olistvrp.initializers.nearest import nearest_neighbour, nn_initializer, nn_population
from tests.initializers._instances import instances, random_instance


def literal_nearest_neighbour(instance: Instance) -> list[list[int]]:
    """The rule written out plainly: nearest unvisited customer that fits, else the depot."""
    unvisited = set(range(1, instance.size))
    routes, route, current, remaining = [], [], 0, instance.capacity
    while unvisited:
        fitting = [j for j in sorted(unvisited) if instance.demand[j] <= remaining]
        if not fitting:
            routes.append(route)
            route, current, remaining = [], 0, instance.capacity
            continue
        nxt = min(fitting, key=lambda j: (instance.cost[current, j], j))
        route.append(nxt)
        unvisited.remove(nxt)
        remaining -= int(instance.demand[nxt])
        current = nxt
    routes.append(route)
    return [r for r in routes if r]


@settings(max_examples=60, deadline=None)
@given(instances())
def test_greedy_matches_the_literal_rule_and_is_feasible(instance):
    solution = nearest_neighbour(instance)
    assert check_solution(instance, solution, respect_fleet=False) == []
    assert [list(r) for r in solution.routes] == literal_nearest_neighbour(instance)


def test_greedy_follows_the_driving_direction():
    # From the depot 2 is nearest going out (0->2 = 1) although 1 is nearest coming back.
    cost = np.array([[0, 5, 1], [1, 0, 9], [9, 1, 0]])
    instance = Instance("dir", cost, [0, 1, 1], capacity=2, fleet=1, x=np.zeros(3), y=np.zeros(3))
    assert nearest_neighbour(instance).routes == ((2, 1),)
    instance_t = instance.replace(cost=cost.T.copy())
    assert nearest_neighbour(instance_t).routes == ((1, 2),)


@settings(max_examples=40, deadline=None)
@given(instances(), st.integers(0, 2**32 - 1), st.integers(1, 5), st.booleans())
def test_randomised_variant_is_feasible_and_seeded(instance, seed, k, random_first):
    a = nearest_neighbour(instance, np.random.default_rng(seed), random_first=random_first, k=k)
    b = nearest_neighbour(instance, np.random.default_rng(seed), random_first=random_first, k=k)
    assert a == b
    assert check_solution(instance, a, respect_fleet=False) == []
    assert a.cost(instance) == sum(
        int(instance.cost[p, q]) for route in a.routes for p, q in zip((0, *route), (*route, 0), strict=False)
    )


def test_randomised_variant_needs_an_rng():
    instance = random_instance(10, 20, 0)
    with pytest.raises(ValueError, match="explicit rng"):
        nearest_neighbour(instance, random_first=True)
    with pytest.raises(ValueError, match="k must be"):
        nearest_neighbour(instance, np.random.default_rng(0), k=0)


@settings(max_examples=30, deadline=None)
@given(instances(min_size=2, max_size=30), st.integers(0, 10), st.integers(0, 1000))
def test_initializer_result(instance, n, seed):
    result = nn_initializer(instance, n, seed, None)
    verify_result(instance, result)  # capacity-feasible, true fleet flags
    assert result.name == "nn" and result.fallback is None
    assert len(result.solutions) <= n
    assert len({s.routes for s in result.solutions}) == len(result.solutions)  # distinct
    if n:
        assert result.solutions[0] == nearest_neighbour(instance)
        assert len(result.solutions) == n or result.extra["short_by"] == n - len(result.solutions)
    again = nn_initializer(instance, n, seed, None)
    assert again.solutions == result.solutions


def test_population_is_diverse_and_depends_on_the_seed():
    instance = random_instance(60, 40, 3)
    a, info = nn_population(instance, 8, seed=1)
    b, _ = nn_population(instance, 8, seed=2)
    assert len(a) == 8 and "short_by" not in info
    assert a[0] == b[0]  # the greedy one
    assert a[1:] != b[1:]
    costs = [s.cost(instance) for s in a[1:]]
    assert costs == sorted(costs)


def test_population_reports_a_shortfall():
    # Two customers: only 2 distinct orders with one route each, or 1-2 routes; ask for many.
    instance = random_instance(3, 100, 0)
    solutions, info = nn_population(instance, 10, seed=0)
    assert len(solutions) < 10
    assert info["short_by"] == 10 - len(solutions)
    assert info["short_reason"] == "too many duplicate draws"


def test_bad_arguments():
    instance = random_instance(5, 10, 0)
    with pytest.raises(ValueError, match="n_solutions"):
        nn_initializer(instance, -1, 0, None)
    with pytest.raises(ValueError, match="time_cap_s"):
        nn_initializer(instance, 2, 0, 0.0)


def test_time_cap_stops_the_randomised_draws_but_keeps_the_greedy_one():
    instance = random_instance(200, 30, 1)
    result = nn_initializer(instance, 8, 0, 1e-9)
    assert result.solutions == (nearest_neighbour(instance),)
    assert result.extra["time_capped"] is True
    assert result.extra["short_reason"] == "time cap reached" and result.extra["short_by"] == 7


def test_absurd_costs_are_refused_not_overflowed():
    instance = random_instance(5, 10, 0)
    cost = instance.cost.copy()
    cost[1, 2] = 2**61
    with pytest.raises(ValueError, match=r"2\*\*(40|60)"):  # the instance refuses it (past 2**40) before the solver
        nearest_neighbour(instance.replace(cost=cost))
