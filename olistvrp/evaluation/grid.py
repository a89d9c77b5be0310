"""The run grid: instance x solver x initializer x budget x seed.

Policies (docs/evaluation.md):
- An initializer runs once per (instance, initializer, seed), through
  `olistvrp.initializers.run.make_starts` (verified, fleet-gated, timed by
  the harness); that measured time is charged against every budget
  (`olistvrp.core.budget`): the solver gets budget - init time.
- Where `solver_answers_budgets(name)` is true, one run at the largest
  budget answers the smaller ones from its anytime trace (rows marked
  `trace_derived`, carrying that run's verification); otherwise one run
  per budget.
- Rows are `olistvrp.evaluation.rows.ResultRow`s; a run that did not
  finish gives rows with `failed` set, which a rerun retries.
- A solver registered as a complete pipeline (`deepaco`: it brings its
  own start) runs with initializer "none" only.
- Plugin modules (`GridConfig.plugins`) are imported in the driver and in
  every worker before a job runs, so the names they register exist there.
- Jobs run in worker processes (backends.py); the driver writes every
  finished job's rows at once (store.py), so a rerun skips what is done.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from numbers import Integral
from pathlib import Path
from typing import TYPE_CHECKING, Any

from olistvrp.core import budget
from olistvrp.core.instance import Instance, Solution
from olistvrp.core.machine import machine_facts
from olistvrp.evaluation.backends import JobFailed
from olistvrp.evaluation.rows import ResultRow, versions
from olistvrp.initializers.registry import NO_INIT
from olistvrp.instances.card import dataset_key

if TYPE_CHECKING:
    from olistvrp.solvers.base import SolveResult

INIT_JOB = "olistvrp.evaluation.grid:run_init_job"
SOLVE_JOB = "olistvrp.evaluation.grid:run_solve_job"


def instance_columns(dataset: str, instance: Instance) -> dict[str, Any]:
    """The per-instance columns of a result row."""
    return {
        "dataset": dataset,
        "instance": instance.name,
        "city": instance.city,
        "split": instance.split,
        "size": instance.size,
        "capacity": instance.capacity,
        "fleet": instance.fleet,
        "fleet_lower_bound": instance.fleet_lower_bound,
        "cost_unit": instance.cost_unit,
        "provenance": json.dumps(dict(instance.provenance), sort_keys=True),
    }


def instance_geometry(instance: Instance) -> dict[str, Any]:
    """What the report needs to draw a solution map (stored in the results' metadata)."""
    geo = {"x": instance.x.round(3).tolist(), "y": instance.y.round(3).tolist(), "cost_unit": instance.cost_unit}
    if instance.lat is not None and instance.lng is not None:
        geo["lat"] = instance.lat.round(7).tolist()
        geo["lng"] = instance.lng.round(7).tolist()
    return geo


# -- jobs and their outcomes (picklable: they cross process boundaries) -----------------


@dataclass(frozen=True)
class InitOutcome:
    """What one initializer job gave: the gated starts, the seconds charged to every budget, and what
    the rows record. With `error` the initializer gave nothing: every row of its start says why.

    `wall_s` is the time the harness measured (`olistvrp.initializers.run`); `reported_s` the
    initializer's own figure (None: a journal written before it was recorded)."""

    routes: tuple[tuple[tuple[int, ...], ...], ...] = ()
    wall_s: float = 0.0
    fallback: str | None = None
    n_candidates: int | None = 0  # None: a journal written before it was recorded
    candidates_meet_fleet: int = 0
    checkpoint: str | None = None
    checkpoint_sha256: str | None = None
    profile: str | None = None  # JSON: how the start was fitted to the solver (initializers that fit it)
    error: str | None = None
    reported_s: float | None = None
    call_s: float = 0.0
    call_cpu_s: float = 0.0
    job_s: float = 0.0
    job_cpu_s: float = 0.0
    span: tuple[int, float, float] | None = None

    def starts(self) -> tuple[Solution, ...]:
        return tuple(Solution(routes) for routes in self.routes)

    def record(self) -> dict[str, Any]:
        """JSON-able, for the results journal; `from_record` reads it back."""
        record = asdict(self)
        record["routes"] = [[list(r) for r in solution] for solution in self.routes]
        record["span"] = list(self.span) if self.span is not None else None
        return record

    @classmethod
    def from_record(cls, record: Mapping[str, Any]) -> InitOutcome:
        known = {f.name for f in fields(cls)}
        values = {k: v for k, v in record.items() if k in known}
        values["routes"] = tuple(tuple(tuple(int(c) for c in r) for r in s) for s in record.get("routes") or ())
        values["span"] = tuple(record["span"]) if record.get("span") is not None else None
        values.setdefault("n_candidates", None)
        return cls(**values)


@dataclass(frozen=True)
class InitJob:
    """One initializer on one instance for one seed; its outcome is shared by every solver and budget."""

    id: str
    dataset: str
    instance: Instance
    initializer: str
    seed: int
    n_solutions: int
    time_cap_s: float | None
    deadline_s: float = float("inf")
    options: Mapping[str, str] = field(default_factory=dict)
    plugins: tuple[str, ...] = ()


@dataclass(frozen=True)
class SolveJob:
    """One solver run at the largest of `budgets`; its trace answers the others (when valid)."""

    id: str
    dataset: str
    instance: Instance
    solver: str
    initializer: str
    seed: int
    tags: str
    budgets: tuple[float, ...]
    deadline_s: float = float("inf")
    plugins: tuple[str, ...] = ()
    init_id: str | None = None  # the InitJob whose candidates this run starts from
    init: InitOutcome | None = None
    command: str | None = None  # what the rows record as the command that ran the grid


@dataclass(frozen=True)
class SolveOutcome:
    """The rows one solver run answers, and where its time went."""

    rows: tuple[ResultRow, ...]
    call_s: float
    call_cpu_s: float
    wall_s: float
    cpu_s: float
    span: tuple[int, float, float]


# -- the worker side: one initializer call, or one solver call ----------------------------


def run_init_job(job: InitJob) -> InitOutcome:
    """Run one initializer on one instance through `olistvrp.initializers.run.make_starts` (call,
    verify, gate, time), once, here. The outcome records how many raw candidates there were and how
    many kept within the fleet before gating, the gated starts, the one fallback message, the
    measured and the reported seconds, and the model checkpoint (earli)."""
    from olistvrp.core.registry import RegistryError, load_plugins
    from olistvrp.initializers.run import InitializerFailed, make_starts

    load_plugins(job.plugins)
    start, cpu_start = time.perf_counter(), time.process_time()
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        made = make_starts(job.instance, job.initializer, job.n_solutions, job.seed, job.time_cap_s, job.options)
        outcome = InitOutcome(
            routes=tuple(s.routes for s in made.solutions),
            wall_s=made.init_s,
            reported_s=made.reported_s,
            fallback=made.fallback,
            n_candidates=made.n_candidates,
            candidates_meet_fleet=made.candidates_meet_fleet,
            checkpoint=made.extra.get("checkpoint_name"),
            checkpoint_sha256=made.extra.get("checkpoint_sha256"),
            profile=_profile(made.extra.get("start_profile")),
        )
    except InitializerFailed as error:  # recorded on every row of this start; the solver is not run
        outcome = InitOutcome(error=str(error))
    except RegistryError as error:  # unavailable in this worker (its import failed here)
        outcome = InitOutcome(error=f"initializer {job.initializer!r} failed: {error}")
    return replace(
        outcome,
        call_s=time.perf_counter() - t0,
        call_cpu_s=time.process_time() - c0,
        job_s=time.perf_counter() - start,
        job_cpu_s=time.process_time() - cpu_start,
        span=_span(start),
    )


def _profile(profile: Mapping[str, Any] | None) -> str | None:
    return None if profile is None else json.dumps(dict(profile), sort_keys=True, separators=(",", ":"))


def _deadline_s(budgets: Sequence[float]) -> float:
    """How long a worker may take for a job before it is presumed hung (generous: timing is the solver's job)."""
    return 3 * max(budgets) + 120


def _span(start_perf: float) -> tuple[int, float, float]:
    """(worker pid, job start, job end) in epoch seconds: the harness benchmark's timeline."""
    end = time.time()
    return (os.getpid(), end - (time.perf_counter() - start_perf), end)


def _init_columns(init: InitOutcome | None, instance: Instance, starts: Sequence[Solution]) -> dict[str, Any]:
    if init is None:
        return {}
    best_cost, best = min(((s.cost(instance), s) for s in starts), key=lambda cs: cs[0], default=(None, None))
    return {
        "init_s": float(init.wall_s),
        "init_reported_s": None if init.reported_s is None else float(init.reported_s),
        "init_n_solutions": len(starts),
        "init_meets_fleet": int(init.candidates_meet_fleet),
        "init_best_cost": best_cost,
        "init_best_routes": best.n_routes if best else None,
        "fallback": init.fallback,
        "init_n_candidates": init.n_candidates,
        "init_checkpoint": init.checkpoint,
        "init_checkpoint_sha256": init.checkpoint_sha256,
        "init_profile": init.profile,
    }


def _blank_rows(job: SolveJob, budgets: Sequence[float], starts: Sequence[Solution]) -> list[ResultRow]:
    """One row per budget, nothing answered yet; the start's columns are computed once for all of them."""
    shared = {
        **instance_columns(job.dataset, job.instance),
        **_init_columns(job.init, job.instance, starts),
        "solver": job.solver,
        "initializer": job.initializer,
        "seed": int(job.seed),
        "tags": job.tags,
        "run_budget_s": float(max(job.budgets)),
        "versions": versions(),
        "command": job.command,
    }
    return [ResultRow(budget_s=float(budget), **shared) for budget in budgets]


def _failed(rows: Sequence[ResultRow], message: str) -> list[ResultRow]:
    """The rows of a run that did not finish: kept with the reason, retried by the next run."""
    return [replace(row, errors=json.dumps([message]), failed=True) for row in rows]


def run_solve_job(job: SolveJob) -> SolveOutcome:
    """One solver call (at the largest budget of the job) and the rows it answers."""
    from olistvrp.core.registry import load_plugins
    from olistvrp.solvers import solve

    load_plugins(job.plugins)
    start, cpu_start = time.perf_counter(), time.process_time()
    budgets = sorted(float(b) for b in job.budgets)
    init = job.init
    initial = init.starts() if init else ()
    rows = _blank_rows(job, budgets, initial)
    call_s = call_cpu_s = 0.0
    if init and init.error:
        rows = _failed(rows, init.error)
    else:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            # solve() charges the init time itself and answers from the best start when no time is left.
            result = solve(
                job.instance,
                job.solver,
                budgets[-1],
                initial_solutions=initial,
                seed=int(job.seed),
                init_time_s=float(init.wall_s) if init else 0.0,
            )
        except Exception as exc:  # one failed run is a row with its error, not a dead grid
            rows = _failed(rows, f"solver {job.solver!r} raised {type(exc).__name__}: {exc}")
        else:
            rows = [_answer(row, job.instance, result, initial) for row in rows]
        call_s, call_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    wall = time.perf_counter() - start
    rows = [replace(row, wall_s=wall) for row in rows]
    return SolveOutcome(tuple(rows), call_s, call_cpu_s, wall, time.process_time() - cpu_start, _span(start))


def _answer(row: ResultRow, instance: Instance, result: SolveResult, starts: Sequence[Solution]) -> ResultRow:
    """The row of one budget, answered by the run itself, by the best start (the initializer used the
    budget up), or by the run's trace (a shorter budget)."""
    version = str(result.solver_version)
    stamp = versions(version)
    if row.budget_s == result.budget_s:
        routes = [list(r) for r in result.solution.routes] if result.solution is not None else None
        return replace(
            row,
            solver_version=version,
            versions=stamp,
            cost=None if result.cost is None else int(result.cost),  # None: routes outside the matrix
            feasible=bool(result.feasible),
            n_routes=int(result.n_routes) if routes else None,
            verified=bool(result.verified),
            errors=json.dumps([str(e) for e in result.errors]),
            notes=json.dumps([str(n) for n in result.notes]),
            routes=json.dumps(routes) if routes is not None else None,
            trace=json.dumps([[float(t), int(c)] for t, c in result.trace]),
            solver_s=float(result.solver_s),
            over_budget=bool(result.extra.get("over_budget", False)),
        )
    if result.init_s >= row.budget_s:
        answer = budget.answer_from_start(instance, starts, result.init_s, row.budget_s)
        found = answer.solution
        return replace(
            row,
            solver_version=version,
            versions=stamp,
            cost=answer.cost,
            feasible=found is not None,
            n_routes=found.n_routes if found is not None else None,
            verified=found is not None,  # the start's routes were just checked
            notes=json.dumps([answer.note]),
            routes=json.dumps([list(r) for r in found.routes]) if found is not None else None,
            trace=json.dumps([[float(t), int(c)] for t, c in answer.trace]),
            over_budget=answer.over_budget,
        )
    # A shorter budget answered by the longer run's trace: only as good as that run's verification.
    best = budget.trace_answer(result.trace, row.budget_s)
    trusted = bool(result.verified)
    return replace(
        row,
        solver_version=version,
        versions=stamp,
        cost=int(best) if best is not None and trusted else None,
        feasible=best is not None and trusted and bool(result.feasible),
        verified=trusted,
        trace_derived=True,
        errors=json.dumps([f"the {row.run_budget_s:g} s run this row is answered from: {e}" for e in result.errors]),
        notes=json.dumps([f"answered from the trace of the {row.run_budget_s:g} s run"]),
        trace=json.dumps([[t, c] for t, c in budget.trace_until(result.trace, row.budget_s)]),
        solver_s=float(max(0.0, min(row.budget_s - result.init_s, result.solver_s))),
    )


def failed_rows(job: SolveJob, message: str) -> list[ResultRow]:
    """Rows for a job whose worker never answered (died, or ran past its deadline)."""
    return _failed(_blank_rows(job, sorted(job.budgets), job.init.starts() if job.init else ()), message)


# -- the driver side -------------------------------------------------------------------


@dataclass(frozen=True)
class GridConfig:
    """What a grid runs: names are registry names or "all"; `plugins` register more (module names or .py files)."""

    dataset: str
    budgets: tuple[float, ...]
    seeds: tuple[int, ...]
    solvers: tuple[str, ...] | str = "all"
    initializers: tuple[str, ...] | str = "all"
    n_init_solutions: int = 8
    tags: str = "{}"
    limit: int | None = None
    split: str = "test"
    plugins: tuple[str, ...] = ()
    # Keyword options per initializer, e.g. (("earli", "checkpoint", "/abs/model.pt"),), sorted.
    init_options: tuple[tuple[str, str, Any], ...] = ()  # (initializer, keyword, typed value)
    command: str | None = None  # the command line (or API call) the rows record

    def options_for(self, initializer: str) -> dict[str, Any]:
        return {key: value for name, key, value in self.init_options if name == initializer}

    def __post_init__(self) -> None:
        if not self.budgets:
            raise ValueError("at least one budget is needed")
        for b in self.budgets:
            budget.seconds(b, "a budget", positive=True)
        if (
            isinstance(self.n_init_solutions, bool)
            or not isinstance(self.n_init_solutions, Integral)
            or (self.n_init_solutions < 0)
        ):
            raise ValueError(f"--n-init must be a non-negative integer, got {self.n_init_solutions!r}")
        if len(set(self.budgets)) != len(self.budgets):
            raise ValueError(f"a budget is named twice in {self.budgets}")
        if not self.seeds:
            raise ValueError("at least one seed is needed")
        if self.limit is not None and self.limit < 1:
            raise ValueError(f"--limit must be at least 1, got {self.limit}")


@dataclass
class GridReport:
    """What a grid run did (printed by the command, used by the benchmark)."""

    rows_written: int = 0
    rows_skipped: int = 0
    jobs: int = 0
    init_jobs: int = 0
    failed_jobs: int = 0  # jobs whose worker died or hung
    failed_rows: int = 0  # rows written as failed (a worker failure, or an initializer or solver that raised)
    fallbacks: int = 0
    wall_s: float = 0.0
    busy_s: float = 0.0  # seconds inside initializer and solver calls, all workers together
    job_s: float = 0.0  # seconds the workers spent on jobs (calls plus decoding and row building)
    busy_cpu_s: float = 0.0  # CPU seconds inside initializer and solver calls
    job_cpu_s: float = 0.0  # CPU seconds of whole jobs in the workers
    setup_s: float = 0.0  # driver time before the first job was handed out
    workers: int = 1
    skipped_solvers: dict[str, str] = field(default_factory=dict)
    skipped_initializers: dict[str, str] = field(default_factory=dict)
    spans: list[tuple[int, float, float]] = field(default_factory=list)  # (pid, start, end) per job
    started_at: float = 0.0  # epoch seconds
    dataset: str = ""  # what the rows call the dataset (its id@version when built, see olistvrp.instances.card)

    @property
    def overhead(self) -> float:
        """Share of the workers' time not spent inside initializer or solver calls."""
        capacity = self.wall_s * self.workers
        return 1.0 - self.busy_s / capacity if capacity > 0 else float("nan")


def resolve_solvers(requested: Sequence[str] | str) -> tuple[tuple[str, ...], dict[str, str]]:
    """(usable solver names, {skipped name: reason}); unknown names are an error.

    Only the named solvers are imported (`all` imports every registered one)."""
    from olistvrp.solvers import SOLVERS

    return SOLVERS.resolve(requested)


def resolve_initializers(requested: Sequence[str] | str) -> tuple[tuple[str, ...], dict[str, str]]:
    """(usable initializer names, {skipped name: reason}); `none` = no injection."""
    from olistvrp.initializers import REGISTRY

    return REGISTRY.resolve(requested, also=(NO_INIT,))


def complete_pipeline(solver: str) -> bool:
    """Whether `solver` brings its own start (runs with initializer "none" only)."""
    from olistvrp.solvers import solver_facts

    return solver_facts(solver).complete_pipeline


def answers_budgets(solver: str) -> bool:
    from olistvrp.solvers import solver_answers_budgets

    return bool(solver_answers_budgets(solver))


def plan(
    config: GridConfig,
    instances: Sequence[Instance],
    solvers: Sequence[str],
    initializers: Sequence[str],
    done: set[tuple],
    trace_ok: Callable[[str], bool] = answers_budgets,
) -> tuple[list[SolveJob], list[InitJob]]:
    """(solve jobs, init jobs) for the rows not yet stored."""
    solve_jobs, init_keys = [], {}
    for instance in instances:
        for solver in solvers:
            inits = (NO_INIT,) if complete_pipeline(solver) else tuple(initializers)
            for initializer in inits:
                for seed in config.seeds:
                    missing = [
                        b
                        for b in sorted(config.budgets)
                        if (config.dataset, instance.name, solver, initializer, float(b), int(seed), config.tags)
                        not in done
                    ]
                    if not missing:
                        continue
                    groups = [tuple(missing)] if trace_ok(solver) else [(b,) for b in missing]
                    for budgets in groups:
                        job_id = json.dumps(
                            [config.dataset, instance.name, solver, initializer, int(seed), config.tags, list(budgets)]
                        )
                        init_id = None
                        if initializer != NO_INIT:
                            start_use = start_use_for(config, initializer, solver)
                            init_id = init_job_id(config, instance.name, initializer, seed, start_use)
                            options = config.options_for(initializer)
                            if start_use is not None:
                                options["start_use"] = start_use
                            init_keys[init_id] = InitJob(
                                init_id,
                                config.dataset,
                                instance,
                                initializer,
                                int(seed),
                                config.n_init_solutions,
                                float(max(config.budgets)),
                                _deadline_s(config.budgets),
                                options,
                                config.plugins,
                            )
                        solve_jobs.append(
                            SolveJob(
                                job_id,
                                config.dataset,
                                instance,
                                solver,
                                initializer,
                                int(seed),
                                config.tags,
                                tuple(budgets),
                                _deadline_s(budgets),
                                config.plugins,
                                init_id,
                                command=config.command,
                            )
                        )
    # Longest first: the pool ends together instead of waiting on one long run.
    solve_jobs.sort(key=lambda j: -max(j.budgets))
    return solve_jobs, list(init_keys.values())


def start_use_for(config: GridConfig, initializer: str, solver: str) -> str | None:
    """The solver's start use when `initializer` fits its starts to the solver and the
    run did not fix one (`--init-option NAME.start_use=...`); None otherwise."""
    from olistvrp.initializers import fits_solver
    from olistvrp.solvers import solver_facts

    if not fits_solver(initializer) or "start_use" in config.options_for(initializer):
        return None
    return solver_facts(solver).start_use


def init_job_id(config: GridConfig, instance: str, initializer: str, seed: int, start_use: str | None = None) -> str:
    key = [config.dataset, instance, initializer, int(seed), config.n_init_solutions, config.tags]
    options = config.options_for(initializer)
    if options:  # another checkpoint is another start (ids without options stay as before)
        key.append(sorted(options.items()))
    if start_use is not None:  # a start fitted to the solver: one per start use
        key.append(["start_use", start_use])
    return json.dumps(key)


def load_instances(dataset: str | Path, limit: int | None = None, split: str = "test") -> list[Instance]:
    """The dataset's instances of `split` (a built dataset folder holds train, val and test files;
    `all`, or a dataset without split labels, keeps every instance), then the first `limit`."""
    from olistvrp.formats import load_any

    instances = load_any(dataset)
    splits = sorted({inst.split for inst in instances})
    if split != "all" and not set(splits) <= {"unknown"}:
        instances = [inst for inst in instances if inst.split == split]
        if not instances:
            raise ValueError(f"{dataset}: no instances of split {split!r} (it holds {', '.join(splits)}); use --split")
    if limit is not None:
        instances = instances[:limit]
    if not instances:
        raise ValueError(f"{dataset}: holds no instances")
    names = [inst.name for inst in instances]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})[:5]
        raise ValueError(f"{dataset}: instance names must be unique to key results; repeated: {dup}")
    return instances


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def run_grid(
    config: GridConfig,
    out: str | Path,
    backend: Any,
    *,
    instances: Sequence[Instance] | None = None,
    solver_names: Sequence[str] | str | None = None,
    initializer_names: Sequence[str] | str | None = None,
    progress: bool = True,
    say: Callable[[str], None] = _say,
    extra_meta: Mapping[str, Any] | None = None,
) -> GridReport:
    """Run every missing row of the grid on `backend`, appending as jobs finish, then compact.

    The solvers and initializers are the config's, unless `solver_names` / `initializer_names` are given."""
    from tqdm import tqdm

    from olistvrp.core.registry import load_plugins
    from olistvrp.evaluation.rows import row_key
    from olistvrp.evaluation.store import ResultStore

    started = time.perf_counter()
    plugins = load_plugins(config.plugins)  # before the names are resolved: they may register some
    report = GridReport(workers=int(getattr(backend, "workers", 1)), started_at=time.time())
    if instances is None:
        instances = load_instances(config.dataset, config.limit, config.split)
    solvers, report.skipped_solvers = resolve_solvers(config.solvers if solver_names is None else solver_names)
    initializers, report.skipped_initializers = resolve_initializers(
        config.initializers if initializer_names is None else initializer_names
    )
    for name, why in report.skipped_solvers.items():
        say(f"skipping solver {name}: {why}")
    for name, why in report.skipped_initializers.items():
        say(f"skipping initializer {name}: {why}")
    if not solvers:
        raise ValueError(
            "no usable solver among those requested"
            + (f" (skipped: {', '.join(report.skipped_solvers)})" if report.skipped_solvers else "")
        )
    if not initializers and not all(complete_pipeline(s) for s in solvers):
        raise ValueError("no usable initializer among those requested")
    # Rows name a built dataset by its id@version (olistvrp.instances.card), not by the path typed.
    config = GridConfig(
        **{
            **asdict(config),
            "solvers": solvers,
            "initializers": initializers,
            "plugins": plugins,
            "dataset": dataset_key(config.dataset, instances),
        }
    )
    report.dataset = config.dataset

    store = ResultStore(Path(out))
    done = store.done_keys()
    solve_jobs, init_jobs = plan(config, instances, solvers, initializers, done)
    total_rows = (
        len(instances)
        * len(config.seeds)
        * len(config.budgets)
        * sum(1 if complete_pipeline(s) else len(initializers) for s in solvers)
    )
    pending_rows = sum(len(j.budgets) for j in solve_jobs)
    report.rows_skipped = total_rows - pending_rows
    store.save_meta(
        {
            **dict(extra_meta or {}),
            "instances": {f"{config.dataset}::{inst.name}": instance_geometry(inst) for inst in instances},
            "skipped_solvers": report.skipped_solvers,
            "skipped_initializers": report.skipped_initializers,
            # An invocation with nothing left to run adds no run record (a study rerun that only reports).
            "runs": [
                {
                    "dataset": config.dataset,
                    "solvers": list(solvers),
                    "initializers": list(initializers),
                    "budgets": list(config.budgets),
                    "seeds": list(config.seeds),
                    "tags": config.tags,
                    "n_init_solutions": config.n_init_solutions,
                    "limit": config.limit,
                    "split": config.split,
                    "init_options": [list(o) for o in config.init_options],
                    "trace_answered": sorted(s for s in solvers if answers_budgets(s)),
                    "command": config.command,
                    # As the workers see it (their thread settings), where the backend can say.
                    "machine": backend.machine_facts() if hasattr(backend, "machine_facts") else machine_facts(),
                }
            ]
            if solve_jobs
            else [],
        }
    )
    say(
        f"grid: {len(instances)} instances x {len(solvers)} solvers x {len(initializers)} initializers x "
        f"{len(config.budgets)} budgets x {len(config.seeds)} seeds = {total_rows} rows; "
        f"{report.rows_skipped} already stored, {len(solve_jobs)} solver runs to do on {report.workers} "
        f"{backend.name} worker(s)"
    )

    inits = {key: InitOutcome.from_record(record) for key, record in store.load_inits().items()}
    todo = [j for j in init_jobs if j.id not in inits]
    report.setup_s = time.perf_counter() - started
    report.init_jobs = len(todo)
    if todo:
        bar = tqdm(total=len(todo), desc="initializers", unit="run", file=sys.stderr, disable=not progress)
        for index, outcome in backend.imap_unordered(INIT_JOB, todo):
            job = todo[index]
            if isinstance(outcome, JobFailed):
                outcome = InitOutcome(error=f"initializer {job.initializer!r}: {outcome.reason}")
            report.busy_s += outcome.call_s
            report.job_s += outcome.job_s
            report.busy_cpu_s += outcome.call_cpu_s
            report.job_cpu_s += outcome.job_cpu_s
            if outcome.span is not None:
                report.spans.append(outcome.span)
            store.save_init(job.id, outcome.record())
            inits[job.id] = outcome
            bar.update(1)
        bar.close()

    solve_jobs = [job if job.init_id is None else replace(job, init=inits[job.init_id]) for job in solve_jobs]
    report.jobs = len(solve_jobs)
    # Progress in budget-seconds, so the ETA weighs a 10 s run ten times a 1 s one.
    weights = [int(round(1000 * max(j.budgets))) for j in solve_jobs]
    bar = tqdm(
        total=sum(weights),
        desc="solver runs",
        file=sys.stderr,
        disable=not progress,
        bar_format="{l_bar}{bar}| {percentage:.0f}% of "
        + f"{sum(weights) / 1000:.1f}"
        + " budget-s [{elapsed}<{remaining}]",
    )
    for index, result in backend.imap_unordered(SOLVE_JOB, solve_jobs):
        job = solve_jobs[index]
        if isinstance(result, JobFailed):
            report.failed_jobs += 1
            rows = failed_rows(job, result.reason)
            say(f"run failed: {job.solver}/{job.initializer} on {job.instance.name}: {result.reason}")
        else:
            rows = list(result.rows)
            report.busy_s += result.call_s
            report.job_s += result.wall_s
            report.busy_cpu_s += result.call_cpu_s
            report.job_cpu_s += result.cpu_s
            report.spans.append(result.span)
        assert all(row_key(r) not in done for r in rows)
        store.append(rows, job.id)
        report.rows_written += len(rows)
        report.fallbacks += sum(1 for r in rows if r.fallback)
        report.failed_rows += sum(1 for r in rows if r.failed)
        bar.update(weights[index])
    bar.close()
    fallbacks: dict[str, int] = {}
    for job in solve_jobs:
        message = job.init.fallback if job.init else None
        if message:
            fallbacks[message] = fallbacks.get(message, 0) + 1
    for message, count in sorted(fallbacks.items()):
        say(f"initializer fallback in {count} solver run(s): {message}")
    store.compact()
    report.wall_s = time.perf_counter() - started
    return report
