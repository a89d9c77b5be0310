"""`olistvrp bks`: checked reference solutions per instance, resumable, read by the report."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import olistvrp
from olistvrp.cli import main
from olistvrp.core.instance import check_solution
from olistvrp.evaluation.stats import read_best_known
from olistvrp.formats.cvrplib import read_cvrplib_solution
from olistvrp.formats.earli_pickle import write_pickle
from olistvrp.instances import best_known as bk
from olistvrp.instances.verify import verify_dataset


@pytest.fixture
def dataset(sample_dataset: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(sample_dataset, tmp_path / "d"))


def test_bks_writes_checked_solutions_and_resumes(dataset: Path, capsys: pytest.CaptureFixture) -> None:
    argv = ["bks", "--dataset", str(dataset), "--budget", "0.2", "--solver", "pyvrp", "--limit", "2", "--no-progress"]
    assert main(argv) == 0
    folder = dataset / bk.FOLDER
    table = bk.read_table(folder / bk.TABLE)
    instances = {i.name: i for i in olistvrp.load(dataset / "instances-test-n12.npz")}
    assert sorted(table) == sorted(instances)[:2]
    for name, entry in table.items():
        solution, cost = read_cvrplib_solution(folder / entry.sol)
        assert check_solution(instances[name], solution) == []
        assert cost == entry.cost == solution.cost(instances[name])
        assert (entry.solver, entry.budget_s, entry.source) == ("pyvrp", 0.2, "solved")
    # What the report and `evaluate --best-known` read: the table and the folder of .sol files.
    assert read_best_known(folder / bk.TABLE) == {n: float(e.cost) for n, e in table.items()}
    assert read_best_known(folder, instances) == {n: float(e.cost) for n, e in table.items()}
    # The reference results are listed in the manifest: verify vouches for them.
    assert verify_dataset(dataset).ok
    capsys.readouterr()
    assert main(argv) == 0
    assert "2 already solved with pyvrp at 0.2 s seed 0; 0 to solve" in capsys.readouterr().out
    assert bk.read_table(folder / bk.TABLE) == table


def test_a_worse_run_keeps_the_reference(tmp_path: Path, small_instance) -> None:
    from olistvrp.core.instance import Solution

    folder = tmp_path / "ref"
    folder.mkdir()
    routes = Solution(tuple((c,) for c in range(1, small_instance.size)))  # one route per customer
    good = bk.Entry(small_instance.name, 1, "hgs", 10.0, 0, "solved", "x.sol")
    (folder / bk.TABLE).write_bytes(bk.table_bytes([good]))
    assert bk.check_entry(small_instance, routes, 1) != []  # a stated cost that is not the matrix's is refused
    table = bk.improve([small_instance], folder, "pyvrp", 0.1, 0, say=lambda m: None, progress=False)
    assert table[small_instance.name] == good  # nothing beats cost 1
    assert "pyvrp,0.1,0" in (folder / "runs.csv").read_text()


def test_published_costs_by_index_by_name_and_in_order(tmp_path: Path, small_instance) -> None:
    pkl = write_pickle(tmp_path / "test_n20.pkl", [small_instance, small_instance.replace(name="b")])
    names = [i.name for i in olistvrp.load(pkl)]
    assert names == ["test_n20-0000", "test_n20-0001"]
    (tmp_path / "by_index.csv").write_text("problem,bks\n1,120.5\n0,99\n")
    assert bk.read_published(tmp_path / "by_index.csv", names) == {"test_n20-0001": 120.5, "test_n20-0000": 99.0}
    (tmp_path / "in_order.csv").write_text("best_cost\n99\n120\n")
    assert bk.read_published(tmp_path / "in_order.csv", names) == {"test_n20-0000": 99.0, "test_n20-0001": 120.0}
    (tmp_path / "by_name.csv").write_text("name,cost\ntest_n20-0001,7\n")
    assert bk.read_published(tmp_path / "by_name.csv", names) == {"test_n20-0001": 7.0}
    (tmp_path / "bad.csv").write_text("name,cost\nnope,7\n")
    with pytest.raises(ValueError, match="bad.csv: column 'name': 1 name\\(s\\) match no instance"):
        bk.read_published(tmp_path / "bad.csv", names)
    (tmp_path / "neg.csv").write_text("cost\n5\n-1\n")
    with pytest.raises(ValueError, match="neg.csv: row 3, column 'cost'"):
        bk.read_published(tmp_path / "neg.csv", names)
    (tmp_path / "nocost.csv").write_text("name,value\n")
    with pytest.raises(ValueError, match="no cost column"):
        bk.read_published(tmp_path / "nocost.csv", names)


def test_bks_on_a_published_pickle_merges_its_csv(tmp_path: Path, small_instance, capsys) -> None:
    pkl = write_pickle(tmp_path / "test_n20.pkl", [small_instance])
    (tmp_path / "bks.csv").write_text("cost\n1\n")  # unbeatable: stays the best-known cost
    assert (
        main(
            [
                "bks",
                "--dataset",
                str(pkl),
                "--split",
                "all",
                "--budget",
                "0.1",
                "--solver",
                "pyvrp",
                "--published",
                str(tmp_path / "bks.csv"),
                "--no-progress",
            ]
        )
        == 0
    )
    table = bk.read_table(tmp_path / "test_n20-best-known" / bk.TABLE)
    assert table["test_n20-0000"].source == "published" and table["test_n20-0000"].cost == 1
    assert "1 published costs" in capsys.readouterr().out


def test_evaluate_reads_the_datasets_reference_results(dataset: Path, tmp_path: Path, capsys) -> None:
    from olistvrp.evaluation.store import read_results

    assert (
        main(
            ["bks", "--dataset", str(dataset), "--budget", "0.2", "--solver", "pyvrp", "--limit", "1", "--no-progress"]
        )
        == 0
    )
    out = tmp_path / "results.parquet"
    assert (
        main(
            [
                "evaluate",
                "--dataset",
                str(dataset),
                "--solvers",
                "pyvrp",
                "--initializers",
                "random",
                "--budgets",
                "0.05",
                "--limit",
                "1",
                "--workers",
                "1",
                "--results",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    assert "best-known costs from" in capsys.readouterr().err
    df, meta = read_results(out)
    table = bk.read_table(dataset / bk.FOLDER / bk.TABLE)
    assert meta["best_known"] == {n: float(e.cost) for n, e in table.items()}
    assert set(df["dataset"]) == {verify_dataset(dataset).key}
