"""The fleet budget: the smallest number of routes for which a feasible
solution is known (the paper's "minimal number of vehicles that permits a
known feasible solution").

For pure CVRP a solution with K routes exists exactly when the customer
demands pack into K bins of size Q, so the budget is a bin-packing question:

1. lower bound L1 = ceil(sum d / Q);
2. first-fit decreasing (FFD) gives a packing; FFD == L1 proves it minimal;
3. else the Martello-Toth bound L2 (>= L1); FFD == L2 proves it minimal;
4. else an exact search for K = L2 .. FFD-1: by default a depth-first branch
   and bound with a node limit (deterministic: the same answer on any
   machine); or a feasibility MILP (scipy / HiGHS) with a time cap, which is
   not deterministic when the cap binds. A search that hits its limit is said
   so in `method`, and the best known packing is kept.

Demands are node demands with the depot at index 0 (as in `Instance.demand`);
the packing lists node indices 1..N-1, so each bin is a feasible route.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Branch-and-bound nodes per K (deterministic cap), MILP seconds per K.
DEFAULT_NODE_LIMIT = 100_000
DEFAULT_TIME_CAP_S = 2.0
EXACT_METHODS = ("bnb", "milp", "none")


@dataclass(frozen=True)
class FleetBudget:
    fleet: int  # smallest K with a known packing
    lower_bound: int  # ceil(sum d / Q)
    ffd: int  # bins used by first-fit decreasing
    method: str  # how `fleet` was obtained / proven (stored in provenance)
    proven_minimal: bool
    packing: tuple[tuple[int, ...], ...]  # node indices per bin; len == fleet

    def provenance(self) -> dict:
        return {
            "fleet_method": self.method,
            "fleet_lower_bound": self.lower_bound,
            "fleet_ffd": self.ffd,
            "fleet_proven_minimal": self.proven_minimal,
        }


def lower_bound(demand: np.ndarray, capacity: int) -> int:
    return int(-(-int(np.asarray(demand).sum()) // int(capacity)))


def martello_toth_l2(demand: np.ndarray, capacity: int) -> int:
    """The L2 bound of Martello and Toth (1990): valid and at least ceil(sum d / Q)."""
    d = np.sort(np.asarray(demand, dtype=np.int64)[np.asarray(demand) > 0])[::-1]
    q = int(capacity)
    best = lower_bound(d, q)
    if d.size == 0:
        return 0
    # The bound only changes at K = 0 and at the distinct demands <= Q/2.
    for k in np.unique(np.concatenate([[0], d[d <= q // 2]])):
        j1 = d > q - k
        j2 = (d <= q - k) & (d > q / 2)
        j3 = (d <= q / 2) & (d >= k)
        spare = int(j2.sum()) * q - int(d[j2].sum())
        extra = max(0, -(-(int(d[j3].sum()) - spare) // q))
        best = max(best, int(j1.sum()) + int(j2.sum()) + extra)
    return best


def first_fit_decreasing_batch(demand: np.ndarray, capacity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """FFD for a batch at once: demand (B, N) with 0 at the depot, capacity (B,).

    Returns (bins (B,), assignment (B, N) with -1 for zero-demand nodes).
    Vectorised over the batch: one numpy step per item position.
    """
    demand = np.atleast_2d(np.asarray(demand, dtype=np.int64))
    capacity = np.broadcast_to(np.asarray(capacity, dtype=np.int64), (demand.shape[0],))
    b, n = demand.shape
    if np.any(demand.max(axis=1) > capacity):
        row = int(np.flatnonzero(demand.max(axis=1) > capacity)[0])
        raise ValueError(f"instance {row}: a demand of {demand[row].max()} exceeds capacity {capacity[row]}")
    # Stable sort: ties keep node order, so the packing is deterministic.
    order = np.argsort(-demand, axis=1, kind="stable")
    residual = np.repeat(capacity[:, None], n, axis=1)  # at most n bins
    assignment = np.full((b, n), -1, dtype=np.int64)
    rows = np.arange(b)
    for t in range(n):
        node = order[:, t]
        d = demand[rows, node]
        active = d > 0
        if not active.any():
            break
        first = np.argmax(residual >= d[:, None], axis=1)
        residual[rows[active], first[active]] -= d[active]
        assignment[rows[active], node[active]] = first[active]
    bins = assignment.max(axis=1) + 1
    return bins.astype(np.int64), assignment


def _packing(assignment: np.ndarray, k: int) -> tuple[tuple[int, ...], ...]:
    return tuple(tuple(int(i) for i in np.flatnonzero(assignment == j)) for j in range(k))


def _bnb_pack(demand: np.ndarray, capacity: int, k: int, node_limit: int):
    """Exact K-bin feasibility by depth-first search: ("feasible", assignment),
    ("infeasible", None) or ("node limit", None).

    Items go in decreasing order; each tries the bins with distinct residuals
    (equal residuals are symmetric), best fit first. A bin whose residual drops
    below the smallest item is waste for good; prune when the waste exceeds
    the slack K Q - sum d.
    """
    nodes = np.flatnonzero(demand > 0)
    order = np.argsort(-demand[nodes], kind="stable")
    nodes = nodes[order]
    d = [int(v) for v in demand[nodes]]
    m = len(d)
    slack = k * capacity - sum(d)
    if slack < 0 or sum(1 for v in d if 2 * v > capacity) > k:
        return "infeasible", None
    dmin = d[-1]
    residual = [capacity] * k
    choices: list[list[int]] = [[] for _ in range(m)]
    pos = [0] * m
    placed = [-1] * m
    wasted = [0] * m
    waste = 0
    count = 0

    def options(t: int) -> list[int]:
        seen, out = set(), []
        for b in sorted(range(k), key=lambda b: (residual[b], b)):
            r = residual[b]
            if r >= d[t] and r not in seen:
                seen.add(r)
                out.append(b)
        return out

    t = 0
    choices[0] = options(0)
    while True:
        if placed[t] >= 0:  # undo the previous choice at this depth
            residual[placed[t]] += d[t]
            waste -= wasted[t]
            placed[t] = -1
        if pos[t] >= len(choices[t]):
            pos[t] = 0
            t -= 1
            if t < 0:
                return "infeasible", None
            continue
        b = choices[t][pos[t]]
        pos[t] += 1
        count += 1
        if count > node_limit:
            return "node limit", None
        residual[b] -= d[t]
        wasted[t] = residual[b] if residual[b] < dmin else 0
        waste += wasted[t]
        placed[t] = b
        if waste > slack:
            continue
        if t + 1 == m:
            assignment = np.full(demand.shape[0], -1, dtype=np.int64)
            assignment[nodes] = placed
            return "feasible", assignment
        t += 1
        choices[t] = options(t)
        pos[t] = 0


def _milp_pack(demand: np.ndarray, capacity: int, k: int, node_limit: int, time_cap_s: float):
    """Exact K-bin feasibility: ("feasible", assignment), ("infeasible", None),
    ("node limit", None) or ("time cap", None)."""
    import time

    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_matrix

    nodes = np.flatnonzero(demand > 0)
    d = demand[nodes]
    order = np.argsort(-d, kind="stable")
    nodes, d = nodes[order], d[order]
    m = len(d)
    # Symmetry breaking: items larger than Q/2 are pairwise incompatible, so
    # the first `big` (sorted) items get bins 0..big-1; item i then uses bins <= i.
    big = int((d > capacity / 2).sum())
    if big > k:
        return "infeasible", None
    var_item, var_bin = [], []
    for i in range(m):
        if i < big:
            var_item.append(i)
            var_bin.append(i)
        else:
            for j in range(min(i + 1, k)):
                var_item.append(i)
                var_bin.append(j)
    var_item_a = np.array(var_item)
    var_bin_a = np.array(var_bin)
    nv = len(var_item_a)
    cols = np.arange(nv)
    assign = coo_matrix((np.ones(nv), (var_item_a, cols)), shape=(m, nv))
    load = coo_matrix((d[var_item_a].astype(float), (var_bin_a, cols)), shape=(k, nv))
    constraints = [
        LinearConstraint(assign.tocsr(), lb=1, ub=1),
        LinearConstraint(load.tocsr(), lb=0, ub=capacity),
    ]
    start = time.perf_counter()
    res = milp(
        c=np.zeros(nv),
        constraints=constraints,
        integrality=np.ones(nv),
        bounds=Bounds(0, 1),
        options={"node_limit": int(node_limit), "time_limit": float(time_cap_s), "presolve": True},
    )
    if res.status == 0 and res.x is not None:
        chosen = res.x > 0.5
        assignment = np.full(demand.shape[0], -1, dtype=np.int64)
        assignment[nodes[var_item_a[chosen]]] = var_bin_a[chosen]
        return "feasible", assignment
    if res.status == 2:
        return "infeasible", None
    elapsed = time.perf_counter() - start
    return ("time cap" if elapsed >= 0.9 * time_cap_s else "node limit"), None


def fleet_budget(
    demand: np.ndarray,
    capacity: int,
    *,
    exact: bool | str = "bnb",
    node_limit: int = DEFAULT_NODE_LIMIT,
    time_cap_s: float = DEFAULT_TIME_CAP_S,
    _ffd: tuple[int, np.ndarray] | None = None,
) -> FleetBudget:
    """The fleet budget of one instance (node demands, depot at 0).

    `exact`: "bnb" (default; True means it), "milp", or "none" (False).
    """
    exact = {True: "bnb", False: "none"}.get(exact, exact)  # type: ignore[arg-type]
    if exact not in EXACT_METHODS:
        raise ValueError(f"exact search must be one of {EXACT_METHODS}, got {exact!r}")
    demand = np.asarray(demand, dtype=np.int64)
    capacity = int(capacity)
    lb = lower_bound(demand, capacity)
    if _ffd is None:
        bins, assignment = first_fit_decreasing_batch(demand[None, :], np.array([capacity]))
        ffd, assignment = int(bins[0]), assignment[0]
    else:
        ffd, assignment = _ffd
    ffd_packing = _packing(assignment, ffd)
    if ffd == lb:
        return FleetBudget(ffd, lb, ffd, "ffd = lower bound", True, ffd_packing)
    l2 = martello_toth_l2(demand, capacity)
    if ffd == l2:
        return FleetBudget(ffd, lb, ffd, "ffd = L2 bound", True, ffd_packing)
    if exact == "none":
        return FleetBudget(ffd, lb, ffd, "ffd (no exact search)", False, ffd_packing)
    undecided: list[str] = []
    for k in range(l2, ffd):
        if exact == "bnb":
            status, found = _bnb_pack(demand, capacity, k, node_limit)
        else:
            status, found = _milp_pack(demand, capacity, k, node_limit, time_cap_s)
        if status == "feasible":
            if undecided:
                method = f"{exact} (not proven minimal: {', '.join(undecided)})"
                return FleetBudget(k, lb, ffd, method, False, _packing(found, k))
            return FleetBudget(k, lb, ffd, exact, True, _packing(found, k))
        if status != "infeasible":
            undecided.append(f"K={k} hit the {status}")
    if undecided:
        label = f"{exact} timed out" if any("time cap" in u for u in undecided) else f"{exact} node limit"
        return FleetBudget(ffd, lb, ffd, f"ffd ({label}: {', '.join(undecided)})", False, ffd_packing)
    return FleetBudget(ffd, lb, ffd, f"ffd ({exact} proved smaller K infeasible)", True, ffd_packing)


def fleet_budgets(
    demand: np.ndarray,
    capacity: np.ndarray,
    *,
    exact: bool | str = "bnb",
    node_limit: int = DEFAULT_NODE_LIMIT,
    time_cap_s: float = DEFAULT_TIME_CAP_S,
    progress: bool = False,
    desc: str = "fleet budgets",
) -> list[FleetBudget]:
    """Fleet budgets for a batch (B, N) of demands; FFD runs vectorised over the batch."""
    import sys

    from tqdm import tqdm

    demand = np.atleast_2d(np.asarray(demand, dtype=np.int64))
    capacity = np.broadcast_to(np.asarray(capacity, dtype=np.int64), (demand.shape[0],))
    bins, assignment = first_fit_decreasing_batch(demand, capacity)
    rows = tqdm(range(demand.shape[0]), desc=desc, file=sys.stderr, disable=not progress, leave=False)
    return [
        fleet_budget(
            demand[b],
            int(capacity[b]),
            exact=exact,
            node_limit=node_limit,
            time_cap_s=time_cap_s,
            _ffd=(int(bins[b]), assignment[b]),
        )
        for b in rows
    ]
