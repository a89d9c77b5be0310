import json

import numpy as np
import pytest

from olistvrp.core.instance import Solution
from olistvrp.solvers import (
    SOLVERS,
    SolveResult,
    SolverUnavailable,
    available_solvers,
    get_solver,
    register_solver,
    solve,
    solver_answers_budgets,
    solver_facts,
    solver_status,
    verify,
)
from olistvrp.solvers.facts import SolverFacts
from tests.conftest import make_random_instance


@pytest.fixture
def inst():
    return make_random_instance(12, seed=3, capacity=20)


def _feasible(inst):
    """Greedy fill in index order: a feasible solution to plant errors into."""
    routes, route, load = [], [], 0
    for c in range(1, inst.size):
        d = int(inst.demand[c])
        if load + d > inst.capacity:
            routes.append(tuple(route))
            route, load = [], 0
        route.append(c)
        load += d
    routes.append(tuple(route))
    return Solution(tuple(routes))


def test_verifier_accepts_a_feasible_solution(inst):
    sol = _feasible(inst)
    verdict = verify(inst, sol, sol.cost(inst))
    assert verdict.feasible and verdict.errors == () and verdict.cost == sol.cost(inst)


def test_verifier_catches_a_missing_customer(inst):
    sol = _feasible(inst)
    routes = list(sol.routes)
    missing = routes[0][0]
    routes[0] = routes[0][1:]
    verdict = verify(inst, Solution(tuple(routes)))
    assert not verdict.feasible
    assert any("never visited" in e and str(missing) in e for e in verdict.errors)


def test_verifier_catches_an_overloaded_route(inst):
    merged = Solution((tuple(range(1, inst.size)),))
    assert int(inst.demand.sum()) > inst.capacity
    verdict = verify(inst, merged)
    assert not verdict.feasible
    assert any("capacity" in e for e in verdict.errors)


def test_verifier_catches_a_wrong_cost(inst):
    sol = _feasible(inst)
    verdict = verify(inst, sol, sol.cost(inst) + 7)
    assert verdict.feasible  # the routes are fine, the claim is not
    assert verdict.cost == sol.cost(inst)
    assert any("cost mismatch" in e for e in verdict.errors)


def test_verifier_catches_too_many_routes(inst):
    singles = Solution(tuple((c,) for c in range(1, inst.size)))
    assert singles.n_routes > inst.fleet
    verdict = verify(inst, singles)
    assert not verdict.feasible and any("fleet budget" in e for e in verdict.errors)


def test_verifier_uses_the_asymmetric_matrix(inst):
    route = (1, 2, 3)
    sol = Solution((route,) + tuple((c,) for c in range(4, inst.size)))
    forward = verify(inst, sol).cost
    backward = verify(inst, Solution(((3, 2, 1),) + sol.routes[1:])).cost
    expected = int(inst.cost[0, 1] + inst.cost[1, 2] + inst.cost[2, 3] + inst.cost[3, 0])
    assert forward - backward == expected - int(inst.cost[0, 3] + inst.cost[3, 2] + inst.cost[2, 1] + inst.cost[1, 0])
    assert forward != backward


@pytest.fixture
def planted():
    added = []

    def add(name, func):
        register_solver(name, f"tests.solvers._planted:{func}")
        added.append(name)

    yield add
    for name in added:
        SOLVERS.pop(name, None)  # and its imported adapter with it


def test_a_solver_reporting_a_wrong_cost_is_not_verified(inst, planted):
    planted("liar", "wrong_cost")
    start = _feasible(inst)
    result = solve(inst, "liar", 1.0, initial_solutions=[start])
    assert result.cost == start.cost(inst)  # the recomputed cost, not the claim
    assert not result.verified and not result.feasible  # a run that failed verification is never feasible
    assert any("cost mismatch" in e for e in result.errors)


def test_a_trace_better_than_the_answer_is_an_error(inst, planted):
    planted("boaster", "trace_below_answer")
    result = solve(inst, "boaster", 1.0, initial_solutions=[_feasible(inst)])
    assert not result.verified and any("trace claims" in e for e in result.errors)


def test_a_dropped_customer_is_an_error(inst, planted):
    planted("dropper", "drops_customer")
    result = solve(inst, "dropper", 1.0, initial_solutions=[_feasible(inst)])
    assert not result.feasible and not result.verified
    assert any("never visited" in e for e in result.errors)


def test_infeasible_initial_solutions_are_dropped_with_a_note(inst):
    bad = Solution((tuple(range(1, inst.size)),))
    result = solve(inst, "pyvrp", 0.2, initial_solutions=[bad], seed=0)
    assert result.extra["n_initial_given"] == 1 and result.extra["n_initial_used"] == 0
    assert any("initial solution 0 dropped" in n for n in result.notes)
    assert result.verified and result.feasible


def test_no_time_left_returns_the_best_start_and_says_so(inst):
    start = _feasible(inst)
    result = solve(inst, "pyvrp", 0.5, initial_solutions=[start], init_time_s=0.6)
    assert result.solver_s == 0.0 and result.extra["solver_called"] is False
    assert result.solution == start and result.cost == start.cost(inst) and result.verified
    assert any("no time left" in n for n in result.notes)
    assert result.trace == ((0.6, start.cost(inst)),)


def test_no_time_left_and_no_start_is_an_error(inst):
    result = solve(inst, "pyvrp", 0.5, init_time_s=0.5)
    assert result.solution is None and not result.feasible and not result.verified


