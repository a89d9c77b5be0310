"""PyVRP's granular local search (C++) on our solutions, with explicit parameters.

One search for every caller, so that comparisons between methods see the same
local search, or a recorded difference: the parameters are a frozen
`SearchParams`, and each caller passes a named preset (`EARLI_POLISH`,
`DEEPACO_POLISH`) and stores `SearchParams.record()` beside its results.

`PolishSearch.improve` runs one exhaustive descent from a solution and keeps
capacity (a load unit costs more than moves can save, and an overloaded result
is replaced by the input). `improve_within_fleet` also keeps `instance.fleet`
routes: when the descent leaves more, the lightest routes are merged until the
budget holds (overloading them), then searched again with exactly `fleet`
vehicles and the load penalty, as HGS repairs infeasible offspring; a repair
that leaves an overload gives None.

PyVRP 0.14 routes are lists of client indices: node i of ours is client i-1
(one depot, node 0).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Literal

import pyvrp
from pyvrp import search

from olistvrp.core.instance import Instance, Solution
from olistvrp.core.pyvrp_data import from_pyvrp, problem_data, to_pyvrp

# HGS's operator set: relocate 1/2, swap 1-1/2-1/2-2, swap tails (2-opt*).
_HGS = (search.Relocate1, search.Relocate2, search.Swap11, search.Swap21, search.Swap22, search.SwapTails)


@dataclass(frozen=True)
class SearchParams:
    # "all": every operator in pyvrp.search.OPERATORS that supports the data; "hgs": the six above.
    operators: Literal["all", "hgs"] = "hgs"
    neighbours: int = 20  # granular neighbours per client (capped at n - 2)
    # On: PyVRP's default PerturbationManager; off: none (a deterministic descent).
    perturbation: bool = False
    # Cost per unit of overload: a number, or "max_cost_x_n" (max arc cost * n + 1, more than any route can save).
    load_penalty: float | Literal["max_cost_x_n"] = "max_cost_x_n"
    # Vehicles the first search may use: the instance's fleet budget, or one per client.
    vehicles: Literal["fleet", "one_per_client"] = "one_per_client"

    def __post_init__(self) -> None:
        if self.operators not in ("all", "hgs"):
            raise ValueError(f"local search operators must be 'all' or 'hgs', got {self.operators!r}")
        if self.vehicles not in ("fleet", "one_per_client"):
            raise ValueError(f"local search vehicles must be 'fleet' or 'one_per_client', got {self.vehicles!r}")
        if isinstance(self.load_penalty, str) and self.load_penalty != "max_cost_x_n":
            raise ValueError(f"local search load_penalty must be a number or 'max_cost_x_n', got {self.load_penalty!r}")
        if self.neighbours < 1:
            raise ValueError(f"local search neighbours must be at least 1, got {self.neighbours}")

    def record(self) -> dict:
        """The parameters as stored in results' extras."""
        return asdict(self)


# EARLI polishes decoded solutions within the fleet budget with all operators.
EARLI_POLISH = SearchParams(operators="all", neighbours=20, perturbation=True, load_penalty=1_000_000, vehicles="fleet")
# DeepACO's ants ignore the fleet, so its search starts unbounded (then repairs, see improve_within_fleet).
DEEPACO_POLISH = SearchParams(
    operators="hgs", neighbours=20, perturbation=False, load_penalty="max_cost_x_n", vehicles="one_per_client"
)


class PolishSearch:
    """The local search bound to one instance (building it costs more than one call)."""

    def __init__(self, instance: Instance, params: SearchParams, seed: int = 0) -> None:
        n = instance.size
        self.instance = instance
        self.params = params
        self._seed = seed
        vehicles = instance.fleet if params.vehicles == "fleet" else max(n - 1, 1)
        self.data = problem_data(instance, vehicles, durations=False)
        self._ls = self._search(self.data)
        self._fleet: tuple[pyvrp.ProblemData, search.LocalSearch] | None = None  # built on the first repair
        penalty = params.load_penalty
        if penalty == "max_cost_x_n":
            penalty = float(instance.cost.max()) * n + 1.0
        self._evaluator = pyvrp.CostEvaluator([penalty], 0, 0)
        self.repairs = 0  # solutions that needed the fleet repair
        self.failed_repairs = 0

    def _search(self, data: pyvrp.ProblemData) -> search.LocalSearch:
        k = max(1, min(self.params.neighbours, self.instance.size - 2))
        neighbours = search.compute_neighbours(data, search.NeighbourhoodParams(num_neighbours=k))
        rng = pyvrp.RandomNumberGenerator(seed=self._seed)
        if self.params.perturbation:
            ls = search.LocalSearch(data, rng, neighbours)  # PyVRP's default perturbation manager
        else:
            ls = search.LocalSearch(data, rng, neighbours, search.PerturbationManager(search.PerturbationParams(0, 0)))
        operators = search.OPERATORS if self.params.operators == "all" else _HGS
        for op in operators:
            if op.supports(data):
                ls.add_operator(op(data))
        return ls

    def to_pyvrp(self, solution: Solution) -> pyvrp.Solution:
        return to_pyvrp(self.data, solution)

    def _descend(self, ls: search.LocalSearch, data: pyvrp.ProblemData, solution: Solution) -> Solution | None:
        """The local optimum from `solution`, or None when it is overloaded."""
        found = ls(to_pyvrp(data, solution), self._evaluator, exhaustive=True)
        return from_pyvrp(found) if found.is_feasible() else None

    def improve(self, solution: Solution) -> Solution:
        """A local optimum reached from `solution`, within capacity (the input if the search ends overloaded)."""
        improved = self._descend(self._ls, self.data, solution)
        return solution if improved is None else improved

    def improve_within_fleet(self, solution: Solution) -> Solution | None:
        """As `improve`, also within `instance.fleet` routes (repairing if needed), or None when the repair fails."""
        improved = self.improve(solution)
        if improved.n_routes <= self.instance.fleet:
            return improved
        return self.repair_fleet(improved)

    def repair_fleet(self, solution: Solution) -> Solution | None:
        self.repairs += 1
        inst = self.instance
        if self._fleet is None:
            data = problem_data(inst, inst.fleet, durations=False)
            self._fleet = (data, self._search(data))
        data, ls = self._fleet
        routes = sorted((list(r) for r in solution.routes), key=lambda r: int(inst.demand[r].sum()))
        while len(routes) > inst.fleet:
            # Merge the two lightest routes: the least overload to repair.
            routes = sorted([routes[0] + routes[1]] + routes[2:], key=lambda r: int(inst.demand[r].sum()))
        found = self._descend(ls, data, Solution(tuple(tuple(r) for r in routes)))
        if found is None:
            self.failed_repairs += 1
        return found
