"""olistvrp: a reproducible benchmark and toolkit for repeated VRP on real delivery data.

The pipeline as functions (olistvrp/api.py), one per command: `build`,
`synth`, `train`, `evaluate`, `report`, `info`, `bks`, `export`, plus `solve` and
`load`; plugins through `register_initializer` and
`register_solver` (or the entry-point groups `olistvrp.initializers` and
`olistvrp.solvers`).

The public names are imported on first use (module `__getattr__`), so that
`import olistvrp` and the `olistvrp` command start without numpy or any
solver library.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from olistvrp.core.version import __version__

# Public name -> the module that defines it.
_HOMES = {
    "olistvrp.api": (
        "BksResult",
        "BuildResult",
        "DatasetInfo",
        "DeepACOConfig",
        "EarliOptions",
        "HeatmapConfig",
        "InstanceOptions",
        "MatrixOptions",
        "PoolOptions",
        "ReportResult",
        "build",
        "evaluate",
        "load",
        "report",
        "solve",
        "SynthSet",
        "bks",
        "export",
        "info",
        "synth",
        "train",
        "TrainResult",
    ),
    "olistvrp.formats.export": ("ExportedFile",),
    "olistvrp.core.instance": ("Instance", "Solution", "check_solution", "solution_cost"),
    "olistvrp.core.registry": ("RegistryError", "Unavailable", "UnknownName"),
    "olistvrp.initializers": ("InitResult", "make_result", "register_initializer"),
    "olistvrp.solvers": ("SolveResult", "SolverRun", "register_solver"),
    "olistvrp.solvers.facts": ("SolverFacts",),
}
_HOME_OF = {name: module for module, names in _HOMES.items() for name in names}

__all__ = [
    "BksResult",
    "BuildResult",
    "DatasetInfo",
    "DeepACOConfig",
    "EarliOptions",
    "ExportedFile",
    "HeatmapConfig",
    "InitResult",
    "Instance",
    "InstanceOptions",
    "MatrixOptions",
    "PoolOptions",
    "RegistryError",
    "ReportResult",
    "Solution",
    "SolveResult",
    "SolverFacts",
    "SolverRun",
    "SynthSet",
    "TrainResult",
    "Unavailable",
    "UnknownName",
    "__version__",
    "bks",
    "build",
    "check_solution",
    "evaluate",
    "export",
    "info",
    "load",
    "make_result",
    "register_initializer",
    "register_solver",
    "report",
    "solution_cost",
    "solve",
    "synth",
    "train",
]


def __getattr__(name: str) -> Any:
    module = _HOME_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'olistvrp' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_HOME_OF})


if TYPE_CHECKING:  # what static checkers and IDEs see
    from olistvrp.api import (
        BksResult,
        BuildResult,
        DatasetInfo,
        DeepACOConfig,
        EarliOptions,
        HeatmapConfig,
        InstanceOptions,
        MatrixOptions,
        PoolOptions,
        ReportResult,
        SynthSet,
        TrainResult,
        bks,
        build,
        evaluate,
        export,
        info,
        load,
        report,
        solve,
        synth,
        train,
    )
    from olistvrp.core.instance import Instance, Solution, check_solution, solution_cost
    from olistvrp.core.registry import RegistryError, Unavailable, UnknownName
    from olistvrp.formats.export import ExportedFile
    from olistvrp.initializers import InitResult, make_result, register_initializer
    from olistvrp.solvers import SolveResult, SolverRun, register_solver
    from olistvrp.solvers.facts import SolverFacts
