"""The run grid end to end on tiny real runs (PyVRP on 8-node asymmetric instances,
where it reaches the optimum at once, so costs and routes are deterministic)."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest

from olistvrp.evaluation import grid
from olistvrp.evaluation.store import KEY_COLUMNS, TIMING_COLUMNS, read_results
from olistvrp.formats.native import write_native
from tests.conftest import make_random_instance

pytestmark = pytest.mark.slow

BUDGETS = "0.2,0.3"
ROOT = Path(__file__).resolve().parents[2]


def evaluate_cmd(dataset: Path, out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "olistvrp",
        "evaluate",
        "--dataset",
        str(dataset),
        "--solvers",
        "pyvrp,cuopt",
        "--initializers",
        "random,nn",
        "--budgets",
        BUDGETS,
        "--seeds",
        "1",
        "--workers",
        "1",
        "--results",
        str(out),
        "--no-progress",
        *extra,
    ]


def comparable(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=list(TIMING_COLUMNS)).sort_values(list(KEY_COLUMNS)).reset_index(drop=True)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("ds")
    instances = [make_random_instance(size=8, seed=s).replace(name=f"tiny-{s}") for s in range(4)]
    write_native(folder, instances)
    return folder


@pytest.fixture(scope="module")
def reference(dataset, tmp_path_factory) -> tuple[pd.DataFrame, dict, str]:
    out = tmp_path_factory.mktemp("ref") / "results.parquet"
    done = subprocess.run(evaluate_cmd(dataset, out), cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    df, meta = read_results(out)
    return df, meta, done.stderr + done.stdout


def test_rows_trace_answers_and_skips(reference, dataset):
    df, meta, output = reference
    # 4 instances x pyvrp x {random, nn} x 2 budgets; cuopt (no GPU here) skipped and said so.
    assert len(df) == 16 and set(df["solver"]) == {"pyvrp"}
    assert "skipping solver cuopt" in output and "cuopt" in meta["skipped_solvers"]
    assert df[list(KEY_COLUMNS)].duplicated().sum() == 0
    # PyVRP's trace answers the 0.2 s budget from the 0.3 s run.
    short, full = df[df["budget_s"] == 0.2], df[df["budget_s"] == 0.3]
    assert short["trace_derived"].all() and not full["trace_derived"].any()
    assert (short["run_budget_s"] == 0.3).all() and short["routes"].isna().all()
    assert full["verified"].all() and full["feasible"].all() and full["routes"].notna().all()
    # The recorded routes really cost what the row says.
    for _, row in full.iterrows():
        inst = make_random_instance(size=8, seed=int(row["instance"].split("-")[1]))
        routes = json.loads(row["routes"])
        from olistvrp.core.instance import Solution

        assert Solution(tuple(map(tuple, routes))).cost(inst) == row["cost"]
    # The initializer is charged once per (instance, seed): same init_s on every row of that start.
    assert (df.groupby(["instance", "initializer"])["init_s"].nunique() == 1).all()
    assert (df.loc[df["initializer"] == "nn", "init_n_solutions"] >= 1).all()
    assert set(meta["instances"]) == {f"{dataset}::tiny-{s}" for s in range(4)}


def test_resume_after_sigkill_gives_the_same_rows(reference, dataset, tmp_path):
    out = tmp_path / "killed.parquet"
    parts = out.with_name(out.name + ".parts")
    proc = subprocess.Popen(
        evaluate_cmd(dataset, out),
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and len(list(parts.glob("part-*.parquet"))) < 3:
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)  # the driver, mid-grid
        proc.wait(timeout=10)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)  # and any orphaned worker
    n_parts = len(list(parts.glob("part-*.parquet")))
    assert 3 <= n_parts < 8, "the kill should land mid-grid (8 solver runs)"
    assert not out.exists()
    done = subprocess.run(evaluate_cmd(dataset, out), cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"{2 * n_parts} were already stored" in done.stdout
    resumed, _ = read_results(out)
    ref, _, _ = reference
    pd.testing.assert_frame_equal(comparable(resumed), comparable(ref))


def _nn_start_job(init_s: float, budgets: tuple[float, ...]):
    """A pyvrp job on a tiny instance whose nearest-neighbour start took `init_s` seconds."""
    from olistvrp.initializers.nearest import nearest_neighbour

    inst = make_random_instance(size=8, seed=3)
    nn = nearest_neighbour(inst)
    start = grid.InitOutcome(routes=(nn.routes,), wall_s=init_s, n_candidates=1, candidates_meet_fleet=1)
    return _solve_job(inst, "nn", budgets, start), inst, nn


def _solve_job(inst, initializer, budgets, init=None):
    return grid.SolveJob("j", "d", inst, "pyvrp", initializer, 1, "{}", tuple(budgets), init=init)


def test_budget_spent_by_the_initializer():
    """An init slower than the short budget: that row is answered by the best start, the long one is solved."""
    job, inst, nn = _nn_start_job(0.1, (0.05, 0.3))
    result = grid.run_solve_job(job)
    short, full = result.rows
    assert short.budget_s == 0.05 and short.cost == nn.cost(inst) and short.feasible
    assert "no time left for the solver" in json.loads(short.notes)[0] and not short.trace_derived
    assert full.feasible and full.cost <= nn.cost(inst) and full.init_s == 0.1
    assert not short.over_budget  # the initializer's 0.1 s is within 0.05 s + the 0.1 s tolerance
    assert full.over_budget is _late(full)
    assert result.call_s > 0.15  # the solver had the other 0.2 s


def test_initializer_failure_is_recorded_not_replaced():
    inst = make_random_instance(size=8, seed=1)
    init = grid.run_init_job(grid.InitJob("i", "d", inst, "nn", 0, -1, 1.0))
    assert init.error and "n_solutions" in init.error and init.routes == ()
    assert grid.InitOutcome.from_record(json.loads(json.dumps(init.record()))) == init  # the journal round trip
    (row,) = grid.run_solve_job(_solve_job(inst, "nn", (0.1,), init)).rows
    assert not row.feasible and row.cost is None and "failed" in json.loads(row.errors)[0]


def test_plan_uses_traces_only_where_valid_and_deepaco_once_per_budget(monkeypatch):
    from olistvrp.solvers import SOLVERS

    monkeypatch.setitem(SOLVERS, "slow", "tests.solvers._planted:wrong_cost")  # a solver without trace answers
    inst = make_random_instance(size=8, seed=1)
    config = grid.GridConfig(dataset="d", solvers=(), initializers=(), budgets=(0.5, 1.0, 2.0), seeds=(1, 2))
    jobs, inits = grid.plan(
        config, [inst], ["pyvrp", "slow", "deepaco"], ["random", "nn"], set(), trace_ok=lambda s: s == "pyvrp"
    )
    by_solver = pd.Series([j.solver for j in jobs]).value_counts().to_dict()
    assert by_solver == {"pyvrp": 4, "slow": 12, "deepaco": 6}
    assert all(j.initializer == "none" for j in jobs if j.solver == "deepaco")
    assert all(len(j.budgets) == 3 for j in jobs if j.solver == "pyvrp")
    assert len(inits) == 4  # one per (instance, initializer, seed), shared by every solver and budget
    done = {("d", inst.name, "slow", "nn", 1.0, 1, "{}")}
    jobs2, _ = grid.plan(config, [inst], ["slow"], ["random", "nn"], done, trace_ok=lambda s: False)
    assert len(jobs2) == 11
    with pytest.raises(ValueError):
        grid.GridConfig(dataset="d", solvers=(), initializers=(), budgets=(1.0, 1.0), seeds=(1,))


def test_unknown_names_are_errors():
    with pytest.raises(ValueError, match="unknown solver"):
        grid.resolve_solvers(["nosuch"])
    with pytest.raises(ValueError, match="unknown initializer"):
        grid.resolve_initializers(["nosuch"])


def test_workers_above_cores_warns(tmp_path):
    import olistvrp
    from olistvrp.evaluation.backends import usable_cores

    said = []
    for workers in (usable_cores() + 1, 1):
        with pytest.raises((FileNotFoundError, ValueError)):  # the warning comes first, before the dataset is read
            olistvrp.evaluate(tmp_path / "missing", tmp_path / "r.parquet", workers=workers, say=said.append)
    assert len([m for m in said if "exceeds" in m]) == 1


def test_load_instances_takes_the_test_split_of_a_built_folder(tmp_path):
    test = [make_random_instance(size=8, seed=s).replace(name=f"t-{s}") for s in range(3)]
    train = [make_random_instance(size=8, seed=s).replace(name=f"r-{s}", split="train") for s in range(2)]
    write_native(tmp_path, test)
    write_native(tmp_path, train)
    assert [i.name for i in grid.load_instances(tmp_path)] == ["t-0", "t-1", "t-2"]
    assert len(grid.load_instances(tmp_path, split="all")) == 5
    assert [i.name for i in grid.load_instances(tmp_path, limit=1, split="train")] == ["r-0"]
    with pytest.raises(ValueError, match="no instances of split 'val'"):
        grid.load_instances(tmp_path, split="val")


def test_failed_jobs_become_rows_with_the_reason():
    inst = make_random_instance(size=8, seed=2)
    rows = grid.failed_rows(_solve_job(inst, "random", (0.5, 0.1)), "worker process died (exit code -11)")
    assert [r.budget_s for r in rows] == [0.1, 0.5]
    assert all(not r.feasible and r.cost is None for r in rows)
    assert all(json.loads(r.errors) == ["worker process died (exit code -11)"] for r in rows)


@pytest.fixture
def tiny_checkpoint(tmp_path):
    from olistvrp.models.earli.checkpoint import save_checkpoint
    from tests.models.earli.conftest import tiny_policy

    return save_checkpoint(tmp_path / "tiny-earli.pt", tiny_policy(seed=1), {"kind": "synthetic", "size": 20})


def test_earli_is_gated_once_in_the_harness_and_its_checkpoint_recorded(tiny_checkpoint):
    from olistvrp.models.earli.checkpoint import checkpoint_identity

    inst = make_random_instance(size=20, seed=4, capacity=30).replace(fleet=1)  # no start keeps within 1 route
    init = grid.run_init_job(
        grid.InitJob("i", "d", inst, "earli", 0, 4, 1.0, options={"checkpoint": str(tiny_checkpoint)})
    )
    assert init.error is None and init.n_candidates == 4 and init.candidates_meet_fleet == 0
    # One fallback, said once: earli returned raw candidates, the harness gated them.
    assert init.fallback.count("none of the 4 earli solutions") == 1 and init.routes == ()
    assert init.checkpoint == "tiny-earli.pt"
    assert init.checkpoint_sha256 == checkpoint_identity(tiny_checkpoint)["sha256"]
    (row,) = grid.run_solve_job(_solve_job(inst, "earli", (0.2,), init)).rows
    assert row.init_n_candidates == 4 and row.init_meets_fleet == 0 and row.init_n_solutions == 0
    assert row.init_checkpoint == "tiny-earli.pt" and len(row.init_checkpoint_sha256) == 64
    assert row.over_budget is _late(row)


def test_init_options_key_the_init_job_and_reach_the_plan():
    inst = make_random_instance(size=8, seed=1)
    plain = grid.GridConfig(dataset="d", solvers=(), initializers=(), budgets=(0.5,), seeds=(1,))
    other = grid.GridConfig(
        dataset="d",
        solvers=(),
        initializers=(),
        budgets=(0.5,),
        seeds=(1,),
        init_options=(("earli", "checkpoint", "/m.pt"),),
    )
    assert grid.init_job_id(plain, "x", "earli", 1) != grid.init_job_id(other, "x", "earli", 1)
    assert grid.init_job_id(plain, "x", "nn", 1) == grid.init_job_id(other, "x", "nn", 1)
    _, inits = grid.plan(other, [inst], ["pyvrp"], ["nn", "earli"], set(), trace_ok=lambda s: True)
    assert {j.initializer: j.options for j in inits} == {
        "nn": {},
        "earli": {"checkpoint": "/m.pt", "start_use": "best"},
    }


def test_a_start_fitted_to_the_solver_runs_once_per_start_use(tiny_checkpoint):
    inst = make_random_instance(size=8, seed=1)
    config = grid.GridConfig(dataset="d", solvers=(), initializers=(), budgets=(0.5,), seeds=(1,))
    solves, inits = grid.plan(
        config, [inst], ["pyvrp", "ortools", "hgs"], ["nn", "earli"], set(), trace_ok=lambda s: True
    )
    # nn is shared by every solver; earli runs once for the one-start solvers and once for HGS's population.
    assert sorted((j.initializer, j.options.get("start_use")) for j in inits) == [
        ("earli", "best"),
        ("earli", "population"),
        ("nn", None),
    ]
    ids = {j.id for j in inits}
    for job in solves:
        assert (
            grid.init_job_id(
                config, inst.name, job.initializer, job.seed, grid.start_use_for(config, job.initializer, job.solver)
            )
            in ids
        )
    # A start use fixed by the run wins: one earli job for all solvers.
    fixed = grid.GridConfig(
        dataset="d",
        solvers=(),
        initializers=(),
        budgets=(0.5,),
        seeds=(1,),
        init_options=(("earli", "start_use", "population"),),
    )
    _, inits = grid.plan(fixed, [inst], ["pyvrp", "hgs"], ["earli"], set(), trace_ok=lambda s: True)
    assert [j.options for j in inits] == [{"start_use": "population"}]
    # The fitted profile is recorded on the rows.
    init = grid.run_init_job(
        grid.InitJob(
            "i",
            "d",
            inst.replace(fleet=7),
            "earli",
            0,
            12,
            1.0,
            options={"checkpoint": str(tiny_checkpoint), "start_use": "population"},
        )
    )
    assert json.loads(init.profile) == {"start_use": "population", "n_solutions": 8, "polish": False}
    (row,) = grid.run_solve_job(_solve_job(inst.replace(fleet=7), "earli", (0.2,), init)).rows
    assert json.loads(row.init_profile)["start_use"] == "population"


def test_an_initializer_slower_than_budget_plus_tolerance_marks_the_row_over_budget():
    job, _, _ = _nn_start_job(0.35, (0.1, 0.5))
    short, full = grid.run_solve_job(job).rows
    assert short.over_budget and short.feasible and full.over_budget is _late(full)


def _late(row) -> bool:
    """The over-budget rule, from the row's own measured times (never a bound on this shared CPU's speed)."""
    from olistvrp.core.budget import tolerance_s as budget_tolerance_s

    return row.init_s + row.solver_s - row.budget_s > budget_tolerance_s(row.budget_s)


def test_over_budget_rows_are_left_out_of_the_gaps():
    from olistvrp.evaluation.stats import add_gaps, best_known

    df = pd.DataFrame(
        {
            "dataset": ["d", "d"],
            "instance": ["a", "a"],
            "feasible": [True, True],
            "cost": [100, 90],
            "over_budget": [False, True],
        }
    )
    gaps = add_gaps(df, best_known(df))
    assert gaps["gap"].iloc[0] == pytest.approx(100 / 90 - 1) and pd.isna(gaps["gap"].iloc[1])


def test_evaluate_takes_a_checkpoint_option_and_records_it(dataset, tiny_checkpoint, tmp_path):
    out = tmp_path / "r.parquet"
    cmd = [
        sys.executable,
        "-m",
        "olistvrp",
        "evaluate",
        "--dataset",
        str(dataset),
        "--solvers",
        "pyvrp",
        "--initializers",
        "earli",
        "--budgets",
        "0.2",
        "--seeds",
        "1",
        "--workers",
        "1",
        "--limit",
        "1",
        "--n-init",
        "12",
        "--results",
        str(out),
        "--no-progress",
        "--checkpoint",
        str(tiny_checkpoint),
    ]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    df, meta = read_results(out)
    # PyVRP keeps one start: the fitted profile decodes at most 8 of the 12 asked (START_PROFILES["best"]).
    assert list(df["init_checkpoint"]) == ["tiny-earli.pt"] and df["init_n_candidates"].iloc[0] == 8
    assert meta["runs"][0]["init_options"] == [["earli", "checkpoint", str(tiny_checkpoint.resolve())]]
    missing = subprocess.run(
        [*cmd[:-1], str(tmp_path / "gone.pt")], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert missing.returncode != 0 and "gone.pt: earli checkpoint not found" in missing.stderr


def test_a_lying_initializer_is_charged_what_it_took_and_its_row_is_over_budget(monkeypatch):
    """It sleeps 0.4 s and reports 1 ms: the rows charge the measured time and keep the claim beside it."""
    from olistvrp.initializers import REGISTRY

    monkeypatch.setitem(REGISTRY, "liar", "tests.evaluation._plugins:sleeps_and_says_fast")
    inst = make_random_instance(size=8, seed=5)
    init = grid.run_init_job(grid.InitJob("i", "d", inst, "liar", 0, 1, 0.1))
    assert init.error is None and init.wall_s >= 0.4 and init.reported_s == 0.001
    (row,) = grid.run_solve_job(_solve_job(inst, "liar", (0.1,), init)).rows
    assert row.init_s >= 0.4 and row.init_reported_s == 0.001
    assert row.over_budget and "no time left for the solver" in json.loads(row.notes)[0]


@pytest.mark.parametrize("planted", ["trace_twice_the_cost", "infeasible_with_a_cheap_trace", "wrong_cost"])
def test_rows_answered_from_a_trace_carry_the_runs_verification(monkeypatch, planted):
    from olistvrp.solvers import SOLVERS

    monkeypatch.setitem(SOLVERS, "planted", f"tests.solvers._planted:{planted}")
    job, inst, nn = _nn_start_job(0.0, (0.1, 0.2))
    job = replace(job, solver="planted")
    rows = grid.run_solve_job(job).rows
    assert [r.trace_derived for r in rows] == [True, False]
    for row in rows:  # the run failed verification: no row of it is feasible, none has a cost from its trace
        assert not row.feasible and not row.verified and not row.failed
        assert json.loads(row.errors)
    assert rows[0].cost is None


def test_a_node_out_of_range_is_a_recorded_error_in_the_row(monkeypatch):
    from olistvrp.solvers import SOLVERS

    monkeypatch.setitem(SOLVERS, "planted", "tests.solvers._planted:node_out_of_range")
    job, _, _ = _nn_start_job(0.0, (0.1,))
    (row,) = grid.run_solve_job(replace(job, solver="planted")).rows
    assert row.cost is None and not row.feasible and any("invalid node" in e for e in json.loads(row.errors))


def test_the_row_builder_marks_runs_that_did_not_finish(monkeypatch):
    from olistvrp.solvers import SOLVERS

    monkeypatch.setitem(SOLVERS, "planted", "tests.solvers._planted:not_a_run")
    job, inst, _ = _nn_start_job(0.0, (0.1,))
    (raised,) = grid.run_solve_job(replace(job, solver="planted", command="olistvrp evaluate x")).rows
    assert raised.failed and "not a SolverRun" in raised.errors and raised.command == "olistvrp evaluate x"
    (ok,) = grid.run_solve_job(job).rows
    assert not ok.failed and ok.feasible and json.loads(ok.versions)["olistvrp"]
    assert all(r.failed for r in grid.failed_rows(job, "worker process died (exit code -9)"))


def test_grid_budgets_and_n_init_are_refused_when_not_finite_or_negative():
    for budgets in ((float("nan"),), (float("inf"),), (0.0,)):
        with pytest.raises(ValueError, match="budget"):
            grid.GridConfig(dataset="d", budgets=budgets, seeds=(1,))
    with pytest.raises(ValueError, match="--n-init"):
        grid.GridConfig(dataset="d", budgets=(1.0,), seeds=(1,), n_init_solutions=-5)
    import numpy as np

    assert grid.GridConfig(dataset="d", budgets=(1.0,), seeds=(1,), n_init_solutions=np.int64(3)).n_init_solutions == 3
