"""OR-Tools routing (guided local search) behind the solver interface.

The arc costs are the instance's asymmetric matrix (registered as a transit
matrix, so no Python callback runs per arc); a capacity dimension carries the
demands; `instance.fleet` vehicles. The best given initial solution is read
in with ReadAssignmentFromRoutes and the search starts from it; without one
OR-Tools builds its own first solution (PATH_CHEAPEST_ARC). A solution
callback time-stamps every solution the search accepts; the trace keeps the
running best.
"""

from __future__ import annotations

import importlib.metadata
import time
from collections.abc import Sequence
from typing import Any

from olistvrp.core.instance import Instance, Solution
from olistvrp.solvers.base import SolverRun

try:
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2
except ImportError as _error:  # optional extra: olistvrp[ortools]
    pywrapcp = routing_enums_pb2 = None
    _IMPORT_ERROR = f"ortools is not installed (pip install 'olistvrp[ortools]'): {_error}"
else:
    _IMPORT_ERROR = None


def unavailable_reason() -> str | None:
    return _IMPORT_ERROR


def version() -> str:
    return f"ortools {importlib.metadata.version('ortools')}"


def _routes(routing: Any, manager: Any, assignment: Any, n_vehicles: int) -> Solution:
    routes = []
    for v in range(n_vehicles):
        index = routing.Start(v)
        route = []
        index = assignment.Value(routing.NextVar(index))
        while not routing.IsEnd(index):
            route.append(manager.IndexToNode(index))
            index = assignment.Value(routing.NextVar(index))
        routes.append(tuple(route))
    return Solution(tuple(routes))


def run(
    instance: Instance,
    time_s: float,
    initial_solutions: Sequence[Solution] = (),
    seed: int = 0,
    **options: Any,
) -> SolverRun:
    if pywrapcp is None:
        raise RuntimeError(_IMPORT_ERROR)
    if options:
        raise TypeError(f"ortools adapter: unknown options {sorted(options)}")
    start = time.perf_counter()
    n_vehicles = int(instance.fleet)
    manager = pywrapcp.RoutingIndexManager(instance.size, n_vehicles, 0)
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(instance.cost.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    demand = routing.RegisterUnaryTransitVector(instance.demand.tolist())
    routing.AddDimensionWithVehicleCapacity(demand, 0, [int(instance.capacity)] * n_vehicles, True, "load")

    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    # OR-Tools' search is deterministic; the seed is recorded but changes nothing.
    left = float(time_s) - (time.perf_counter() - start)
    params.time_limit.FromMicroseconds(max(1, int(left * 1e6)))

    trace: list[tuple[float, float]] = []

    def on_solution() -> None:
        trace.append((time.perf_counter() - start, float(routing.CostVar().Value())))

    routing.AddAtSolutionCallback(on_solution)
    notes: list[str] = []
    if initial_solutions:
        routing.CloseModelWithParameters(params)
        first = initial_solutions[0]
        trace.append((0.0, float(first.cost(instance))))
        routes = [list(r) for r in first.routes] + [[] for _ in range(n_vehicles - first.n_routes)]
        initial = routing.ReadAssignmentFromRoutes(routes, True)
        if initial is None:
            notes.append("ortools could not read the initial solution; it built its own first solution")
            assignment = routing.SolveWithParameters(params)
        else:
            assignment = routing.SolveFromAssignmentWithParameters(initial, params)
    else:
        assignment = routing.SolveWithParameters(params)
    end = time.perf_counter()
    status = int(routing.status())
    if assignment is None:
        return SolverRun(
            None,
            None,
            tuple(trace),
            version(),
            {"status": status},
            tuple(notes) + (f"ortools found no solution (status {status})",),
        )
    solution = _routes(routing, manager, assignment, n_vehicles)
    cost = float(assignment.ObjectiveValue())
    trace.append((end - start, cost))
    return SolverRun(
        solution=solution,
        reported_cost=cost,
        trace=tuple(trace),
        version=version(),
        extra={"status": status, "solutions_seen": len(trace)},
        notes=tuple(notes),
    )
