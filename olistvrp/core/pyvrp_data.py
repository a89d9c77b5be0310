"""Our Instance and Solution in PyVRP's terms, one adapter for every user of PyVRP
(the `pyvrp` solver, EARLI's local search, DeepACO's local search)."""

from __future__ import annotations

import numpy as np
import pyvrp

from olistvrp.core.instance import Instance, Solution


def problem_data(instance: Instance, n_vehicles: int | None = None, *, durations: bool = True) -> pyvrp.ProblemData:
    """Explicit int64 matrices, one depot at node 0, `n_vehicles` (default the fleet budget).

    With `durations`, the cost matrix is also the duration matrix; without,
    durations are zero (they play no part in a CVRP objective either way).
    """
    cost = np.ascontiguousarray(instance.cost, dtype=np.int64)
    locations = [pyvrp.Location(float(x), float(y)) for x, y in zip(instance.x, instance.y, strict=False)]
    clients = [pyvrp.Client(location=i, delivery=[int(instance.demand[i])]) for i in range(1, instance.size)]
    vehicles = instance.fleet if n_vehicles is None else int(n_vehicles)
    vehicle = pyvrp.VehicleType(num_available=vehicles, capacity=[int(instance.capacity)])
    duration = cost if durations else np.zeros_like(cost)
    # pyvrp's stubs spell a matrix ndarray[int, ...] (an old numpy shape spelling): an int64 array is what it takes.
    return pyvrp.ProblemData(
        locations, clients, [pyvrp.Depot(location=0)], [vehicle], [cost], [duration]  # type: ignore[list-item]
    )


def to_pyvrp(data: pyvrp.ProblemData, solution: Solution) -> pyvrp.Solution:
    # PyVRP's route integers are client indices: node - 1 with the single depot at 0.
    return pyvrp.Solution(data, [[c - 1 for c in route] for route in solution.routes])


def from_pyvrp(solution: pyvrp.Solution) -> Solution:
    return Solution(tuple(tuple(int(a.idx) + 1 for a in route if a.is_client()) for route in solution.routes()))
