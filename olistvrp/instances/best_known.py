"""Reference results of a dataset: a best-known cost per instance, each backed by a
`.sol` file (read and written by `olistvrp.formats.cvrplib`) whose solution passed
`check_entry`, the one best-known rule (feasible within the fleet budget, the stated
cost the one re-computed from the matrix), and came from a verified solver run.

Layout, inside the dataset folder (or `<file stem>-best-known/` beside a file):

    best-known/best-known.csv   name,cost,solver,budget_s,seed,source,sol
    best-known/<instance>.sol   VRPLIB solution: `Route #k: ...` lines and `Cost C`

Both forms are what `olistvrp report --best-known` and `olistvrp evaluate
--best-known` read. A rerun keeps the lower cost per instance and skips
instances already solved with the same solver, budget and seed, so killed work
resumes. Published best-known costs (the EARLI release's CSV, for its pickle
files) enter the table as `source=published`, without routes.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from olistvrp.core import numbers
from olistvrp.core.errors import read_csv_rows
from olistvrp.core.instance import Instance, Solution, check_solution
from olistvrp.core.io import safe_file_name, sweep_temporaries, write_bytes_atomic

FOLDER = "best-known"
TABLE = "best-known.csv"
FIELDS = ("name", "cost", "solver", "budget_s", "seed", "source", "sol")
# Column names a published best-known CSV may use (checked in this order).
NAME_COLUMNS = ("name", "instance", "instance_name", "problem_name")
INDEX_COLUMNS = ("index", "instance_id", "problem", "problem_id", "idx", "id")
COST_COLUMNS = ("cost", "bks", "best_cost", "best_known", "best_known_cost", "objective", "obj")


@dataclass(frozen=True)
class Entry:
    name: str
    cost: float  # an integer for solved entries; published costs are kept as published
    solver: str
    budget_s: float
    seed: int
    source: str  # "solved" (a run of `olistvrp bks`), "study" (a checked study row) or "published" (cost only)
    sol: str = ""  # file name of the .sol inside the folder, "" when there are no routes

    @property
    def has_routes(self) -> bool:
        return bool(self.sol)


def reference_dir(dataset: str | Path) -> Path:
    from olistvrp.instances.suites import find_suite, is_suite_reference

    if is_suite_reference(dataset):  # a released suite keeps its best-known solutions in its folder
        return find_suite(dataset).best_known_dir
    dataset = Path(dataset)
    return dataset / FOLDER if dataset.is_dir() else dataset.with_name(f"{dataset.stem}-{FOLDER}")


def dataset_best_known_file(dataset: str | Path) -> Path | None:
    """The dataset's best-known table when `olistvrp bks` wrote one."""
    path = reference_dir(dataset) / TABLE
    return path if path.is_file() else None


# -- the table -----------------------------------------------------------------------


def read_table(path: str | Path) -> dict[str, Entry]:
    path = Path(path)
    if not path.exists():
        return {}
    _, rows = read_csv_rows(path, "best-known table", required=FIELDS)
    table = {}
    for line, row in rows:
        where = f"{path}: row {line}, column"
        entry = Entry(
            row["name"],
            _number(numbers.number(row["cost"], f"{where} 'cost'", low=0)),
            row["solver"],
            numbers.number(row["budget_s"], f"{where} 'budget_s'", low=0),
            numbers.integer(row["seed"], f"{where} 'seed'"),
            row["source"],
            row["sol"],
        )
        table[entry.name] = entry
    return table


def _number(value: str | float) -> float:
    """An integral cost as int (so it prints without a decimal point), else the float."""
    number = float(value)
    return int(number) if number.is_integer() else number


def table_bytes(entries: Iterable[Entry]) -> bytes:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(FIELDS)
    for e in sorted(entries, key=lambda e: e.name):
        writer.writerow([e.name, _number(e.cost), e.solver, f"{e.budget_s:g}", e.seed, e.source, e.sol])
    return out.getvalue().encode()


def check_entry(instance: Instance, solution: Solution, cost: int) -> list[str]:
    """Why a solution cannot serve as the instance's reference (empty when it can).

    The one best-known rule: every customer once, loads within capacity, at most the
    instance's fleet budget of routes, and the stated cost the one re-computed from the matrix.

    Parameters
    ----------
    instance
        The instance the solution claims to solve.
    solution, cost
        Its routes and the cost stated with them.

    Returns
    -------
    list of str
        The problems; empty when the solution is a valid reference.
    """
    problems = check_solution(instance, solution)
    if problems:
        return [f"not a feasible solution of {instance.name}: {'; '.join(problems)}"]
    actual = solution.cost(instance)
    if actual != cost:
        return [f"states cost {cost}, but its routes cost {actual} on {instance.name}"]
    return []


# -- solving ---------------------------------------------------------------------------