def test_bad_budgets_are_refused(inst):
    with pytest.raises(ValueError, match="budget_s"):
        solve(inst, "pyvrp", 0.0)
    with pytest.raises(ValueError, match="init_time_s"):
        solve(inst, "pyvrp", 1.0, init_time_s=-1)


@pytest.mark.parametrize(
    "budget_s, init_s", [(float("nan"), 0.0), (float("inf"), 0.0), (1.0, float("nan")), (1.0, float("inf")), ("1", 0.0)]
)
def test_non_finite_times_are_refused_before_any_solver_runs(inst, budget_s, init_s):
    # A NaN budget compared false everywhere and the solver ran without a limit; a NaN init time
    # left it the whole budget.
    with pytest.raises(ValueError, match="budget_s|init_time_s"):
        solve(inst, "pyvrp", budget_s, init_time_s=init_s)


def test_a_node_out_of_range_is_a_recorded_error_not_a_crash(inst, planted):
    planted("wanderer", "node_out_of_range")
    result = solve(inst, "wanderer", 1.0, initial_solutions=[_feasible(inst)])
    assert result.cost is None and not result.feasible and not result.verified
    assert any("invalid node" in e for e in result.errors)


def test_a_trace_above_the_answer_is_an_error(inst, planted):
    planted("inflater", "trace_twice_the_cost")
    start = _feasible(inst)
    result = solve(inst, "inflater", 1.0, initial_solutions=[start])
    assert not result.verified and not result.feasible
    assert any(f"trace claims best cost {2 * start.cost(inst)}" in e for e in result.errors)


def test_an_infeasible_answer_with_a_cheap_trace_is_never_feasible(inst, planted):
    planted("cheat", "infeasible_with_a_cheap_trace")
    result = solve(inst, "cheat", 1.0, initial_solutions=[_feasible(inst)])
    assert not result.feasible and not result.verified
    assert any("trace claims a feasible cost 1" in e for e in result.errors)


def test_an_adapter_returning_something_else_raises(inst, planted):
    planted("odd", "not_a_run")
    with pytest.raises(TypeError, match="not a SolverRun"):
        solve(inst, "odd", 1.0)


def test_registry_lists_reasons_for_unavailable_solvers(planted):
    status = solver_status()
    assert status["pyvrp"] is None and "pyvrp" in available_solvers()
    assert "lkh" not in status  # lkhpy 0.0.9 cannot answer the benchmark's budgets: not registered
    assert "deepaco" in status
    planted("ghost", "no_such_function")
    register_solver("ghost2", "no_such_module_xyz:run")
    try:
        status = solver_status()
        assert "ModuleNotFoundError" in status["ghost2"] and "no_such_module_xyz" in status["ghost2"]
        assert "AttributeError" in status["ghost"]
        with pytest.raises(SolverUnavailable, match="ghost2"):
            get_solver("ghost2")
    finally:
        SOLVERS.pop("ghost2")
    with pytest.raises(KeyError, match="unknown solver"):
        get_solver("nope")
    with pytest.raises(ValueError, match="module:callable"):
        register_solver("bad", "nocolon")


def test_each_solver_declares_its_facts_with_its_entry():
    assert solver_answers_budgets("pyvrp") is True and solver_answers_budgets("hgs") is False  # measured
    assert solver_answers_budgets("cuopt") is False  # never measured: run once per budget
    assert solver_facts("deepaco") == SolverFacts(complete_pipeline=True)
    with pytest.raises(KeyError):
        solver_answers_budgets("nope")


def test_registering_a_taken_name_needs_replace(planted):
    with pytest.raises(ValueError, match="solver 'pyvrp' is already registered"):
        register_solver("pyvrp", "tests.solvers._planted:wrong_cost")
    planted("twice", "wrong_cost")
    register_solver("twice", "tests.solvers._planted:wrong_cost")  # the same again: a re-imported plugin
    register_solver("twice", "tests.solvers._planted:drops_customer", answers_budgets=True, replace=True)
    assert SOLVERS.entry("twice").label.endswith("drops_customer") and solver_answers_budgets("twice")


def test_result_round_trips_through_json(inst):
    result = solve(inst, "pyvrp", 0.2, seed=1)
    again = SolveResult.from_dict(json.loads(json.dumps(result.to_dict())))
    assert again == result
    assert result.routes is result.solution
    assert result.best_at(result.total_s + 1) == min(c for _, c in result.trace) == result.cost
    assert result.best_at(-1) is None
    assert np.all(np.diff([c for _, c in result.trace]) < 0)  # improvements only


def test_an_overrun_past_the_tolerance_is_flagged_and_noted_but_still_verifies(inst, planted):
    planted("slowpoke", "sleeps_past_budget")
    result = solve(inst, "slowpoke", 0.1, initial_solutions=[_feasible(inst)])
    assert result.total_s > 0.1 + 0.5
    assert result.verified and not result.errors  # late is not wrong: the routes check out
    assert any(n.startswith("budget overrun") for n in result.notes)
    assert result.extra["over_budget_s"] > 0.5 and result.extra["over_budget"] is True


def test_a_reported_cost_that_is_not_a_number_is_a_mismatch(inst):
    sol = _feasible(inst)
    for claim in (float("nan"), "cheap"):
        verdict = verify(inst, sol, claim)
        assert verdict.cost == sol.cost(inst) and any("cost mismatch" in e for e in verdict.errors)
