"""The compiled fleet repair (numba): the same moves, and the same solutions, as the Python reference.

`repair(cost, demand, capacity, fleet, routes)` empties routes until at most
`fleet` are left, exactly as `olistvrp.initializers.fleet_repair` does in
Python (`repair_fleet(..., reference=True)`, whose docstring gives the rule):
the victims by (load, length, index), at most `max_victims` of them per step,
each tried with the rules "cheapest" then "best-fit"; reinsertion largest
demand first (ties in route order) at the first cheapest arc; the one-swap
ejection when a customer fits nowhere. The Python version rebuilds numpy
arrays of every arc for each customer it puts back (and an arcs x candidates
matrix for each ejection), which made it the largest cost of the savings
initializers at N = 500; the kernel scans the routes in place instead.

The routes are one flat array of customers, route after route, with each
route's start and length: inserting customer c at position p of route r
(`routes[r].insert(p, c)`) shifts the customers after it by one, and the arcs
are read in the reference's order (route 0's 0 -> c1, ..., cL -> 0, then route
1's, ...). Every tie-break is the reference's: the first minimum in that order
wins (strict `<`), the ejection picks e's arc by comparing its detour as a
float64 (as `np.where(room, delta, np.inf)` does) and the pair by the int64
total. Costs are int64 (as `Instance` stores them); the kernel also sums the
costs before and after (the int64 sums `solution_cost` makes, route by route).

numba compiles on first use (seconds) and caches the machine code on disk
(`cache=True`). Call `warm_up()` before any timed work.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from itertools import chain

import numpy as np
from numba import njit

_WARM = False
_NO_TOTAL = np.iinfo(np.int64).max  # the reference's total for a candidate whose customer has no room anywhere


@njit(cache=True, nogil=True)
def _insert(seq, start, length, n_routes, r, p, c):  # pragma: no cover (compiled)
    """`routes[r].insert(p, c)` on the flat representation."""
    end = start[n_routes - 1] + length[n_routes - 1]
    g = start[r] + p
    for t in range(end, g, -1):
        seq[t] = seq[t - 1]
    seq[g] = c
    length[r] += 1
    for q in range(r + 1, n_routes):
        start[q] += 1


@njit(cache=True, nogil=True)
def _eject_for(cost, demand, capacity, seq, start, length, load, n_routes, c):  # pragma: no cover (compiled)
    """The reference `_eject_for`: c takes the place of a smaller customer e (whose route then holds c),
    e goes to its first cheapest arc in another route with room; the first cheapest pair wins."""
    d = demand[c]
    found = False
    any_room = False
    best_total = _NO_TOTAL
    best_r = best_p = best_e = best_r2 = best_p2 = -1
    for r in range(n_routes):
        spare_r = capacity - load[r]
        base = start[r]
        n = length[r]
        for p in range(n):
            e = seq[base + p]
            de = demand[e]
            if not (de < d and spare_r + de >= d):
                continue
            # e's first cheapest arc (compared as float64, like the reference) in another route with room.
            r2 = -1
            p2 = -1
            best_v = np.inf
            best_delta = 0
            for q in range(n_routes):
                if q == r or capacity - load[q] < de:
                    continue
                qbase = start[q]
                qn = length[q]
                a = 0
                for k in range(qn + 1):
                    b = seq[qbase + k] if k < qn else 0
                    delta = cost[a, e] + cost[e, b] - cost[a, b]
                    v = float(delta)
                    if r2 < 0 or v < best_v:
                        best_v = v
                        best_delta = delta
                        r2 = q
                        p2 = k
                    a = b
            if r2 >= 0:
                any_room = True
                prev = seq[base + p - 1] if p > 0 else 0
                nxt = seq[base + p + 1] if p + 1 < n else 0
                swap = cost[prev, c] + cost[c, nxt] - cost[prev, e] - cost[e, nxt]
                total = swap + best_delta
            else:
                total = _NO_TOTAL
                r2 = 0  # the reference's argmin over no room at all: the first arc
                p2 = 0
            if not found or total < best_total:
                found = True
                best_total = total
                best_r = r
                best_p = p
                best_e = e
                best_r2 = r2
                best_p2 = p2
    if not found or not any_room:
        return False
    seq[start[best_r] + best_p] = c
    load[best_r] += d - demand[best_e]
    _insert(seq, start, length, n_routes, best_r2, best_p2, best_e)
    load[best_r2] += demand[best_e]
    return True


@njit(cache=True, nogil=True)
def _reinsert(cost, demand, capacity, seq, start, length, load, n_routes, customers, best_fit):  # pragma: no cover
    """The reference `_reinsert` (in place); False when a customer fits nowhere, even by a swap."""
    for c in customers:
        d = demand[c]
        fits = False
        tightest = 0
        for r in range(n_routes):
            s = capacity - load[r]
            if s >= d and (not fits or s < tightest):
                fits = True
                tightest = s
        if not fits:
            if not _eject_for(cost, demand, capacity, seq, start, length, load, n_routes, c):
                return False
            continue
        best = 0
        best_r = -1
        best_p = -1
        for r in range(n_routes):
            s = capacity - load[r]
            if s < d or (best_fit and s != tightest):
                continue
            base = start[r]
            n = length[r]
            a = 0
            for p in range(n + 1):
                b = seq[base + p] if p < n else 0
                delta = cost[a, c] + cost[c, b] - cost[a, b]
                if best_r < 0 or delta < best:
                    best = delta
                    best_r = r
                    best_p = p
                a = b
        _insert(seq, start, length, n_routes, best_r, best_p, c)
        load[best_r] += d
    return True


@njit(cache=True, nogil=True)
def _empty_one(cost, demand, capacity, seq, start, length, n_routes, max_victims):  # pragma: no cover (compiled)
    """The reference `_empty_one` (n_routes >= 2): (True, the routes less one) or (False, the routes unchanged)."""
    load = np.zeros(n_routes, np.int64)
    for r in range(n_routes):
        for t in range(start[r], start[r] + length[r]):
            load[r] += demand[seq[t]]
    total = start[n_routes - 1] + length[n_routes - 1]
    tried = np.zeros(n_routes, np.bool_)
    for _ in range(min(max_victims, n_routes)):
        # The next victim by (load, length, index).
        victim = -1
        for r in range(n_routes):
            if tried[r]:
                continue
            if victim < 0 or load[r] < load[victim] or (load[r] == load[victim] and length[r] < length[victim]):
                victim = r
        tried[victim] = True
        # Its customers, largest demand first, ties in route order (a stable insertion sort).
        n = length[victim]
        customers = seq[start[victim] : start[victim] + n].copy()
        for t in range(1, n):
            c = customers[t]
            u = t - 1
            while u >= 0 and demand[customers[u]] < demand[c]:
                customers[u + 1] = customers[u]
                u -= 1
            customers[u + 1] = c
        for rule in range(2):
            kept = np.zeros(total, np.int64)
            kept_start = np.zeros(n_routes - 1, np.int64)
            kept_length = np.zeros(n_routes - 1, np.int64)
            kept_load = np.zeros(n_routes - 1, np.int64)
            k = 0
            t = 0
            for r in range(n_routes):
                if r == victim:
                    continue
                kept_start[k] = t
                kept_length[k] = length[r]
                kept_load[k] = load[r]
                for i in range(start[r], start[r] + length[r]):
                    kept[t] = seq[i]
                    t += 1
                k += 1
            if _reinsert(
                cost, demand, capacity, kept, kept_start, kept_length, kept_load, n_routes - 1, customers, rule == 1
            ):
                return True, kept, kept_start, kept_length
    return False, seq, start, length


@njit(cache=True, nogil=True)
def _cost(cost, seq, length):  # pragma: no cover (compiled)
    """`solution_cost` of the routes: every arc, depot to depot."""
    total = 0
    t = 0
    for r in range(len(length)):
        a = 0
        for _ in range(length[r]):
            total += cost[a, seq[t]]
            a = seq[t]
            t += 1
        total += cost[a, 0]
    return total


@njit(cache=True, nogil=True)
def _repair(cost, demand, capacity, fleet, seq, length, max_victims):  # pragma: no cover (compiled)
    """(succeeded, routes, their lengths, cost before, cost after): the reference's repair loop."""
    before = _cost(cost, seq, length)
    n_routes = len(length)
    start = np.zeros(n_routes, np.int64)
    for r in range(1, n_routes):
        start[r] = start[r - 1] + length[r - 1]
    while n_routes > fleet:
        ok, seq, start, length = _empty_one(cost, demand, capacity, seq, start, length, n_routes, max_victims)
        if not ok:
            return False, seq, length, before, before
        n_routes -= 1
    return True, seq, length, before, _cost(cost, seq, length)


