"""LKH-3 through lkhpy: registered, but unavailable for the short budgets of this benchmark.

Measured here (lkhpy 0.0.9, which bundles LKH-3.0.12, 2-core CPU, X-n101-k25
written as a CVRPLIB problem file, `LKHpy.par_file`): with TIME_LIMIT = 1 /
2 / 5 s the call took 1.08 / 4.23 / 7.49 s wall (LKH's preprocessing, the
subgradient ascent, is outside its TIME_LIMIT), it returned an empty tour
and wrote no TOUR_FILE; without TIME_LIMIT (MAX_TRIALS = 100) it had not
returned after 120 s. `LKHpy.cost_matrix` works, but only for (m)TSP: it has
no way to pass demands and a capacity. `probe()` repeats the measurement.
"""

from __future__ import annotations

import importlib.metadata
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

from olistvrp.instance import Instance, Solution
from olistvrp.solvers.base import SolverRun

REASON = (
    "lkhpy 0.0.9 cannot serve short budgets: on X-n101-k25 its par_file CVRP run took 4.23 s wall for "
    "TIME_LIMIT = 2 s and returned an empty tour (no TOUR_FILE); its cost_matrix entry point has no "
    "demands/capacity (docs/solvers.md)"
)


def unavailable_reason() -> str | None:
    try:
        import LKHpy  # noqa: F401
    except ImportError as error:
        return f"lkhpy is not installed (pip install 'olistvrp[lkh]'): {error}"
    return REASON


def version() -> str:
    try:
        return f"lkhpy {importlib.metadata.version('lkhpy')}"
    except importlib.metadata.PackageNotFoundError:
        return "lkhpy (not installed)"


def run(instance: Instance, time_s: float, initial_solutions: Sequence[Solution] = (), seed: int = 0,
        **options: Any) -> SolverRun:
    raise RuntimeError(REASON)


_PROBE = """
import sys, time, LKHpy
t = time.perf_counter()
tour = LKHpy.par_file(sys.argv[1])
print(time.perf_counter() - t, len(tour))
"""


def probe(vrp_file: str | Path, time_limit_s: float, vehicles: int, timeout_s: float = 60.0) -> dict[str, Any]:
    """Run lkhpy on a CVRPLIB file in a child process (it may not return): wall s, tour length."""
    vrp_file = Path(vrp_file).resolve()
    with tempfile.TemporaryDirectory() as tmp:
        par = Path(tmp) / "run.par"
        tour = Path(tmp) / "out.tour"
        par.write_text(
            f"PROBLEM_FILE = {vrp_file}\nRUNS = 1\nMAX_TRIALS = 10000\nVEHICLES = {vehicles}\n"
            f"TIME_LIMIT = {time_limit_s}\nSEED = 1\nTOUR_FILE = {tour}\n"
        )
        start = time.perf_counter()
        try:
            out = subprocess.run([sys.executable, "-c", _PROBE, str(par)], capture_output=True, text=True,
                                 timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return {"time_limit_s": time_limit_s, "wall_s": time.perf_counter() - start, "returned": False,
                    "tour_nodes": None, "tour_file": False}
        wall = time.perf_counter() - start
        fields = out.stdout.split()
        return {"time_limit_s": time_limit_s, "wall_s": wall, "returned": out.returncode == 0,
                "tour_nodes": int(fields[1]) if len(fields) == 2 else None, "tour_file": tour.exists(),
                "stderr": out.stderr[-300:]}
