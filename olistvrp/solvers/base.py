"""One interface to every solver: independent verification of every answer, anytime
traces and a registry with lazy imports (time accounting: `olistvrp.core.budget`).

An adapter is a callable `adapter(instance, time_s, initial_solutions, seed,
**options) -> SolverRun`; it solves within `time_s` wall-clock seconds and
reports what the solver itself claims (routes, cost, trace). `solve()` turns
that claim into a `SolveResult` whose cost is recomputed here from the
instance's matrix, so no solver's arithmetic is ever taken on trust.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from olistvrp.core import budget
from olistvrp.core.budget import Trace
from olistvrp.core.instance import Instance, Solution, check_solution
from olistvrp.core.registry import Registry, Unavailable
from olistvrp.solvers.facts import SolverFacts


@dataclass(frozen=True)
class SolverRun:
    """What an adapter hands back, before verification.

    `trace` holds (seconds since the adapter was called, best feasible cost as
    the solver reports it); `reported_cost` is the solver's cost of `solution`.
    """

    solution: Solution | None
    reported_cost: float | None
    trace: tuple[tuple[float, float], ...]
    version: str
    extra: Mapping[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class SolveResult:
    """A verified solver outcome under the paper's time accounting.

    Times: `init_s` is what the initializer spent (given by the caller),
    `solver_s` the wall-clock of the solver call, `total_s = init_s + solver_s`.
    `trace` entries are (seconds since the start of the whole budget, i.e.
    including `init_s`; best feasible cost). `cost` is recomputed from
    `instance.cost`; `verified` is True only when `errors` is empty, and
    `feasible` only for a verified answer within capacity and fleet.
    """

    solution: Solution | None
    cost: int | None
    feasible: bool
    n_routes: int
    solver_s: float
    init_s: float
    total_s: float
    trace: Trace
    verified: bool
    errors: tuple[str, ...]
    solver: str
    solver_version: str
    seed: int
    budget_s: float
    extra: Mapping[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def routes(self) -> Solution | None:
        """Alias of `solution` (the contract calls it "routes as Solution")."""
        return self.solution

    def best_at(self, elapsed_s: float) -> int | None:
        """Best feasible cost the trace had reached `elapsed_s` seconds into the budget."""
        best = budget.trace_answer(self.trace, elapsed_s)
        return None if best is None else int(best)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (routes as lists); `from_dict` inverts it."""
        return {
            "routes": [list(r) for r in self.solution.routes] if self.solution is not None else None,
            "cost": self.cost,
            "feasible": self.feasible,
            "n_routes": self.n_routes,
            "solver_s": self.solver_s,
            "init_s": self.init_s,
            "total_s": self.total_s,
            "trace": [[t, c] for t, c in self.trace],
            "verified": self.verified,
            "errors": list(self.errors),
            "solver": self.solver,
            "solver_version": self.solver_version,
            "seed": self.seed,
            "budget_s": self.budget_s,
            "extra": dict(self.extra),
            "notes": list(self.notes),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SolveResult:
        routes = data["routes"]
        return cls(
            solution=Solution(tuple(tuple(r) for r in routes)) if routes is not None else None,
            cost=data["cost"],
            feasible=bool(data["feasible"]),
            n_routes=int(data["n_routes"]),
            solver_s=float(data["solver_s"]),
            init_s=float(data["init_s"]),
            total_s=float(data["total_s"]),
            trace=tuple((float(t), int(c)) for t, c in data["trace"]),
            verified=bool(data["verified"]),
            errors=tuple(data["errors"]),
            solver=str(data["solver"]),
            solver_version=str(data["solver_version"]),
            seed=int(data["seed"]),
            budget_s=float(data["budget_s"]),
            extra=dict(data.get("extra", {})),
            notes=tuple(data.get("notes", ())),
        )


# --- verification -------------------------------------------------------------


@dataclass(frozen=True)
class Verdict:
    cost: int | None
    feasible: bool
    errors: tuple[str, ...]


def verify(instance: Instance, solution: Solution | None, reported_cost: float | None = None) -> Verdict:
    """Check `solution` independently of whoever produced it.

    Each customer exactly once, valid indices, loads within capacity, at most
    `instance.fleet` routes, and the cost recomputed from the (asymmetric)
    matrix; a solver-reported cost that differs from the recomputed one (or is
    not a finite number) is an error (the recomputed cost is the one kept).
    `Verdict.feasible` speaks of the routes alone; a run is feasible only when
    there is no error at all (`solve`).
    """
    if solution is None:
        return Verdict(None, False, ("solver returned no solution",))
    if not isinstance(solution, Solution):
        return Verdict(None, False, (f"solver returned a {type(solution).__name__}, not a Solution",))
    problems = check_solution(instance, solution)
    errors = [f"infeasible: {p}" for p in problems]
    n = instance.size
    if any(not 1 <= c < n for r in solution.routes for c in r):
        return Verdict(None, False, tuple(errors))  # no cost: the routes leave the matrix
    cost = solution.cost(instance)
    try:
        claimed = None if reported_cost is None else float(reported_cost)
    except (TypeError, ValueError):
        claimed = float("nan")  # not a number: a mismatch like any other
    if claimed is not None and not abs(claimed - cost) <= 1e-6 * max(1.0, abs(cost)):
        errors.append(f"cost mismatch: solver reported {reported_cost!r}, recomputed from the matrix {cost}")
    return Verdict(cost, not problems, tuple(errors))


def check_trace(trace: Trace, verdict: Verdict) -> list[str]:
    """A trace must end at the verified answer: its best cost is the answer's recomputed cost.

    A trace claiming feasible costs while the answer is not a feasible solution, or a best
    cost above or below the answer's, is an error (rows answered from it would carry a cost
    nobody checked)."""
    if not trace:
        return []
    best = min(c for _, c in trace)
    if verdict.cost is None or not verdict.feasible:
        return [f"trace claims a feasible cost {best}, but the run's answer is not a feasible solution"]
    if best < verdict.cost:
        return [f"trace claims cost {best} below the verified final cost {verdict.cost}"]
    if best > verdict.cost:
        return [f"trace claims best cost {best}, but the verified final solution costs {verdict.cost}"]
    return []


# --- registry -----------------------------------------------------------------

# name -> "module:callable", imported on first use (an optional solver's missing
# library costs nothing until that solver is asked for), with the solver's facts.
# answers_budgets, measured by `olistvrp perf traces` (docs/solvers.md): pyvrp
# and ortools follow a budget-independent trajectory on a wall clock, so trace
# and separate runs agree within the seed-to-seed spread; hgs limits CPU
# seconds, so on a shared CPU a run at t overruns t in wall time and beats the
# long run's wall-clock trace at t (+0.4..0.8 % here), and it reports nothing
# while its population is built: run it once per budget. deepaco builds its
# own start (a complete pipeline: initializer "none" only). lkhpy 0.0.9 is not
# registered: it cannot answer this benchmark's budgets (docs/solvers.md).
SOLVERS = Registry("solver", group="olistvrp.solvers", default_facts=SolverFacts())
SOLVERS.register("pyvrp", "olistvrp.solvers.pyvrp_adapter:run", SolverFacts(answers_budgets=True))
SOLVERS.register("hgs", "olistvrp.solvers.hgs_adapter:run", SolverFacts(answers_budgets=False, start_use="population"))
SOLVERS.register("ortools", "olistvrp.solvers.ortools_adapter:run", SolverFacts(answers_budgets=True))
SOLVERS.register("cuopt", "olistvrp.solvers.cuopt_adapter:run")
SOLVERS.register("deepaco", "olistvrp.models.deepaco.solver:solve_deepaco", SolverFacts(complete_pipeline=True))

SolverUnavailable = Unavailable


def register_solver(
    name: str,
    target: str | Callable[..., SolverRun],
    *,
    answers_budgets: bool = False,
    complete_pipeline: bool = False,
    start_use: str = "best",
    replace: bool = False,
) -> None:
    """Register an adapter `(instance, time_s, initial_solutions, seed, **options) -> SolverRun` as `name`,
    given as `"module:callable"` or as the callable, with its facts (SolverFacts). A name already
    taken needs `replace=True`."""
    SOLVERS.register(
        name,
        target,
        SolverFacts(bool(answers_budgets), bool(complete_pipeline), start_use),
        replace=replace,
        source="register_solver",
    )


def get_solver(name: str) -> Callable[..., SolverRun]:
    """The adapter registered as `name`; UnknownName or Unavailable (ValueErrors, saying why) otherwise."""
    return SOLVERS.load(name)


def solver_status() -> dict[str, str | None]:
    """{name: None if usable here, else the reason it is not}."""
    return SOLVERS.status()


def available_solvers() -> list[str]:
    """Names of the registered solvers that can run here."""
    return list(SOLVERS.available())


def solver_facts(name: str) -> SolverFacts:
    """What the harness needs to know about `name` (UnknownName if it is not registered)."""
    return SOLVERS.facts(name)


def solver_answers_budgets(name: str) -> bool:
    """Whether one long run's trace answers shorter budgets for `name` (measured; False if unmeasured)."""
    return solver_facts(name).answers_budgets


# --- the entry point ----------------------------------------------------------


def feasible_starts(instance: Instance, initial_solutions: Sequence[Solution]) -> tuple[list[Solution], list[str]]:
    """The initial solutions a solver may be given (feasible within the fleet), best first,
    and a note for each one dropped."""
    kept, notes = [], []
    for k, sol in enumerate(initial_solutions):
        problems = check_solution(instance, sol)
        if problems:
            notes.append(f"initial solution {k} dropped: {'; '.join(problems)}")
        else:
            kept.append((sol.cost(instance), k, sol))
    kept.sort(key=lambda item: (item[0], item[1]))
    return [s for _, _, s in kept], notes


def solve(
    instance: Instance,
    solver: str,
    budget_s: float,
    initial_solutions: Sequence[Solution] = (),
    seed: int = 0,
    init_time_s: float = 0.0,
    **options: Any,
) -> SolveResult:
    """Solve `instance` with the registered `solver` within a wall-clock `budget_s`.

    `init_time_s` is what producing `initial_solutions` already cost: the
    solver gets `budget_s - init_time_s`. Infeasible initial solutions are
    dropped (and said so in `notes`). When no time is left the solver is not
    called and the answer is the best feasible initial solution, if any.
    """
    budget_s = budget.seconds(budget_s, "budget_s", positive=True)
    init_s = budget.seconds(init_time_s, "init_time_s")
    adapter = get_solver(solver)
    starts, notes = feasible_starts(instance, tuple(initial_solutions))
    remaining = budget.solver_time_s(budget_s, init_s)
    if remaining <= 0:
        answer = budget.answer_from_start(instance, starts, init_s, budget_s)
        notes.append(answer.note)
        run = SolverRun(answer.solution, None, answer.trace, _version_of(solver), {"solver_called": False})
        solver_s, offset_s = 0.0, 0.0  # the start's trace is in budget time already
    else:
        t0 = time.perf_counter()
        run = adapter(instance, remaining, tuple(starts), int(seed), **options)
        solver_s, offset_s = time.perf_counter() - t0, init_s
        if not isinstance(run, SolverRun):
            raise TypeError(f"solver {solver!r} returned {type(run).__name__}, not a SolverRun")
        notes.extend(run.notes)
    verdict = verify(instance, run.solution, run.reported_cost)
    errors = list(verdict.errors)
    try:
        trace = budget.normalise_trace(run.trace, offset_s)
    except (TypeError, ValueError) as error:
        trace = ()
        errors.append(f"trace refused: {error}")
    errors.extend(check_trace(trace, verdict))
    if run.solution is None and starts:
        errors.append("solver returned no solution although feasible initial solutions were given")
    extra = {"n_initial_given": len(initial_solutions), "n_initial_used": len(starts), **dict(run.extra)}
    # Past the tolerance the answer came too late for this budget, whether the solver or the initializer overran.
    extra["over_budget"] = budget.over_budget(budget_s, init_s + solver_s)
    late = budget.overrun_note(budget_s, init_s + solver_s) if remaining > 0 else None
    if late is not None:
        extra["over_budget_s"] = round(init_s + solver_s - budget_s, 6)
        notes.append(late)
    return SolveResult(
        solution=run.solution,
        cost=verdict.cost,
        feasible=verdict.feasible and not errors,  # an answer that failed any check is never feasible
        n_routes=run.solution.n_routes if run.solution is not None else 0,
        solver_s=solver_s,
        init_s=init_s,
        total_s=init_s + solver_s,
        trace=trace,
        verified=not errors,
        errors=tuple(errors),
        solver=solver,
        solver_version=run.version,
        seed=int(seed),
        budget_s=budget_s,
        extra=extra,
        notes=tuple(notes),
    )


def _version_of(solver: str) -> str:
    module_name = SOLVERS[solver].partition(":")[0]
    try:
        return str(importlib.import_module(module_name).version())
    except Exception:
        return "unknown"
