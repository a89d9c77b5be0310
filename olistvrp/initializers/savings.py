"""Clarke-Wright savings (parallel version) on the directed cost matrix, and randomised variants.

Every customer starts on its own route 0 -> i -> 0. Joining the route that
ends at i to the route that starts at j saves

    s(i, j) = c(i, 0) + c(0, j) - lambda * c(i, j)

(lambda = 1 is the plain method; `cost[i, j]` is read in the driving
direction, so asymmetric road matrices need no symmetrisation and no route
is ever reversed). The parallel version goes through all pairs by decreasing
saving and joins whenever i still ends a route, j still starts another and
the joined load fits the capacity; pairs with no positive saving are never
joined.

Speed: the savings matrix is numpy; the join runs compiled
(`olistvrp.initializers.savings_kernel`, numba). Both it and the Python
reference `parallel_savings` take the pairs in rounds of the best remaining
ones and drop, between rounds, every pair whose ends are already taken; the
result is exactly the one-pass rule over all N^2 pairs, and the two give the
same solutions (tested). `clarke_wright(..., reference=True)` runs the
reference.

Candidates for a population: candidate 0 is the plain construction; candidate
k >= 1 draws lambda uniformly in `LAMBDA_RANGE` and multiplies every saving by
(1 + `NOISE` * u), u uniform in [-1, 1] (which also breaks ties at random).
Constructions over the fleet budget go through `olistvrp.initializers.fleet_repair`.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from olistvrp.core.instance import Instance, Solution
from olistvrp.initializers import InitResult, check_arguments, make_result
from olistvrp.initializers.fleet_repair import fleet_aware_candidates

# Tuned on synthetic N=500 (best of 8 vs the plain one): wider lambda ranges or
# noise above about 1 % give worse candidates; the small noise only breaks ties.
LAMBDA_RANGE = (0.9, 1.3)
NOISE = 0.002


def savings_matrix(cost: np.ndarray, lam: float = 1.0) -> np.ndarray:
    """s[i-1, j-1] = c(i, 0) + c(0, j) - lam * c(i, j) for customers i != j (float64; diagonal -inf)."""
    c = cost.astype(np.float64)
    s = c[1:, :1] + c[:1, 1:] - lam * c[1:, 1:]
    np.fill_diagonal(s, -np.inf)
    return s


def _join(pairs: np.ndarray, state: dict, capacity: int) -> None:
    """Go through ordered flat pair indices (i-1) * m + (j-1), joining where the rule allows (in place)."""
    m = state["m"]
    succ, pred, head, tail, load = state["succ"], state["pred"], state["head"], state["tail"], state["load"]
    rows, cols = np.divmod(pairs, m)
    for i, j in zip((rows + 1).tolist(), (cols + 1).tolist(), strict=False):
        if succ[i] or pred[j]:
            continue  # i no longer ends a route, or j no longer starts one
        a = head[i]
        if a == j:
            continue  # the same route: joining would close a cycle
        joined = load[a] + load[j]
        if joined > capacity:
            continue
        b = tail[j]
        succ[i] = j
        pred[j] = i
        tail[a] = b
        head[b] = a
        load[a] = joined


def parallel_savings(s: np.ndarray, demand: np.ndarray, capacity: int, block: int | None = None) -> Solution:
    """The parallel savings join over all pairs with a positive saving, by decreasing saving
    (ties: smaller i, then smaller j); routes kept as linked lists (0 = none).

    Exactly the one-pass rule, done in rounds: a round takes the `block` best
    remaining pairs (all pairs tied with the last one included), sorts them and
    joins in order; before the next round the pairs whose i already has a
    successor or whose j already has a predecessor are dropped in one numpy
    pass (a node never loses its neighbour again, so the pass would skip them).
    """
    m = s.shape[0]
    n = m + 1
    block = block or max(64, 8 * m)
    state = {
        "m": m,
        "succ": [0] * n,
        "pred": [0] * n,
        "head": list(range(n)),
        "tail": list(range(n)),
        "load": demand.tolist(),
    }  # head[e]: first customer of the route ending at e; tail[b]: last
    flat = s.ravel()
    pairs = np.flatnonzero(flat > 0)  # ascending: the (i, j) tie order
    values = flat[pairs]
    first = True
    while pairs.size:
        if not first:
            open_ = (np.asarray(state["succ"])[pairs // m + 1] == 0) & (np.asarray(state["pred"])[pairs % m + 1] == 0)
            pairs, values = pairs[open_], values[open_]
            if not pairs.size:
                break
        first = False
        if pairs.size > block:
            cut = np.partition(values, pairs.size - block)[pairs.size - block]
            take = values >= cut
        else:
            take = np.ones(pairs.size, dtype=bool)
        now, now_values = pairs[take], values[take]
        _join(now[np.argsort(-now_values, kind="stable")], state, capacity)
        pairs, values = pairs[~take], values[~take]
    return linked_routes(state["succ"], state["pred"])


def linked_routes(succ: list[int], pred: list[int]) -> Solution:
    """The routes of successor and predecessor lists (0 = none), by first customer."""
    routes = []
    for start in range(1, len(succ)):
        if pred[start]:
            continue
        route, node = [start], succ[start]
        while node:
            route.append(node)
            node = succ[node]
        routes.append(tuple(route))
    return Solution(tuple(routes))


def clarke_wright(
    instance: Instance,
    lam: float = 1.0,
    noise: float = 0.0,
    rng: np.random.Generator | None = None,
    reference: bool = False,
) -> Solution:
    """One parallel savings construction (capacity-feasible; the fleet budget is not looked at).

    Parameters
    ----------
    instance
        The instance.
    lam
        The savings' lambda.
    noise
        Relative noise on every saving (needs `rng`).
    rng
        The random stream of the noise.
    reference
        Join with the Python reference `parallel_savings` instead of the compiled kernel (same result).

    Returns
    -------
    Solution
        The routes, by first customer.
    """
    if noise and rng is None:
        raise ValueError("clarke_wright: noise needs an explicit rng")
    if not reference:
        from olistvrp.initializers import savings_kernel

        m = instance.size - 1
        u = rng.uniform(-1.0, 1.0, (m, m)) if noise else None  # the draw of the reference, below
        succ, pred = savings_kernel.construct(instance.cost, lam, noise, u, instance.demand, instance.capacity)
        return linked_routes(succ.tolist(), pred.tolist())
    s = savings_matrix(instance.cost, lam)
    if noise:
        s *= 1.0 + noise * rng.uniform(-1.0, 1.0, s.shape)
    return parallel_savings(s, instance.demand, instance.capacity)


def savings_population(
    instance: Instance, n_solutions: int, seed: int, time_cap_s: float | None = None, reference: bool = False
) -> tuple[list[Solution], dict]:
    """The plain construction first, then randomised ones by cost; each repaired when over the fleet."""
    start = time.perf_counter()
    rng = np.random.default_rng(seed)

    def build(k: int):
        if k == 0:
            return clarke_wright(instance, reference=reference), {"lambda": 1.0, "noise": 0.0}
        lam = float(rng.uniform(*LAMBDA_RANGE))
        return clarke_wright(instance, lam, NOISE, rng, reference), {"lambda": round(lam, 6), "noise": NOISE}

    solutions, info = fleet_aware_candidates(instance, n_solutions, build, time_cap_s, start)
    return solutions, {"variant": "parallel savings on the directed matrix", **info}


def savings_initializer(instance: Instance, n_solutions: int, seed: int, time_cap_s: float | None = None) -> InitResult:
    """Registry entry `savings`: parallel Clarke-Wright plus randomised variants, fleet-repaired."""
    check_arguments("savings", n_solutions, time_cap_s)
    from olistvrp.initializers import savings_kernel

    start = time.perf_counter()
    # A compile inside the call is part of its time: say so (the workers call warm_up() before the clock).
    compile_s = savings_kernel.warm_up() if n_solutions else 0.0
    if compile_s:
        print(
            f"savings: compiling the numba kernel took {compile_s:.2f} s inside this call and is charged to it; "
            "call olistvrp.initializers.savings.warm_up() before timed work",
            file=sys.stderr,
        )
    solutions, info = savings_population(instance, int(n_solutions), seed, time_cap_s)
    wall = time.perf_counter() - start
    return make_result("savings", instance, solutions, wall, extra=info)


def warm_up() -> float:
    """Compile the savings kernel (or load it from numba's disk cache); seconds taken, 0 when warm."""
    from olistvrp.initializers import savings_kernel

    return savings_kernel.warm_up()
