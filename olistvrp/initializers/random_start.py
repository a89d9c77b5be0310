"""`random`: the solver's own default start. Nothing is injected.

It is an initializer like the others so that it shows up in the results with
its (near-zero) wall time and the same fields; the name follows the paper
("default random initialization"). Kept out of `baselines/random.py` so that it
can never shadow the standard library's `random`.
"""

from __future__ import annotations

import time

from olistvrp.core.instance import Instance
from olistvrp.initializers import InitResult, check_arguments


def random_initializer(instance: Instance, n_solutions: int, seed: int, time_cap_s: float | None = None) -> InitResult:
    """Registry entry `random`: no solutions; the solver builds its own (seeded by the solver's seed)."""
    start = time.perf_counter()
    check_arguments("random", n_solutions, time_cap_s)
    return InitResult(
        name="random",
        solutions=(),
        wall_s=time.perf_counter() - start,
        meets_fleet=(),
        fallback=None,
        extra={"start": "solver default", "requested": int(n_solutions)},
    )
