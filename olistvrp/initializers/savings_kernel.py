"""The compiled parallel savings method (numba): the same rule, and the same solutions, as the Python reference.

`join(s, demand, capacity)` goes through every pair with a positive saving by
decreasing saving (ties: smaller i, then smaller j) and joins the route ending
at i to the route starting at j when both ends are free and the load fits
(`olistvrp.initializers.savings.parallel_savings` is the Python reference).
It works in value levels: the first holds about `first` pairs, each next one
`GROWTH` times more (cuts from a strided sample), the last reaches 0. A level
scans only the rows whose customer still ends a route and the columns whose
customer still starts one (and whose load leaves room for some partner: loads
only grow), orders what it finds with a stable radix sort and joins. A pair
left out of a scan could never join again, and a level is a value range (equal
values share one), so this is the one-pass rule exactly. `construct` also
computes the savings (and their noise) itself, with the same float operations
as `savings_matrix`.

numba compiles on first use (seconds) and caches the machine code on disk
(`cache=True`; a later process loads it in well under a second). Call
`warm_up()` before any timed work: `olistvrp.initializers.savings` says on
stderr when a compile happened inside a call (and was charged to it).
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

_WARM = False
GROWTH = 2  # pairs of a value level over those of the one before


@njit(cache=True, nogil=True)
def _order(values: np.ndarray) -> np.ndarray:  # pragma: no cover (compiled)
    """Indices of `values` (all > 0) by decreasing value, ties in input order: stable LSD radix sort.

    Positive doubles compare like their bit patterns read as int64, so the key
    max_int64 - bits sorts ascending in the wanted order, one byte per pass."""
    n = len(values)
    keys = np.iinfo(np.int64).max - values.view(np.int64)
    idx = np.arange(n)
    keys_out = np.empty(n, np.int64)
    idx_out = np.empty(n, np.int64)
    count = np.empty(257, np.int64)
    for shift in range(0, 64, 8):
        count[:] = 0
        for t in range(n):
            count[((keys[t] >> shift) & 255) + 1] += 1
        if count[1:].max() == n:
            continue  # every key has the same byte here: the pass would move nothing
        for d in range(256):
            count[d + 1] += count[d]
        for t in range(n):
            d = (keys[t] >> shift) & 255
            p = count[d]
            count[d] = p + 1
            keys_out[p] = keys[t]
            idx_out[p] = idx[t]
        keys, keys_out = keys_out, keys
        idx, idx_out = idx_out, idx
    return idx


@njit(cache=True, nogil=True)
def _sort_desc(values: np.ndarray) -> np.ndarray:  # pragma: no cover (compiled)
    """`_order`, with an insertion sort for short inputs (stable too)."""
    n = len(values)
    if n > 48:
        return _order(values)
    idx = np.arange(n)
    for t in range(1, n):
        k = idx[t]
        v = values[k]
        u = t - 1
        while u >= 0 and values[idx[u]] < v:
            idx[u + 1] = idx[u]
            u -= 1
        idx[u + 1] = k
    return idx


@njit(cache=True, nogil=True)
def _savings(cost: np.ndarray, lam: float, noise: float, u: np.ndarray) -> np.ndarray:  # pragma: no cover
    """`savings_matrix(cost, lam)`, times (1 + noise * u) where noise != 0: the same float operations
    (the integer costs made float64 first, as `savings_matrix` does)."""
    n = cost.shape[0]
    m = n - 1
    s = np.empty((m, m))
    for a in range(m):
        ca0 = float(cost[a + 1, 0])
        for b in range(m):
            if a == b:
                s[a, b] = -np.inf
                continue
            v = (ca0 + float(cost[0, b + 1])) - lam * float(cost[a + 1, b + 1])
            if noise != 0.0:
                v = v * (1.0 + noise * u[a, b])
            s[a, b] = v
    return s


@njit(cache=True, nogil=True)
def _guided(
    fixed: np.ndarray, inner: np.ndarray, lam: float, noise: float, u: np.ndarray
) -> np.ndarray:  # pragma: no cover
    """(fixed - lam * inner) * (1 + noise * u) where noise != 0, with numpy's float operations in numpy's order
    (so `heat_savings` gets the bytes its numpy form gave, without two (m, m) temporaries per candidate)."""
    m = fixed.shape[0]
    s = np.empty((m, m))
    for a in range(m):
        for b in range(m):
            v = fixed[a, b] - lam * inner[a, b]
            if noise != 0.0:
                v = v * (1.0 + noise * u[a, b])
            s[a, b] = v
    return s


@njit(cache=True, nogil=True)
def _join(s: np.ndarray, demand: np.ndarray, capacity: int, first: int):  # pragma: no cover (compiled)
    m = s.shape[0]
    n = m + 1
    succ = np.zeros(n, np.int64)
    pred = np.zeros(n, np.int64)
    head = np.arange(n)  # head[e]: first customer of the route ending at e
    tail = np.arange(n)  # tail[b]: last customer of the route starting at b
    load = demand.copy()
    # Value levels from a strided sample: about `first` pairs above the first cut, twice as
    # many in each next level, the last one down to 0. A level is a value range, so equal
    # values share a level and the levels go by decreasing value.
    flat = s.ravel()
    step = max(1, m * m // 4096)
    sample = np.empty(len(range(0, m * m, step)))
    k = 0
    for t in range(0, m * m, step):
        if flat[t] > 0:
            sample[k] = flat[t]
            k += 1
    sample = sample[:k]
    ranked = sample[_order(sample)] if k else sample
    cuts = []
    rank = max(1, first // step)
    while rank < k:
        cuts.append(ranked[rank - 1])
        rank *= GROWTH
    cuts.append(0.0)
    rows = np.empty(m, np.int64)
    cols = np.empty(m, np.int64)
    ti = np.empty(m * m, np.int32)
    tj = np.empty(m * m, np.int32)
    tv = np.empty(m * m, np.float64)
    upper = np.inf
    for lower in cuts:
        # Ends that can still join: i ends a route, j starts one, and some partner fits the load
        # (loads only grow, so a route too full now stays too full).
        min_row = capacity + 1
        min_col = capacity + 1
        for c in range(1, n):
            if succ[c] == 0:
                min_row = min(min_row, load[head[c]])
            if pred[c] == 0:
                min_col = min(min_col, load[c])
        n_rows = 0
        n_cols = 0
        for c in range(1, n):
            if succ[c] == 0 and load[head[c]] + min_col <= capacity:
                rows[n_rows] = c - 1
                n_rows += 1
            if pred[c] == 0 and load[c] + min_row <= capacity:
                cols[n_cols] = c - 1
                n_cols += 1
        found = 0
        for r in range(n_rows):  # row-major: the (i, j) tie order
            a = rows[r]
            for q in range(n_cols):
                b = cols[q]
                v = s[a, b]
                if v < upper and (v > lower if lower == 0.0 else v >= lower):
                    ti[found] = a + 1
                    tj[found] = b + 1
                    tv[found] = v
                    found += 1
        upper = lower
        if found == 0:
            continue
        order = _sort_desc(tv[:found])
        for q in range(found):
            i = ti[order[q]]
            j = tj[order[q]]
            if succ[i] != 0 or pred[j] != 0:
                continue  # i no longer ends a route, or j no longer starts one
            h = head[i]
            if h == j:
                continue  # the same route: joining would close a cycle
            joined = load[h] + load[j]
            if joined > capacity:
                continue
            b = tail[j]
            succ[i] = j
            pred[j] = i
            tail[h] = b
            head[b] = h
            load[h] = joined
    return succ, pred


def join(s: np.ndarray, demand: np.ndarray, capacity: int, first: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Successor and predecessor of every node (0 = none) after the parallel savings join.

    Parameters
    ----------
    s
        (m, m) savings of the m customers, float64 (`savings_matrix`); only entries > 0 are joined.
    demand
        (m + 1,) demands, the depot first.
    capacity
        Vehicle capacity.
    first
        About how many pairs the first value level holds (default 8 m); the result does not depend on it.

    Returns
    -------
    succ, pred
        int64 arrays of length m + 1.
    """
    global _WARM
    s = np.ascontiguousarray(s, dtype=np.float64)
    first = int(first or 8 * s.shape[0])
    if first < 1:
        raise ValueError(f"first must be >= 1, got {first}")
    result = _join(s, np.asarray(demand, dtype=np.int64).copy(), int(capacity), first)
    _WARM = True
    return result


