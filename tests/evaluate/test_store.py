"""The results store: atomic parts, resume keys, compaction without duplicates."""

from __future__ import annotations

import json
import shutil

import pyarrow.parquet as pq
import pytest

from olistvrp.evaluate.store import COLUMNS, KEY_COLUMNS, ResultStore, read_results, row_key


def row(instance="i1", budget=1.0, cost=100, **changes):
    base = {c: None for c in COLUMNS}
    base.update(dataset="d", instance=instance, solver="pyvrp", initializer="random", budget_s=budget, seed=1,
                tags="{}", city="synthetic", split="test", size=8, capacity=50, fleet=2, fleet_lower_bound=2,
                cost_unit="u", provenance="{}", cost=cost, feasible=cost is not None, n_routes=2, verified=True,
                trace_derived=False, run_budget_s=budget, errors="[]", notes="[]", init_s=0.0, init_n_solutions=0,
                init_meets_fleet=0, solver_s=budget, wall_s=budget, trace="[]", versions="{}")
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
