"""Studies: one TOML file names a result completely, and one command makes it.

A study file names the suite (and its version), the best-known runs, one or
more grids (solvers, starts, budgets, seeds, tags, checkpoints) and its
status. `run_study` makes it end to end into one folder, each stage
resumable:

    <out>/study.toml       the study file, byte for byte
    <out>/best-known/      the suite's shipped best-known solutions plus the study's own runs (lower cost kept)
    <out>/results.parquet  every grid's rows (a rerun skips stored rows)
    <out>/index.md ...     the report (figures, tables), with the command that made it
    <out>/study-run.json   the runs done, their CPU-seconds and the dry-run's estimate

`plan_study` is the dry run: the runs still to do and their CPU-seconds,
from the same planner the grid uses, so a trace-answering solver (PyVRP,
OR-Tools) runs once per (instance, start, seed) at its longest budget and
answers the shorter ones from its anytime trace, while HGS runs every
budget separately (its trajectory depends on the budget: docs/solvers.md).
"""

from __future__ import annotations

import hashlib
import json
import resource
import shutil
import time
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from olistvrp.core.io import write_json_atomic

STATUSES = ("current", "superseded", "planned")
STUDY_COPY = "study.toml"
RUN_RECORD = "study-run.json"
RESULTS = "results.parquet"
# Seconds a run spends beyond its budget in the worker (solver set-up, verification, storing the row),
# measured on the smoke study (docs/studies.md); worker start-up is not counted.
# What a run takes beyond its budget, in worker-seconds (initializer time included), measured over the
# 15,000 runs of the committed studies: PyVRP, OR-Tools and DeepACO use their budget and 0.01-0.04 s
# more; HGS ends 0.04-0.09 s early (it skips a last CPU slice shorter than MIN_SLICE_CPU_S).
RUN_EXCESS_S = {"hgs": -0.07}
DEFAULT_RUN_EXCESS_S = 0.02


class StudyError(ValueError):
    """A study file that cannot be used; the message names the file and the key."""


@dataclass(frozen=True)
class BestKnownSpec:
    solver: str = "hgs"
    budget_s: float = 5.0
    seeds: tuple[int, ...] = (0,)


@dataclass(frozen=True)
class GridSpec:
    """One grid of a study, as `olistvrp evaluate` takes it."""

    solvers: tuple[str, ...]
    initializers: tuple[str, ...]
    budgets: tuple[float, ...]
    seeds: tuple[int, ...]
    tags: Mapping[str, Any] = field(default_factory=dict)
    n_init: int = 8
    checkpoints: Mapping[str, str] = field(default_factory=dict)  # initializer -> checkpoint path
    init_options: Mapping[str, Mapping[str, str]] = field(default_factory=dict)
    limit: int | None = None

    def options(self, root: Path) -> dict[str, dict[str, str]]:
        """Initializer options, the checkpoints as paths relative to `root` (the repository) when not absolute."""
        options = {name: dict(values) for name, values in self.init_options.items()}
        for name, path in self.checkpoints.items():
            full = Path(path) if Path(path).is_absolute() else root / path
            options.setdefault(name, {})["checkpoint"] = str(full)
        return options


@dataclass(frozen=True)
class Study:
    """A study file, read and checked."""

    name: str
    path: Path
    suite: str
    suite_version: str
    status: str
    title: str
    best_known: BestKnownSpec
    grids: tuple[GridSpec, ...]
    workers: int = 2
    sha256: str = ""
    focus: str = "earli"  # the start the report's paired comparison is centred on (`report --focus`)

    @property
    def suite_key(self) -> str:
        return f"{self.suite}@{self.suite_version}"

    def budgets(self) -> set[float]:
        return {b for g in self.grids for b in g.budgets}


def _get(table: Mapping[str, Any], key: str, kind: Any, path: Path, where: str, default: Any = ...) -> Any:
    if key not in table:
        if default is ...:
            raise StudyError(f"{path}: [{where}] needs `{key}`")
        return default
    value = table[key]
    ok = isinstance(value, kind) and not (isinstance(value, bool) and kind is not bool)
    if not ok:
        raise StudyError(f"{path}: [{where}] {key} = {value!r} is not {getattr(kind, '__name__', kind)}")
    return value


def _names(values: Any, path: Path, where: str, key: str) -> tuple[str, ...]:
    if not isinstance(values, list) or not values or not all(isinstance(v, str) and v for v in values):
        raise StudyError(f"{path}: [{where}] {key} must be a non-empty list of names, got {values!r}")
    if len(set(values)) != len(values):
        raise StudyError(f"{path}: [{where}] {key} names one twice: {values!r}")
    return tuple(values)


