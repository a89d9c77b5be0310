"""Fleet-aware repair for constructions that use more routes than the fleet budget.

Savings and sweep build routes without looking at the fleet budget, and on
tight instances (budget = the bin-packing minimum) they often end 1-3 routes
over it. The repair empties routes into the others' spare capacity:

1. pick the emptiest route (smallest load; ties: fewer customers, then the
   earlier route);
2. take its customers out and put them back one by one, largest demand first
   (the first-fit-decreasing order of bin packing), each at its cheapest
   insertion position (directed: cost[a, c] + cost[c, b] - cost[a, b]) among
   the routes whose spare capacity holds it;
3. repeat until the budget is met.

When a customer fits nowhere, it swaps in for a smaller customer of a route
with almost enough room, which moves to another route with room for it (the
cheapest such swap). When that fails too, the attempt is redone with best
fit (the route with the least spare capacity that holds the customer,
cheapest position inside it), which keeps large gaps open for large demands;
then the next-emptiest route is tried (up to `MAX_VICTIMS` of them). The
repair never returns an infeasible solution: when it fails, the unrepaired
solution is returned and `succeeded` says so.

The functions below are the Python reference (`repair_fleet(..., reference=True)`);
by default `repair_fleet` runs the compiled `fleet_repair_kernel`, which makes
the same moves with the same tie-breaks and returns the same solutions (tested
for equality). The kernel takes int64 costs (as `Instance` stores them) and
customers 1..N-1; anything else goes to the reference.
"""

from __future__ import annotations

from itertools import chain

import numpy as np

from olistvrp.core.instance import Instance, Solution

RULES = ("cheapest", "best-fit")
MAX_VICTIMS = 4  # routes tried per step, emptiest first: later ones rarely help and cost time