def _open(folder: str | Path) -> Path:
    """The reference folder, made if new, without the temporaries of writers killed mid-write."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    sweep_temporaries(folder)
    return folder


def improve(
    instances: Sequence[Instance],
    folder: str | Path,
    solver: str,
    budget_s: float,
    seed: int = 0,
    *,
    say: Callable[[str], None] = print,
    progress: bool = True,
) -> dict[str, Entry]:
    """Solve every instance not yet solved with (solver, budget, seed); keep the best entry each;
    write each .sol and the table atomically as it goes. Returns the table."""
    from tqdm import tqdm

    from olistvrp.formats.cvrplib import write_cvrplib_solution
    from olistvrp.solvers.base import solve

    folder = _open(folder)
    table = read_table(folder / TABLE)
    done = _runs(folder)
    todo = [i for i in instances if (i.name, solver, float(budget_s), int(seed)) not in done]
    say(
        f"bks: {len(instances)} instances, {len(instances) - len(todo)} already solved with {solver} "
        f"at {budget_s:g} s seed {seed}; {len(todo)} to solve into {folder}"
    )
    for instance in tqdm(todo, desc=f"bks {solver} {budget_s:g} s", unit="inst", disable=not progress):
        result = solve(instance, solver, budget_s, seed=seed)
        # A reference needs a correct solution, not a punctual one: a run past its nominal budget
        # (a loaded machine) is flagged `over_budget` but still verifies, and counts here.
        if result.solution is None or result.cost is None or not result.feasible or not result.verified:
            say(f"bks: {instance.name}: no verified feasible solution ({'; '.join(result.errors) or 'none found'})")
            continue
        cost = int(result.cost)
        problems = check_entry(instance, result.solution, cost)
        if problems:  # `solve` verifies too; a second, independent look before it becomes a reference
            say(f"bks: {instance.name}: solution rejected: {'; '.join(problems)}")
            continue
        old = table.get(instance.name)
        improved = old is None or cost < old.cost
        if improved:
            entry = Entry(
                instance.name,
                cost,
                solver,
                float(budget_s),
                int(seed),
                "solved",
                safe_file_name(instance.name, "instance name") + ".sol",
            )
            write_cvrplib_solution(folder / entry.sol, result.solution, cost)
            table[instance.name] = entry
            write_bytes_atomic(folder / TABLE, table_bytes(table.values()))
        _remember(folder, instance.name, solver, budget_s, seed, cost, improved)
    return table


RUNS = "runs.csv"  # every run made, also those that did not improve: what a rerun skips


def _append_lines(path: Path, header: str, lines: Iterable[str]) -> None:
    """Append CSV lines to a log file (its header first when new), rewritten atomically."""
    text = path.read_text() if path.exists() else header + "\n"
    write_bytes_atomic(path, (text + "".join(f"{line}\n" for line in lines)).encode())


def _remember(folder: Path, name: str, solver: str, budget_s: float, seed: int, cost: int, improved: bool) -> None:
    line = f"{name},{solver},{budget_s:g},{seed},{cost},{int(improved)}"
    _append_lines(folder / RUNS, "name,solver,budget_s,seed,cost,improved", [line])


def _runs(folder: Path) -> set[tuple[str, str, float, int]]:
    path = folder / RUNS
    if not path.exists():
        return set()
    return {
        (r["name"], r["solver"], float(r["budget_s"]), int(r["seed"]))
        for r in csv.DictReader(io.StringIO(path.read_text()))
    }


# -- solutions found elsewhere: checked study rows, another reference folder -------------------

IMPORTS = "imported.csv"  # every solution taken from a study's rows: which run found it
IMPORT_FIELDS = ("name", "cost", "solver", "initializer", "budget_s", "seed", "study")


@dataclass(frozen=True)
class Found:
    """A solution a study run found: the candidate `import_found` checks before it becomes a reference."""

    name: str
    cost: int
    solution: Solution
    solver: str
    initializer: str
    budget_s: float
    seed: int
    study: str


def import_found(
    instances: Sequence[Instance],
    folder: str | Path,
    found: Iterable[Found],
    *,
    say: Callable[[str], None] = print,
) -> list[Found]:
    """Enter found solutions that beat the table (the lowest per instance), each re-checked by `check_entry`;
    write each .sol, the table and `imported.csv` atomically. Returns the ones entered."""
    from olistvrp.formats.cvrplib import write_cvrplib_solution

    folder = _open(folder)
    table = read_table(folder / TABLE)
    by_name = {i.name: i for i in instances}
    best: dict[str, Found] = {}
    for f in found:
        if f.name not in by_name:
            raise ValueError(f"{f.study}: instance {f.name!r} is not one of the {len(by_name)} instances given")
        if f.name not in best or f.cost < best[f.name].cost:
            best[f.name] = f
    entered = []
    for name, f in sorted(best.items()):
        old = table.get(name)
        if old is not None and f.cost >= old.cost:
            continue
        problems = check_entry(by_name[name], f.solution, f.cost)
        if problems:
            say(f"bks: {name}: the solution from {f.study} is rejected: {'; '.join(problems)}")
            continue
        sol = safe_file_name(name, "instance name") + ".sol"
        entry = Entry(name, f.cost, f.solver, f.budget_s, f.seed, "study", sol)
        write_cvrplib_solution(folder / entry.sol, f.solution, f.cost)
        table[name] = entry
        entered.append(f)
    if entered:
        write_bytes_atomic(folder / TABLE, table_bytes(table.values()))
        _append_lines(
            folder / IMPORTS,
            ",".join(IMPORT_FIELDS),
            (f"{f.name},{f.cost},{f.solver},{f.initializer},{f.budget_s:g},{f.seed},{f.study}" for f in entered),
        )
    return entered


def imported_in_use(folder: str | Path) -> list[dict[str, str]]:
    """The `imported.csv` rows whose solution is still the table's (a later, lower cost replaces one)."""
    folder = Path(folder)
    path = folder / IMPORTS
    if not path.is_file():
        return []
    table = read_table(folder / TABLE)
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    return [
        r
        for r in rows
        if (e := table.get(r["name"])) is not None and e.source == "study" and _number(r["cost"]) == e.cost
    ]


