"""Registry entry `deepaco` (initializer): the heatmap-guided ants' solutions as starts for another solver.

One ACO iteration of the complete pipeline (`olistvrp.models.deepaco.solver`),
without pheromone: the shipped checkpoint nearest in size (or `checkpoint`)
gives the heatmap, `n_solutions` ants (at least `MIN_ANTS`) build tours from
heatmap^alpha * (1/cost)^beta, each tour goes through DeepACO's local search
and, when over the fleet budget, its fleet repair. The distinct solutions
within the fleet, cheapest first, are the starts (at most `n_solutions`).

Time: the network's pass, the ants and their local search are charged; the
checkpoint load and torch's first pass are the process's one-time set-up
(`warm_up`, `extra["setup_s"]`). The ants stop early, after the first, when
`time_cap_s` has passed.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import torch

from olistvrp.core.instance import Instance, Solution
from olistvrp.initializers.result import InitResult, check_arguments, make_result
from olistvrp.models.deepaco.ants import AntParams, construct, instance_tensors, log_weights
from olistvrp.models.deepaco.model import cached_checkpoint, heatmaps, nearest_checkpoint
from olistvrp.models.deepaco.solver import AcoParams
from olistvrp.models.local_search import DEEPACO_POLISH, PolishSearch
from olistvrp.models.threads import one_thread

NAME = "deepaco"
MIN_ANTS = 4  # fewer ants rarely give one start within a tight fleet


def _checkpoint(instance: Instance, checkpoint: str | Path | None) -> Path:
    if checkpoint is None:
        return nearest_checkpoint(instance.size)
    path = Path(checkpoint)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: DeepACO checkpoint not found")
    return path


def deepaco_initializer(
    instance: Instance,
    n_solutions: int = 8,
    seed: int = 0,
    time_cap_s: float | None = None,
    checkpoint: str | Path | None = None,
) -> InitResult:
    """Up to `n_solutions` starts from one iteration of DeepACO's ants and local search (see the module doc)."""
    check_arguments(NAME, n_solutions, time_cap_s)
    from olistvrp.models.earli.checkpoint import checkpoint_identity

    setup = time.perf_counter()
    path = _checkpoint(instance, checkpoint)
    loaded = cached_checkpoint(path)
    identity = checkpoint_identity(path)
    setup_s = time.perf_counter() - setup
    with one_thread():  # the harness's one thread per job
        start = time.perf_counter()
        heat = heatmaps(loaded.model, [instance], k=AcoParams().k)
        cost_t, demand_t, capacity_t = instance_tensors([instance])
        with torch.no_grad():
            weights = log_weights(heat, cost_t, AntParams())
            tours = construct(
                weights, demand_t, capacity_t, max(int(n_solutions), MIN_ANTS), torch.Generator().manual_seed(int(seed))
            )
        heatmap_s = time.perf_counter() - start
        search = PolishSearch(instance, DEEPACO_POLISH, seed=int(seed))
        found: dict[tuple, int] = {}
        ants = 0
        for tour in tours.solutions(0) if n_solutions else []:
            if ants and time_cap_s is not None and time.perf_counter() - start > time_cap_s:
                break
            ants += 1
            improved = search.improve_within_fleet(tour)
            if improved is not None:
                found.setdefault(improved.routes, improved.cost(instance))
        wall = time.perf_counter() - start
    best = sorted(found, key=lambda routes: (found[routes], routes))[: int(n_solutions)]
    solutions = [Solution(routes) for routes in best]
    fallback = None
    if n_solutions and not solutions:
        fallback = f"none: no ant's solution kept within the fleet of {instance.fleet} routes ({ants} ants)"
    extra = {
        "heatmap_s": round(heatmap_s, 6),
        "ants": ants,
        "fleet_repairs": search.repairs,
        "failed_fleet_repairs": search.failed_repairs,
        "setup_s": round(setup_s, 6),
        "checkpoint_size": loaded.metadata.get("size"),
        "checkpoint_name": identity["name"],
        "checkpoint_sha256": identity["sha256"],
    }
    return make_result(NAME, instance, solutions, wall, fallback=fallback, extra=extra)


def warm_up(instances: Sequence[Instance] = (), checkpoint: str | Path | None = None, **_options: str) -> None:
    """A process's one-time set-up before the clock: the checkpoint loaded and hashed, one pass per size."""
    for instance in instances:
        deepaco_initializer(instance, 1, 0, None, checkpoint)
