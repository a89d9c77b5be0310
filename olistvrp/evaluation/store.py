"""The results table: one row per instance x solver x initializer x budget x seed.

Rows are appended while the grid runs, as one small parquet part file per
finished run written atomically into `<out>.parts/`; at the end the parts are
compacted into `<out>`. A killed run therefore loses only the runs in flight,
a rerun skips every row already stored, and compaction de-duplicates on the
row key, so no row is ever stored twice.

Several processes may write one store at once: compaction and the metadata
journal take an exclusive lock (`<out>.lock`), and compaction removes only the
journal files it has read, so parts appended meanwhile stay for the next one.
A failed row (column `failed`: a solver or initializer raised, a worker died
or hung) is kept with its error but does not count as done: a rerun retries it, and a later
successful row of the same key replaces it.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import shutil
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from olistvrp.core.errors import InputError
from olistvrp.core.io import atomic_path, sweep_temporaries, write_json_atomic
from olistvrp.evaluation.rows import (  # noqa: F401  (re-exported: the store's public names)
    ADDED_COLUMNS,
    COLUMNS,
    KEY_COLUMNS,
    TIMING_COLUMNS,
    ResultRow,
    row_key,
    rows_to_table,
    schema,
    upgrade_table,
)
from olistvrp.evaluation.rows import legacy_failed as is_failed  # noqa: F401  (for frames of old stores)

# The row type and its schema live in rows.py; these names stay importable from here.
SCHEMA = schema()
META_KEY = b"olistvrp.evaluate"


def canonical_tags(tags: Mapping[str, Any] | None) -> str:
    return json.dumps(dict(tags or {}), sort_keys=True, separators=(",", ":"))


def _sorted(df: pd.DataFrame) -> pd.DataFrame:
    return df.sort_values(list(KEY_COLUMNS), kind="mergesort").reset_index(drop=True)


def merge_meta(old: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    """Union of two metadata records: instances and skips by name, runs appended."""
    merged = {**old, **new}
    for key in ("instances", "skipped_solvers", "skipped_initializers"):
        merged[key] = {**dict(old.get(key, {})), **dict(new.get(key, {}))}
    runs = list(old.get("runs", []))
    for run in new.get("runs", []):
        if run not in runs:
            runs.append(run)
    merged["runs"] = runs
    return merged


@dataclass(frozen=True)
class ResultStore:
    """The final parquet `path` and its journal folder `path.parts/`."""

    path: Path
    # Parts this process wrote, kept in memory so that compaction does not
    # read back hundreds of files it has just written.
    _written: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def parts(self) -> Path:
        return self.path.with_name(self.path.name + ".parts")

    @contextlib.contextmanager
    def _locked(self):
        """Exclusive among processes for the read-modify-write steps (blocking; held briefly)."""
        lock = self.path.with_name(self.path.name + ".lock")
        lock.parent.mkdir(parents=True, exist_ok=True)
        with open(lock, "a") as handle:
            fcntl.flock(handle, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    # -- journal ---------------------------------------------------------------

    def append(self, rows: Sequence[ResultRow | Mapping[str, Any]], job_id: str) -> Path:
        """Store the rows of one finished run as one atomically written part file."""
        self.parts.mkdir(parents=True, exist_ok=True)
        digest = hashlib.sha1(job_id.encode()).hexdigest()[:20]
        target = self.parts / f"part-{digest}.parquet"
        table = rows_to_table(rows)
        # Locked: a compaction in another process must not remove the folder meanwhile.
        with self._locked(), atomic_path(target) as tmp:
            pq.write_table(table, tmp)
        self._written[target.name] = table
        return target

    def save_init(self, init_id: str, outcome: Mapping[str, Any]) -> None:
        """Journal an initializer outcome so that a resumed grid charges the same init."""
        digest = hashlib.sha1(init_id.encode()).hexdigest()[:20]
        with self._locked():
            write_json_atomic(self.parts / f"init-{digest}.json", {"id": init_id, **outcome})

    def load_inits(self) -> dict[str, dict[str, Any]]:
        """Journaled initializer outcomes, failed ones left out so that a rerun retries them."""
        found = {}
        if self.parts.is_dir():
            for path in sorted(self.parts.glob("init-*.json")):
                record = _read_json(path, "initializer record")
                if not isinstance(record.get("id"), str):
                    raise ValueError(
                        f"{path}: damaged initializer record (no id); delete it and rerun to redo that part"
                    )
                if not record.get("error"):
                    found[record.pop("id")] = record
        return found

    def save_meta(self, meta: Mapping[str, Any]) -> None:
        with self._locked():
            current = self._journal_meta()
            write_json_atomic(self.parts / "meta.json", merge_meta(current, meta))

    def _journal_meta(self) -> dict[str, Any]:
        path = self.parts / "meta.json"
        return _read_json(path, "journal metadata") if path.exists() else {}

    # -- reading ---------------------------------------------------------------

    def _part_tables(self, read: list[Path] | None = None) -> list[pa.Table]:
        tables = []
        if self.parts.is_dir():
            for part in sorted(self.parts.glob("part-*.parquet")):
                if read is not None:
                    read.append(part)
                if part.name in self._written:
                    tables.append(self._written[part.name])
                    continue
                try:
                    tables.append(upgrade_table(pq.read_table(part)).select(list(COLUMNS)).cast(SCHEMA))
                except Exception as error:  # parts are written atomically, so this is damage
                    raise ValueError(f"{part}: unreadable result part ({error}); delete it to rerun that job") from None
        return tables

    def read_table(self, _read: list[Path] | None = None) -> tuple[pa.Table, dict[str, Any]]:
        """All stored rows (final file plus journal), de-duplicated and sorted by key, and the metadata.

        Of rows sharing a key the first finished one wins (final file before
        journal parts), a failed row only when no finished row exists."""
        tables: list[pa.Table] = []
        meta: dict[str, Any] = {}
        if self.path.exists():
            table, meta = read_results_table(self.path)
            tables.append(table.select(list(COLUMNS)).cast(SCHEMA).replace_schema_metadata(None))
        tables.extend(self._part_tables(_read))
        meta = merge_meta(meta, self._journal_meta())
        if not tables:
            return SCHEMA.empty_table(), meta
        table = pa.concat_tables(tables)
        keys = table.select(list(KEY_COLUMNS)).to_pandas()
        keys["_failed"] = pc.fill_null(table.column("failed"), False).to_numpy(zero_copy_only=False)
        keys = keys.sort_values("_failed", kind="mergesort").drop_duplicates(list(KEY_COLUMNS), keep="first")
        keys = keys.sort_values(list(KEY_COLUMNS), kind="mergesort")
        return table.take(pa.array(keys.index.to_numpy())), meta

    def read(self) -> tuple[pd.DataFrame, dict[str, Any]]:
        table, meta = self.read_table()
        return table.to_pandas(), meta

    def done_keys(self) -> set[tuple]:
        """Keys of finished rows; failed rows are not done, so a rerun retries them."""
        sweep_temporaries(self.path.parent)  # a killed earlier run's half-written files
        sweep_temporaries(self.parts)
        table, _ = self.read_table()
        return {row_key(r) for r in table.select([*KEY_COLUMNS, "failed"]).to_pylist() if not r["failed"]}

    def failed_rows(self, dataset: str | None = None) -> pd.DataFrame:
        """Stored rows whose run raised, died or hung (of `dataset`, when given)."""
        df, _ = self.read()
        failed = df[df["failed"].astype(bool)] if len(df) else df
        return failed if dataset is None else failed[failed["dataset"] == dataset]

    # -- compaction --------------------------------------------------------------

    def compact(self) -> pd.DataFrame:
        """Write every stored row into `path` (atomically), then drop the journal."""
        with self._locked():
            read: list[Path] = []
            table, meta = self.read_table(read)
            table = table.replace_schema_metadata({META_KEY: json.dumps(meta, sort_keys=True).encode()})
            with atomic_path(self.path) as tmp:
                pq.write_table(table, tmp)
            # Only after the final file is in place: a kill here leaves parts that
            # duplicate final rows, which the next read de-duplicates. Only what
            # was read leaves the journal (parts another process appended since
            # stay); it is moved away at once and deleted by a thread: unlinking
            # hundreds of parts is slow on some disks, and it need not hold up
            # the caller (a non-daemon thread finishes before exit).
            for stale in self.path.parent.glob(f"{self.path.name}.parts.trash-*"):
                shutil.rmtree(stale, ignore_errors=True)  # left by a kill during an earlier clean-up
            if self.parts.is_dir():
                trash = self.parts.with_name(f"{self.parts.name}.trash-{os.getpid()}-{time.monotonic_ns()}")
                trash.mkdir()
                consumed = [*read, *self.parts.glob("init-*.json"), self.parts / "meta.json"]
                for path in consumed:
                    with contextlib.suppress(FileNotFoundError):
                        os.replace(path, trash / path.name)
                with contextlib.suppress(OSError):
                    self.parts.rmdir()  # only when empty: nothing was appended meanwhile
                threading.Thread(
                    target=shutil.rmtree, args=(trash,), kwargs={"ignore_errors": True}, name="olistvrp-journal-cleanup"
                ).start()
        self._written.clear()
        return table.to_pandas()


def _read_json(path: Path, what: str) -> dict[str, Any]:
    try:
        record = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: damaged {what} ({error}); delete it and rerun to redo that part") from None
    if not isinstance(record, dict):
        raise ValueError(f"{path}: damaged {what} (not a JSON object); delete it and rerun to redo that part")
    return record


def read_results_table(path: str | Path) -> tuple[pa.Table, dict[str, Any]]:
    path = Path(path)
    try:
        table = pq.read_table(path)
    except Exception as error:
        raise ValueError(f"{path}: not a readable parquet file ({error})") from None
    raw = (table.schema.metadata or {}).get(META_KEY)
    table = upgrade_table(table)  # columns added since the file was written get their defaults
    missing = [c for c in COLUMNS if c not in table.column_names]
    if missing:
        raise ValueError(f"{path}: not an olistvrp results file (missing columns {missing})")
    return table, _metadata(raw, path)


def _metadata(raw: bytes | None, path: Path) -> dict[str, Any]:
    """The results file's metadata record: a JSON object, or a one-line error naming the file."""
    try:
        meta = json.loads(raw) if raw else {}
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: damaged results metadata ({error})") from None
    if not isinstance(meta, dict):
        raise InputError(f"{path}: damaged results metadata (a JSON {type(meta).__name__}, expected an object)")
    return meta


def read_results(path: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A results parquet (or an unfinished run's `.parts` journal) as a DataFrame, and its metadata."""
    path = Path(path)
    if path.name.endswith(".parts") and path.is_dir():
        return ResultStore(path.with_name(path.name[: -len(".parts")])).read()
    if not path.exists():
        if path.with_name(path.name + ".parts").is_dir():
            return ResultStore(path).read()
        raise FileNotFoundError(f"{path}: no such results file")
    if path.with_name(path.name + ".parts").is_dir():
        return ResultStore(path).read()  # an interrupted rerun: final rows plus journal
    table, meta = read_results_table(path)
    return table.to_pandas(), meta
