"""A short PyVRP reference solve (best-known costs for validating the agent).

The local search that polishes decoded solutions is `olistvrp.models.local_search`.
"""

from __future__ import annotations

import pyvrp
from pyvrp.stop import MaxRuntime

from olistvrp.core.instance import Instance, Solution
from olistvrp.core.pyvrp_data import from_pyvrp, problem_data


def reference_solve(instance: Instance, seconds: float, seed: int = 0) -> Solution:
    """PyVRP's iterated local search for `seconds` (fleet unbounded: n-1 vehicles)."""
    data = problem_data(instance, instance.size - 1, durations=False)
    result = pyvrp.solve(data, MaxRuntime(seconds), seed=seed, collect_stats=False)
    if not result.best.is_feasible():
        raise RuntimeError(f"PyVRP found no feasible solution for {instance.name} in {seconds} s")
    return from_pyvrp(result.best)
