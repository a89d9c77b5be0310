"""NVIDIA cuOpt behind an import guard: it needs the cuopt package and an NVIDIA GPU.

Not exercised on this project's CPU machines; registered so that a GPU host
with `cuopt-cu12` installed can try it. Initial solutions are not passed on
(cuOpt's initial-solution API was not verified here): each run says so.
"""

from __future__ import annotations

import importlib.metadata
import shutil
import subprocess
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from olistvrp.core.instance import Instance, Solution
from olistvrp.solvers.base import SolverRun


def unavailable_reason() -> str | None:
    try:
        import cudf  # noqa: F401
        from cuopt import routing  # noqa: F401
    except ImportError as error:
        return f"cuopt is not installed (it needs an NVIDIA GPU and cuopt-cu12/cu13): {error}"
    smi = shutil.which("nvidia-smi")
    if smi is None or subprocess.run([smi, "-L"], capture_output=True).returncode != 0:
        return "no NVIDIA GPU visible (nvidia-smi -L failed)"
    return None


def version() -> str:
    for name in ("cuopt-cu12", "cuopt-cu13", "cuopt"):
        try:
            return f"cuopt {importlib.metadata.version(name)}"
        except importlib.metadata.PackageNotFoundError:
            continue
    return "cuopt (not installed)"


def run(
    instance: Instance, time_s: float, initial_solutions: Sequence[Solution] = (), seed: int = 0, **options: Any
) -> SolverRun:
    import cudf
    from cuopt import routing

    start = time.perf_counter()
    n = instance.size
    model = routing.DataModel(n, int(instance.fleet), n - 1)
    model.add_cost_matrix(cudf.DataFrame(np.asarray(instance.cost, dtype=np.float32)))
    model.add_capacity_dimension(
        "load",
        cudf.Series(instance.demand[1:].astype(np.int32)),
        cudf.Series(np.full(instance.fleet, instance.capacity, dtype=np.int32)),
    )
    model.set_order_locations(cudf.Series(np.arange(1, n, dtype=np.int32)))
    settings = routing.SolverSettings()
    settings.set_time_limit(max(0.01, float(time_s) - (time.perf_counter() - start)))
    answer = routing.Solve(model, settings)
    end = time.perf_counter()
    notes = ["cuopt adapter: initial solutions are not passed to cuOpt"] if initial_solutions else []
    if answer.get_status() != 0:
        return SolverRun(
            None,
            None,
            (),
            version(),
            {"status": int(answer.get_status())},
            tuple(notes) + (f"cuopt status {answer.get_status()}",),
        )
    table = answer.get_route().to_pandas()
    routes = []
    for _, group in table.groupby("truck_id", sort=True):
        routes.append(tuple(int(loc) for loc in group["location"] if int(loc) != 0))
    cost = float(answer.get_total_objective())
    return SolverRun(Solution(tuple(routes)), cost, ((end - start, cost),), version(), {"status": 0}, tuple(notes))