def construct(
    cost: np.ndarray, lam: float, noise: float, u: np.ndarray | None, demand: np.ndarray, capacity: int
) -> tuple[np.ndarray, np.ndarray]:
    """`join` of the savings `savings_matrix(cost, lam) * (1 + noise * u)`, computed in the kernel.

    `u` is the (m, m) uniform draw of the noise (ignored, and may be None, when `noise` is 0)."""
    # Instance costs are int64: read as they are (no float copy of the matrix per candidate).
    c = cost if cost.dtype == np.int64 and cost.flags.c_contiguous else np.ascontiguousarray(cost, dtype=np.float64)
    m = c.shape[0] - 1
    if noise:
        u = np.ascontiguousarray(u, dtype=np.float64)
        if u.shape != (m, m):
            raise ValueError(f"the noise draw must have shape {(m, m)}, got {u.shape}")
    else:
        u = np.empty((0, 0))
    return join(_savings(c, float(lam), float(noise), u), demand, capacity)


def guided_construct(
    fixed: np.ndarray,
    inner: np.ndarray,
    lam: float,
    noise: float,
    u: np.ndarray | None,
    demand: np.ndarray,
    capacity: int,
) -> tuple[np.ndarray, np.ndarray]:
    """`join` of the savings (fixed - lam * inner) * (1 + noise * u), computed in the kernel: the guided savings
    of `olistvrp.initializers.heat_savings` (fixed and inner (m, m) float64)."""
    m = fixed.shape[0]
    if noise:
        u = np.ascontiguousarray(u, dtype=np.float64)
        if u.shape != (m, m):
            raise ValueError(f"the noise draw must have shape {(m, m)}, got {u.shape}")
    else:
        u = np.empty((0, 0))
    s = _guided(
        np.ascontiguousarray(fixed, dtype=np.float64),
        np.ascontiguousarray(inner, dtype=np.float64),
        float(lam),
        float(noise),
        u,
    )
    return join(s, demand, capacity)


