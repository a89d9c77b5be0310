from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from olistvrp.core.instance import check_solution
from olistvrp.initializers import verify_result
from olistvrp.initializers.random_keys import (
    cut_routes,
    decode,
    first_fit,
    qbl_initializer,
    quasi_opposite,
    random_keys_solutions,
    route_sequences,
    sequence_costs,
    tent_map,
    tnt_initializer,
    to_solution,
)
from tests.initializers._instances import instances, random_instance


def literal_cut_and_fill(order: list[int], demand, capacity: int) -> list[list[int]]:
    """The supplement's steps written out: cut the order, then fill each route from later routes."""
    routes, route, load = [], [], 0
    for c in order:
        if load + demand[c] > capacity:
            routes.append(route)
            route, load = [], 0
        route.append(c)
        load += demand[c]
    routes.append(route)
    for i in range(len(routes)):
        residual = capacity - sum(demand[c] for c in routes[i])
        for j in range(i + 1, len(routes)):
            for c in list(routes[j]):
                if demand[c] <= residual:
                    routes[j].remove(c)
                    routes[i].append(c)
                    residual -= demand[c]
    return [r for r in routes if r]


@settings(max_examples=80, deadline=None)
@given(instances(), st.integers(0, 2**32 - 1))
def test_first_fit_equals_the_literal_fill(instance, seed):
    keys = np.random.default_rng(seed).random((3, instance.n_customers))
    orders = decode(keys)
    seq, route = route_sequences(orders, first_fit(orders, instance.demand, instance.capacity))
    cuts = cut_routes(orders, instance.demand, instance.capacity)
    for k in range(3):
        expected = literal_cut_and_fill(orders[k].tolist(), instance.demand.tolist(), instance.capacity)
        got = to_solution(seq[k], route[k])
        assert [list(r) for r in got.routes] == expected
        # the plain cut (before filling) never uses fewer routes
        assert cuts[k, -1] + 1 >= got.n_routes


@settings(max_examples=60, deadline=None)
@given(instances(), st.integers(0, 2**32 - 1))
def test_vectorised_costs_equal_the_matrix_sum(instance, seed):
    orders = decode(np.random.default_rng(seed).random((4, instance.n_customers)))
    seq, route = route_sequences(orders, first_fit(orders, instance.demand, instance.capacity))
    costs = sequence_costs(instance.cost, seq, route)
    for k in range(4):
        assert costs[k] == to_solution(seq[k], route[k]).cost(instance)


def test_maps_stay_in_the_unit_interval():
    rng = np.random.default_rng(0)
    keys = rng.random(10_000)
    t = tent_map(keys)
    assert t.min() >= 0 and t.max() <= 1
    np.testing.assert_allclose(tent_map(np.array([0.1, 0.5, 0.75])), [0.2, 1.0, 0.5])
    q = quasi_opposite(keys, rng)
    lo, hi = np.minimum(0.5, 1 - keys), np.maximum(0.5, 1 - keys)
    assert np.all((q >= lo) & (q <= hi))


@pytest.mark.parametrize("init", [tnt_initializer, qbl_initializer])
@settings(max_examples=30, deadline=None)
@given(instance=instances(), n=st.integers(0, 9), seed=st.integers(0, 2**32 - 1))
def test_initializer_result(init, instance, n, seed):
    result = init(instance, n, seed, None)
    verify_result(instance, result)
    assert len(result.solutions) == n
    for s in result.solutions:
        assert check_solution(instance, s, respect_fleet=False) == []
    costs = [s.cost(instance) for s in result.solutions]
    assert costs == sorted(result.extra["joint_costs"])[:n]  # best n of the joint 2n
    assert len(result.extra["joint_costs"]) == 2 * n
    assert init(instance, n, seed, None).solutions == result.solutions


def test_methods_and_seeds_differ():
    instance = random_instance(80, 50, 1)
    tnt, _ = random_keys_solutions(instance, 8, 0, "tnt")
    qbl, _ = random_keys_solutions(instance, 8, 0, "qbl")
    tnt2, _ = random_keys_solutions(instance, 8, 1, "tnt")
    assert tnt != qbl and tnt != tnt2
    with pytest.raises(ValueError, match="tnt' or 'qbl"):
        random_keys_solutions(instance, 8, 0, "lhs")


def test_filling_reduces_routes():
    # Many small and large demands: a plain cut wastes capacity that the fill recovers.
    instance = random_instance(200, 30, 5)
    _, info = random_keys_solutions(instance, 8, 0, "tnt")
    assert all(a <= b for a, b in zip(info["routes_after_fill"], info["routes_before_fill"], strict=False))
    assert sum(info["routes_after_fill"]) < sum(info["routes_before_fill"])


def test_a_time_cap_overrun_is_reported():
    instance = random_instance(100, 30, 1)
    assert tnt_initializer(instance, 8, 0, 1e-9).extra["time_cap_exceeded"] is True
    assert qbl_initializer(instance, 8, 0, 60.0).extra["time_cap_exceeded"] is False
