"""The results store: atomic parts, resume keys, compaction without duplicates."""

from __future__ import annotations

import json
import shutil

import pyarrow.parquet as pq
import pytest

from olistvrp.evaluation.store import COLUMNS, KEY_COLUMNS, ResultStore, read_results, row_key


def row(instance="i1", budget=1.0, cost=100, **changes):
    base = {c: None for c in COLUMNS}
    base.update(
        dataset="d",
        instance=instance,
        solver="pyvrp",
        initializer="random",
        budget_s=budget,
        seed=1,
        tags="{}",
        city="synthetic",
        split="test",
        size=8,
        capacity=50,
        fleet=2,
        fleet_lower_bound=2,
        cost_unit="u",
        provenance="{}",
        cost=cost,
        feasible=cost is not None,
        n_routes=2,
        verified=True,
        trace_derived=False,
        run_budget_s=budget,
        errors="[]",
        notes="[]",
        init_s=0.0,
        init_n_solutions=0,
        init_meets_fleet=0,
        solver_s=budget,
        wall_s=budget,
        trace="[]",
        versions="{}",
        failed=False,
    )
    base.update(changes)
    return base


def test_append_resume_keys_and_compact(tmp_path):
    store = ResultStore(tmp_path / "r.parquet")
    store.append([row("i1", 1.0), row("i1", 2.0, cost=90)], "job-a")
    store.append([row("i2", 1.0, cost=None)], "job-b")
    store.save_meta({"instances": {"d::i1": {"x": [0.0]}}, "runs": [{"n": 1}]})
    assert store.done_keys() == {row_key(row("i1", 1.0)), row_key(row("i1", 2.0)), row_key(row("i2", 1.0))}
    df, meta = read_results(tmp_path / "r.parquet")  # an unfinished run reads from its journal
    assert len(df) == 3 and meta["instances"]["d::i1"] == {"x": [0.0]}
    final = store.compact()
    assert not store.parts.exists() and len(final) == 3
    df, meta = read_results(tmp_path / "r.parquet")
    assert df[list(KEY_COLUMNS)].duplicated().sum() == 0
    assert df["cost"].isna().tolist() == [False, False, True]
    assert meta["runs"] == [{"n": 1}]
    # A second invocation adds rows and merges its metadata.
    store.append([row("i3", 1.0)], "job-c")
    store.save_meta({"runs": [{"n": 2}], "skipped_solvers": {"lkh": "missing"}})
    store.compact()
    df, meta = read_results(tmp_path / "r.parquet")
    assert len(df) == 4 and meta["runs"] == [{"n": 1}, {"n": 2}] and meta["skipped_solvers"] == {"lkh": "missing"}


def test_kill_between_compaction_and_cleanup_leaves_no_duplicates(tmp_path):
    store = ResultStore(tmp_path / "r.parquet")
    store.append([row("i1")], "job-a")
    saved = tmp_path / "saved"
    shutil.copytree(store.parts, saved)
    store.compact()
    shutil.copytree(saved, store.parts)  # as if killed after writing the final file
    df, _ = store.read()
    assert len(df) == 1
    store.compact()
    assert pq.read_table(tmp_path / "r.parquet").num_rows == 1


def test_same_rows_give_byte_identical_files(tmp_path):
    for name in ("a", "b"):
        store = ResultStore(tmp_path / name / "r.parquet")
        store.append([row("i2"), row("i1")], "job")
        store.save_meta({"runs": [{"n": 1}]})
        store.compact()
    assert (tmp_path / "a" / "r.parquet").read_bytes() == (tmp_path / "b" / "r.parquet").read_bytes()


