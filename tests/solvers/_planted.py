"""Planted adapters for verifier tests: solvers that lie in ways no real solver
can be made to (a wrong cost, a trace better than the answer, a dropped customer)."""

from olistvrp.core.instance import Solution
from olistvrp.solvers.base import SolverRun


def _chain(instance):
    # one customer per route: feasible whenever the fleet allows it
    return Solution(tuple((c,) for c in range(1, instance.size)))


def wrong_cost(instance, time_s, initial_solutions=(), seed=0, **options):
    sol = initial_solutions[0] if initial_solutions else _chain(instance)
    cost = sol.cost(instance)
    return SolverRun(sol, cost - 1, ((0.0, cost - 1),), "planted 0")


def trace_below_answer(instance, time_s, initial_solutions=(), seed=0, **options):
    sol = initial_solutions[0]
    cost = sol.cost(instance)
    return SolverRun(sol, cost, ((0.0, cost), (0.01, cost - 5)), "planted 0")


def drops_customer(instance, time_s, initial_solutions=(), seed=0, **options):
    sol = initial_solutions[0]
    routes = list(sol.routes)
    routes[0] = routes[0][1:]
    dropped = Solution(tuple(routes))
    return SolverRun(dropped, dropped.cost(instance), (), "planted 0")


def sleeps_past_budget(instance, time_s, initial_solutions=(), seed=0, **options):
    import time

    time.sleep(time_s + 0.6)
    sol = initial_solutions[0]
    return SolverRun(sol, sol.cost(instance), ((0.0, sol.cost(instance)),), "planted 0")


def node_out_of_range(instance, time_s, initial_solutions=(), seed=0, **options):
    sol = initial_solutions[0]
    bad = Solution(((instance.size + 5,), *sol.routes))
    return SolverRun(bad, None, (), "planted 0")


def trace_twice_the_cost(instance, time_s, initial_solutions=(), seed=0, **options):
    sol = initial_solutions[0]
    cost = sol.cost(instance)
    return SolverRun(sol, cost, ((0.0, 2 * cost),), "planted 0")


def infeasible_with_a_cheap_trace(instance, time_s, initial_solutions=(), seed=0, **options):
    merged = Solution((tuple(range(1, instance.size)),))  # one route over capacity
    return SolverRun(merged, merged.cost(instance), ((0.0, 1),), "planted 0")


def not_a_run(instance, time_s, initial_solutions=(), seed=0, **options):
    return {"routes": [[1]]}
