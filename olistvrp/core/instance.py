"""The one `Instance` and one `Solution` type that every stage, solver,
initializer and file format speaks. Adapters convert at their edges.

Conventions (shared by all of olistvrp):

- Node 0 is the depot; nodes 1..N-1 are customers. `size` is N, the number
  of nodes including the depot (the paper's "N = 100" instances have 99
  customers).
- `cost[i, j]` is the integer cost of driving from i to j (seconds for road
  instances, scaled distance for synthetic / CVRPLIB ones; `cost_unit` says
  which). It may be asymmetric.
- A route is the sequence of customers a vehicle visits; the depot at both
  ends is implicit and never written.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from olistvrp.core.numbers import QUANTITY_MAX, integer, integers, numbers

Route = tuple[int, ...]


def _frozen_array(values: Any, dtype: Any, name: str, ndim: int) -> np.ndarray:
    array = np.array(values, dtype=dtype, copy=True)
    if array.ndim != ndim:
        raise ValueError(f"Instance.{name} must have {ndim} dimension(s), got shape {array.shape}")
    array.flags.writeable = False
    return array


def _as_int_array(values: Any, name: str, ndim: int) -> np.ndarray:
    # Exact integers only: a fraction, NaN, a boolean or a value past QUANTITY_MAX is refused, never cast.
    return _frozen_array(integers(values, f"Instance.{name}", low=0, high=QUANTITY_MAX), np.int64, name, ndim)


@dataclass(frozen=True, eq=False)
class Instance:
    """A capacitated VRP instance with an explicit (possibly asymmetric) cost matrix."""

    name: str
    cost: np.ndarray  # (N, N) int64
    demand: np.ndarray  # (N,) int64, demand[0] == 0
    capacity: int
    fleet: int  # the fleet budget: at most this many routes
    x: np.ndarray  # (N,) float64, local coordinates (metres for cities)
    y: np.ndarray  # (N,) float64
    lat: np.ndarray | None = None  # (N,) float64 where the nodes are real places
    lng: np.ndarray | None = None
    city: str = "unknown"  # city preset, "synthetic" or "cvrplib"
    split: str = "unknown"  # train / val / test
    cost_unit: str = "unknown"  # "s" (driving seconds), "m", "1e-4 unit", ...
    seed: int | None = None
    provenance: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        cost = _as_int_array(self.cost, "cost", 2)
        n = cost.shape[0]
        if cost.shape != (n, n) or n < 2:
            raise ValueError(f"Instance.cost must be square with at least 2 nodes, got {cost.shape}")
        if np.any(cost < 0):
            raise ValueError("Instance.cost holds negative entries")
        demand = _as_int_array(self.demand, "demand", 1)
        if demand.shape != (n,):
            raise ValueError(f"Instance.demand has shape {demand.shape}, expected ({n},)")
        if demand[0] != 0:
            raise ValueError(f"Instance.demand[0] (the depot) must be 0, got {demand[0]}")
        if np.any(demand[1:] <= 0):
            bad = np.flatnonzero(demand <= 0)
            bad = bad[bad > 0][:5].tolist()
            raise ValueError(f"Instance.demand must be positive for customers; nodes {bad} are not")
        capacity = integer(self.capacity, "Instance.capacity", low=1, high=QUANTITY_MAX)
        if demand.max() > capacity:
            node = int(demand.argmax())
            raise ValueError(f"impossible demand: node {node} needs {demand[node]} > capacity {capacity}")
        fleet = integer(self.fleet, "Instance.fleet", low=1, high=QUANTITY_MAX)
        set_(self, "cost", cost)
        set_(self, "demand", demand)
        set_(self, "capacity", capacity)
        set_(self, "fleet", fleet)
        for name in ("x", "y", "lat", "lng"):
            values = getattr(self, name)
            if values is None:
                continue
            array = _frozen_array(numbers(values, f"Instance.{name}"), np.float64, name, 1)
            if array.shape != (n,):
                raise ValueError(f"Instance.{name} has shape {array.shape}, expected ({n},)")
            set_(self, name, array)
        # JSON round trip: provenance must be storable in every format.
        set_(self, "provenance", MappingProxyType(json.loads(json.dumps(dict(self.provenance)))))

    @property
    def size(self) -> int:
        """N, the number of nodes including the depot."""
        return int(self.cost.shape[0])

    @property
    def n_customers(self) -> int:
        return self.size - 1

    @property
    def fleet_lower_bound(self) -> int:
        """ceil(sum of demands / capacity): no solution uses fewer routes."""
        return int(-(-int(self.demand.sum()) // self.capacity))

    def check_fleet(self) -> Instance:
        """`self` when its fleet can serve every customer, else a ValueError. Readers of dataset files call
        it (a stored fleet below the bound is damage); code may build such instances on purpose."""
        if self.fleet < self.fleet_lower_bound:
            raise ValueError(
                f"fleet {self.fleet} is below ceil(sum of demands / capacity) = {self.fleet_lower_bound}: "
                "no solution can serve every customer"
            )
        return self

    @property
    def coords(self) -> np.ndarray:
        return np.stack([self.x, self.y], axis=1)

    def replace(self, **changes: Any) -> Instance:
        return replace(self, **changes)

    def __reduce__(self) -> tuple:
        # The read-only provenance view does not pickle: rebuild through the constructor
        # (which checks and freezes again), so worker processes get Instances as they are.
        state = {f.name: getattr(self, f.name) for f in fields(self)}
        state["provenance"] = dict(self.provenance)
        return (_instance_from_fields, (state,))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Instance):
            return NotImplemented
        return instance_differences(self, other) == []

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"Instance(name={self.name!r}, city={self.city!r}, split={self.split!r}, "
            f"size={self.size}, capacity={self.capacity}, fleet={self.fleet})"
        )


def _instance_from_fields(state: Mapping[str, Any]) -> Instance:
    return Instance(**state)


def instance_differences(a: Instance, b: Instance, *, atol: float = 1e-9) -> list[str]:
    """Names of the fields in which two instances differ (empty when equal)."""
    diffs = []
    for name in ("name", "capacity", "fleet", "city", "split", "cost_unit", "seed"):
        if getattr(a, name) != getattr(b, name):
            diffs.append(name)
    for name in ("cost", "demand"):
        if not np.array_equal(getattr(a, name), getattr(b, name)):
            diffs.append(name)
    for name in ("x", "y", "lat", "lng"):
        va, vb = getattr(a, name), getattr(b, name)
        if (
            (va is None) != (vb is None)
            or va is not None
            and not np.allclose(va, vb, atol=atol, rtol=0, equal_nan=True)
        ):
            diffs.append(name)
    if dict(a.provenance) != dict(b.provenance):
        diffs.append("provenance")
    return diffs


@dataclass(frozen=True)
class Solution:
    """Routes as tuples of customer node indices (1..N-1); depots implicit."""

    routes: tuple[Route, ...]

    def __post_init__(self) -> None:
        routes = tuple(tuple(int(c) for c in route) for route in self.routes)
        object.__setattr__(self, "routes", tuple(r for r in routes if r))

    @classmethod
    def from_giant_tour(cls, tour: Iterable[int]) -> Solution:
        """From a node sequence where 0 separates routes, e.g. [0, 3, 1, 0, 2, 0]."""
        routes: list[list[int]] = [[]]
        for node in tour:
            if int(node) == 0:
                routes.append([])
            else:
                routes[-1].append(int(node))
        return cls(tuple(tuple(r) for r in routes))

    def giant_tour(self) -> list[int]:
        tour = [0]
        for route in self.routes:
            tour.extend(route)
            tour.append(0)
        return tour

    @property
    def n_routes(self) -> int:
        return len(self.routes)

    def cost(self, instance: Instance) -> int:
        return solution_cost(instance, self.routes)

    def loads(self, instance: Instance) -> np.ndarray:
        return np.array([int(instance.demand[list(r)].sum()) for r in self.routes], dtype=np.int64)

    def is_feasible(self, instance: Instance, *, respect_fleet: bool = True) -> bool:
        return not check_solution(instance, self, respect_fleet=respect_fleet)


def solution_cost(instance: Instance, routes: Sequence[Sequence[int]]) -> int:
    """Sum of cost[i, j] along every route, depot to depot (asymmetric-aware)."""
    total = 0
    cost = instance.cost
    for route in routes:
        if len(route) == 0:
            continue
        path = np.fromiter(route, dtype=np.int64)
        total += int(cost[0, path[0]]) + int(cost[path[-1], 0])
        if len(path) > 1:
            total += int(cost[path[:-1], path[1:]].sum())
    return total


def check_solution(instance: Instance, solution: Solution, *, respect_fleet: bool = True) -> list[str]:
    """Every way in which `solution` is not a feasible CVRP solution of `instance`.

    Independent of any solver: each customer exactly once, indices valid,
    loads within capacity, and (optionally) at most `instance.fleet` routes.
    """
    problems: list[str] = []
    n = instance.size
    seen = np.zeros(n, dtype=np.int64)
    for k, route in enumerate(solution.routes):
        for node in route:
            if not 1 <= node < n:
                problems.append(f"route {k} visits invalid node {node}")
            else:
                seen[node] += 1
    missing = np.flatnonzero(seen[1:] == 0) + 1
    repeated = np.flatnonzero(seen[1:] > 1) + 1
    if missing.size:
        problems.append(f"customers never visited: {missing[:10].tolist()}" + (" ..." if missing.size > 10 else ""))
    if repeated.size:
        problems.append(f"customers visited more than once: {repeated[:10].tolist()}")
    for k, route in enumerate(solution.routes):
        valid = [c for c in route if 1 <= c < n]
        load = int(instance.demand[valid].sum())
        if load > instance.capacity:
            problems.append(f"route {k} carries {load} > capacity {instance.capacity}")
    if respect_fleet and solution.n_routes > instance.fleet:
        problems.append(f"{solution.n_routes} routes exceed the fleet budget of {instance.fleet}")
    return problems
