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


def _worsen_first_best_known(suite_root) -> tuple[str, int]:
    """Replace instance 0's shipped solution by a worse feasible one (two customers of a route swapped),
    re-sealed, so that a study run can lower it. Returns (its name, the worse cost)."""
    from olistvrp.core.instance import Solution
    from olistvrp.formats.cvrplib import read_cvrplib_solution, write_cvrplib_solution
    from olistvrp.instances import best_known as bk
    from olistvrp.instances.suites import load_suite, seal

    folder = suite_root / "test-roads-8"
    instance = load_suite(folder)[0]
    table = bk.read_table(folder / "best-known" / bk.TABLE)
    entry = table[instance.name]
    solution, cost = read_cvrplib_solution(folder / "best-known" / entry.sol)
    routes = [list(r) for r in solution.routes]
    longest = max(routes, key=len)
    worse = None
    for i in range(len(longest)):
        for j in range(i + 2, len(longest)):
            trial = [list(r) for r in routes]
            k = routes.index(longest)
            trial[k][i], trial[k][j] = trial[k][j], trial[k][i]
            candidate = Solution(tuple(tuple(r) for r in trial))
            if worse is None or candidate.cost(instance) > worse.cost(instance):
                worse = candidate
    assert worse is not None and worse.cost(instance) > cost
    write_cvrplib_solution(folder / "best-known" / entry.sol, worse, worse.cost(instance))
    table[instance.name] = bk.Entry(instance.name, worse.cost(instance), "pyvrp", 0.05, 0, "solved", entry.sol)
    (folder / "best-known" / bk.TABLE).write_bytes(bk.table_bytes(table.values()))
    seal(folder)
    return instance.name, worse.cost(instance)


def test_suites_improve_takes_lower_checked_study_solutions_and_reseals(suite_root, tmp_path, capsys):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from olistvrp.evaluation.store import read_results
    from olistvrp.instances import best_known as bk
    from olistvrp.instances.suites import find_suite, verify_suite
    from tests.evaluation.test_studies import write_study

    name, worse = _worsen_first_best_known(suite_root)
    study_dir = tmp_path / "study"
    study_dir.mkdir()
    write_study(study_dir, limit=2).rename(study_dir / "study.toml")
    olistvrp.evaluate(
        "test-roads-8",
        study_dir / "results.parquet",
        solvers=["pyvrp"],
        initializers=["nn", "savings"],
        budgets=(0.05, 0.1),
        seeds=(1,),
        workers=1,
        limit=2,
        progress=False,
        say=lambda _: None,
    )
    # A row with a forged cost below every real one: the check refuses it, so it cannot become a reference.
    df, _ = read_results(study_dir / "results.parquet")
    df = df.reset_index(drop=True)
    forged = int(df.index[(df["instance"] != name) & df["routes"].notna()][0])
    other = str(df.loc[forged, "instance"])
    df.loc[forged, "cost"] = 1.0
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), study_dir / "results.parquet")
    before = bk.read_table(find_suite("test-roads-8").best_known_dir / bk.TABLE)

    assert main(["suites", "improve", "--suite", "test-roads-8", "--from", str(study_dir)]) == 0
    out = capsys.readouterr().out
    # The forged row and the rows answered from its trace are left out, and named.
    assert "2 row problem(s), left out:" in out and f"row {forged} (" in out and "cost 1 != " in out

    suite = find_suite("test-roads-8")
    after = bk.read_table(suite.best_known_dir / bk.TABLE)
    assert after[name].cost < worse and after[name].source == "study"
    assert after[other].cost == before[other].cost  # the forged row did not enter
    imported = (suite.best_known_dir / bk.IMPORTS).read_text().splitlines()
    assert imported[0] == ",".join(bk.IMPORT_FIELDS)
    assert imported[1].startswith(f"{name},{after[name].cost},pyvrp,") and imported[1].endswith(",tiny")
    assert verify_suite("test-roads-8").problems == (f"{N_INSTANCES} instances, a released suite has at least 64",)
    card = (suite.folder / "README.md").read_text()
    assert "1 from study tiny (pyvrp at up to" in card and "imported.csv" in card
    assert suite.meta["best_known"]["from_studies"][0]["study"] == "tiny"

    # Nothing left to lower: a second run enters nothing and leaves the files as they are.
    sums = (suite.folder / "SHA256SUMS").read_text()
    assert main(["suites", "improve", "--suite", "test-roads-8", "--from", str(study_dir)]) == 0
    assert "0 best-known solution(s) lowered" in capsys.readouterr().out
    assert (suite.folder / "SHA256SUMS").read_text() == sums


def test_suites_improve_refuses_a_study_of_another_suite(suite_root, tmp_path, capsys):
    from tests.evaluation.test_studies import write_study

    study_dir = tmp_path / "study"
    study_dir.mkdir()
    write_study(study_dir, version="2.0").rename(study_dir / "study.toml")
    assert main(["suites", "improve", "--suite", "test-roads-8", "--from", str(study_dir)]) == 2
    assert "study.toml: the study is on test-roads-8@2.0, not test-roads-8@1.0" in capsys.readouterr().err
    assert main(["suites", "improve", "--suite", "test-roads-8", "--from", str(tmp_path)]) == 2
    assert "no study.toml: not the folder of a study run" in capsys.readouterr().err
