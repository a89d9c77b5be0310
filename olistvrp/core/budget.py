"""Time accounting, the paper's way, in one place.

A run has a wall-clock budget. What the initializer spent (as the harness
measured it, see `olistvrp.initializers.run`) is charged first; the solver
gets the rest. When nothing is left the solver is not called and the answer
is the best feasible start. A run that ends later than the budget plus a
tolerance does not answer that budget (`over_budget`). One long run's
anytime trace answers shorter budgets (`trace_answer`) for solvers whose
registry facts say so. A solver that can only limit CPU seconds derives its
limit from the wall-clock time left (`cpu_limit_s`).

Every time that enters here is checked to be a finite number: a NaN budget
or init time would otherwise make a solver run without a limit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from olistvrp.core.instance import Instance, Solution, check_solution

# Past the budget by more than this a result notes that it overran ...
OVERSHOOT_NOTE_S = 0.05
# ... and by more than max(0.1 s, 5 % of the budget) it no longer answers its budget.
TOLERANCE_S = 0.1
TOLERANCE_SHARE = 0.05
# Trace times are rounded to microseconds: a point at the budget's end still counts.
_EPSILON_S = 1e-9

Trace = tuple[tuple[float, int], ...]


def seconds(value: object, what: str, *, positive: bool = False) -> float:
    """`value` as finite, non-negative seconds (positive with `positive`); ValueError naming `what` otherwise.

    Parameters
    ----------
    value
        The number to check (an int, a float, or anything `float()` takes except strings).
    what
        How the message names it, e.g. ``"budget_s"``.
    positive
        Refuse zero too.

    Returns
    -------
    float
        The value as a float.
    """
    if isinstance(value, (str, bytes, bool)) or value is None:
        raise ValueError(f"{what} must be a number of seconds, got {value!r}")
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number of seconds, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{what} must be a finite number of seconds, got {number}")
    if number < 0 or (positive and number == 0):
        raise ValueError(f"{what} must be {'positive' if positive else 'non-negative'}, got {number:g}")
    return number


def tolerance_s(budget_s: float) -> float:
    """How far past `budget_s` a run may end and still answer its budget."""
    return max(TOLERANCE_S, TOLERANCE_SHARE * float(budget_s))


def over_budget(budget_s: float, elapsed_s: float) -> bool:
    """Whether a run that took `elapsed_s` (init time included) came too late for `budget_s`."""
    return float(elapsed_s) - float(budget_s) > tolerance_s(budget_s)


def solver_time_s(budget_s: float, init_s: float) -> float:
    """What the solver gets of `budget_s` once the initializer's `init_s` is charged (<= 0: nothing)."""
    return seconds(budget_s, "budget_s", positive=True) - seconds(init_s, "init time")


def overrun_note(budget_s: float, elapsed_s: float) -> str | None:
    """The note for a solver call that ended past its budget (None when on time)."""
    over = float(elapsed_s) - float(budget_s)
    if over <= OVERSHOOT_NOTE_S:
        return None
    message = f"the solver call ended {over:.3f} s after the {budget_s:g} s budget"
    # Lateness is not a wrong answer: the solution still verifies, but `over_budget` marks that it
    # does not answer this budget (the statistics leave such rows out and count them).
    return f"budget overrun: {message}" if over_budget(budget_s, elapsed_s) else message


@dataclass(frozen=True)
class StartAnswer:
    """The answer when the initializer left the solver no time: its best feasible start, if any.

    `trace` is that start reached at the end of the initializer's time; `over_budget` says
    whether the initializer alone overran the budget's tolerance."""

    solution: Solution | None
    cost: int | None
    trace: Trace
    note: str
    over_budget: bool


def answer_from_start(instance: Instance, starts: Sequence[Solution], init_s: float, budget_s: float) -> StartAnswer:
    """The answer of a budget the initializer used up (`init_s >= budget_s`).

    Parameters
    ----------
    instance
        The instance the starts belong to (they are checked against it, fleet included).
    starts
        The initial solutions the initializer gave.
    init_s, budget_s
        Seconds charged to the initializer, and the budget.

    Returns
    -------
    StartAnswer
        The best feasible start (None when there is none), with the note saying so.
    """
    note = f"no time left for the solver: the initializer took {init_s:.3f} s of the {budget_s:g} s budget"
    feasible = [(s.cost(instance), k, s) for k, s in enumerate(starts) if not check_solution(instance, s)]
    late = over_budget(budget_s, init_s)
    if not feasible:
        return StartAnswer(None, None, (), note + "; and left no feasible solution", late)
    cost, _, best = min(feasible, key=lambda item: (item[0], item[1]))
    return StartAnswer(
        best,
        int(cost),
        ((round(float(init_s), 6), int(cost)),),
        note + "; the answer is the best initial solution",
        late,
    )


def normalise_trace(points: Sequence[tuple[float, float]], offset_s: float) -> Trace:
    """A solver's (seconds since its call, cost) points as the running best in budget time.

    Times are shifted by the init time `offset_s`; only improvements are kept. A non-finite
    time or cost is refused: it could not be placed on the budget's clock."""
    out: list[tuple[float, int]] = []
    for t, c in sorted(points, key=lambda p: p[0]):
        if not (math.isfinite(float(t)) and math.isfinite(float(c))):
            raise ValueError(f"trace point ({t}, {c}) is not finite")
        cost = int(round(c))
        if not out or cost < out[-1][1]:
            out.append((round(offset_s + max(0.0, float(t)), 6), cost))
    return tuple(out)


def trace_answer(trace: Sequence[Sequence[float]], budget_s: float) -> float | None:
    """Best feasible cost a run's trace (budget time) had reached `budget_s` seconds in; None if none yet."""
    best = None
    for elapsed, cost in trace:
        if elapsed <= budget_s + _EPSILON_S and (best is None or cost < best):
            best = cost
    return best


def trace_until(trace: Sequence[Sequence[float]], budget_s: float) -> Trace:
    """The part of a trace that a run with budget `budget_s` would have seen."""
    return tuple((float(t), int(c)) for t, c in trace if t <= budget_s + _EPSILON_S)


def cpu_limit_s(wall_left_s: float, cpu_share: float, contended: bool, *, contended_fraction: float = 0.5) -> float:
    """A CPU-seconds limit that should end within `wall_left_s` wall-clock seconds.

    A process that gets `cpu_share` of a core spends `wall_left_s * cpu_share` CPU seconds in
    that wall time; on a contended CPU the share is a guess, so only `contended_fraction` of it is
    given (a drop in share to that fraction then costs no overrun)."""
    limit = max(0.0, float(wall_left_s)) * float(cpu_share)
    return limit * contended_fraction if contended else limit