def test_bad_inputs_name_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such results file"):
        read_results(tmp_path / "missing.parquet")
    junk = tmp_path / "junk.parquet"
    junk.write_text("not parquet")
    with pytest.raises(ValueError, match="junk.parquet"):
        read_results(junk)
    import pandas as pd

    other = tmp_path / "other.parquet"
    pd.DataFrame({"a": [1]}).to_parquet(other)
    with pytest.raises(ValueError, match="missing columns"):
        read_results(other)
    store = ResultStore(tmp_path / "r.parquet")
    store.append([row()], "job")
    (store.parts / "part-broken.parquet").write_text("half a file")
    with pytest.raises(ValueError, match="part-broken.parquet"):
        store.read()
    with pytest.raises(ValueError, match="lack columns"):
        store.append([{"instance": "x"}], "job2")
    assert json.loads(row()["errors"]) == []


def test_failed_rows_are_not_done_and_a_later_success_replaces_them(tmp_path):
    store = ResultStore(tmp_path / "r.parquet")
    raised = json.dumps(["solver 'pyvrp' raised RuntimeError: boom"])
    store.append([row("i1", cost=None, errors=raised, failed=True), row("i2")], "job-a")
    # The row builder's `failed` decides, never the wording of an error.
    store.append([row("i3", cost=None, errors=json.dumps(["solver 'x' raised nothing, it says so"]))], "job-b")
    store.compact()
    # A solver's own finding is a result; only raised / died / hung runs are retried.
    assert store.done_keys() == {row_key(row("i2")), row_key(row("i3"))}
    assert store.failed_rows()["instance"].tolist() == ["i1"]
    store.append([row("i1", cost=77)], "job-a-retry")
    df, _ = store.read()
    assert df.set_index("instance").loc["i1", "cost"] == 77 and len(df) == 3
    store.compact()
    assert store.failed_rows().empty and len(read_results(tmp_path / "r.parquet")[0]) == 3


def test_failed_initializer_records_are_retried(tmp_path):
    store = ResultStore(tmp_path / "r.parquet")
    store.save_init("a", {"routes": [], "error": "initializer 'earli' failed: ValueError: x"})
    store.save_init("b", {"routes": [[1]], "error": None})
    assert set(store.load_inits()) == {"b"}


def test_damaged_journal_json_is_a_one_line_error_naming_the_file(tmp_path):
    store = ResultStore(tmp_path / "r.parquet")
    store.save_meta({"runs": [{"n": 1}]})
    (store.parts / "meta.json").write_text('{"runs": [')
    with pytest.raises(ValueError, match=r"meta.json: damaged journal metadata"):
        store.read()
    (store.parts / "meta.json").unlink()
    store.save_init("a", {"routes": []})
    next(store.parts.glob("init-*.json")).write_bytes(b"\xff\xfe")
    with pytest.raises(ValueError, match=r"init-.*\.json: damaged initializer record"):
        store.load_inits()


def test_an_initializer_record_without_its_id_is_a_one_line_error(tmp_path):
    store = ResultStore(tmp_path / "r.parquet")
    store.save_init("a", {"routes": []})
    next(store.parts.glob("init-*.json")).write_text('{"routes": []}')
    with pytest.raises(ValueError, match=r"init-.*\.json: damaged initializer record \(no id\)"):
        store.load_inits()


def test_a_store_written_before_the_newer_columns_loads_with_their_defaults(tmp_path):
    import pyarrow as pa

    from olistvrp.evaluation.rows import ADDED_COLUMNS

    rows = [row("i1", cost=None, errors=json.dumps(["worker process died (exit code -9)"])), row("i2")]
    table = pa.Table.from_pylist(rows).drop_columns(list(ADDED_COLUMNS))
    pq.write_table(table, tmp_path / "old.parquet")
    df, _ = read_results(tmp_path / "old.parquet")
    assert set(df.columns) == set(COLUMNS)
    assert df["failed"].tolist() == [True, False]  # read from the errors as that version wrote them
    assert df["command"].isna().all() and df["init_reported_s"].isna().all() and not df["over_budget"].any()
    store = ResultStore(tmp_path / "old.parquet")
    assert store.done_keys() == {row_key(row("i2"))}
