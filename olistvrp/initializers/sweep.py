"""Sweep (Gillett and Miller): angular order around the depot, cut by capacity.

Customers are ordered by their polar angle around the depot, counted from a
start angle in the sweep direction (ties: smaller node first), and the order
is cut greedily into capacity-feasible routes (`olistvrp.initializers.random_keys.cut_routes`).
Each route then visits its customers in nearest-neighbour order from the
depot on the (directed) cost matrix, since the angular order zigzags in and
out.

Angles come from the instance's planar coordinates `x`, `y` (metres for
cities, the unit square for synthetic sets); where those are all equal and
`lat`/`lng` exist, from an equirectangular projection of those.

Candidates: candidate 0 starts at angle -pi (due west) and sweeps
counter-clockwise; candidate k >= 1 starts at 2 pi (k + u) / K from there,
u uniform in [0, 1) drawn once from the seed, and odd k sweep clockwise.
Constructions over the fleet budget go through `olistvrp.initializers.fleet_repair`.
"""

from __future__ import annotations

import time

import numpy as np

from olistvrp.core.instance import Instance, Solution
from olistvrp.initializers import InitResult, check_arguments, make_result
from olistvrp.initializers.fleet_repair import fleet_aware_candidates
from olistvrp.initializers.random_keys import cut_routes


def polar_angles(instance: Instance) -> np.ndarray:
    """Angle in [-pi, pi] of every node around the depot (node 0 gets 0)."""
    x, y = instance.x, instance.y
    if np.ptp(x) == 0 and np.ptp(y) == 0 and instance.lat is not None and instance.lng is not None:
        y = instance.lat
        x = instance.lng * np.cos(np.radians(instance.lat[0]))
    return np.arctan2(y - y[0], x - x[0])


def sweep_order(angles: np.ndarray, start: float = -np.pi, clockwise: bool = False) -> np.ndarray:
    """Customers 1..N-1 by angle swept from `start` in the given direction (ties: smaller node)."""
    turned = (start - angles[1:]) if clockwise else (angles[1:] - start)
    # Rounded so that angles equal up to float noise tie (and then go by node).
    key = np.round(np.mod(turned, 2 * np.pi), 12)
    return np.lexsort((np.arange(1, angles.size), key)) + 1


def nearest_order(cost: np.ndarray, customers: np.ndarray) -> list[int]:
    """The customers in nearest-neighbour order from the depot (directed; ties: first in the given order)."""
    nodes = np.concatenate([[0], customers])
    sub = cost[np.ix_(nodes, nodes)].astype(np.float64)
    sub[:, 0] = np.inf
    route, current = [], 0
    for _ in range(customers.size):
        nxt = int(np.argmin(sub[current]))
        route.append(int(nodes[nxt]))
        sub[:, nxt] = np.inf
        current = nxt
    return route


def sweep(instance: Instance, start: float = -np.pi, clockwise: bool = False) -> Solution:
    """One sweep construction (capacity-feasible; the fleet budget is not looked at)."""
    order = sweep_order(polar_angles(instance), start, clockwise)
    if order.size == 0:
        return Solution(())
    route = cut_routes(order[None, :], instance.demand, instance.capacity)[0]
    cuts = np.flatnonzero(route[1:] != route[:-1]) + 1
    return Solution(tuple(tuple(nearest_order(instance.cost, part)) for part in np.split(order, cuts)))


def sweep_population(
    instance: Instance, n_solutions: int, seed: int, time_cap_s: float | None = None
) -> tuple[list[Solution], dict]:
    """Candidate 0 (west, counter-clockwise) first, then the other start angles by cost; fleet-repaired."""
    start = time.perf_counter()
    u = float(np.random.default_rng(seed).random())

    def build(k: int):
        angle = -np.pi + (2 * np.pi * (k + u) / n_solutions if k else 0.0)
        clockwise = bool(k % 2)
        return sweep(instance, angle, clockwise), {"start_angle": round(angle, 9), "clockwise": clockwise}

    solutions, info = fleet_aware_candidates(instance, n_solutions, build, time_cap_s, start)
    return solutions, {"variant": "sweep, capacity cuts, nearest-neighbour order per route", **info}


def sweep_initializer(instance: Instance, n_solutions: int, seed: int, time_cap_s: float | None = None) -> InitResult:
    """Registry entry `sweep`: K start angles (alternating directions), fleet-repaired."""
    check_arguments("sweep", n_solutions, time_cap_s)
    begin = time.perf_counter()
    solutions, info = sweep_population(instance, int(n_solutions), seed, time_cap_s)
    wall = time.perf_counter() - begin
    return make_result("sweep", instance, solutions, wall, extra=info)


def warm_up() -> float:
    """Compile (or load from numba's disk cache) the fleet repair's kernel before timed work; seconds taken."""
    from olistvrp.initializers import fleet_repair_kernel

    return fleet_repair_kernel.warm_up()