def merge_lower(source: str | Path, target: str | Path) -> list[str]:
    """Take every entry of `source` (with its .sol) that is missing from `target` or lower there;
    other files of `source` only where `target` lacks them. Returns the instances taken."""
    import shutil

    source, target = Path(source), _open(target)
    if not source.is_dir():
        return []
    for path in sorted(source.iterdir()):
        if path.is_file() and path.name != TABLE and path.suffix != ".sol" and not (target / path.name).exists():
            shutil.copyfile(path, target / path.name)
    theirs, ours = read_table(source / TABLE), read_table(target / TABLE)
    taken = []
    for name, entry in sorted(theirs.items()):
        mine = ours.get(name)
        if mine is not None and mine.cost <= entry.cost:
            continue
        if entry.sol:
            write_bytes_atomic(target / entry.sol, (source / entry.sol).read_bytes())
        ours[name] = entry
        taken.append(name)
    if taken or not (target / TABLE).exists():
        write_bytes_atomic(target / TABLE, table_bytes(ours.values()))
    return taken


# -- published costs ----------------------------------------------------------------


def read_published(csv_path: str | Path, names: Sequence[str]) -> dict[str, float]:
    """A published best-known CSV as instance name -> cost.

    Rows name their instance by a name column (matched to `names`) or by an
    index column, or else are taken in order: row k belongs to `names[k]` (the
    instances of the published pickle, `<file stem>-<k:04d>` as olistvrp reads them).
    """
    import pandas as pd

    path = Path(csv_path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such best-known CSV")
    header, rows = read_csv_rows(path, "published best-known CSV")
    lines = [line for line, _ in rows]
    table = pd.DataFrame([row for _, row in rows], columns=header)
    columns = {c.lower().strip(): c for c in table.columns}
    cost_col = next((columns[c] for c in COST_COLUMNS if c in columns), None)
    if cost_col is None:
        raise ValueError(f"{path}: no cost column (one of {', '.join(COST_COLUMNS)}); has {list(table.columns)}")
    cost = pd.to_numeric(table[cost_col], errors="coerce")
    bad = cost.isna() | (cost <= 0)
    if bad.any():
        row = int(bad.to_numpy().nonzero()[0][0])
        raise ValueError(
            f"{path}: row {lines[row]}, column {cost_col!r}: {table[cost_col].iloc[row]!r} is not a positive number"
        )
    name_col = next((columns[c] for c in NAME_COLUMNS if c in columns), None)
    index_col = next((columns[c] for c in INDEX_COLUMNS if c in columns), None)
    if name_col is not None:
        keys = [str(v) for v in table[name_col]]
        unknown = sorted(set(keys) - set(names))
        if unknown:
            raise ValueError(
                f"{path}: column {name_col!r}: {len(unknown)} name(s) match no instance, e.g. {unknown[0]!r}"
            )
    else:
        index = (
            [
                numbers.integer(v, f"{path}: row {n}, column {index_col!r}")
                for v, n in zip(table[index_col], lines, strict=True)
            ]
            if index_col is not None
            else list(range(len(table)))
        )
        out_of_range = [i for i in index if not 0 <= i < len(names)]
        if out_of_range:
            raise ValueError(f"{path}: index {out_of_range[0]} outside the {len(names)} instances given")
        keys = [names[i] for i in index]
    return dict(zip(keys, cost.astype(float), strict=False))


def merge_published(folder: str | Path, published: Mapping[str, float]) -> dict[str, Entry]:
    """Enter published costs where they beat (or fill) the table; write the table."""
    folder = _open(folder)
    table = read_table(folder / TABLE)
    for name, cost in published.items():
        old = table.get(name)
        if old is None or cost < old.cost:
            table[name] = Entry(name, _number(cost), "published", 0.0, 0, "published", "")
    write_bytes_atomic(folder / TABLE, table_bytes(table.values()))
    return table
