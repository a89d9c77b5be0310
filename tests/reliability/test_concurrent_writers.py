"""Several processes writing one results store at once lose no row."""

from __future__ import annotations

import multiprocessing

import pytest

from olistvrp.evaluation.store import KEY_COLUMNS, ResultStore, read_results
from tests.evaluation.test_store import row


def _writer(path: str, worker: int, jobs: int) -> None:
    store = ResultStore(__import__("pathlib").Path(path))
    for j in range(jobs):
        store.append([row(f"w{worker}-i{j}", budget=b) for b in (1.0, 2.0)], f"w{worker}-job{j}")
        store.save_meta({"runs": [{"worker": worker, "job": j}]})
        if j % 3 == 2:
            store.compact()  # compactions interleave with the other writers' appends
    store.compact()


def test_concurrent_appends_and_compactions_keep_every_row(tmp_path):
    out = tmp_path / "r.parquet"
    writers, jobs = 4, 12
    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_writer, args=(str(out), w, jobs)) for w in range(writers)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
    assert [p.exitcode for p in procs] == [0] * writers
    df, meta = read_results(out)
    assert len(df) == writers * jobs * 2 and not df[list(KEY_COLUMNS)].duplicated().any()
    assert len(meta["runs"]) == writers * jobs
    assert not ResultStore(out).parts.exists()
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name or "trash" in p.name]


@pytest.mark.slow
def test_two_evaluate_commands_with_different_grids_on_one_out_keep_every_row(tmp_path):
    import subprocess
    import sys

    from olistvrp.formats.native import write_native
    from tests.conftest import make_random_instance

    write_native(tmp_path / "ds", [make_random_instance(8, s) for s in range(3)])
    out = tmp_path / "r.parquet"

    def command(budgets, seeds):
        return [
            sys.executable,
            "-m",
            "olistvrp",
            "evaluate",
            "--dataset",
            str(tmp_path / "ds"),
            "--solvers",
            "pyvrp",
            "--initializers",
            "random,nn",
            "--budgets",
            budgets,
            "--seeds",
            seeds,
            "--workers",
            "1",
            "--results",
            str(out),
            "--no-progress",
        ]

    runs = [
        subprocess.Popen(command("0.1", "1,2"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE),
        subprocess.Popen(command("0.15", "3,4"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE),
    ]
    for run in runs:
        assert run.wait(120) == 0, run.stderr.read().decode()
    df, meta = read_results(out)
    assert len(df) == 2 * (3 * 2 * 2) and not df[list(KEY_COLUMNS)].duplicated().any()
    assert sorted(df["seed"].unique()) == [1, 2, 3, 4] and len(meta["runs"]) == 2
    assert not ResultStore(out).parts.exists()
