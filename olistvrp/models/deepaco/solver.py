"""`solve_deepaco`: DeepACO as a solver with its own clock and anytime trace.

One call: heatmap from the shipped checkpoint nearest in size (or a given
`checkpoint`, or `heatmap="uniform"`: ones on the same sparse graph, the
ablation), then ACO iterations until the budget: `n_ants` ants construct
tours from pheromone * heatmap^alpha * (1/cost)^beta, each tour goes through
the local search (and the fleet repair when it uses too many routes), the
iteration's best and the best so far deposit pheromone. The clock starts at
the call, so the GNN's time and the checkpoint load count against the budget.
The budget is checked after every ant's local search, so a call overruns it
by at most one local search (a few ms at N=100).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from olistvrp.core.instance import Instance, Solution, check_solution
from olistvrp.models.deepaco.ants import (
    AntParams,
    construct,
    instance_tensors,
    log_weights,
    update_pheromone,
)
from olistvrp.models.deepaco.model import cached_checkpoint, heatmaps, nearest_checkpoint
from olistvrp.models.local_search import DEEPACO_POLISH, PolishSearch


@dataclass(frozen=True)
class AcoParams:
    n_ants: int = 20
    alpha: float = 1.0
    beta: float = 1.0
    rho: float = 0.1  # pheromone evaporation per iteration
    k: int | None = None  # graph neighbours; None: n // 5 (the reference's test graph)


@dataclass(frozen=True)
class AcoRun:
    best: Solution | None  # best solution within capacity and fleet, None if none found
    best_cost: int | None
    trace: list[tuple[float, int]]  # (seconds since the call, best feasible cost)
    elapsed_s: float
    heatmap_s: float
    iterations: int
    ants: int
    repairs: int
    failed_repairs: int
    heatmap: str  # "uniform" or the checkpoint path
    info: dict = field(default_factory=dict)


@functools.lru_cache(maxsize=4)
def _cached_published(path: str, loader):
    return loader(path)


def run_aco(
    instance: Instance,
    budget_s: float,
    *,
    seed: int = 0,
    heatmap: str = "learned",
    checkpoint: str | Path | None = None,
    params: AcoParams = AcoParams(),
    initial_solutions: Sequence[Solution] = (),
    max_iterations: int | None = None,
) -> AcoRun:
    """ACO until `budget_s` seconds have passed since the call (or `max_iterations`)."""
    start = time.perf_counter()
    if budget_s <= 0:
        raise ValueError(f"budget_s must be positive, got {budget_s}")
    if heatmap not in ("learned", "uniform", "published"):
        raise ValueError(f"heatmap must be 'learned', 'uniform' or 'published', got {heatmap!r}")
    info: dict = {"local_search": DEEPACO_POLISH.record()}
    if heatmap == "published":
        # The fidelity check (olistvrp/models/deepaco/published.py): the published weights, their own inputs.
        from olistvrp.models.deepaco.published import load_published, published_heatmap

        if checkpoint is None:
            raise ValueError("heatmap='published' needs checkpoint= the published state dict (e.g. cvrp100_nls.pt)")
        heat = published_heatmap(_cached_published(str(Path(checkpoint).resolve()), load_published), instance)
        label = f"published:{checkpoint}"
    else:
        if heatmap == "learned":
            path = Path(checkpoint) if checkpoint is not None else nearest_checkpoint(instance.size)
            loaded = cached_checkpoint(path)
            # A machine-independent label for stored results.
            model, label = loaded.model, (str(path) if checkpoint is not None else f"shipped:{path.name}")
            info["checkpoint_size"] = loaded.metadata.get("size")
            info["checkpoint_dataset"] = loaded.metadata.get("dataset")
        else:
            model, label = None, "uniform"
        heat = heatmaps(model, [instance], k=params.k)
    heatmap_s = time.perf_counter() - start

    cost_t, demand_t, capacity_t = instance_tensors([instance])
    ant_params = AntParams(params.alpha, params.beta)
    generator = torch.Generator().manual_seed(int(seed))
    search = PolishSearch(instance, DEEPACO_POLISH, seed=int(seed))
    pheromone = np.ones((instance.size, instance.size), dtype=np.float64)
    best: Solution | None = None
    best_cost: int | None = None
    trace: list[tuple[float, int]] = []
    iterations = ants = 0

    def offer(solution: Solution | None, c: int | None = None) -> bool:
        nonlocal best, best_cost
        if solution is None:
            return False
        if c is None:
            c = solution.cost(instance)
        if best_cost is None or c < best_cost:
            best, best_cost = solution, c
            trace.append((time.perf_counter() - start, c))
            return True
        return False

    def out_of_time() -> bool:
        return time.perf_counter() - start >= budget_s

    for solution in initial_solutions:
        if out_of_time():
            break
        problems = check_solution(instance, solution, respect_fleet=False)
        if problems:
            raise ValueError(f"{instance.name}: an initial solution is not valid: {problems[0]}")
        offer(search.improve_within_fleet(solution))

    with torch.no_grad():
        # Heatmap and cost terms are fixed; only the pheromone term changes per iteration.
        base_weights = log_weights(heat, cost_t, ant_params)
    while not out_of_time() and (max_iterations is None or iterations < max_iterations):
        with torch.no_grad():
            weights = base_weights + torch.log(torch.from_numpy(pheromone).to(heat.dtype)[None])
            tours = construct(weights, demand_t, capacity_t, params.n_ants, generator)
        found: list[tuple[int, Solution]] = []
        for solution in tours.solutions(0):
            improved = search.improve_within_fleet(solution)
            ants += 1
            if improved is not None:
                c = improved.cost(instance)
                found.append((c, improved))
                offer(improved, c)
            if out_of_time():
                break
        iterations += 1
        if found and best is not None:
            winner_cost, winner = min(found, key=lambda cs: cs[0])
            pheromone = update_pheromone(
                pheromone, [winner, best], [winner_cost, best_cost], rho=params.rho, reference_cost=float(best_cost)
            )
    return AcoRun(
        best=best,
        best_cost=best_cost,
        trace=trace,
        elapsed_s=time.perf_counter() - start,
        heatmap_s=heatmap_s,
        iterations=iterations,
        ants=ants,
        repairs=search.repairs,
        failed_repairs=search.failed_repairs,
        heatmap=label,
        info=info,
    )


VERSION = "olistvrp-deepaco-1"


def version() -> str:
    return f"{VERSION} (pyvrp {_pyvrp_version()} local search, torch {torch.__version__})"


def _pyvrp_version() -> str:
    from importlib.metadata import version as dist_version

    return dist_version("pyvrp")


def unavailable_reason() -> str | None:
    """DeepACO runs wherever torch and pyvrp import (a missing checkpoint is reported per call)."""
    return None


def solve_deepaco(
    instance: Instance,
    time_s: float,
    initial_solutions: Sequence[Solution] = (),
    seed: int = 0,
    **options,
):
    """The solver-registry adapter: `run_aco` within `time_s`, as an `olistvrp.solvers.base.SolverRun`.

    Options: heatmap ("learned" | "uniform"), checkpoint (path), params
    (`AcoParams`) or n_ants / alpha / beta / rho / k, max_iterations.
    Initial solutions (feasible ones, from the harness) are improved by the
    local search and compete with the ants; they deposit no pheromone.
    """
    from olistvrp.solvers.base import SolverRun

    param_names = {"n_ants", "alpha", "beta", "rho", "k"}
    loose = {k: options.pop(k) for k in list(options) if k in param_names}
    if loose:
        if "params" in options:
            raise ValueError("give DeepACO either params= or n_ants/alpha/beta/rho/k, not both")
        options["params"] = AcoParams(**loose)
    from olistvrp.models.threads import one_thread

    # One thread, like the other (single-threaded) solvers.
    with one_thread():
        run = run_aco(instance, time_s, seed=seed, initial_solutions=tuple(initial_solutions), **options)
    extra = {
        "heatmap": run.heatmap,
        "heatmap_s": round(run.heatmap_s, 6),
        "iterations": run.iterations,
        "ants": run.ants,
        "fleet_repairs": run.repairs,
        "failed_fleet_repairs": run.failed_repairs,
        **run.info,
    }
    notes: tuple[str, ...] = ()
    if run.best is None:
        notes = (
            f"deepaco found no solution within the fleet budget of {instance.fleet} routes "
            f"in {run.ants} ants ({run.failed_repairs} fleet repairs failed)",
        )
    return SolverRun(
        solution=run.best,
        reported_cost=run.best_cost,
        trace=tuple(run.trace),
        version=version(),
        extra=extra,
        notes=notes,
    )
