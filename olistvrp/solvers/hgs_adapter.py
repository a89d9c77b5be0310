"""HGS-CVRP (Vidal's hybrid genetic search) through hybgensea, behind the solver interface.

Seeds: every given initial solution is injected into the population. HGS-CVRP
builds a random initial population of 4 * mu individuals (each improved by
local search) before the genetic loop starts, seeded or not; when seeds are
given, `mu` is lowered (`seeded_mu`: 5 up to N = 200, fewer above, as that
phase's cost grows with N) so it is short and the seeds compete at once
(`olistvrp perf hgs_population`, docs/solvers.md).

Trace: the periodic log is too coarse, so the log is asked for after every
iteration (`nbIterTraces = 1`) and each line is time-stamped as it arrives.

Clock: HGS-CVRP's `timeLimit` counts process CPU seconds (C `clock()`), not
wall-clock. On a CPU shared with other work a run would overrun a wall-clock
budget by the inverse of its CPU share (3x was measured here). So the budget
is spent in slices: each slice's CPU limit is the wall time left times the
CPU share measured so far (before the first slice: the lower of what the
load average and the tasks runnable at that moment allow); on a
shared CPU (a share below 1, or no core to spare) each slice takes only half
of that, so a drop in share to half costs no overrun. Each later slice is
seeded with the previous slice's feasible population. On a machine with a
core to spare this is one ordinary HGS call. `sliced=False` gives the plain
single call (and its overrun).
"""

from __future__ import annotations

import importlib.metadata
import os
import re
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from olistvrp.core import budget
from olistvrp.core.instance import Instance, Solution
from olistvrp.solvers.base import SolverRun

try:
    import hybgensea as _hgs
except ImportError as _error:  # optional extra: olistvrp[hgs]
    _hgs = None
    _IMPORT_ERROR = f"hybgensea is not installed (pip install 'olistvrp[hgs]'): {_error}"
else:
    _IMPORT_ERROR = None

DEFAULT_MU = 25  # HGS-CVRP's default
SEEDED_MU = 5  # with seeds: 4 * 5 = 20 random individuals instead of 100 ...
SEEDED_MU_TIMES_N = 1000  # ... while mu * N stays within this (mu >= 1): N = 500 gets mu = 2
MIN_SLICE_CPU_S = 0.05  # below this a new slice would only rebuild a population
RESEED = 25  # feasible individuals carried into the next slice
CONTENDED_FRACTION = 0.5  # of the remaining wall time (times the CPU share) per slice on a shared CPU
SPARE_CORE = 0.5  # busy cores (this task included) above cores - SPARE_CORE: no core to spare, the CPU is shared

# "It  785  62 | T(s) 1.00 | Feas 25 25261.00 25510.16 | Inf ..."
_LINE = re.compile(r"^It\s+\d+\s+\d+\s+\|\s+T\(s\)\s+\S+\s+\|\s+Feas\s+(\d+)\s+(\S+)")


def unavailable_reason() -> str | None:
    return _IMPORT_ERROR


def version() -> str:
    return f"hybgensea {importlib.metadata.version('hybgensea')}"