def _numbers(values: Any, path: Path, where: str, key: str, kind: type) -> tuple:
    good = (
        isinstance(values, list)
        and values
        and all(isinstance(v, (int, float) if kind is float else int) and not isinstance(v, bool) for v in values)
    )
    if not good:
        raise StudyError(f"{path}: [{where}] {key} must be a non-empty list of {kind.__name__}s, got {values!r}")
    out = tuple(kind(v) for v in values)
    if kind is float and any(not (0 < v < float("inf")) for v in out):
        raise StudyError(f"{path}: [{where}] {key} must be positive, finite seconds, got {values!r}")
    if len(set(out)) != len(out):
        raise StudyError(f"{path}: [{where}] {key} repeats a value: {values!r}")
    return out


def read_study(path: str | Path) -> Study:
    """A study file (TOML), every key checked; an error names the file, the table and the key."""
    path = Path(path)
    try:
        data = path.read_bytes()
        raw = tomllib.loads(data.decode())
    except FileNotFoundError:
        raise StudyError(f"{path}: no such study file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise StudyError(f"{path}: not valid TOML ({error})") from None
    unknown = sorted(set(raw) - {"study", "best_known", "grid"})
    if unknown:
        raise StudyError(f"{path}: unknown table(s) {', '.join(unknown)} (expected study, best_known, grid)")
    head = _get(raw, "study", dict, path, "file")
    for where, table, keys in (
        ("study", head, {"name", "title", "suite", "suite_version", "status", "workers", "focus"}),
        ("best_known", raw.get("best_known", {}), {"solver", "budget_s", "seeds"}),
    ):
        extra = sorted(set(table) - keys) if isinstance(table, dict) else []
        if extra:
            raise StudyError(f"{path}: [{where}] unknown key(s) {', '.join(extra)}")
    status = _get(head, "status", str, path, "study", "current")
    if status not in STATUSES:
        raise StudyError(f"{path}: [study] status = {status!r} is not one of {', '.join(STATUSES)}")
    bk = _get(raw, "best_known", dict, path, "file", {})
    best = BestKnownSpec(
        _get(bk, "solver", str, path, "best_known", "hgs"),
        float(_get(bk, "budget_s", (int, float), path, "best_known", 5.0)),
        _numbers(bk.get("seeds", [0]), path, "best_known", "seeds", int),
    )
    if best.budget_s <= 0:
        raise StudyError(f"{path}: [best_known] budget_s must be positive, got {best.budget_s:g}")
    grids_raw = _get(raw, "grid", list, path, "file")
    if not grids_raw:
        raise StudyError(f"{path}: no [[grid]]")
    grids = []
    for k, g in enumerate(grids_raw, 1):
        where = f"grid {k}"
        extra = sorted(
            set(g)
            - {"solvers", "initializers", "budgets", "seeds", "tags", "n_init", "checkpoints", "init_options", "limit"}
        )
        if extra:
            raise StudyError(f"{path}: [{where}] unknown key(s) {', '.join(extra)}")
        grids.append(
            GridSpec(
                solvers=_names(g.get("solvers"), path, where, "solvers"),
                initializers=_names(g.get("initializers", ["none"]), path, where, "initializers"),
                budgets=_numbers(g.get("budgets"), path, where, "budgets", float),
                seeds=_numbers(g.get("seeds", [1]), path, where, "seeds", int),
                tags=dict(_get(g, "tags", dict, path, where, {})),
                n_init=int(_get(g, "n_init", int, path, where, 8)),
                checkpoints=dict(_get(g, "checkpoints", dict, path, where, {})),
                init_options={n: dict(v) for n, v in _get(g, "init_options", dict, path, where, {}).items()},
                limit=_get(g, "limit", int, path, where, None),
            )
        )
    return Study(
        name=_get(head, "name", str, path, "study"),
        path=path,
        suite=_get(head, "suite", str, path, "study"),
        suite_version=_get(head, "suite_version", str, path, "study"),
        status=status,
        title=_get(head, "title", str, path, "study", ""),
        best_known=best,
        grids=tuple(grids),
        workers=int(_get(head, "workers", int, path, "study", 2)),
        sha256=hashlib.sha256(data).hexdigest(),
        focus=_get(head, "focus", str, path, "study", "earli"),
    )


# -- planning ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class PlannedRuns:
    """Runs of one kind still to do: `count` solver calls of `budget_s` each, answering `rows` result rows."""

    stage: str  # "best-known" or "grid <k>"
    solver: str
    initializer: str
    seed: int
    budget_s: float  # of each run (the longest it answers)
    answers: tuple[float, ...]  # the budgets its rows are (trace reuse where more than one)
    count: int

    @property
    def cpu_s(self) -> float:
        return self.count * max(0.0, self.budget_s + RUN_EXCESS_S.get(self.solver, DEFAULT_RUN_EXCESS_S))


@dataclass(frozen=True)
class StudyPlan:
    study: Study
    suite_key: str
    instances: int
    runs: tuple[PlannedRuns, ...]
    rows_done: int
    workers: int

    @property
    def cpu_s(self) -> float:
        """Estimated CPU-seconds of what is left: each run's budget and what its solver takes beyond it."""
        return sum(r.cpu_s for r in self.runs)

    @property
    def budget_s(self) -> float:
        """The sum of the budgets the study must run (one per solver call)."""
        return sum(r.count * r.budget_s for r in self.runs)

    @property
    def nominal_s(self) -> float:
        """What the same rows would cost as separate runs, without trace reuse."""
        return sum(r.count * sum(r.answers) for r in self.runs)

    def lines(self) -> list[str]:
        """The dry run's text: one line per stage, solver and run length (starts and seeds counted)."""
        out = [
            f"study {self.study.name} on {self.suite_key}: {self.instances} instances; {self.rows_done} rows "
            "already stored"
        ]
        groups: dict[tuple, list[PlannedRuns]] = {}
        for r in self.runs:
            groups.setdefault((r.stage, r.solver, r.budget_s, r.answers), []).append(r)
        for (stage, solver, budget, answers), runs in groups.items():
            reuse = (
                f", each answering {', '.join(f'{b:g}' for b in answers)} s from its trace" if len(answers) > 1 else ""
            )
            starts = sorted({r.initializer for r in runs})
            seeds = sorted({r.seed for r in runs})
            out.append(
                f"  {stage}: {solver} from {', '.join(starts)}, seeds {', '.join(map(str, seeds))}: "
                f"{sum(r.count for r in runs)} runs of {budget:g} s{reuse} = {sum(r.cpu_s for r in runs):,.0f} CPU-s"
            )
        out.append(
            f"total: {sum(r.count for r in self.runs)} runs, {self.cpu_s:,.0f} CPU-s estimated "
            f"({self.budget_s:,.0f} s of budgets; {self.nominal_s:,.0f} s as separate runs); about "
            f"{self.cpu_s / max(1, self.workers) / 3600:.2f} h on {self.workers} worker(s)"
        )
        return out


def _suite_instances(study: Study) -> tuple[Any, list]:
    from olistvrp.instances.suites import find_suite, load_suite

    suite = find_suite(study.suite)
    if suite.version != study.suite_version:
        raise StudyError(f"{study.path}: the study is for {study.suite_key}, this checkout has {suite.key}")
    return suite, load_suite(suite.folder)


def plan_study(study: Study, out: str | Path, *, workers: int | None = None) -> StudyPlan:
    """The runs `run_study(study, out)` would do now, with their CPU-seconds (nothing is run or written)."""
    from olistvrp.evaluation.grid import GridConfig, plan, resolve_initializers, resolve_solvers
    from olistvrp.evaluation.store import ResultStore, canonical_tags

    out = Path(out)
    suite, instances = _suite_instances(study)
    groups: dict[tuple, int] = {}
    done_runs = _best_known_runs(suite, out)
    spec = study.best_known
    for seed in spec.seeds:
        todo = sum((i.name, spec.solver, float(spec.budget_s), int(seed)) not in done_runs for i in instances)
        if todo:
            groups[("best-known", spec.solver, "none", seed, spec.budget_s, (spec.budget_s,))] = todo
    store = ResultStore(out / RESULTS)
    done = store.done_keys() if (out / RESULTS).exists() or store.parts.is_dir() else set()
    rows_done = 0
    for k, grid in enumerate(study.grids, 1):
        solvers, _ = resolve_solvers(list(grid.solvers))
        initializers, _ = resolve_initializers([i for i in grid.initializers if i != "none"])
        initializers = (*initializers, *(["none"] if "none" in grid.initializers else []))
        chosen = instances[: grid.limit] if grid.limit else instances
        config = GridConfig(
            dataset=suite.key,
            solvers=solvers,
            initializers=initializers,
            budgets=grid.budgets,
            seeds=grid.seeds,
            n_init_solutions=grid.n_init,
            tags=canonical_tags(grid.tags),
        )
        jobs, _ = plan(config, chosen, solvers, initializers, done)
        rows_done += sum(1 for key in done if key[0] == suite.key and key[6] == config.tags)
        for job in jobs:
            key = (f"grid {k}", job.solver, job.initializer, job.seed, max(job.budgets), tuple(job.budgets))
            groups[key] = groups.get(key, 0) + 1
    runs = tuple(
        PlannedRuns(stage, solver, init, seed, budget, answers, count)
        for (stage, solver, init, seed, budget, answers), count in groups.items()
    )
    return StudyPlan(study, suite.key, len(instances), runs, rows_done, workers or study.workers)


def _best_known_runs(suite: Any, out: Path) -> set[tuple]:
    """(name, solver, budget, seed) of the best-known runs already made: the suite's shipped ones and the study's."""
    import csv
    import io

    runs = set()
    for folder in (suite.best_known_dir, out / "best-known"):
        path = folder / "runs.csv"
        if path.is_file():
            runs |= {
                (r["name"], r["solver"], float(r["budget_s"]), int(r["seed"]))
                for r in csv.DictReader(io.StringIO(path.read_text()))
            }
    return runs


# -- running -----------------------------------------------------------------------------------


def _cpu_s() -> float:
    """CPU-seconds of this process and of every finished child (the grid's workers)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _seed_best_known(suite: Any, folder: Path) -> list[str]:
    """Bring the suite's shipped best-known solutions into the study's folder where they are lower (all of
    them on a first run; on a rerun the ones `olistvrp suites improve` lowered since). Returns those taken."""
    from olistvrp.instances import best_known as bk

    return bk.merge_lower(suite.best_known_dir, folder)


def run_study(
    study: Study,
    out: str | Path,
    *,
    workers: int | None = None,
    progress: bool = True,
    report: bool = True,
    say: Callable[[str], None] = print,
    command: str | None = None,
    repo_root: str | Path = ".",
) -> dict[str, Any]:
    """Best-known runs, every grid, then the report, into `out`; a rerun resumes where a stop left it.

    Returns the run record (also written to `<out>/study-run.json`)."""
    from olistvrp.api import evaluate
    from olistvrp.instances import best_known as bk

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    workers = workers or study.workers
    estimate = plan_study(study, out, workers=workers)
    for line in estimate.lines():
        say(line)
    copy = out / STUDY_COPY
    if copy.exists() and hashlib.sha256(copy.read_bytes()).hexdigest() != study.sha256:
        problem = extension_problem(read_study(copy), study)
        if problem:
            raise StudyError(
                f"{copy}: holds another version of the study file that the edited one does not extend ({problem}); "
                "use a fresh --out for the edited study"
            )
        say(f"{study.path}: extends the study run in {out}: its stored rows are kept, only the new runs are made")
    shutil.copyfile(study.path, copy)
    suite, instances = _suite_instances(study)
    cpu0, wall0 = _cpu_s(), time.perf_counter()
    worker0 = results_worker_s(out / RESULTS)  # the rows a run extends are not its work
    earlier = _earlier_runs(out / RUN_RECORD)  # read first: an unreadable record stops the run before its grids
    stages: dict[str, Any] = {}
    known = out / "best-known"
    taken = _seed_best_known(suite, known)
    if taken and (out / RESULTS).exists():
        say(f"best-known: {len(taken)} lower solution(s) from the suite's best-known folder taken into {known}")
    spec = study.best_known
    for seed in spec.seeds:
        bk.improve(instances, known, spec.solver, spec.budget_s, seed, say=say, progress=progress)
    # How many of the suite's (lowered) best-known solutions this run took: why a rerun's gaps can move.
    stages["best-known"] = {"cpu_s": round(_cpu_s() - cpu0, 2), "taken_from_suite": len(taken)}
    meta = {
        "study": {
            "name": study.name,
            "file": study.path.name,
            "sha256": study.sha256,
            "status": study.status,
            "suite": suite.key,
            "command": command,
        }
    }
    for k, grid in enumerate(study.grids, 1):
        cpu = _cpu_s()
        evaluate(
            suite.folder,
            out / RESULTS,
            solvers=list(grid.solvers),
            initializers=list(grid.initializers),
            budgets=grid.budgets,
            seeds=grid.seeds,
            workers=workers,
            n_init=grid.n_init,
            init_options=grid.options(Path(repo_root)),
            limit=grid.limit,
            best_known=known / bk.TABLE,
            tags=dict(grid.tags),
            progress=progress,
            extra_meta=meta,
            say=say,
        )
        stages[f"grid {k}"] = {"cpu_s": round(_cpu_s() - cpu, 2)}
    work_cpu = _cpu_s() - cpu0
    # The report shows checked results only: every row re-verified on the suite's own files first.
    from olistvrp.evaluation.submissions import check_submission

    verdict = check_submission(out / RESULTS, study.path)
    for line in verdict.lines():
        say(line)
    if not verdict.ok:
        raise StudyError(f"{out / RESULTS}: {len(verdict.problems)} check failure(s), e.g. {verdict.problems[0]}")
    worker_s = results_worker_s(out / RESULTS) - worker0
    record = {
        "study": study.name,
        "study_sha256": study.sha256,
        "suite": suite.key,
        "command": command,
        "check": {
            "rows": verdict.rows,
            "routes_checked": verdict.routes_checked,
            "trace_rows": verdict.trace_rows,
            "unsolved": verdict.unsolved,
            "over_budget": verdict.over_budget,
        },
        "estimate": {
            "cpu_s": round(estimate.cpu_s, 1),
            "budget_s": round(estimate.budget_s, 1),
            "nominal_s": round(estimate.nominal_s, 1),
            "runs": sum(r.count for r in estimate.runs),
        },
        "measured": {
            "cpu_s": round(work_cpu, 1),
            "worker_s": round(worker_s, 1),
            "worker_s_all_rows": round(worker_s + worker0, 1),
            "wall_s": round(time.perf_counter() - wall0, 1),
            "load_average": [round(v, 2) for v in _load()],
            "stages": stages,
        },
        "earlier": earlier,
    }
    # Written before the report, so a report that fails loses no measurement.
    write_json_atomic(out / RUN_RECORD, record)
    if report:
        cpu = _cpu_s()
        _write_report(study, out, command, say)
        stages["report"] = {"cpu_s": round(_cpu_s() - cpu, 2)}
        write_json_atomic(out / RUN_RECORD, record)
    say(
        f"study {study.name}: {worker_s:,.1f} worker-s, {work_cpu:,.1f} CPU-s for best-known and grids "
        f"(estimated {estimate.cpu_s:,.1f}; budgets {estimate.budget_s:,.1f} s); {out}"
    )
    return record


def report_study(study: Study, out: str | Path, *, say: Callable[[str], None] = print) -> int:
    """Rewrite a study folder's report from its stored results, running nothing: after `olistvrp suites
    improve` lowered the suite's best-known solutions (the lower ones are taken in first, as a run takes
    them), or after a change to the report itself. Returns how many suite solutions it took."""
    from olistvrp.instances.suites import find_suite

    out = Path(out)
    check_reproducible(study, out)
    if not (out / RESULTS).is_file():
        raise StudyError(f"{out}: no {RESULTS}: run the study first (olistvrp study run {study.path})")
    known = out / "best-known"
    taken = _seed_best_known(find_suite(study.suite), known)
    record = json.loads((out / RUN_RECORD).read_text(encoding="utf-8")) if (out / RUN_RECORD).is_file() else {}
    if taken and record:  # the gaps moved without a run: the record says so
        record.setdefault("report_rewrites", []).append({"taken_from_suite": len(taken)})
        write_json_atomic(out / RUN_RECORD, record)
    say(f"best-known: {len(taken)} lower solution(s) taken from the suite's best-known folder into {known}")
    _write_report(study, out, record.get("command"), say)
    return len(taken)


def _write_report(study: Study, out: Path, command: str | None, say: Callable[[str], None]) -> None:
    """The study folder's report, against its best-known folder, and the command that made it."""
    from olistvrp.api import report as write_report
    from olistvrp.instances import best_known as bk

    write_report(out / RESULTS, out, best_known=out / "best-known" / bk.TABLE, focus=study.focus, say=say)
    _append_command(out / "index.md", study, command)


def _earlier_runs(path: Path) -> list[dict[str, Any]]:
    """The records of the runs before this one into the same folder, oldest first (a run that extends a
    study keeps the measurements of the runs it extends)."""
    if not path.exists():
        return []
    try:
        previous = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise StudyError(f"{path}: unreadable run record ({error}); move it aside to start a new one") from error
    earlier = previous.pop("earlier", [])
    return [*earlier, previous]


def results_worker_s(results: Path) -> float:
    """Seconds the workers spent in the study's runs: each solver call's wall time once (the rows a trace
    answers share their run), plus each start's initializer time once."""
    from olistvrp.evaluation.store import read_results

    if not results.exists():
        return 0.0
    df, _ = read_results(results)
    if df.empty:
        return 0.0
    runs = df.groupby(["dataset", "instance", "solver", "initializer", "seed", "tags", "run_budget_s"])["wall_s"].max()
    inits = df[df["initializer"] != "none"].groupby(["dataset", "instance", "initializer", "seed"])["init_s"].max()
    return float(runs.sum() + inits.sum())


def _load() -> tuple[float, ...]:
    import os

    return os.getloadavg()


def _append_command(index: Path, study: Study, command: str | None) -> None:
    """The report's index.md says which study and command made it (added once per report write)."""
    if not index.is_file():
        return
    text = index.read_text()
    if "## Reproduce" in text:
        return
    line = command or f"olistvrp study run {study.path}"
    text += (
        f"\n## Reproduce\n\nStudy `{study.name}` ({study.status}; file `{STUDY_COPY}` here, sha256 "
        f"`{study.sha256[:12]}`) on suite `{study.suite_key}`:\n\n```\n{line}\n```\n"
    )
    from olistvrp.core.io import write_bytes_atomic

    write_bytes_atomic(index, text.encode())


def _grid_covers(new: GridSpec, old: GridSpec) -> bool:
    """Every run of `old` is a run of `new`, made the same way (tags, starts' count, checkpoints, options)."""
    return (
        set(old.solvers) <= set(new.solvers)
        and set(old.initializers) <= set(new.initializers)
        and set(old.budgets) <= set(new.budgets)
        and set(old.seeds) <= set(new.seeds)
        and dict(old.tags) == dict(new.tags)
        and (old.n_init, old.limit) == (new.n_init, new.limit)
        and all(new.checkpoints.get(i) == old.checkpoints.get(i) for i in old.initializers)
        and all(dict(new.init_options.get(i, {})) == dict(old.init_options.get(i, {})) for i in old.initializers)
    )


def extension_problem(old: Study, new: Study) -> str | None:
    """Why the rows of study `old` are not valid rows of `new`, or None when `new` only adds runs to it
    (more solvers, starts, budgets, seeds or grids; title, status and comments may change)."""
    if (old.name, old.suite_key) != (new.name, new.suite_key):
        return f"study {old.name} on {old.suite_key} became {new.name} on {new.suite_key}"
    if old.best_known != new.best_known:
        return "its [best_known] runs changed"
    for k, grid in enumerate(old.grids, 1):
        if not any(_grid_covers(g, grid) for g in new.grids):
            return f"grid {k} of the stored file is not inside any grid of the edited one with the same settings"
    return None


def list_studies(folder: str | Path) -> list[Study]:
    """Every study file (`*.toml`) of a folder, read and checked."""
    return [read_study(p) for p in sorted(Path(folder).glob("*.toml"))]


def study_summary(study: Study) -> str:
    grids = "; ".join(
        f"{','.join(g.solvers)} x {len(g.initializers)} starts x {len(g.budgets)} budgets x {len(g.seeds)} seeds"
        for g in study.grids
    )
    return f"{study.name} [{study.status}] on {study.suite_key}: {grids}"


def committed_folder(study: Study, root: str | Path = "docs") -> Path | None:
    """The committed result folder of a study: the `root/results-*` folder whose study.toml names it."""
    for copy in sorted(Path(root).glob(f"results-*/{STUDY_COPY}")):
        try:
            if read_study(copy).name == study.name:
                return copy.parent
        except StudyError:
            continue
    return None


def study_copy(folder: str | Path) -> Path:
    """The study file a result folder was run from (its byte-for-byte copy), or a StudyError."""
    copy = Path(folder) / STUDY_COPY
    if not copy.is_file():
        raise StudyError(f"{folder}: no {STUDY_COPY}: not the folder of a study run")
    return copy


def check_reproducible(study: Study, committed: Path) -> None:
    """Refuse a reproduction whose committed folder was run from another version of the study file."""
    copy = study_copy(committed)
    if hashlib.sha256(copy.read_bytes()).hexdigest() != study.sha256:
        raise StudyError(
            f"{copy}: another version of {study.path} (sha256 differs): its result is not what this file runs"
        )
