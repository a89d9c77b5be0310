"""Bad options and bad paths end in one line naming the value or file, exit status 2, no traceback."""

from __future__ import annotations

import pytest

from olistvrp.cli import main
from olistvrp.formats.native import write_native
from tests.conftest import make_random_instance


def _run(capsys, argv):
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse's own exit for a rejected option
        code = stop.code
    err = capsys.readouterr().err.strip().splitlines()
    return code, err[-1] if err else ""


@pytest.mark.parametrize(
    "option,value,says",
    [
        ("--center", "100,0", "LAT must be in [-90, 90]"),
        ("--center", "nan,-46.6", "LAT must be in [-90, 90]"),
        ("--center", "-23.5", "expected LAT,LNG"),
        ("--box-km", "inf", "finite length in km"),
        ("--box-km", "nan", "finite length in km"),
        ("--box-km", "-3", "finite length in km"),
        ("--seed", "-1", "non-negative integer"),
    ],
)
def test_build_values_are_checked(tmp_path, capsys, option, value, says):
    code, last = _run(capsys, ["build", option, value, "--out", str(tmp_path / "b"), "--stage", "pools"])
    assert code == 2 and f"argument {option}" in last and says in last
    assert not (tmp_path / "b").exists()


@pytest.fixture
def dataset(tmp_path):
    write_native(tmp_path / "ds", [make_random_instance(8, 0)])
    return tmp_path / "ds"


@pytest.mark.parametrize(
    "option,value,says",
    [
        ("--budgets", "inf", "must be finite"),
        ("--budgets", "1,nan", "must be finite"),
        ("--seeds", "-1", "non-negative integer"),
    ],
)
def test_evaluate_values_are_checked_before_any_journal(tmp_path, capsys, dataset, option, value, says):
    out = tmp_path / "r.parquet"
    code, last = _run(
        capsys,
        [
            "evaluate",
            "--dataset",
            str(dataset),
            "--solvers",
            "pyvrp",
            "--initializers",
            "random",
            option,
            value,
            "--results",
            str(out),
            "--no-progress",
        ],
    )
    assert code == 2 and says in last
    assert not list(tmp_path.glob("r.parquet*"))


def test_out_paths_that_cannot_be_written_name_the_path(tmp_path, capsys, dataset):
    afile = tmp_path / "afile"
    afile.write_text("x")
    code, last = _run(capsys, ["export", "--format", "vrplib", "--dataset", str(dataset), "--out", str(afile)])
    assert code == 2 and last == f"olistvrp export: error: {afile}: exists and is not a folder"
    code, last = _run(capsys, ["export", "--format", "vrplib", "--dataset", str(dataset), "--out", str(afile / "sub")])
    assert code == 2 and "a part of this path is a file, not a folder" in last
    code, last = _run(
        capsys,
        [
            "evaluate",
            "--dataset",
            str(dataset),
            "--solvers",
            "pyvrp",
            "--initializers",
            "random",
            "--budgets",
            "0.1",
            "--results",
            str(tmp_path),
            "--no-progress",
        ],
    )
    assert code == 2 and "is a folder; give the results file" in last