def compiled() -> bool:
    """Whether the kernel (and the fleet repair's) runs without compiling first in this process."""
    from olistvrp.initializers import fleet_repair_kernel

    return _WARM and fleet_repair_kernel.is_warm()


def warm_up() -> float:
    """Compile (or load from numba's disk cache) the kernel and the fleet repair's, which every savings start
    calls; returns the seconds it took (0 when warm)."""
    from olistvrp.initializers import fleet_repair_kernel

    return _warm_up() + fleet_repair_kernel.warm_up()


def _warm_up() -> float:
    if _WARM:
        return 0.0
    start = time.perf_counter()
    cost = np.array([[0, 2, 2], [2, 0, 1], [2, 1, 0]])
    construct(cost, 1.0, 0.0, None, np.array([0, 1, 1]), 2)
    construct(cost, 1.0, 0.01, np.zeros((2, 2)), np.array([0, 1, 1]), 2)
    fixed = np.array([[-np.inf, 3.0], [3.0, -np.inf]])
    guided_construct(fixed, np.ones((2, 2)), 1.0, 0.0, None, np.array([0, 1, 1]), 2)
    guided_construct(fixed, np.ones((2, 2)), 1.0, 0.01, np.zeros((2, 2)), np.array([0, 1, 1]), 2)
    return time.perf_counter() - start
