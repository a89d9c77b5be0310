"""The result row: one instance x solver x initializer x budget x seed, typed, with its schema.

`ResultRow` is what the grid builds and the store writes; the parquet schema
is derived from its fields (each field's metadata names its arrow type), so the
two cannot drift apart. Columns added after results were first published have
defaults (`ADDED_COLUMNS`): an older results file reads with those.
"""

from __future__ import annotations

import functools
import importlib.metadata
import json
import platform
import re
import shlex
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pyarrow only where tables are made (the driver), not in every worker
    import pyarrow as pa


def _column(kind: str, doc: str = "", default: Any = None) -> Any:
    return field(default=default, metadata={"arrow": kind, "doc": doc})


@dataclass(frozen=True)
class ResultRow:
    """One stored result. JSON columns hold JSON text; `None` is a null."""

    dataset: str = _column("string", "the dataset's id@version (built) or its path")
    instance: str = _column("string")
    solver: str = _column("string")
    initializer: str = _column("string", '"none": no start injected')
    budget_s: float = _column("float64", "the wall-clock budget this row answers")
    seed: int = _column("int64")
    tags: str = _column("string", 'JSON object, e.g. {"train_size": 40}; "{}" when none', "{}")
    city: str = _column("string")
    split: str = _column("string")
    size: int = _column("int64", "nodes, the depot included")
    capacity: int = _column("int64")
    fleet: int = _column("int64")
    fleet_lower_bound: int = _column("int64")
    cost_unit: str = _column("string")
    provenance: str = _column("string", "JSON of Instance.provenance", "{}")
    cost: int | None = _column("int64", "recomputed from the matrix; null when no solution came back")
    feasible: bool = _column("bool", "a verified solution within capacity and fleet", False)
    n_routes: int | None = _column("int64", "null for trace-derived rows (the trace holds costs only)")
    verified: bool = _column("bool", "the run's answer passed verification (trace rows: their source run's)", False)
    trace_derived: bool = _column("bool", "answered from the anytime trace of a longer run", False)
    run_budget_s: float = _column("float64", "the budget of the solver call that produced the row", 0.0)
    errors: str = _column("string", "JSON list of strings: what went wrong", "[]")
    notes: str = _column("string", "JSON list of strings: what the harness or solver did and why", "[]")
    fallback: str | None = _column("string", "what the initializer used instead, and why; null if none")
    init_s: float = _column("float64", "initializer seconds charged to the budget, as the harness measured them", 0.0)
    init_reported_s: float | None = _column("float64", "the initializer's own figure for its time (not charged)")
    init_n_solutions: int = _column("int64", "starts handed to the solver (after gating)", 0)
    init_meets_fleet: int = _column("int64", "candidates within the fleet before gating", 0)
    init_best_cost: int | None = _column("int64")
    init_best_routes: int | None = _column("int64")
    init_n_candidates: int | None = _column("int64", "raw candidates the initializer returned, before gating", 0)
    init_checkpoint: str | None = _column("string", "file name of the model checkpoint the initializer ran")
    init_checkpoint_sha256: str | None = _column("string")
    init_profile: str | None = _column("string", "JSON: the start fitted to the solver's start use, if any")
    over_budget: bool = _column("bool", "ended past budget + max(0.1 s, 5 %): excluded from means", False)
    solver_s: float = _column("float64", "", 0.0)
    wall_s: float = _column("float64", "the whole job in the worker, solver call included", 0.0)
    routes: str | None = _column("string", "JSON list of routes; null for trace-derived rows")
    trace: str = _column("string", "JSON list of [elapsed_s, best feasible cost]", "[]")
    solver_version: str | None = _column("string")
    versions: str = _column("string", "JSON: olistvrp, python and the installed package versions", "{}")
    failed: bool = _column("bool", "the run did not finish (raised, died, hung): retried by the next run", False)
    command: str | None = _column("string", "the command line (or API call) that ran the grid")

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


COLUMNS = tuple(f.name for f in fields(ResultRow))
# The row key: a stored row with this key is a finished run.
KEY_COLUMNS = ("dataset", "instance", "solver", "initializer", "budget_s", "seed", "tags")
# Added after results were first published: older files read them with their defaults.
ADDED_COLUMNS = (
    "init_n_candidates",
    "init_checkpoint",
    "init_checkpoint_sha256",
    "over_budget",
    "init_profile",
    "init_reported_s",
    "failed",
    "command",
)
# Columns that vary between runs of the same grid: timings, the anytime trace, notes (they report
# wall-clock observations such as a solver's overrun), and the command line that ran it.
TIMING_COLUMNS = ("init_s", "init_reported_s", "solver_s", "wall_s", "trace", "notes", "over_budget", "command")
_ARROW = {f.name: f.metadata["arrow"] for f in fields(ResultRow)}
FLOAT_COLUMNS = frozenset(name for name, kind in _ARROW.items() if kind == "float64")


