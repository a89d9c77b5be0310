"""`olistvrp suites`, `verify SUITE`, `export SUITE`, `evaluate --suite` and `bks SUITE` on a real pool suite."""

from __future__ import annotations

import pickle

import pandas as pd
import pytest

import olistvrp
from olistvrp.cli import main
from tests.instances._suites import N_INSTANCES, make_suite


@pytest.fixture()
def suite_root(tmp_path, monkeypatch):
    monkeypatch.setenv("OLISTVRP_SUITES", str(tmp_path / "suites"))
    make_suite(tmp_path / "suites")
    return tmp_path / "suites"


def test_suites_lists_name_version_size_and_overlap(suite_root, capsys):
    assert main(["suites"]) == 0
    out = capsys.readouterr().out
    line = next(row for row in out.splitlines() if row.startswith("test-roads-8"))
    assert "1.0" in line and " 8 " in line and "pool" in line and "%" in line and "0.05 s" in line


def test_verify_a_suite_by_name(suite_root, capsys):
    # The fixture holds fewer than 64 instances: the one problem verify reports.
    assert main(["verify", "--dataset", "test-roads-8"]) == 1
    out = capsys.readouterr().out
    assert "at least 64" in out and f"{N_INSTANCES} best-known solutions checked" in out


def test_export_a_suite_as_vrplib_and_earli_pickle(suite_root, tmp_path):
    assert main(["export", "--format", "vrplib", "--dataset", "test-roads-8", "--out", str(tmp_path / "vrp")]) == 0
    files = sorted((tmp_path / "vrp").glob("*.vrp"))
    assert len(files) == N_INSTANCES
    suite = olistvrp.load("test-roads-8")
    (back,) = olistvrp.load(files[0])
    assert (back.cost == suite[0].cost).all() and (back.demand == suite[0].demand).all()
    assert main(["export", "--format", "pickle", "--dataset", "test-roads-8", "--out", str(tmp_path / "pkl")]) == 0
    (path,) = (tmp_path / "pkl").glob("*.pkl")
    with path.open("rb") as handle:
        assert isinstance(pickle.load(handle), dict)
    assert [(i.cost == j.cost).all() for i, j in zip(olistvrp.load(path), suite, strict=True)] == [True] * N_INSTANCES


def test_evaluate_by_suite_name_rows_name_the_version(suite_root, tmp_path):
    out = tmp_path / "r.parquet"
    code = main(
        [
            "evaluate",
            "--suite",
            "test-roads-8",
            "--solvers",
            "pyvrp",
            "--initializers",
            "nn",
            "--budgets",
            "0.05",
            "--limit",
            "2",
            "--workers",
            "1",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    df = pd.read_parquet(out)
    assert set(df["dataset"]) == {"test-roads-8@1.0"} and len(df) == 2


def test_bks_on_a_suite_writes_into_its_folder_keeping_the_lower_cost(suite_root):
    table = suite_root / "test-roads-8" / "best-known" / "best-known.csv"
    before = pd.read_csv(table).set_index("name")["cost"]
    assert (
        main(
            [
                "bks",
                "--dataset",
                "test-roads-8",
                "--solver",
                "pyvrp",
                "--budget",
                "0.1",
                "--limit",
                "2",
                "--no-progress",
            ]
        )
        == 0
    )
    after = pd.read_csv(table).set_index("name")["cost"]
    assert (after <= before).all()
    runs = pd.read_csv(suite_root / "test-roads-8" / "best-known" / "runs.csv")
    assert set(runs["budget_s"]) == {0.05, 0.1}
