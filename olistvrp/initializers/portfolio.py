"""Registry entry `portfolio`: Clarke-Wright savings and the EARLI agent's solutions in one set of starts.

Half the starts come from savings, half from the learned model (fitted to the
solver as `earli`'s are). A solver that keeps one start (PyVRP) gets the best
of them, since the harness's gate sorts the starts by cost; a solver that
seeds a population (HGS) gets them all. The time of both is charged, and the
learned half gets only what savings left of `time_cap_s`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from olistvrp.core.instance import Instance
from olistvrp.initializers.result import InitResult, check_arguments, make_result


def split(n_solutions: int) -> tuple[int, int]:
    """(from savings, from the model) for `n_solutions` starts: savings gets the odd one."""
    n = int(n_solutions)
    return (n + 1) // 2, n // 2


def portfolio_initializer(
    instance: Instance,
    n_solutions: int = 8,
    seed: int = 0,
    time_cap_s: float | None = None,
    checkpoint: str | Path | None = None,
    *,
    start_use: str | None = None,
    **earli_options: Any,
) -> InitResult:
    """`n_solutions` starts: half from `savings`, half from `earli` (`checkpoint`, `start_use` and the
    other keyword options go to `earli_initializer`). `extra` keeps each part's time, count and cost, and
    whether the model's part fell back (then this start says so too)."""
    check_arguments("portfolio", n_solutions, time_cap_s)
    from olistvrp.initializers.savings import savings_initializer
    from olistvrp.models.earli.infer import earli_initializer

    n_savings, n_model = split(n_solutions)  # earli caps its part to the solver's start profile itself
    start = time.perf_counter()
    classical = savings_initializer(instance, n_savings, seed, time_cap_s)
    left = None if time_cap_s is None else time_cap_s - (time.perf_counter() - start)
    parts = [classical]
    if n_model and (left is None or left > 0):
        parts.append(earli_initializer(instance, n_model, seed, left, checkpoint, start_use=start_use, **earli_options))
    wall = time.perf_counter() - start
    learned = parts[1] if len(parts) > 1 else None
    extra: dict[str, Any] = {
        part.name: {
            "n": part.n_solutions,
            "wall_s": part.wall_s,
            "best_cost": min((s.cost(instance) for s in part.solutions), default=None),
        }
        for part in parts
    }
    fallback = None
    if learned is None:
        fallback = "savings only: no time was left for the model's starts" if n_model else None
    else:
        for key in ("checkpoint_name", "checkpoint_sha256", "setup_s"):
            if key in learned.extra:
                extra[key] = learned.extra[key]
        if learned.fallback is not None:
            fallback = f"earli part: {learned.fallback}"
    solutions = tuple(s for part in parts for s in part.solutions)
    return make_result("portfolio", instance, solutions, wall, fallback=fallback, extra=extra)


def warm_up(instances: Sequence[Instance] = (), checkpoint: str | Path | None = None, **options: Any) -> None:
    """Both parts' one-time set-up: the savings kernel compiled, the model loaded (as `earli`'s warm-up)."""
    from olistvrp.initializers.savings import warm_up as savings_warm_up
    from olistvrp.models.earli.infer import warm_up as earli_warm_up

    savings_warm_up()
    earli_warm_up(instances, checkpoint, **options)  # it ignores the options it does not take