def _arcs(routes: list[list[int]]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every arc (a -> b) of the routes, depot included, with its route and position of b."""
    lengths = np.fromiter((len(r) + 1 for r in routes), dtype=np.int64, count=len(routes))
    total = int(lengths.sum())
    customers = np.fromiter(chain.from_iterable(routes), dtype=np.int64, count=total - len(routes))
    owner = np.repeat(np.arange(len(routes), dtype=np.int64), lengths)
    position = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    # A route c1..cL has arcs 0 -> c1, ..., cL -> 0: its customers are the heads of all arcs but the
    # last and the tails of all arcs but the first.
    tails = np.zeros(total, dtype=np.int64)
    heads = np.zeros(total, dtype=np.int64)
    tails[position != 0] = customers
    heads[position != lengths[owner] - 1] = customers
    return tails, heads, owner, position


def _reinsert(instance: Instance, routes: list[list[int]], loads: list[int], customers: list[int], rule: str) -> bool:
    """Insert `customers` (in the given order) into `routes` in place; False if one fits nowhere."""
    cost, demand, capacity = instance.cost, instance.demand, instance.capacity
    for c in customers:
        d = int(demand[c])
        tails, heads, owner, position = _arcs(routes)
        spare = capacity - np.asarray(loads, dtype=np.int64)
        fits = spare[owner] >= d
        if not fits.any():
            if not _eject_for(instance, routes, loads, c, spare):
                return False
            continue
        delta = cost[tails, c] + cost[c, heads] - cost[tails, heads]
        if rule == "best-fit":
            # Tightest route first, the cheapest position inside it second.
            key = np.where(fits, spare[owner] - d, np.iinfo(np.int64).max)
            fits &= key == key.min()
        best = int(np.flatnonzero(fits)[np.argmin(delta[fits])])
        r, p = int(owner[best]), int(position[best])
        routes[r].insert(p, c)
        loads[r] += d
    return True


def _eject_for(instance: Instance, routes: list[list[int]], loads: list[int], c: int, spare: np.ndarray) -> bool:
    """Make room for `c` by one swap: c takes the place of a smaller customer e whose route then
    holds c, and e goes to its cheapest position in another route with room for it (in place).

    The cheapest such pair (c's detour in e's place plus e's insertion) is taken, the first in route
    and position order on ties (each e's insertion: the first cheapest arc); False if none exists.
    """
    cost, demand = instance.cost, instance.demand
    d = int(demand[c])
    tails, heads, owner, position = _arcs(routes)
    # Customer e sits at the head of arc t (t is never a route's last arc), between tails[t] and heads[t + 1].
    at = np.flatnonzero(heads != 0)
    e, r = heads[at], owner[at]
    de = demand[e].astype(np.int64)
    eligible = (de < d) & (spare[r] + de >= d)
    at, e, r, de = at[eligible], e[eligible], r[eligible], de[eligible]
    if not at.size:
        return False
    # (arcs, candidates): where e could go, and what it adds there.
    room = (spare[owner][:, None] >= de[None, :]) & (owner[:, None] != r[None, :])
    has_room = room.any(axis=0)
    if not has_room.any():
        return False
    delta = cost[np.ix_(tails, e)] + cost[np.ix_(e, heads)].T - cost[tails, heads][:, None]
    arc = np.argmin(np.where(room, delta, np.inf), axis=0)  # the first cheapest arc with room
    prev, nxt = tails[at], heads[at + 1]
    swap = cost[prev, c] + cost[c, nxt] - cost[prev, e] - cost[e, nxt]
    total = np.trunc(swap + delta[arc, np.arange(at.size)]).astype(np.int64)
    total = np.where(has_room, total, np.iinfo(np.int64).max)
    q = int(np.argmin(total))  # the first cheapest candidate
    rr, p, ee = int(r[q]), int(position[at[q]]), int(e[q])
    r2, p2 = int(owner[arc[q]]), int(position[arc[q]])
    routes[rr][p] = c
    loads[rr] += d - int(demand[ee])
    routes[r2].insert(p2, ee)
    loads[r2] += int(demand[ee])
    return True


def _empty_one(instance: Instance, routes: list[list[int]]) -> list[list[int]] | None:
    """One route fewer (emptiest route first, then the next ones; both rules), or None."""
    demand = instance.demand
    loads = [int(demand[r].sum()) for r in routes]
    order = sorted(range(len(routes)), key=lambda r: (loads[r], len(routes[r]), r))
    for victim in order[:MAX_VICTIMS]:
        # Largest demand first; ties in route order, so the result is deterministic.
        customers = sorted(routes[victim], key=lambda c: -int(demand[c]))
        for rule in RULES:
            kept = [list(r) for i, r in enumerate(routes) if i != victim]
            kept_loads = [loads[i] for i in range(len(routes)) if i != victim]
            if _reinsert(instance, kept, kept_loads, customers, rule):
                return kept
    return None


def _repair_reference(instance: Instance, solution: Solution) -> list[list[int]] | None:
    """The repaired routes (at most `instance.fleet` of them), or None when the repair fails."""
    routes = [list(r) for r in solution.routes]
    while len(routes) > instance.fleet:
        fewer = _empty_one(instance, routes)
        if fewer is None:
            return None
        routes = fewer
    return routes


def _kernel_applies(instance: Instance, solution: Solution) -> bool:
    """Whether the compiled repair takes this input: int64 costs, customers 1..N-1."""
    if instance.cost.dtype != np.int64 or instance.demand.dtype != np.int64:
        return False
    nodes = [c for r in solution.routes for c in r]
    return not nodes or (min(nodes) >= 1 and max(nodes) < instance.size)


def repair_fleet(instance: Instance, solution: Solution, reference: bool = False) -> tuple[Solution, dict]:
    """(solution within the fleet budget if the repair managed it, else `solution`; what happened).

    The info dict: `needed` (the solution was over the budget), `succeeded`
    (None when not needed), `routes_before`, `routes_after`, `cost_before`,
    `cost_after`. `reference=True` runs the Python reference instead of the
    compiled kernel (same result).
    """
    before = solution.n_routes
    info: dict = {"needed": before > instance.fleet, "succeeded": None, "routes_before": before, "routes_after": before}
    if not info["needed"]:
        return solution, info
    if reference or not _kernel_applies(instance, solution):
        routes = _repair_reference(instance, solution)
        info["succeeded"] = routes is not None
        if routes is None:
            return solution, info
        repaired = Solution(tuple(tuple(r) for r in routes))
        costs = {"cost_before": solution.cost(instance), "cost_after": repaired.cost(instance)}
    else:
        from olistvrp.initializers import fleet_repair_kernel

        compiled = fleet_repair_kernel.repair(
            instance.cost, instance.demand, instance.capacity, instance.fleet, solution.routes, MAX_VICTIMS
        )
        info["succeeded"] = compiled is not None
        if compiled is None:
            return solution, info
        routes, before_cost, after_cost = compiled
        repaired = Solution(tuple(tuple(r) for r in routes))
        costs = {"cost_before": before_cost, "cost_after": after_cost}  # `Solution.cost`'s, summed in the kernel
    info.update(routes_after=repaired.n_routes, **costs)
    return repaired, info


def repair_summary(infos: list[dict]) -> dict:
    """Counts over the candidates of one call, for `InitResult.extra`."""
    needed = [i for i in infos if i["needed"]]
    return {
        "repair_needed": sum(1 for _ in needed),
        "repair_succeeded": sum(1 for i in needed if i["succeeded"]),
        "routes_before_repair": [i["routes_before"] for i in infos],
        "routes_after_repair": [i["routes_after"] for i in infos],
    }


def fleet_aware_candidates(
    instance: Instance,
    n_solutions: int,
    build,
    time_cap_s: float | None,
    start: float,
) -> tuple[list[Solution], dict]:
    """Candidates `build(k)` for k = 0.. (0: the plain construction), each repaired when over the budget.

    `build(k) -> (Solution, variant)`; `variant` (JSON-able) says how candidate
    k was drawn. Duplicates (after the repair) are dropped; the time cap, checked
    between candidates, stops the draws (candidate 0 is always made). The plain
    candidate stays first, the others follow by cost.
    """
    import time

    solutions: list[Solution] = []
    variants: list = []
    repairs: list[dict] = []
    seen: set = set()
    info: dict = {"duplicates_dropped": 0, "time_capped": False}
    for k in range(int(n_solutions)):
        if k and time_cap_s is not None and time.perf_counter() - start > time_cap_s:
            info["time_capped"] = True
            break
        built, variant = build(k)
        solution, repair = repair_fleet(instance, built)
        repairs.append(repair)
        if solution.routes in seen:
            info["duplicates_dropped"] += 1
            continue
        seen.add(solution.routes)
        solutions.append(solution)
        variants.append(variant)
    if len(solutions) > 2:
        costs = [s.cost(instance) for s in solutions]
        order = [0] + sorted(range(1, len(solutions)), key=lambda i: (costs[i], i))
        solutions = [solutions[i] for i in order]
        variants = [variants[i] for i in order]
    info["variants"] = variants
    info.update(repair_summary(repairs))
    if len(solutions) < n_solutions:
        info["short_by"] = int(n_solutions) - len(solutions)
        info["short_reason"] = "time cap reached" if info["time_capped"] else "duplicate candidates"
    return solutions, info
