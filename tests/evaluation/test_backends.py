"""Backends: local worker isolation (a dying or overrunning job fails alone), workers that ignore Ctrl-C and
leave at once when their pipe closes, warm-up with only the grid's modules, and a real two-worker Dask
LocalCluster on loopback giving the same rows as the local pool, in batched tasks."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

import pandas as pd
import pytest

from olistvrp.evaluation.backends import DaskBackend, JobFailed, LocalBackend, batch_size, make_backend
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


def interrupted(job: dict) -> dict:
    os.kill(os.getpid(), signal.SIGINT)  # as a terminal's Ctrl-C reaches every process of the group
    time.sleep(0.2)
    return {"pid": os.getpid()}


def unpicklable(job: dict) -> object:
    return threading.Lock()


def loaded(job: dict) -> list[str]:
    return sorted(sys.modules)


def models_loaded(job: dict) -> int:
    from olistvrp.models.earli import infer

    return infer._policy.cache_info().currsize


def task_key(job: dict) -> str:
    from distributed.worker import thread_state

    return thread_state.key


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


def test_a_worker_leaves_at_once_when_its_pipe_closes_mid_job():
    backend = LocalBackend(workers=1, stop_timeout_s=60)
    jobs = iter(backend.imap_unordered(f"{HERE}:sleepy", [{"sleep": 0.0}, {"sleep": 600}]))
    next(jobs)  # the first answer came: the worker is now in the 600 s job
    worker = backend._pool[0].process
    backend.close()  # closes the pipe; the worker must not finish (or wait out) its job
    assert worker.exitcode == 0  # it left by itself: not killed (-9) after the stop timeout


def test_workers_ignore_sigint_and_an_unsendable_result_fails_alone():
    with LocalBackend(workers=1) as backend:
        got = dict(backend.imap_unordered(f"{HERE}:interrupted", [{}]))
        assert "pid" in got[0], got  # the job finished: Ctrl-C is the driver's to handle
        bad = dict(backend.imap_unordered(f"{HERE}:unpicklable", [{}]))
        assert isinstance(bad[0], JobFailed) and "cannot be sent" in bad[0].reason
        assert dict(backend.imap_unordered(f"{HERE}:echo", [{"x": 4}]))[0]["value"] == 8  # the same worker lives
        assert len(backend._pool) == 1 and backend._pool[0].process.is_alive()


def test_prepare_starts_the_workers_and_warms_them_before_the_first_job():
    with LocalBackend(workers=2) as backend:
        backend.prepare(jobs=1)
        assert len(backend._pool) == 1  # never more workers than jobs
        backend.prepare([("importlib:import_module", {"name": "json.tool"})])
        modules = dict(backend.imap_unordered(f"{HERE}:loaded", [{}]))[0]
        assert "json.tool" in modules and "torch" not in modules
    facts = backend.machine_facts()  # what the stored results record: the workers' thread settings
    assert facts["omp_num_threads"] == "1" and facts["torch_threads"] in (1, None)


@pytest.mark.slow
def test_an_earli_grid_has_its_checkpoint_loaded_before_the_first_job():
    pytest.importorskip("torch")
    from olistvrp.evaluation import warm

    instance = make_random_instance(size=20, seed=0)
    calls = warm.plan(["pyvrp"], ["nn", "earli"], [instance, make_random_instance(size=20, seed=1)])
    modules = [kwargs["module"] for _, kwargs in calls]
    assert modules == ["olistvrp.solvers.pyvrp_adapter", "olistvrp.initializers.nearest", "olistvrp.models.earli.infer"]
    assert [len(kwargs["kwargs"].get("instances", ())) for _, kwargs in calls] == [0, 0, 1]  # one per size and kind
    with LocalBackend(workers=1) as backend:
        backend.prepare(calls)
        assert dict(backend.imap_unordered(f"{HERE}:models_loaded", [{}]))[0] == 1


def test_batch_sizes_shrink_to_single_jobs():
    sizes, left = [], 48
    while left:
        sizes.append(batch_size(left, 2))
        left -= sizes[-1]
    assert sizes[0] == 12 and sizes[-1] == 1 and sizes == sorted(sizes, reverse=True) and len(sizes) < 48 // 2
    assert batch_size(20, 2, job_s=1.0) == 5  # long jobs: as above
    assert batch_size(20, 2, job_s=0.001) == 20  # millisecond jobs: one task for all, not a round trip each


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
        keys = [r for _, r in backend.imap_unordered(f"{HERE}:task_key", [{} for _ in range(20)])]
    assert report.failed_jobs == 0 and report.rows_written == 12
    assert len(keys) == 20 and len(set(keys)) < 20  # batched: fewer tasks than jobs
    local, _ = read_results(tmp_path / "local.parquet")
    dask, _ = read_results(tmp_path / "dask.parquet")
    drop = list(TIMING_COLUMNS)
    pd.testing.assert_frame_equal(
        local.drop(columns=drop).sort_values(list(KEY_COLUMNS)).reset_index(drop=True),
        dask.drop(columns=drop).sort_values(list(KEY_COLUMNS)).reset_index(drop=True),
    )
