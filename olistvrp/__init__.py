"""olistvrp: a reproducible benchmark and toolkit for repeated VRP on real delivery data.

The pipeline as functions (olistvrp/api.py): `build`, `evaluate`, `report`,
`solve` and `load`; plugins through `register_initializer` and
`register_solver` (or the entry-point groups `olistvrp.initializers` and
`olistvrp.solvers`).
"""

__version__ = "0.1.0"

from olistvrp.api import (  # noqa: E402
    BuildResult,
    InstanceOptions,
    MatrixOptions,
    PoolOptions,
    ReportResult,
    build,
    evaluate,
    load,
    report,
    solve,
)
from olistvrp.core.instance import Instance, Solution, check_solution, solution_cost  # noqa: E402
from olistvrp.core.registry import RegistryError, SolverFacts, Unavailable, UnknownName  # noqa: E402
from olistvrp.initializers import InitResult, make_result, register_initializer  # noqa: E402
from olistvrp.solvers import SolveResult, SolverRun, register_solver  # noqa: E402

__all__ = [
    "BuildResult",
    "InitResult",
    "Instance",
    "InstanceOptions",
    "MatrixOptions",
    "PoolOptions",
    "RegistryError",
    "ReportResult",
    "SolveResult",
    "Solution",
    "SolverFacts",
    "SolverRun",
    "Unavailable",
    "UnknownName",
    "__version__",
    "build",
    "check_solution",
    "evaluate",
    "load",
    "make_result",
    "register_initializer",
    "register_solver",
    "report",
    "solution_cost",
    "solve",
]
