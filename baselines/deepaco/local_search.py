"""Local search on the ants' solutions: PyVRP's granular local search (C++).

Measured here (2 shared cores, N=100): one exhaustive pass from an ant's
solution takes about 1-2 ms, far faster than 2-opt + relocate written in
Python/numpy could be, so we use PyVRP's `pyvrp.search.LocalSearch` with the
HGS operator set (relocate 1/2, swap 1-1/2-1/2-2, swap tails = 2-opt*) and
no perturbation: a deterministic descent to a local optimum.

Ants ignore the fleet budget, so the first search has one vehicle per
customer available and only improves cost within capacity. When its result
still uses more routes than `instance.fleet`, `improve` repairs it: merge the
lightest routes until the budget holds (overloading them), then search again
with exactly `fleet` vehicles and a load penalty, as HGS repairs infeasible
offspring. A repair that leaves an overload returns None (no feasible
solution found from that start); the caller counts those.
"""

from __future__ import annotations

import pyvrp
from pyvrp import search

from olistvrp.instance import Instance, Solution
from olistvrp.pyvrp_data import from_pyvrp, problem_data, to_pyvrp

_OPERATORS = (search.Relocate1, search.Relocate2, search.Swap11, search.Swap21, search.Swap22, search.SwapTails)


class LocalSearch:
    """A reusable search for one instance (building it costs more than one call)."""

    def __init__(self, instance: Instance, seed: int = 0, n_neighbours: int = 20):
        n = instance.size
        self.instance = instance
        self._seed = seed
        self._n_neighbours = max(1, min(n_neighbours, n - 2))
        self.data = problem_data(instance, max(n - 1, 1), durations=False)
        self._ls = self._search(self.data)
        self._fleet_ls = None  # built on the first repair
        # A unit of overload costs more than any route can save, so the
        # search leaves the feasible region only when it must.
        self._evaluator = pyvrp.CostEvaluator([float(instance.cost.max()) * n + 1.0], 0.0, 0.0)
        self.repairs = 0  # how many solutions needed the fleet repair
        self.failed_repairs = 0

    def _search(self, data: pyvrp.ProblemData) -> search.LocalSearch:
        neighbours = search.compute_neighbours(data, search.NeighbourhoodParams(num_neighbours=self._n_neighbours))
        no_perturbation = search.PerturbationManager(search.PerturbationParams(0, 0))
        ls = search.LocalSearch(data, pyvrp.RandomNumberGenerator(self._seed), neighbours, no_perturbation)
        for operator in _OPERATORS:
            ls.add_operator(operator(data))
        return ls

    def to_pyvrp(self, solution: Solution, data: pyvrp.ProblemData | None = None) -> pyvrp.Solution:
        return to_pyvrp(data or self.data, solution)

    def from_pyvrp(self, solution: pyvrp.Solution) -> Solution:
        return from_pyvrp(solution)

    def improve(self, solution: Solution, *, respect_fleet: bool = False) -> Solution | None:
        """A local optimum reached from `solution`, within capacity.

        With `respect_fleet`, also within `instance.fleet` routes (repairing
        if needed), or None when the repair fails.
        """
        improved = self.from_pyvrp(self._ls(self.to_pyvrp(solution), self._evaluator, exhaustive=True))
        if improved.loads(self.instance).max(initial=0) > self.instance.capacity:
            # The penalty makes this unreachable; keep the input rather than return an overload.
            improved = solution
        if not respect_fleet or improved.n_routes <= self.instance.fleet:
            return improved
        return self.repair_fleet(improved)

    def repair_fleet(self, solution: Solution) -> Solution | None:
        self.repairs += 1
        inst = self.instance
        if self._fleet_ls is None:
            self._fleet_data = problem_data(inst, inst.fleet, durations=False)
            self._fleet_ls = self._search(self._fleet_data)
        routes = sorted((list(r) for r in solution.routes), key=lambda r: int(inst.demand[r].sum()))
        while len(routes) > inst.fleet:
            # Merge the two lightest routes: the least overload to repair.
            merged = routes[0] + routes[1]
            routes = sorted([merged] + routes[2:], key=lambda r: int(inst.demand[r].sum()))
        start = Solution(tuple(tuple(r) for r in routes))
        found = self.from_pyvrp(
            self._fleet_ls(self.to_pyvrp(start, self._fleet_data), self._evaluator, exhaustive=True)
        )
        if found.loads(inst).max(initial=0) > inst.capacity:
            self.failed_repairs += 1
            return None
        return found
