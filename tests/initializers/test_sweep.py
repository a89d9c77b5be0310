from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from olistvrp.core.instance import Instance, check_solution
from olistvrp.initializers import verify_result
from olistvrp.initializers.sweep import polar_angles, sweep, sweep_initializer, sweep_order
from tests.initializers._instances import instances, random_instance


@settings(max_examples=60, deadline=None)
@given(instances(min_size=2), st.floats(-math.pi, math.pi), st.booleans())
def test_routes_are_capacity_cuts_of_the_angular_order(instance, start, clockwise):
    angles = polar_angles(instance)
    order = sweep_order(angles, start, clockwise).tolist()
    assert sorted(order) == list(range(1, instance.size))
    turned = [((start - angles[c]) if clockwise else (angles[c] - start)) % (2 * math.pi) for c in order]
    assert all(a <= b + 1e-9 for a, b in zip(turned, turned[1:], strict=False))
    solution = sweep(instance, start, clockwise)
    assert check_solution(instance, solution, respect_fleet=False) == []
    # Literal greedy cut of the order; each route holds one piece (in its own visiting order).
    pieces, piece, load = [], [], 0
    for c in order:
        if load + instance.demand[c] > instance.capacity:
            pieces.append(piece)
            piece, load = [], 0
        piece.append(c)
        load += instance.demand[c]
    pieces.append(piece)
    assert [sorted(r) for r in solution.routes] == [sorted(p) for p in pieces if p]


def test_angles_fall_back_to_lat_lng():
    lat = np.array([0.0, 0.0, 1.0])
    lng = np.array([0.0, 1.0, 0.0])
    instance = Instance(
        "ll",
        np.ones((3, 3)) - np.eye(3),
        [0, 1, 1],
        capacity=1,
        fleet=2,
        x=np.zeros(3),
        y=np.zeros(3),
        lat=lat,
        lng=lng,
    )
    assert np.allclose(polar_angles(instance)[1:], [0.0, math.pi / 2])
    # Counter-clockwise from due east (just below 0): 1 (east) then 2 (north).
    assert sweep_order(polar_angles(instance), -1e-6).tolist() == [1, 2]
    assert sweep_order(polar_angles(instance), 1e-6, clockwise=True).tolist() == [1, 2]


@settings(max_examples=30, deadline=None)
@given(instances(min_size=2, max_size=30), st.integers(0, 8), st.integers(0, 1000))
def test_initializer_result(instance, n, seed):
    result = sweep_initializer(instance, n, seed, None)
    verify_result(instance, result)
    again = sweep_initializer(instance, n, seed, None)
    assert again.solutions == result.solutions and again.extra == result.extra
    assert result.name == "sweep" and result.fallback is None
    assert len({s.routes for s in result.solutions}) == len(result.solutions) <= n
    if n:
        plain = sweep(instance)
        assert result.extra["routes_before_repair"][0] == plain.n_routes
        if plain.n_routes <= instance.fleet:
            assert result.solutions[0] == plain
        assert result.extra["variants"][0] == {"start_angle": round(-math.pi, 9), "clockwise": False}


def test_bad_arguments():
    with pytest.raises(ValueError, match="sweep: n_solutions"):
        sweep_initializer(random_instance(10, 20, 0), 1.5, 0)