@functools.cache
def schema() -> pa.Schema:
    """The parquet schema of a results table, in column order."""
    import pyarrow as pa

    kinds = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_()}
    return pa.schema([(name, kinds[kind]) for name, kind in _ARROW.items()])


def row_key(row: Mapping[str, Any] | ResultRow) -> tuple:
    get = row.__getitem__ if isinstance(row, Mapping) else lambda c: getattr(row, c)
    return tuple(float(get(c)) if c == "budget_s" else get(c) for c in KEY_COLUMNS)


# -- what every row records about the run ---------------------------------------------------

# Packages whose version can change a result (read from the installed metadata, nothing imported).
PACKAGES = ("numpy", "pandas", "pyarrow", "pyvrp", "ortools", "hybgensea", "torch", "vrplib")


@functools.cache
def _installed() -> tuple[tuple[str, str], ...]:
    from olistvrp.core.version import __version__

    found = [("olistvrp", __version__), ("python", platform.python_version())]
    for name in PACKAGES:
        try:
            found.append((name, importlib.metadata.version(name)))
        except importlib.metadata.PackageNotFoundError:
            continue
    return tuple(found)


def versions(solver_version: str | None = None) -> str:
    """JSON of the Python and package versions installed here, plus the solver library's own version."""
    record = dict(_installed())
    if solver_version:
        record["solver"] = solver_version
    return json.dumps(record, sort_keys=True)


def command_line(argv: Sequence[str] | None = None) -> str:
    """The command line as one shell-quoted string; the program by its name (`python -m pkg` for a
    package's `__main__.py`), so the same command reads the same wherever it was installed."""
    argv = [str(a) for a in (sys.argv if argv is None else argv)]
    if argv:
        parts = argv[0].replace("\\", "/").split("/")
        if parts[-1] == "__main__.py" and len(parts) > 1:
            argv[:1] = ["python", "-m", parts[-2]]
        else:
            argv[0] = parts[-1] or argv[0]
    return shlex.join(argv)


# -- tables ------------------------------------------------------------------------------------


def _clean(value: Any, is_float: bool) -> Any:
    """Rows that went through pandas carry NaN / pd.NA for missing ints and strings, and numpy scalars."""
    if value is None or is_float:
        return value
    if isinstance(value, float) and value != value:
        return None
    if type(value).__name__ == "NAType":
        return None
    if hasattr(value, "item"):
        return value.item()
    return value


def rows_to_table(rows: Iterable[ResultRow | Mapping[str, Any]]) -> pa.Table:
    """A results table from rows (typed, or mappings holding every column)."""
    import pyarrow as pa

    records = [row.as_dict() if isinstance(row, ResultRow) else dict(row) for row in rows]
    missing = [c for c in COLUMNS if records and c not in records[0]]
    if missing:
        raise ValueError(f"result rows lack columns {missing}")
    return pa.Table.from_pylist(
        [{c: _clean(r.get(c), c in FLOAT_COLUMNS) for c in COLUMNS} for r in records], schema=schema()
    )


# How the harness worded a run that did not finish, before rows carried `failed`.
_LEGACY_FAILED = re.compile(
    r"^(solver '[^']*' raised |initializer '[^']*'( failed)?: |job raised |job ran past its "
    r"deadline|worker process died)"
)


def legacy_failed(errors: str | None) -> bool:
    """Whether a row written before the `failed` column existed was a run that did not finish.

    Only for reading such files (they said so in their errors' first words); rows written
    since carry `failed` itself."""
    try:
        messages = json.loads(errors) if errors else []
    except (TypeError, ValueError):
        return False
    return isinstance(messages, list) and any(isinstance(m, str) and _LEGACY_FAILED.match(m) for m in messages)


def upgrade_table(table: pa.Table) -> pa.Table:
    """`table` with every column of the current schema: columns added since it was written get their defaults."""
    import pyarrow as pa

    defaults = ResultRow.__dataclass_fields__
    for name in ADDED_COLUMNS:
        if name in table.column_names:
            continue
        kind = schema().field(name).type
        if name == "failed" and "errors" in table.column_names:
            values = pa.array([legacy_failed(e) for e in table.column("errors").to_pylist()], kind)
        else:
            default = defaults[name].default
            values = (
                pa.array([default] * table.num_rows, kind) if default is not None else pa.nulls(table.num_rows, kind)
            )
        table = table.append_column(schema().field(name), values)
    return table
