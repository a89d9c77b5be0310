"""Running an initializer, the one way the harness does it: call, verify, gate, time.

The initializer is a plugin, so nothing it says is taken on trust: its
solutions are checked (every customer once, loads within capacity, true fleet
flags), the fleet gating rule (`olistvrp.initializers.gating`) picks what a
solver gets, and its time is what the harness measured around the call and
the gating fallback. The initializer's own figure (`InitResult.wall_s`) is
kept beside it (`Starts.reported_s`), never charged. `olistvrp.solve` and the
evaluation grid both call `make_starts`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from olistvrp.core.instance import Instance, Solution, check_solution
from olistvrp.initializers.registry import get_initializer, solver_start
from olistvrp.initializers.result import InitResult


class InitializerFailed(ValueError):
    """The initializer raised, or gave solutions that fail verification (the message says which)."""


@dataclass(frozen=True)
class Starts:
    """What a solver gets from one initializer call, and what the results record about it.

    `solutions` are the gated starts, best first. `init_s` is the wall time the harness
    measured (the call plus the gating fallback): what the budget is charged.
    `reported_s` is what the initializer said it took. `n_candidates` and
    `candidates_meet_fleet` count its raw solutions before gating."""

    name: str
    solutions: tuple[Solution, ...]
    init_s: float
    reported_s: float
    fallback: str | None
    n_candidates: int
    candidates_meet_fleet: int
    extra: Mapping[str, Any] = field(default_factory=dict)


def verify_result(instance: Instance, result: InitResult) -> None:
    """Raise ValueError if any solution is not capacity-feasible or a fleet flag is wrong."""
    for i, (solution, meets) in enumerate(zip(result.solutions, result.meets_fleet, strict=True)):
        problems = check_solution(instance, solution, respect_fleet=False)
        if problems:
            raise ValueError(
                f"initializer {result.name!r} solution {i} on {instance.name!r} is infeasible: {'; '.join(problems)}"
            )
        if meets != (solution.n_routes <= instance.fleet):
            raise ValueError(
                f"initializer {result.name!r} solution {i} on {instance.name!r}: meets_fleet={meets} but it has "
                f"{solution.n_routes} routes for a fleet budget of {instance.fleet}"
            )


def make_starts(
    instance: Instance,
    name: str,
    n_solutions: int,
    seed: int,
    time_cap_s: float | None = None,
    options: Mapping[str, Any] | None = None,
) -> Starts:
    """Call initializer `name` on `instance`, check its solutions, gate them to the fleet, and time it.

    Parameters
    ----------
    instance
        The instance to start.
    name
        A registered initializer name.
    n_solutions, seed, time_cap_s
        What the initializer is asked for (`time_cap_s`: the largest budget, or None).
    options
        Keyword options of the initializer (e.g. ``{"checkpoint": "/abs/model.pt"}``).

    Returns
    -------
    Starts
        The gated starts, the measured seconds and the initializer's own figure.

    Raises
    ------
    InitializerFailed
        When the initializer raised or its solutions fail verification; the solver must not run on them.
    """
    from olistvrp.initializers.gating import gate

    initializer = get_initializer(name)  # an unknown or unavailable name is the caller's error, not a failed run
    t0 = time.perf_counter()
    try:
        raw = initializer(instance, n_solutions, seed, time_cap_s, **dict(options or {}))
        call_s = time.perf_counter() - t0
        if not isinstance(raw, InitResult):
            raise TypeError(f"returned {type(raw).__name__}, not an InitResult")
        verify_result(instance, raw)
    except Exception as error:
        raise InitializerFailed(f"initializer {name!r} failed: {type(error).__name__}: {error}") from error
    result, fallback_s = raw, 0.0
    # The solver's own start (the `random` entry): nothing to gate, no nearest-neighbour fallback.
    if raw.solutions or not solver_start(name):
        result = gate(instance, raw)
        fallback_s = float(result.extra["gate"].get("nn_s", 0.0))  # the budget pays for the fallback too
    return Starts(
        name=name,
        solutions=tuple(result.solutions),
        init_s=call_s + fallback_s,
        reported_s=raw.wall_s,
        fallback=result.fallback,
        n_candidates=raw.n_solutions,
        candidates_meet_fleet=int(sum(raw.meets_fleet)),
        extra=dict(raw.extra),
    )
