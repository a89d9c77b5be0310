"""HGS-CVRP (Vidal's hybrid genetic search) through hybgensea, behind the solver interface.

Every given initial solution is injected into the population. HGS-CVRP
builds a random initial population of 4 * mu individuals (each improved by
local search) before the genetic loop starts, seeded or not; when seeds are
given, `mu` is lowered to `SEEDED_MU` so that phase is short and the seeds
compete at once (docs/solvers.md has the measurement). The periodic log is
too coarse for a trace, so the log is asked for after every iteration
(`nbIterTraces = 1`) and each line is time-stamped as it arrives.
"""

from __future__ import annotations

import importlib.metadata
import re
import time
from typing import Any, Sequence

import numpy as np

from olistvrp.instance import Instance, Solution
from olistvrp.solvers.base import SolverRun

try:
    import hybgensea as _hgs
except ImportError as _error:  # optional extra: olistvrp[hgs]
    _hgs = None
    _IMPORT_ERROR = f"hybgensea is not installed (pip install 'olistvrp[hgs]'): {_error}"
else:
    _IMPORT_ERROR = None

DEFAULT_MU = 25  # HGS-CVRP's default
SEEDED_MU = 5  # with seeds: 4 * 5 = 20 random individuals instead of 100

# "It  785  62 | T(s) 1.00 | Feas 25 25261.00 25510.16 | Inf ..."
_LINE = re.compile(r"^It\s+\d+\s+\d+\s+\|\s+T\(s\)\s+\S+\s+\|\s+Feas\s+(\d+)\s+(\S+)")


def unavailable_reason() -> str | None:
    return _IMPORT_ERROR


def version() -> str:
    return f"hybgensea {importlib.metadata.version('hybgensea')}"


def run(
    instance: Instance,
    time_s: float,
    initial_solutions: Sequence[Solution] = (),
    seed: int = 0,
    **options: Any,
) -> SolverRun:
    if _hgs is None:
        raise RuntimeError(_IMPORT_ERROR)
    start = time.perf_counter()
    mu = int(options.pop("mu", SEEDED_MU if initial_solutions else DEFAULT_MU))
    if options:
        raise TypeError(f"hgs adapter: unknown options {sorted(options)}")
    stamped: list[tuple[float, str]] = []

    def on_line(line: str) -> None:
        stamped.append((time.perf_counter() - start, line))

    seeds = [[list(route) for route in sol.routes] for sol in initial_solutions]
    # HGS-CVRP counts timeLimit from its own start; what Python spent before
    # the call is taken off so the whole adapter stays within time_s.
    left = float(time_s) - (time.perf_counter() - start)
    try:
        result = _hgs.solve_cvrp_dist_mtx(
            np.ascontiguousarray(instance.cost, dtype=np.float64),
            instance.demand.astype(np.float64),
            float(instance.capacity),
            x_coords=np.array(instance.x, dtype=np.float64),  # writable copies: nanobind refuses read-only arrays
            y_coords=np.array(instance.y, dtype=np.float64),
            num_vehicles=int(instance.fleet),
            initial_solutions=seeds or None,
            extract_all_feasible=False,
            verbose=True,
            log_callback=on_line,
            timeLimit=max(left, 1e-3),
            seed=int(seed),
            mu=mu,
            nbIterTraces=1,
        )
    except RuntimeError as exc:  # "found no feasible solution" within the time
        return SolverRun(None, None, (), version(), {"mu": mu, "n_seeds": len(seeds)}, (f"hgs: {exc}",))
    end = time.perf_counter()
    trace: list[tuple[float, float]] = []
    if initial_solutions:
        # The seeds are in the population before the search starts.
        trace.append((0.0, float(initial_solutions[0].cost(instance))))
    for t, line in stamped:
        match = _LINE.match(line)
        if match and int(match.group(1)) > 0:
            trace.append((t, float(match.group(2))))
    solution = Solution(tuple(tuple(int(c) for c in r) for r in result.routes))
    trace.append((end - start, float(result.cost)))
    return SolverRun(
        solution=solution,
        reported_cost=float(result.cost),
        trace=tuple(trace),
        version=version(),
        extra={"mu": mu, "n_seeds": len(seeds), "hgs_time_s": float(result.time), "log_lines": len(stamped)},
    )
