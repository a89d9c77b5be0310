"""Behaviour every registered solver must show; each test_<solver>.py runs these."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from olistvrp.core.budget import OVERSHOOT_NOTE_S
from olistvrp.core.budget import tolerance_s as budget_tolerance_s
from olistvrp.core.instance import Instance, Solution
from olistvrp.instances.synthetic import generate
from olistvrp.solvers import SOLVERS, get_solver, register_solver, solve
from tests.conftest import make_random_instance


def check_solves_and_verifies(name: str, budget: float = 0.3) -> None:
    inst = make_random_instance(40, seed=11)  # asymmetric costs
    result = solve(inst, name, budget, seed=1)
    assert result.solution is not None and result.feasible, result.errors
    # verified means: recomputed cost == the solver's own cost, every customer once, loads, fleet
    assert result.verified, result.errors
    assert result.cost == result.solution.cost(inst)
    assert result.trace and result.trace[-1][1] == result.cost
    assert result.solver_version.split()[0] in {"pyvrp", "hybgensea", "ortools"}


def check_asymmetric_costs(name: str, budget: float = 0.3) -> None:
    """One-way streets taken to the extreme: i -> j costs 10x more when i > j."""
    base = make_random_instance(30, seed=5, asymmetric=False)
    n = base.size
    cost = base.cost.copy()
    i, j = np.tril_indices(n, -1)
    cost[i, j] *= 10  # i > j: expensive
    inst = base.replace(cost=cost, name="one-way")
    assert (inst.cost != inst.cost.T).any()
    result = solve(inst, name, budget, seed=2)
    assert result.verified, result.errors
    assert result.cost == result.solution.cost(inst)
    reversed_cost = Solution(tuple(tuple(reversed(r)) for r in result.solution.routes)).cost(inst)
    assert reversed_cost != result.cost  # the direction matters, and it was accounted for


@functools.lru_cache(maxsize=1)
def _seeded_case() -> tuple[Instance, Solution]:
    """An instance and a start no solver reaches in its first moves (a 2 s PyVRP run)."""
    inst = make_random_instance(120, seed=7)
    return inst, solve(inst, "pyvrp", 2.0, seed=3).solution


def check_injected_solution_is_used(name: str, budget: float = 0.3) -> None:
    inst, good = _seeded_case()
    good_cost = good.cost(inst)
    result = solve(inst, name, budget, initial_solutions=[good], seed=0, init_time_s=0.05)
    first_t, first_cost = result.trace[0]
    assert first_cost <= good_cost
    assert first_t >= 0.05  # trace time counts from the start of the whole budget
    assert result.cost <= good_cost and result.verified, result.errors
    # The adapter puts the seed's cost at time 0; what the solver itself reports
    # next must already be at or below it (it searched from the seed) ...
    own = get_solver(name)(inst, budget, (good,), 0).trace[1:]
    assert own and own[0][1] <= good_cost
    # ... whereas its own start is worse than that seed.
    cold = get_solver(name)(inst, budget, (), 0).trace
    assert cold[0][1] > good_cost


def check_budget_accounting(name: str, budget: float = 0.5) -> None:
    """The budget rule, whatever the load of this shared CPU: the solver is given the budget less the
    initializer's time, and the result says it ended late exactly when it did (an error past the
    tolerance). How closely each solver keeps its budget is measured by `olistvrp perf solvers`."""
    inst = make_random_instance(80, seed=9)
    adapter, given = get_solver(name), []

    def recorded(instance, time_s, initial_solutions, seed, **options):
        given.append(time_s)
        return adapter(instance, time_s, initial_solutions, seed, **options)

    register_solver(f"{name}-recorded", recorded)
    try:
        result = solve(inst, f"{name}-recorded", budget, seed=0, init_time_s=0.1)
    finally:
        SOLVERS.pop(f"{name}-recorded")
    assert given == [pytest.approx(budget - 0.1)] and result.init_s == 0.1
    assert result.total_s == pytest.approx(result.init_s + result.solver_s)
    over = result.total_s - result.budget_s
    late = over > budget_tolerance_s(budget)
    assert result.extra["over_budget"] is late
    assert any(n.startswith("budget overrun") for n in result.notes) is late
    assert any("after the" in n for n in result.notes) is (over > OVERSHOOT_NOTE_S)
    assert result.verified and not result.errors, result.errors  # lateness is a flag, not an error
    assert all(t <= result.total_s + 1e-6 for t, _ in result.trace)


def check_fleet_cap(name: str, budget: float = 0.5) -> None:
    inst = generate(50, 1, seed=4)[0]  # fleet = the bin-packing minimum: tight
    result = solve(inst, name, budget, seed=0)
    assert result.solution is not None, result.notes
    assert result.n_routes <= inst.fleet
    assert result.verified, result.errors
