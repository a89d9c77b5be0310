"""Checked submissions: a results file from `olistvrp evaluate` on a released suite, plus its study file.

`check_submission` trusts nothing in the results but the routes: every
row's routes are re-verified against the suite's own instance files by
`check_solution` (each customer once, capacity, fleet budget) and the cost
is re-computed from the suite's matrix; the row must be on the study's suite
at the study's version, and on the study's grid. Rows answered from an
anytime trace (PyVRP, OR-Tools) hold no routes of their own: they must agree
with their source run (the same run at `run_budget_s`, itself checked), whose
trace they read, and cannot claim a cost below its verified one. Runs past
their budget are counted (they are excluded from means, not refused).

A refusal names each failing row (its position in the file and its key);
`SubmissionVerdict.passed` is the mask of rows a report may use.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from olistvrp.core.instance import Instance, Solution, check_solution


@dataclass(frozen=True)
class RowProblem:
    row: int  # position in the results file
    key: str  # instance / solver / initializer / budget / seed
    problem: str

    def __str__(self) -> str:
        return f"row {self.row} ({self.key}): {self.problem}"


@dataclass(frozen=True)
class SubmissionVerdict:
    results: Path
    study: str
    suite: str  # the suite key the study names
    rows: int
    routes_checked: int
    trace_rows: int
    unsolved: int  # rows with no solution (failed runs or nothing found): stored, not refused
    over_budget: int
    problems: tuple[RowProblem, ...] = ()
    passed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # per row

    @property
    def ok(self) -> bool:
        return not self.problems

    def lines(self) -> list[str]:
        head = (
            f"{self.results}: {self.rows} rows on {self.suite} (study {self.study}); routes re-verified "
            f"{self.routes_checked}, trace-answered {self.trace_rows}, without a solution {self.unsolved}, "
            f"over budget {self.over_budget}"
        )
        return [head, *(f"  {p}" for p in self.problems)]


def _key(row: Mapping[str, Any]) -> str:
    budget = f"{float(row['budget_s']):g} s"
    return f"{row['instance']} / {row['solver']} / {row['initializer']} / {budget} / seed {row['seed']}"


def _routes(text: Any) -> tuple[tuple[int, ...], ...]:
    routes = json.loads(text)
    if not isinstance(routes, list) or not all(isinstance(r, list) for r in routes):
        raise ValueError("routes are not a JSON list of lists")
    if not all(isinstance(c, int) and not isinstance(c, bool) for r in routes for c in r):
        raise ValueError("routes hold a non-integer node")
    return tuple(tuple(r) for r in routes)


def _trace(text: Any) -> list[tuple[float, int]]:
    trace = json.loads(text) if isinstance(text, str) and text else []
    return [(float(t), int(c)) for t, c in trace]


def check_row(instance: Instance, row: Mapping[str, Any]) -> list[str]:
    """Why a row with routes does not stand (empty when it does): routes feasible, cost re-computed."""
    try:
        routes = _routes(row["routes"])
    except (ValueError, TypeError) as error:
        return [f"unreadable routes ({error})"]
    solution = Solution(routes)
    problems = check_solution(instance, solution)
    cost = solution.cost(instance)
    if row.get("cost") is None or _isnan(row["cost"]):
        problems.append("routes without a cost")
    elif int(row["cost"]) != cost:
        problems.append(f"cost {int(row['cost'])} != {cost} re-computed from the suite's matrix")
    return problems


def _isnan(value: Any) -> bool:
    try:
        return bool(np.isnan(value))
    except TypeError:
        return False


def check_submission(results: str | Path, study_file: str | Path) -> SubmissionVerdict:
    """Check a results file against a study file and the suite it names (see the module docstring)."""
    from olistvrp.evaluation.store import read_results
    from olistvrp.evaluation.studies import read_study
    from olistvrp.instances.suites import SuiteError, find_suite, load_suite

    results = Path(results)
    study = read_study(study_file)
    df, _ = read_results(results)
    df = df.reset_index(drop=True)
    problems: list[RowProblem] = []
    try:
        suite = find_suite(study.suite)
        instances = {i.name: i for i in load_suite(suite.folder)}
    except SuiteError as error:
        raise ValueError(f"{study_file}: {error}") from None
    if suite.version != study.suite_version:
        raise ValueError(f"{study_file}: the study is for {study.suite_key}, this checkout has {suite.key}")
    grid = _allowed(study)
    passed = np.ones(len(df), dtype=bool)
    sources: dict[tuple, int] = {}
    records = df.to_dict("records")
    for k, row in enumerate(records):
        if not row.get("trace_derived"):
            sources[_source_key(row, float(row["budget_s"]))] = k
    routes_checked = trace_rows = unsolved = 0
    own: dict[int, list[str]] = {}
    for k, row in enumerate(records):
        wrong: list[str] = []
        if row["dataset"] != suite.key:
            wrong.append(f"dataset {row['dataset']!r} is not the study's suite {suite.key} (suite version mismatch)")
        instance = instances.get(row["instance"])
        if instance is None:
            wrong.append(f"instance {row['instance']!r} is not in {suite.key}")
        key = (row["solver"], row["initializer"], float(row["budget_s"]), int(row["seed"]), row["tags"])
        if key not in grid:
            wrong.append("not a run of the study's grid (solver, start, budget, seed or tags)")
        if instance is not None and not wrong:
            if row.get("routes") is not None and not _isnan(row.get("routes")):
                routes_checked += 1
                wrong += check_row(instance, row)
            elif row.get("trace_derived"):
                trace_rows += 1
            elif row.get("cost") is not None and not _isnan(row["cost"]):
                wrong.append("a cost without routes (and not answered from a trace)")
            else:
                unsolved += 1
        own[k] = wrong
    for k, row in enumerate(records):  # trace rows stand on their (checked) source run
        if row.get("trace_derived") and not own[k]:
            own[k] = _check_trace_row(row, records, sources, own)
    for k, wrong in own.items():
        if wrong:
            passed[k] = False
            problems += [RowProblem(k, _key(records[k]), w) for w in wrong]
    over = int(df["over_budget"].fillna(False).astype(bool).sum()) if "over_budget" in df else 0
    return SubmissionVerdict(
        results, study.name, suite.key, len(df), routes_checked, trace_rows, unsolved, over, tuple(problems), passed
    )


def _source_key(row: Mapping[str, Any], budget: float) -> tuple:
    return (row["dataset"], row["instance"], row["solver"], row["initializer"], int(row["seed"]), row["tags"], budget)


def _check_trace_row(
    row: Mapping[str, Any],
    records: Sequence[Mapping[str, Any]],
    sources: Mapping[tuple, int],
    own: Mapping[int, list[str]],
) -> list[str]:
    source = sources.get(_source_key(row, float(row["run_budget_s"])))
    if source is None:
        return [f"answered from the trace of a {float(row['run_budget_s']):g} s run that is not in the file"]
    if own[source]:
        return [f"its source run (row {source}) fails"]
    parent = records[source]
    trace = _trace(row.get("trace"))
    if trace != [p for p in _trace(parent.get("trace")) if p[0] <= float(row["budget_s"]) + 1e-9]:
        return [f"its trace is not the source run's (row {source}) up to {float(row['budget_s']):g} s"]
    best = min((c for _, c in trace), default=None)
    cost = None if row.get("cost") is None or _isnan(row["cost"]) else int(row["cost"])
    if cost != best:
        return [f"cost {cost} is not the best of its trace ({best})"]
    if cost is not None and parent.get("cost") is not None and cost < int(parent["cost"]):
        return [f"cost {cost} is below its source run's verified {int(parent['cost'])}"]
    return []


def _allowed(study: Any) -> set[tuple]:
    from olistvrp.evaluation.grid import complete_pipeline
    from olistvrp.evaluation.store import canonical_tags

    allowed = set()
    for grid in study.grids:
        tags = canonical_tags(grid.tags)
        for solver in grid.solvers:
            # A solver that brings its own start runs with initializer "none" only (as the grid plans it).
            inits = ("none",) if complete_pipeline(solver) else grid.initializers
            for init in inits:
                for budget in grid.budgets:
                    for seed in grid.seeds:
                        allowed.add((solver, init, float(budget), int(seed), tags))
    return allowed


def checked_results(results: str | Path, study_file: str | Path) -> tuple[Any, SubmissionVerdict]:
    """(the rows that pass, the verdict): what a report or leaderboard may show of a submission."""
    from olistvrp.evaluation.store import read_results

    verdict = check_submission(results, study_file)
    df, _ = read_results(results)
    return df.reset_index(drop=True)[verdict.passed], verdict


def study_solutions(results: str | Path, study_file: str | Path) -> tuple[list[Any], SubmissionVerdict]:
    """(the lowest-cost checked solution per instance, the verdict): what a study's rows can give the suite's
    best-known solutions. Only rows with routes of their own that pass `check_submission` count."""
    from olistvrp.evaluation.studies import read_study
    from olistvrp.instances.best_known import Found

    df, verdict = checked_results(results, study_file)
    study = read_study(study_file)
    own = df[df["routes"].notna() & df["cost"].notna() & ~df["trace_derived"].fillna(False).astype(bool)]
    if own.empty:
        return [], verdict
    lowest = own.loc[own.groupby("instance")["cost"].idxmin()]
    found = [
        Found(
            str(r["instance"]),
            int(r["cost"]),
            Solution(_routes(r["routes"])),
            str(r["solver"]),
            str(r["initializer"]),
            float(r["budget_s"]),
            int(r["seed"]),
            study.name,
        )
        for r in lowest.to_dict("records")
    ]
    return found, verdict
