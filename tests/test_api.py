"""The Python API: build, evaluate, report, solve, load as typed functions, on real runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import olistvrp
from olistvrp import InstanceOptions, MatrixOptions, PoolOptions
from olistvrp.evaluation.store import read_results
from olistvrp.formats.native import write_native
from tests.conftest import make_random_instance

ROOT = Path(__file__).resolve().parents[1]


def test_the_api_names_clash_with_no_module(tmp_path):
    # Every import form, in a fresh interpreter: the functions stay functions next to the packages.
    code = (
        "import olistvrp.evaluation.grid as grid, olistvrp.reporting.index, olistvrp; "
        "from olistvrp import build, evaluate, report, solve, load; "
        "import types; "
        "assert not any(isinstance(f, types.ModuleType) for f in (build, evaluate, report, solve, load)); "
        "assert olistvrp.evaluate is olistvrp.api.evaluate and olistvrp.report is olistvrp.api.report; "
        "assert olistvrp.evaluation.grid is grid; print('ok')"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_importing_olistvrp_loads_no_heavy_library(tmp_path):
    code = (
        "import sys, olistvrp; heavy = sorted({m.split('.')[0] for m in sys.modules} & "
        "{'pandas', 'pyarrow', 'torch', 'matplotlib', 'pyvrp', 'scipy'}); print(heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_stage_options_are_checked_where_they_are_made():
    with pytest.raises(ValueError, match="metric must be one of osrm, haversine, euclidean"):
        MatrixOptions(metric="manhattan")
    with pytest.raises(ValueError, match="osrm_algorithm must be one of"):
        MatrixOptions(osrm_algorithm="dijkstra")
    with pytest.raises(ValueError, match="fleet_search"):
        InstanceOptions(fleet_search="greedy")
    with pytest.raises(ValueError, match="sizes must be at least 2"):
        InstanceOptions(sizes=(1,))
    with pytest.raises(ValueError, match="three shares"):
        PoolOptions(split_fractions=(0.5, 0.5))
    with pytest.raises(ValueError, match="orders_without_items"):
        PoolOptions(orders_without_items="keep")
    with pytest.raises(ValueError, match="--orders FILE and --depots FILE go together"):
        PoolOptions(orders="my-orders.csv")
    with pytest.raises(ValueError, match="--geolocation FILE needs --locations geolocation"):
        PoolOptions(geolocation=["extra.csv"])
    assert InstanceOptions(sizes=[20, "50"]).sizes == (20, 50)
    assert InstanceOptions(n_train=3, n_val=2, n_test=1).counts == {"train": 3, "val": 2, "test": 1}
    with pytest.raises(ValueError, match="stage must be one of pools, matrices, instances, all"):
        olistvrp.build("unused", stage="everything")


@pytest.mark.realdata
@pytest.mark.slow
def test_build_runs_every_stage_in_order_and_reports_each(olist_dir, tmp_path):
    seen = []
    result = olistvrp.build(
        tmp_path / "sp",
        city="sao-paulo",
        seed=0,
        progress=False,
        pools=PoolOptions(raw_dir=olist_dir),
        matrices=MatrixOptions(metric="haversine"),
        instances=InstanceOptions(sizes=(20,), n_train=2, n_val=1, n_test=2),
        on_stage=lambda name, partial: seen.append((name, partial.instances is None)),
    )
    assert seen == [("pools", True), ("matrices", True), ("instances", False)]
    assert result.out == tmp_path / "sp" and result.city.name == "sao-paulo" and result.data.startswith("data:")
    assert result.dataset is not None and (tmp_path / "sp" / "DATASET.md").exists()
    assert result.pools_figure.exists() and set(result.pools.pools) == {"train", "val", "test"}
    assert result.matrices.section["cost_unit"] == "m"
    assert sorted((r.split, r.n) for r in result.instances) == [("test", 2), ("train", 2), ("val", 1)]
    test = olistvrp.load(tmp_path / "sp" / "instances-test-n20.npz")
    assert len(test) == 2 and all(i.size == 20 and i.split == "test" for i in test)
    # One stage again: the instances stage alone, from the pools and matrices on disk, same files.
    before = (tmp_path / "sp" / "instances-test-n20.npz").read_bytes()
    again = olistvrp.build(
        tmp_path / "sp",
        seed=0,
        stage="instances",
        progress=False,
        instances=InstanceOptions(sizes=(20,), n_train=2, n_val=1, n_test=2),
    )
    assert again.pools is None and again.matrices is None and all(r.reused for r in again.instances)
    assert (tmp_path / "sp" / "instances-test-n20.npz").read_bytes() == before


@pytest.mark.slow
def test_evaluate_report_solve_on_real_runs(tmp_path):
    instances = [make_random_instance(12, seed=s) for s in range(2)]
    dataset = write_native(tmp_path / "ds", instances)
    out = tmp_path / "results.parquet"
    messages = []
    grid = olistvrp.evaluate(
        dataset,
        out,
        solvers="pyvrp",
        initializers=["random", "nn"],
        budgets=(0.2,),
        workers=1,
        progress=False,
        tags={"run": "api"},
        say=messages.append,
    )
    assert grid.rows_written == 4 and grid.failed_jobs == 0
    df, _ = read_results(out)
    assert sorted(df["initializer"]) == ["nn", "nn", "random", "random"] and df["verified"].all()
    assert set(df["tags"]) == {'{"run":"api"}'} and any("grid:" in m for m in messages)
    # A rerun of the same grid resumes: nothing to do.
    again = olistvrp.evaluate(
        dataset,
        out,
        solvers=["pyvrp"],
        initializers="random,nn",
        budgets=[0.2],
        workers=1,
        progress=False,
        tags={"run": "api"},
        say=messages.append,
    )
    assert again.rows_written == 0 and again.rows_skipped == 4

    made = olistvrp.report(out, tmp_path / "report", say=messages.append)
    assert made.index.read_text().startswith("#") and made.figures
    assert all(path.exists() for path in made.figures.values())

    instance = olistvrp.load(dataset)[0]
    started = olistvrp.solve(instance, "pyvrp", 0.3, initializer="nn", n_init=2, seed=1)
    assert started.verified and started.init_s > 0 and started.extra["initializer"] == "nn"
    assert started.extra["n_initial_given"] >= 1
    cold = olistvrp.solve(instance, "pyvrp", 0.3, seed=1)
    assert cold.verified and cold.init_s == 0 and "initializer" not in cold.extra
    with pytest.raises(ValueError, match="unknown initializer 'lhs'"):
        olistvrp.solve(instance, "pyvrp", 0.3, initializer="lhs")
    with pytest.raises(ValueError, match="not both"):
        olistvrp.solve(instance, "pyvrp", 0.3, initializer="nn", initial_solutions=[started.solution])
