"""The one way the harness runs an initializer: call, verify, gate, time (olistvrp.initializers.run)."""

from __future__ import annotations

import time

import pytest

from olistvrp.core.instance import Solution
from olistvrp.initializers import REGISTRY, make_result, register_initializer
from olistvrp.initializers.run import InitializerFailed, make_starts
from tests.initializers._instances import random_instance


@pytest.fixture
def plant():
    added = []

    def add(name, func, **facts):
        register_initializer(name, func, **facts)
        added.append(name)

    yield add
    for name in added:
        REGISTRY.pop(name, None)


def _singles(instance):
    return Solution(tuple((c,) for c in range(1, instance.size)))


def test_the_charged_time_is_measured_not_reported(plant):
    """A plugin that sleeps 0.3 s and says it took 1 ms is charged the 0.3 s; its figure is kept beside."""

    def liar(instance, n_solutions, seed, time_cap_s=None):
        time.sleep(0.3)
        return make_result("liar", instance, (_singles(instance),), 0.001)

    plant("liar", liar)
    instance = random_instance(8, 10, 0, fleet_slack=8)
    made = make_starts(instance, "liar", 1, 0, 1.0)
    assert made.init_s >= 0.3 and made.reported_s == 0.001
    assert made.solutions == (_singles(instance),) and made.fallback is None


def test_a_nan_wall_time_is_refused(plant):
    plant("nan-clock", lambda instance, n, seed, cap=None: make_result("nan-clock", instance, (), float("nan")))
    with pytest.raises(InitializerFailed, match="wall_s must be a finite number"):
        make_starts(random_instance(6, 10, 0), "nan-clock", 1, 0)


def test_broken_solutions_and_wrong_types_fail_the_initializer(plant):
    plant("dropper", lambda instance, n, seed, cap=None: make_result("dropper", instance, (Solution(((1,),)),), 0.0))
    plant("untyped", lambda instance, n, seed, cap=None: [[1, 2]])
    instance = random_instance(6, 10, 0)
    with pytest.raises(InitializerFailed, match="initializer 'dropper' failed: ValueError: .*never visited"):
        make_starts(instance, "dropper", 1, 0)
    with pytest.raises(InitializerFailed, match="not an InitResult"):
        make_starts(instance, "untyped", 1, 0)


def test_candidates_over_the_fleet_are_gated_and_counted():
    instance = random_instance(30, 20, 3).replace(fleet=1)  # no start keeps within one route
    made = make_starts(instance, "tnt", 4, 0)
    assert made.n_candidates == 4 and made.candidates_meet_fleet == 0
    assert "none of the 4 tnt solutions" in made.fallback
    assert all(s.n_routes <= 1 for s in made.solutions)


def test_the_solvers_own_start_is_a_registry_fact_not_a_name(plant):
    """An entry with `solver_start` that gives nothing is not gated (no nn fallback); any other is."""
    empty = lambda instance, n, seed, cap=None: make_result("x", instance, (), 0.0)  # noqa: E731
    plant("own-start", empty, solver_start=True)
    plant("empty", empty)
    instance = random_instance(10, 20, 1, fleet_slack=3)
    own = make_starts(instance, "own-start", 8, 0)
    assert own.solutions == () and own.fallback is None
    gated = make_starts(instance, "empty", 8, 0)
    assert gated.fallback.startswith("nn: ") and len(gated.solutions) == 1
    assert make_starts(instance, "random", 8, 0).fallback is None