def _runnable_now() -> int | None:
    """Tasks runnable at this moment, this one included (`procs_running` of /proc/stat; None elsewhere)."""
    try:
        with open("/proc/stat") as fh:
            for line in fh:
                if line.startswith("procs_running"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return None


def _cpu_outlook() -> tuple[float, bool]:
    """This process's expected CPU share (1 on an idle machine), and whether the
    CPU is shared. The share is the lower of those the 1-minute load average and
    the tasks runnable right now allow. The load average lags by tens of
    seconds, so work that started just before the call (another job, a test
    run) shows only in the runnable count; without it the first slice would get
    the whole budget and overrun it by the inverse of the true share. Shared
    means no core is left over: the share may be 1 now, but any task that
    starts mid-slice takes its CPU from this one."""
    cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = 1.0
    runnable = _runnable_now()
    busy = max(load, float(runnable) if runnable is not None else 1.0, 1.0)
    return float(min(1.0, max(0.05, cores / busy))), busy > cores - SPARE_CORE


def seeded_mu(n_customers: int) -> int:
    """HGS's mu when seeds are given. Each random individual costs a local search that grows with N (about
    20 ms at N = 500 here), so 20 of them take 0.4 s of a 1 s budget; at N = 500, mu = 2 beat mu = 5 in
    11 of 12 start x budget cells at 1-5 s (docs/solvers.md)."""
    return max(1, min(SEEDED_MU, SEEDED_MU_TIMES_N // max(1, int(n_customers))))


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
    cpu_start = time.process_time()
    deadline = start + float(time_s)
    reseeded_mu = seeded_mu(instance.n_customers)
    mu = int(options.pop("mu", reseeded_mu if initial_solutions else DEFAULT_MU))
    sliced = bool(options.pop("sliced", True))
    if options:
        raise TypeError(f"hgs adapter: unknown options {sorted(options)}")

    stamped: list[tuple[float, str]] = []

    def on_line(line: str) -> None:
        stamped.append((time.perf_counter() - start, line))

    cost = np.ascontiguousarray(instance.cost, dtype=np.float64)
    demand = instance.demand.astype(np.float64)
    # writable copies: nanobind refuses read-only arrays
    xs, ys = np.array(instance.x, dtype=np.float64), np.array(instance.y, dtype=np.float64)
    seeds = [[list(route) for route in sol.routes] for sol in initial_solutions]
    trace: list[tuple[float, float]] = []
    if initial_solutions:
        # The seeds are in the population before the search starts.
        trace.append((0.0, float(initial_solutions[0].cost(instance))))

    share, shared = _cpu_outlook() if sliced else (1.0, False)
    best = None
    slices: list[dict[str, float]] = []
    notes: list[str] = []
    while True:
        # A shared CPU: the share is a guess (the load average, then the last slice), and other work
        # comes and goes; each slice then takes a fraction of what is left so a drop in share costs no overrun.
        cpu_limit = budget.cpu_limit_s(
            deadline - time.perf_counter(), share, shared or share < 0.95, contended_fraction=CONTENDED_FRACTION
        )
        if slices and (cpu_limit < MIN_SLICE_CPU_S or not sliced):
            break
        slice_mu = mu if not slices else reseeded_mu
        w0, c0 = time.perf_counter(), time.process_time()
        try:
            result = _hgs.solve_cvrp_dist_mtx(
                cost,
                demand,
                float(instance.capacity),
                x_coords=xs,
                y_coords=ys,
                num_vehicles=int(instance.fleet),
                initial_solutions=seeds or None,
                extract_all_feasible=sliced,
                verbose=True,
                log_callback=on_line,
                timeLimit=max(cpu_limit, 1e-3),
                seed=int(seed) + len(slices),
                mu=slice_mu,
                nbIterTraces=1,
            )
        except RuntimeError as exc:  # "found no feasible solution" within the time
            notes.append(f"hgs slice {len(slices)}: {exc}")
            result = None
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        slices.append({"cpu_limit_s": round(cpu_limit, 6), "wall_s": round(wall, 6), "cpu_s": round(cpu, 6)})
        if wall > 0:
            share = float(min(1.0, max(0.05, cpu / wall)))
        shared = shared or _cpu_outlook()[1]
        if result is None:
            if best is None and time.perf_counter() < deadline and sliced:
                continue
            break
        if best is None or result.cost < best.cost:
            best = result
        if result.feasible_population is not None and len(result.feasible_population):
            seeds = [ind.routes for ind in result.feasible_population[:RESEED]]
    end = time.perf_counter()
    cpu_s = time.process_time() - cpu_start
    for t, line in stamped:
        match = _LINE.match(line)
        if match and int(match.group(1)) > 0:
            trace.append((t, float(match.group(2))))
    extra = {
        "mu": mu,
        "n_seeds": len(initial_solutions),
        "cpu_s": round(cpu_s, 6),
        "slices": slices,
        "log_lines": len(stamped),
    }
    if best is None:
        return SolverRun(None, None, tuple(trace), version(), extra, tuple(notes))
    trace.append((end - start, float(best.cost)))
    return SolverRun(
        solution=Solution(tuple(tuple(int(c) for c in r) for r in best.routes)),
        reported_cost=float(best.cost),
        trace=tuple(trace),
        version=version(),
        extra=extra,
        notes=tuple(notes),
    )
