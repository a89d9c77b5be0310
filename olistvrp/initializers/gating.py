"""The paper's vehicle-gating rule, in one place for every initializer (RL included),
applied once, by the harness (`olistvrp.initializers.run.make_starts`),
to the raw candidates an initializer returns.

A solver is fed only initial solutions that keep within the instance's fleet
budget (the paper uses the lower bound ceil(sum d / Q); olistvrp instances
carry their budget in `Instance.fleet`), best first. If no candidate does,
the greedy nearest-neighbour solution is fed instead, if it keeps within the
budget; otherwise nothing, and the solver starts on its own. Whatever was
used instead is said in `InitResult.fallback`, with the reason.
"""

from __future__ import annotations

import time

from olistvrp.core.instance import Instance, Solution
from olistvrp.initializers.nearest import nearest_neighbour
from olistvrp.initializers.result import InitResult


def gate(instance: Instance, result: InitResult) -> InitResult:
    """Apply the gating rule to an initializer's candidates; the returned result is what a solver gets.

    Kept solutions are sorted by cost (ties keep the candidate order). The
    time to build the fallback is added to `wall_s`, since the solver's
    budget pays for it. `extra["gate"]` records what happened.
    """
    fleet = instance.fleet
    routes = [s.n_routes for s in result.solutions]
    kept = [s for s in result.solutions if s.n_routes <= fleet]
    info = {
        "fleet": fleet,
        "candidates": len(result.solutions),
        "candidate_routes": routes,
        "kept": len(kept),
    }
    if kept:
        costs = [s.cost(instance) for s in kept]
        order = sorted(range(len(kept)), key=lambda i: costs[i])
        return _with(result, tuple(kept[i] for i in order), result.wall_s, None, info)

    why = _why_none(result.name, routes, fleet)
    start = time.perf_counter()
    nn = nearest_neighbour(instance)
    nn_s = time.perf_counter() - start
    info["nn_routes"] = nn.n_routes
    info["nn_s"] = nn_s
    wall = result.wall_s + nn_s
    if nn.n_routes <= fleet:
        return _with(result, (nn,), wall, f"nn: {why}; the greedy nearest neighbour keeps within it", info)
    fallback = f"none (solver's own start): {why}, and the greedy nearest neighbour uses {nn.n_routes} routes"
    return _with(result, (), wall, fallback, info)


def _why_none(name: str, routes: list[int], fleet: int) -> str:
    if not routes:
        return f"{name} gave no candidate solutions"
    return (
        f"none of the {len(routes)} {name} solutions keeps within the fleet budget of {fleet} "
        f"(fewest routes: {min(routes)})"
    )


def _with(
    result: InitResult, solutions: tuple[Solution, ...], wall_s: float, fallback: str | None, info: dict
) -> InitResult:
    extra = dict(result.extra)
    extra["gate"] = info
    if result.fallback is not None:
        # Keep an earlier fallback (e.g. inside the RL initializer) visible.
        fallback = result.fallback if fallback is None else f"{result.fallback}; then {fallback}"
    return InitResult(
        name=result.name,
        solutions=solutions,
        wall_s=wall_s,
        meets_fleet=(True,) * len(solutions),
        fallback=fallback,
        extra=extra,
    )
