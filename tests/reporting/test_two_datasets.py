"""Done-when for the paper-ready report: a real short evaluation of two datasets
(different sizes) into one results file, then the report: per-dataset tables,
a primal-integral table, the machine, vector figures, and no "nan" cell."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from olistvrp.core.machine import cpu_model
from olistvrp.evaluation.store import read_results
from olistvrp.formats.native import write_native
from olistvrp.reporting.index import md_escape, write_report
from tests.conftest import make_random_instance

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def two_datasets(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("two")
    out = root / "results.parquet"
    for name, size in (("small", 8), ("large", 12)):
        folder = root / name
        write_native(folder, [make_random_instance(size=size, seed=s).replace(name=f"{name}-{s}") for s in range(3)])
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "olistvrp",
                "evaluate",
                "--dataset",
                str(folder),
                "--solvers",
                "pyvrp",
                "--initializers",
                "random,nn",
                "--budgets",
                "0.2,0.4",
                "--seeds",
                "1,2",
                "--workers",
                "1",
                "--results",
                str(out),
                "--no-progress",
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=240,
        )
        assert done.returncode == 0, done.stderr
    return out


def test_report_over_two_datasets_in_one_results_file(two_datasets, tmp_path):
    df, meta = read_results(two_datasets)
    assert df["dataset"].nunique() == 2 and len(df) == 2 * 3 * 2 * 2 * 2
    assert all(run["machine"]["usable_cores"] >= 1 for run in meta["runs"])  # stored by the evaluation
    out = tmp_path / "report"
    made = write_report(two_datasets, out, say=lambda m: None)
    index = (out / "index.md").read_text()

    # per-dataset tables: each (dataset, size) its own heading and rows, in every table
    for dataset, customers in (("small", 7), ("large", 11)):
        heading = f"**{md_escape(f'{two_datasets.parent / dataset}, N-1 = {customers} customers')}**"
        # mean gap, seed spread (two seeds), primal integral, win ratio, feasibility
        assert index.count(heading) == 5, heading
    for name in ("mean_gap", "seed_spread", "primal_integral", "win_ratio", "feasibility"):
        table = pd.read_csv(out / f"{name}.csv")
        assert {"dataset", "customers"} <= set(table.columns)
        assert table.groupby(["dataset", "customers"]).ngroups == 2, name
    # the primal integral per method and budget, between 0 (best known at once) and 10 (nothing found)
    pi = pd.read_csv(out / "primal_integral.csv")
    assert len(pi) == 2 * 2 * 2 and pi["mean_primal_integral"].between(0, 10).all()
    assert "## Primal integral (DIMACS)" in index
    # the machine
    assert "## Machine" in index and md_escape(cpu_model()) in index and "cores, load" in index
    # vector figures beside every PNG
    drawn = [path for path in made.values() if isinstance(path, Path)]
    assert len(drawn) >= 4
    for png in drawn:
        assert png.with_suffix(".pdf").read_bytes().startswith(b"%PDF")
        assert b"<svg" in png.with_suffix(".svg").read_bytes()
    # no "nan" cell and no interval from a single value or without spread
    for text in [index] + [(out / f"{name}.csv").read_text() for name in ("mean_gap", "win_ratio", "feasibility")]:
        cells = [c.strip() for line in text.splitlines() if line.startswith("|") for c in line.split("|")]
        assert "nan" not in [c.lower() for c in cells]
    assert not re.search(r"(\d+\.\d+) \[\1, \1\]", index)
