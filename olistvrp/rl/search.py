"""PyVRP bridges used by the agent: problem data from an explicit matrix, a
reusable local search (to polish decoded solutions) and a short reference
solve (best-known costs for validation).

PyVRP 0.14 routes are lists of client indices: node i of ours is client i-1
(one depot, node 0).
"""

from __future__ import annotations

import numpy as np
import pyvrp
from pyvrp import Client, CostEvaluator, Depot, Location, ProblemData, RandomNumberGenerator, VehicleType
from pyvrp.search import LocalSearch, NeighbourhoodParams, compute_neighbours
from pyvrp.stop import MaxRuntime

from olistvrp.instance import Instance, Solution

# Load violations cost this much per unit in the local search, so its moves
# never trade capacity for distance: what comes out is feasible if what went in was.
_LOAD_PENALTY = 1_000_000


def problem_data(cost: np.ndarray, demand: np.ndarray, capacity: int, xy: np.ndarray, n_vehicles: int) -> ProblemData:
    cost = np.ascontiguousarray(cost, dtype=np.int64)
    n = cost.shape[0]
    return ProblemData(
        [Location(float(x), float(y)) for x, y in np.asarray(xy, dtype=float)],
        [Client(i, delivery=[int(demand[i])]) for i in range(1, n)],
        [Depot(0)],
        [VehicleType(int(n_vehicles), capacity=[int(capacity)])],
        [cost],
        [np.zeros_like(cost)],
    )


def _routes(solution: pyvrp.Solution) -> tuple[tuple[int, ...], ...]:
    return tuple(tuple(a.idx + 1 for a in route if a.is_client()) for route in solution.routes())


class InstanceSearch:
    """PyVRP's local search bound to one instance (neighbourhood built once)."""

    def __init__(self, instance: Instance, n_vehicles: int, seed: int = 0, neighbours: int = 20) -> None:
        self.instance = instance
        self.data = problem_data(instance.cost, instance.demand, instance.capacity, instance.coords, n_vehicles)
        params = NeighbourhoodParams(num_neighbours=min(neighbours, instance.size - 2)) if instance.size > 2 else None
        neigh = compute_neighbours(self.data, params) if params else compute_neighbours(self.data)
        self.search = LocalSearch(self.data, RandomNumberGenerator(seed=seed), neigh)
        for op in pyvrp.search.OPERATORS:
            if op.supports(self.data):
                self.search.add_operator(op(self.data))
        self.evaluator = CostEvaluator([_LOAD_PENALTY], 0, 0)

    def improve(self, solution: Solution) -> Solution:
        start = pyvrp.Solution(self.data, [[c - 1 for c in r] for r in solution.routes])
        better = self.search(start, self.evaluator, exhaustive=True)
        return Solution(_routes(better)) if better.is_feasible() else solution


def reference_solve(instance: Instance, seconds: float, seed: int = 0) -> Solution:
    """PyVRP's iterated local search for `seconds` (fleet unbounded: n-1 vehicles)."""
    data = problem_data(instance.cost, instance.demand, instance.capacity, instance.coords, instance.size - 1)
    result = pyvrp.solve(data, MaxRuntime(seconds), seed=seed, collect_stats=False)
    if not result.best.is_feasible():
        raise RuntimeError(f"PyVRP found no feasible solution for {instance.name} in {seconds} s")
    return Solution(_routes(result.best))
