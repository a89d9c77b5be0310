"""What the harness needs to know about a solver, declared with its registry entry."""

from __future__ import annotations

from dataclasses import dataclass

from olistvrp.core.registry import RegistryError

START_USES = ("best", "population")


@dataclass(frozen=True)
class SolverFacts:
    """What the harness needs to know about a solver, declared with its entry.

    `answers_budgets`: one run's anytime trace answers shorter budgets as
    separate runs would (measured by `olistvrp perf traces`; docs/solvers.md).
    `complete_pipeline`: the solver brings its own start, so it runs with
    initializer "none" only.
    `start_use`: what the solver does with the starts it is given: "best"
    (one warm start, the best given; PyVRP, OR-Tools) or "population" (every
    start joins a population the solver improves itself; HGS). Initializers
    that fit their output to the solver read it (`InitializerFacts`).
    """

    answers_budgets: bool = False
    complete_pipeline: bool = False
    start_use: str = "best"

    def __post_init__(self) -> None:
        if self.start_use not in START_USES:
            raise RegistryError(f"start_use must be one of {', '.join(START_USES)}, got {self.start_use!r}")