def repair(
    cost: np.ndarray,
    demand: np.ndarray,
    capacity: int,
    fleet: int,
    routes: Sequence[Sequence[int]],
    max_victims: int,
) -> tuple[list[list[int]], int, int] | None:
    """(the routes emptied down to at most `fleet`, the cost before, the cost after), or None when the
    repair fails: the reference's repair loop; the costs are `Solution.cost`'s.

    Parameters
    ----------
    cost
        (N, N) int64 costs.
    demand
        (N,) int64 demands, the depot first.
    capacity, fleet
        Vehicle capacity and the fleet budget (>= 1).
    routes
        Non-empty routes of customers 1..N-1.
    max_victims
        Routes tried per step, emptiest first.
    """
    global _WARM
    if cost.dtype != np.int64:
        raise TypeError(f"fleet_repair_kernel.repair needs int64 costs, got {cost.dtype}")
    if fleet < 1:
        raise ValueError(f"the fleet budget must be >= 1, got {fleet}")
    lengths = np.fromiter((len(r) for r in routes), dtype=np.int64, count=len(routes))
    seq = np.fromiter(chain.from_iterable(routes), dtype=np.int64, count=int(lengths.sum()))
    ok, seq, lengths, before, after = _repair(
        np.ascontiguousarray(cost),
        np.ascontiguousarray(demand, dtype=np.int64),
        int(capacity),
        int(fleet),
        seq,
        lengths,
        int(max_victims),
    )
    _WARM = True
    if not ok:
        return None
    flat = seq.tolist()
    out = []
    t = 0
    for n in lengths.tolist():
        out.append(flat[t : t + n])
        t += n
    return out, int(before), int(after)


def is_warm() -> bool:
    """Whether the kernel ran (or was warmed up) in this process."""
    return _WARM


def warm_up() -> float:
    """Compile (or load from numba's disk cache) the kernel; returns the seconds it took (0 when warm)."""
    if _WARM:
        return 0.0
    start = time.perf_counter()
    # Emptying (3,) needs the swap: 3 takes 4's place in (2, 4), and 4 moves next to 1. Read-only arrays,
    # as `Instance` holds them (numba compiles writable ones separately).
    cost = np.ones((5, 5), dtype=np.int64) - np.eye(5, dtype=np.int64)
    demand = np.array([0, 4, 2, 3, 1], dtype=np.int64)
    cost.flags.writeable = demand.flags.writeable = False
    repair(cost, demand, 5, 2, [[1], [2, 4], [3]], 4)
    return time.perf_counter() - start
