"""Backends: local worker isolation (a dying or overrunning job fails alone) and a real
two-worker Dask LocalCluster on loopback giving the same rows as the local pool."""

from __future__ import annotations

import os
import time

import pandas as pd
import pytest

from olistvrp.evaluation.backends import DaskBackend, LocalBackend, make_backend
from olistvrp.evaluation.grid import GridConfig, run_grid
from olistvrp.evaluation.store import KEY_COLUMNS, TIMING_COLUMNS, read_results
from olistvrp.formats.native import write_native
from tests.conftest import make_random_instance

HERE = "tests.evaluation.test_backends"


def echo(job: dict) -> dict:
    return {"value": job["x"] * 2, "pid": os.getpid()}


def crash(job: dict) -> dict:
    os._exit(3)


def sleepy(job: dict) -> dict:
    time.sleep(job["sleep"])
    return {"slept": job["sleep"]}


def test_local_backend_isolates_crashes_and_overruns():
    jobs = [{"x": 1}, {"x": 2}, {"x": 3}]
    with LocalBackend(workers=2) as backend:
        got = dict(backend.imap_unordered(f"{HERE}:echo", jobs))
        assert {i: r["value"] for i, r in got.items()} == {0: 2, 1: 4, 2: 6}
        crashed = dict(backend.imap_unordered(f"{HERE}:crash", [{"x": 0}]))
        assert "worker process died (exit code 3)" in crashed[0].reason
        slow = dict(backend.imap_unordered(f"{HERE}:sleepy", [{"sleep": 30, "deadline_s": 0.5}, {"sleep": 0.0}]))
        assert "deadline" in slow[0].reason and slow[1] == {"slept": 0.0}
        # The pool recovered: replacement workers still answer.
        again = dict(backend.imap_unordered(f"{HERE}:echo", [{"x": 5}]))
        assert again[0]["value"] == 10
        raised = dict(backend.imap_unordered(f"{HERE}:echo", [{}]))
        assert "KeyError" in raised[0].reason


def test_backend_arguments_are_checked():
    with pytest.raises(ValueError, match="at least 1"):
        LocalBackend(workers=0)
    with pytest.raises(ValueError, match="--scheduler"):
        make_backend("dask", 2, None)
    with pytest.raises(ValueError, match="cannot reach"):
        DaskBackend("tcp://127.0.0.1:9", connect_timeout_s=1.0)


@pytest.mark.slow
def test_dask_cluster_gives_the_same_rows_as_local(tmp_path):
    distributed = pytest.importorskip("distributed")
    folder = tmp_path / "ds"
    write_native(folder, [make_random_instance(size=8, seed=s).replace(name=f"tiny-{s}") for s in range(3)])
    config = GridConfig(dataset=str(folder), solvers=(), initializers=(), budgets=(0.1, 0.2), seeds=(1,))
    names = dict(solver_names=["pyvrp"], initializer_names=["random", "nn"], progress=False, say=lambda m: None)
    with LocalBackend(workers=1) as backend:
        run_grid(config, tmp_path / "local.parquet", backend, **names)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        DaskBackend(cluster.scheduler_address) as backend,
    ):
        assert backend.workers == 2
        report = run_grid(config, tmp_path / "dask.parquet", backend, **names)
    assert report.failed_jobs == 0 and report.rows_written == 12
    local, _ = read_results(tmp_path / "local.parquet")
    dask, _ = read_results(tmp_path / "dask.parquet")
    drop = list(TIMING_COLUMNS)
    pd.testing.assert_frame_equal(
        local.drop(columns=drop).sort_values(list(KEY_COLUMNS)).reset_index(drop=True),
        dask.drop(columns=drop).sort_values(list(KEY_COLUMNS)).reset_index(drop=True),
    )
