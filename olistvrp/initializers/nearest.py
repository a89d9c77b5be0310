"""Greedy nearest neighbour on the (asymmetric) cost matrix, and a randomised variant.

From the current node go to the nearest unvisited customer that fits the
remaining capacity; when none fits, go back to the depot and start a new
route. `cost[i, j]` is read in the driving direction i -> j.

The randomised variant (to fill a population) either picks the first
customer of every route uniformly at random, or samples each next customer
among the k nearest that fit, or both; all randomness comes from the `rng`
argument.
"""

from __future__ import annotations

import time

import numpy as np

from olistvrp.core.instance import Instance, Solution
from olistvrp.initializers import InitResult, check_arguments, make_result

# Larger than any route cost, far from int64 overflow when compared.
_BLOCKED = np.int64(1) << np.int64(60)


def nearest_neighbour(
    instance: Instance,
    rng: np.random.Generator | None = None,
    *,
    random_first: bool = False,
    k: int = 1,
) -> Solution:
    """One nearest-neighbour solution; deterministic when `random_first` is False and k == 1."""
    if k < 1:
        raise ValueError(f"nearest_neighbour: k must be >= 1, got {k}")
    if (random_first or k > 1) and rng is None:
        raise ValueError("nearest_neighbour: the randomised variant needs an explicit rng")
    n = instance.size
    demand = instance.demand
    capacity = instance.capacity
    cost = instance.cost
    if int(cost.max()) >= _BLOCKED:
        raise ValueError(f"nearest_neighbour: {instance.name!r} has costs >= 2**60, beyond what the search can mask")
    # Added to a cost row, so one argmin per step finds the nearest unvisited
    # node; the depot is never a target. (A row read per step stays in cache,
    # unlike blanking a column of the matrix.)
    blocked = np.zeros(n, dtype=np.int64)
    blocked[0] = _BLOCKED
    unvisited = np.ones(n, dtype=bool)
    unvisited[0] = False
    left = n - 1
    routes: list[list[int]] = []
    route: list[int] = []
    current, remaining = 0, capacity
    while left:
        if current == 0 and random_first:
            nxt = int(rng.choice(np.flatnonzero(unvisited)))
        else:
            nxt = _next_customer(cost[current] + blocked, demand, remaining, rng, k)
        if nxt < 0:
            routes.append(route)
            route, current, remaining = [], 0, capacity
            continue
        route.append(nxt)
        remaining -= int(demand[nxt])
        blocked[nxt] = _BLOCKED
        unvisited[nxt] = False
        current = nxt
        left -= 1
    routes.append(route)
    return Solution(tuple(tuple(r) for r in routes))


def _next_customer(row: np.ndarray, demand: np.ndarray, remaining: int, rng: np.random.Generator | None, k: int) -> int:
    """The nearest (or one of the k nearest) unvisited customer that fits; -1 if none does."""
    if k == 1:
        nxt = int(row.argmin())
        if row[nxt] >= _BLOCKED:
            return -1
        if demand[nxt] <= remaining:
            return nxt
    # Only near the end of a route (or for k > 1) does the capacity mask cost a pass.
    masked = np.where(demand <= remaining, row, _BLOCKED)
    if k == 1:
        nxt = int(masked.argmin())
        return nxt if masked[nxt] < _BLOCKED else -1
    n_open = int(np.count_nonzero(masked < _BLOCKED))
    if n_open == 0:
        return -1
    k = min(k, n_open)
    nearest = np.argpartition(masked, k - 1)[:k]
    # Sort so the choice does not depend on argpartition's internal order.
    nearest = nearest[np.lexsort((nearest, masked[nearest]))]
    return int(nearest[rng.integers(k)])


def nn_population(
    instance: Instance,
    n_solutions: int,
    seed: int,
    *,
    k: int = 1,
    random_first: bool = True,
    time_cap_s: float | None = None,
    max_attempts_factor: int = 4,
) -> tuple[list[Solution], dict]:
    """The greedy solution first, then distinct randomised ones (sorted by cost) up to `n_solutions`.

    Duplicates are dropped and retried, at most `max_attempts_factor * n_solutions`
    draws in all; a time cap stops the draws (the greedy one is always made).
    """
    start = time.perf_counter()
    info: dict = {
        "variant": _variant_name(random_first, k),
        "attempts": 0,
        "duplicates_dropped": 0,
        "time_capped": False,
    }
    if n_solutions == 0:
        return [], info
    greedy = nearest_neighbour(instance)
    seen = {greedy.routes}
    others: list[Solution] = []
    rng = np.random.default_rng(seed)
    attempts = 0
    while len(others) < n_solutions - 1 and attempts < max_attempts_factor * n_solutions:
        if time_cap_s is not None and time.perf_counter() - start > time_cap_s:
            info["time_capped"] = True
            break
        attempts += 1
        solution = nearest_neighbour(instance, rng, random_first=random_first, k=k)
        if solution.routes in seen:
            info["duplicates_dropped"] += 1
            continue
        seen.add(solution.routes)
        others.append(solution)
    info["attempts"] = attempts
    costs = [s.cost(instance) for s in others]
    order = sorted(range(len(others)), key=lambda i: costs[i])
    solutions = [greedy] + [others[i] for i in order]
    if len(solutions) < n_solutions:
        reason = "time cap reached" if info["time_capped"] else "too many duplicate draws"
        info["short_by"] = n_solutions - len(solutions)
        info["short_reason"] = reason
    return solutions, info


def _variant_name(random_first: bool, k: int) -> str:
    parts = ["greedy first"]
    if random_first:
        parts.append("then random first customer per route")
    if k > 1:
        parts.append(f"sampled among the {k} nearest")
    return ", ".join(parts)


def nn_initializer(instance: Instance, n_solutions: int, seed: int, time_cap_s: float | None = None) -> InitResult:
    """Registry entry `nn`: the greedy solution plus randomised ones (random first customer per route)."""
    check_arguments("nn", n_solutions, time_cap_s)
    start = time.perf_counter()
    solutions, info = nn_population(instance, n_solutions, seed, time_cap_s=time_cap_s)
    wall = time.perf_counter() - start
    return make_result("nn", instance, solutions, wall, extra=info)
