"""PyVRP (iterated local search) behind the solver interface.

The instance goes in as explicit int64 matrices (distance = duration = cost,
so asymmetric costs are kept as they are), one vehicle type with
`num_available = instance.fleet`. The best given initial solution is PyVRP's
warm start. PyVRP builds (and, without a warm start, improves) its own start
before its run-time clock starts, so the stopping criterion here is a
wall-clock deadline measured from the moment this adapter is called.
"""

from __future__ import annotations

import importlib.metadata
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import pyvrp as _pyvrp

from olistvrp.core.instance import Instance, Solution
from olistvrp.core.pyvrp_data import from_pyvrp, problem_data, to_pyvrp
from olistvrp.solvers.base import SolverRun


def version() -> str:
    return f"pyvrp {importlib.metadata.version('pyvrp')}"


class _Deadline:
    """Stop at a perf_counter() deadline fixed before the data was even built."""

    def __init__(self, deadline: float):
        self.deadline = deadline

    def __call__(self, best_cost: float) -> bool:
        return time.perf_counter() >= self.deadline


def run(
    instance: Instance,
    time_s: float,
    initial_solutions: Sequence[Solution] = (),
    seed: int = 0,
    **options: Any,
) -> SolverRun:
    start = time.perf_counter()
    deadline = start + float(time_s)
    data = problem_data(instance)
    init = to_pyvrp(data, initial_solutions[0]) if initial_solutions else None
    stop: Any = _Deadline(deadline)  # or MultipleCriteria below; pyvrp takes any stopping criterion
    max_iterations = options.pop("max_iterations", None)
    if max_iterations is not None:
        # Iteration-capped runs are reproducible; the deadline still applies.
        stop = _pyvrp.stop.MultipleCriteria([stop, _pyvrp.stop.MaxIterations(int(max_iterations))])
    if options:
        raise TypeError(f"pyvrp adapter: unknown options {sorted(options)}")
    result = _pyvrp.solve(data, stop=stop, seed=int(seed), collect_stats=True, initial_solution=init)
    end = time.perf_counter()
    best = result.best
    # Stats runtimes are per-iteration durations from the start of the search
    # loop; anchoring them at the call's end makes every point's time an upper
    # bound (never earlier than the truth).
    runtimes = np.asarray(result.stats.runtimes, dtype=np.float64)
    ends = (end - start) - (runtimes.sum() - np.cumsum(runtimes))
    trace = [(float(t), float(d.best_cost)) for t, d in zip(ends, result.stats.data, strict=False) if d.best_feas]
    if init is not None and init.is_feasible():
        trace.insert(0, (0.0, float(init.distance())))
    feasible = best.is_feasible() and best.is_complete()
    solution = from_pyvrp(best)
    if feasible:
        trace.append((end - start, float(best.distance())))
    notes = () if feasible else ("pyvrp found no feasible solution; its best (infeasible) one is returned",)
    return SolverRun(
        solution=solution,
        reported_cost=float(best.distance()),
        trace=tuple(trace),
        version=version(),
        extra={"iterations": int(result.num_iterations), "warm_start": init is not None},
        notes=notes,
    )
