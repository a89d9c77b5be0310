"""TNT (tent map) and QBL (quasi-opposition based learning) on random keys.

As in the EARLI supplement: draw n random key vectors in [0, 1]^(N-1), map
each (one tent-map iterate for TNT, a quasi-opposite point for QBL), decode
every key vector of the joint set of 2n to a visiting order (argsort), cut
the order into capacity-feasible routes, then fill each route with the
customers of later routes that fit its residual capacity, and keep the n
cheapest solutions.

Cutting greedily and then filling route by route, scanning later customers in
visiting order, gives exactly first-fit bin packing over the visiting order,
with each route visiting its customers in that order (tests check this against
a literal implementation); first fit is what is computed here, for all key
vectors at once.
"""

from __future__ import annotations

import time

import numpy as np

from olistvrp.core.instance import Instance, Solution
from olistvrp.initializers import InitResult, check_arguments, make_result


def tent_map(keys: np.ndarray) -> np.ndarray:
    """One iterate of the tent map x -> 2x (x < 1/2), 2(1 - x) (x >= 1/2)."""
    return np.where(keys < 0.5, 2.0 * keys, 2.0 * (1.0 - keys))


def quasi_opposite(keys: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Quasi-opposite points on [0, 1]: uniform between the centre 1/2 and the opposite 1 - x."""
    centre = 0.5
    return centre + (1.0 - keys - centre) * rng.random(keys.shape)


def decode(keys: np.ndarray) -> np.ndarray:
    """Random keys (K, N-1) -> visiting orders (K, N-1) of customers 1..N-1 (ascending key first)."""
    return np.argsort(keys, axis=1, kind="stable") + 1


def cut_routes(orders: np.ndarray, demand: np.ndarray, capacity: int) -> np.ndarray:
    """Route index of every position when each order is cut greedily into capacity-feasible routes."""
    d = demand[orders]
    n_keys, m = d.shape
    route = np.zeros((n_keys, m), dtype=np.int64)
    load = np.zeros(n_keys, dtype=np.int64)
    current = np.zeros(n_keys, dtype=np.int64)
    for t in range(m):
        load += d[:, t]
        over = load > capacity
        current += over
        load = np.where(over, d[:, t], load)
        route[:, t] = current
    return route


def first_fit(orders: np.ndarray, demand: np.ndarray, capacity: int) -> np.ndarray:
    """Route (bin) index of every position under first-fit packing in visiting order.

    Route indices in use are 0..R-1 (a route is opened only when no open one fits).
    """
    d = demand[orders]
    n_keys, m = d.shape
    # Under first fit any two routes together carry more than the capacity,
    # so R < 2 * total / capacity + 2: that many columns always suffice.
    width = min(m, 2 * int(-(-int(d.sum(axis=1).max()) // capacity)) + 2)
    residual = np.full((n_keys, width), capacity, dtype=np.int64)
    bins = np.empty((n_keys, m), dtype=np.int64)
    rows = np.arange(n_keys)
    for t in range(m):
        dt = d[:, t]
        b = (residual >= dt[:, None]).argmax(axis=1)
        residual[rows, b] -= dt
        bins[:, t] = b
    if np.any(residual < 0):  # cannot happen while every demand <= capacity (Instance checks it)
        raise AssertionError("first_fit overfilled a route")
    return bins


def route_sequences(orders: np.ndarray, bins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Customers grouped by route, each route in visiting order: (sequence, route index), both (K, N-1)."""
    n_keys, m = orders.shape
    rows = np.arange(n_keys)[:, None]
    idx = np.argsort(bins * m + np.arange(m), axis=1, kind="stable")
    return orders[rows, idx], bins[rows, idx]


def sequence_costs(cost: np.ndarray, seq: np.ndarray, route: np.ndarray) -> np.ndarray:
    """Total cost of each grouped sequence, depot to depot per route (asymmetric-aware)."""
    n_keys = seq.shape[0]
    starts = np.ones(seq.shape, dtype=bool)
    starts[:, 1:] = route[:, 1:] != route[:, :-1]
    ends = np.ones(seq.shape, dtype=bool)
    ends[:, :-1] = starts[:, 1:]
    prev = np.zeros(seq.shape, dtype=np.int64)
    prev[:, 1:] = seq[:, :-1]
    prev[starts] = 0
    inner = cost[prev, seq].sum(axis=1)
    back = np.where(ends, cost[seq, 0], 0).sum(axis=1)
    return (inner + back).reshape(n_keys)


def to_solution(seq: np.ndarray, route: np.ndarray) -> Solution:
    cuts = np.flatnonzero(route[1:] != route[:-1]) + 1
    return Solution(tuple(tuple(part.tolist()) for part in np.split(seq, cuts)))


def random_keys_solutions(instance: Instance, n_solutions: int, seed: int, method: str) -> tuple[list[Solution], dict]:
    """The n cheapest solutions of the joint set (n random key vectors and their n mapped ones)."""
    if method not in ("tnt", "qbl"):
        raise ValueError(f"random keys method must be 'tnt' or 'qbl', got {method!r}")
    m = instance.n_customers
    info: dict = {
        "method": method,
        "joint": 2 * n_solutions,
        "from_mapped": 0,
        "routes_before_fill": [],
        "routes_after_fill": [],
        "joint_costs": [],
    }
    if n_solutions == 0:
        return [], info
    rng = np.random.default_rng(seed)
    keys = rng.random((n_solutions, m))
    mapped = tent_map(keys) if method == "tnt" else quasi_opposite(keys, rng)
    joint = np.concatenate([keys, mapped])
    orders = decode(joint)
    bins = first_fit(orders, instance.demand, instance.capacity)
    seq, route = route_sequences(orders, bins)
    costs = sequence_costs(instance.cost, seq, route)
    best = np.argsort(costs, kind="stable")[:n_solutions]
    solutions = [to_solution(seq[i], route[i]) for i in best]
    # Diagnostics only for the kept vectors: this call's time is charged to the solver's budget.
    before = cut_routes(orders[best], instance.demand, instance.capacity)[:, -1] + 1
    info.update(
        from_mapped=int(np.count_nonzero(best >= n_solutions)),
        routes_before_fill=[int(b) for b in before],
        routes_after_fill=[s.n_routes for s in solutions],
        joint_costs=[int(c) for c in costs],
    )
    return solutions, info


def _initializer(method: str, instance: Instance, n_solutions: int, seed: int, time_cap_s: float | None) -> InitResult:
    check_arguments(method, n_solutions, time_cap_s)
    start = time.perf_counter()
    solutions, info = random_keys_solutions(instance, int(n_solutions), seed, method)
    wall = time.perf_counter() - start
    # One vectorised pass: a cap cannot stop it midway, so an overrun is reported, not hidden.
    info["time_cap_exceeded"] = time_cap_s is not None and wall > time_cap_s
    return make_result(method, instance, solutions, wall, extra=info)


def tnt_initializer(instance: Instance, n_solutions: int, seed: int, time_cap_s: float | None = None) -> InitResult:
    """Registry entry `tnt`: random keys and their tent-map iterates, best n of the joint set."""
    return _initializer("tnt", instance, n_solutions, seed, time_cap_s)


def qbl_initializer(instance: Instance, n_solutions: int, seed: int, time_cap_s: float | None = None) -> InitResult:
    """Registry entry `qbl`: random keys and their quasi-opposite points, best n of the joint set."""
    return _initializer("qbl", instance, n_solutions, seed, time_cap_s)
