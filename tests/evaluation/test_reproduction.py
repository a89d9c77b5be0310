"""Does a rerun reproduce a committed result: on a committed study's report, and on two reports
written from stored results with two seeds (so the committed side has a seed-to-seed spread)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from olistvrp.core.errors import InputError
from olistvrp.evaluation import reproduction as R
from olistvrp.evaluation.store import ResultStore
from olistvrp.reporting.index import write_report
from tests.reporting.test_index import make_rows

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "docs/results-headline-sp-roads-200"  # two seeds
ONE_SEED = ROOT / "docs/results-headline-synthetic-200"


def _copy_means(tmp_path: Path) -> Path:
    out = tmp_path / "rerun"
    out.mkdir()
    shutil.copy(COMMITTED / "mean_gap.csv", out / "mean_gap.csv")
    return out


def test_a_committed_report_reproduces_itself():
    result = R.compare_reports(COMMITTED, COMMITTED)
    assert result.reproduced and result.missing.empty and result.extra.empty
    assert len(result.cells) == len(pd.read_csv(COMMITTED / "mean_gap.csv"))
    assert result.lines()[-1] == "reproduced"
    # A study run with one seed has no spread: every cell is judged against its interval, and says so.
    one_seed = R.compare_reports(ONE_SEED, ONE_SEED)
    assert one_seed.reproduced and set(one_seed.cells["basis"]) == {R.INTERVAL}


def test_a_moved_mean_and_a_missing_row_are_named(tmp_path):
    rerun = _copy_means(tmp_path)
    table = pd.read_csv(rerun / "mean_gap.csv")
    hit = (table["method"] == "pyvrp+savings") & (table["budget_s"] == 1.0)
    table.loc[hit, "mean_gap"] += 0.05  # 5 points: outside its seed spread and its interval
    dropped = (table["method"] == "hgs+earli") & (table["budget_s"] == 2.0)
    table[~dropped].to_csv(rerun / "mean_gap.csv", index=False)
    result = R.compare_reports(COMMITTED, rerun)
    assert not result.reproduced
    text = "\n".join(result.lines())
    assert "outside: sp-roads-200@1.0 N-1=199 pyvrp+savings at 1 s" in text
    assert "missing from the rerun: sp-roads-200@1.0 N-1=199 hgs+earli at 2 s" in text
    assert text.count("outside:") == 1 and "difference +5.00 points" in text
    done = subprocess.run(
        [sys.executable, "-m", "olistvrp", "study", "compare", str(COMMITTED), str(rerun)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 1 and "NOT reproduced" in done.stdout


def test_a_bad_value_is_named_by_line_and_column(tmp_path):
    rerun = _copy_means(tmp_path)
    lines = (rerun / "mean_gap.csv").read_text().splitlines()
    fields = lines[3].split(",")
    fields[5] = "lots"
    lines[3] = ",".join(fields)
    (rerun / "mean_gap.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"mean_gap.csv: line 4, column 'mean_gap'"):
        R.compare_reports(COMMITTED, rerun)
    with pytest.raises(ValueError, match="tolerance must be positive"):
        R.compare_reports(COMMITTED, COMMITTED, tolerance=0)


def test_the_default_tolerance_is_family_wise_over_the_cells():
    # A true reproduction passes every cell 95 % of the time: Bonferroni over the table's cells.
    assert [round(R.family_tolerance(m), 2) for m in (1, 12, 24, 100)] == [1.96, 2.87, 3.08, 3.48]


def _store(path: Path, rows: list[dict], meta: dict) -> Path:
    store = ResultStore(path)
    store.append(rows, "x")
    store.save_meta({"instances": meta["instances"]})
    store.compact()
    return path


def test_with_two_seeds_means_are_judged_against_the_seed_spread(tmp_path):
    base, meta = make_rows(np.random.default_rng(1))
    base = [r for r in base if r["dataset"] == "sp" and r["size"] == 21 and r["tags"] == "{}"]
    rng = np.random.default_rng(7)
    two_seeds = []
    for r in base:
        for seed in (1, 2):
            moved = dict(r, seed=seed)
            if moved["cost"] is not None and seed == 2:
                moved["cost"] = int(moved["cost"] * (1 + 0.01 * rng.random()))
            two_seeds.append(moved)
    write_report(_store(tmp_path / "a.parquet", two_seeds, meta), tmp_path / "a", say=lambda m: None)
    spread = pd.read_csv(tmp_path / "a" / "seed_spread.csv")
    assert not spread.empty and (spread["n_seeds"] == 2).all() and (spread["sd"] > 0).any()
    index = (tmp_path / "a" / "index.md").read_text()
    assert "## Seed-to-seed spread of the mean gap (points)" in index
    # Each cell gives the seed means' spread, then the instances', in points.
    first = spread.iloc[0]
    cell = f"{100 * first['sd']:.2f} / {100 * first['instance_sd']:.2f} ({100 * first['lowest']:.2f} to"
    assert cell in index.split("## Seed-to-seed spread")[1]

    # A rerun whose seed-2 costs are one tenth of a per cent higher: within 2 sd of a 1 % spread.
    rerun = [dict(r, cost=int(r["cost"] * 1.001)) if r["cost"] is not None and r["seed"] == 2 else r for r in two_seeds]
    write_report(_store(tmp_path / "b.parquet", rerun, meta), tmp_path / "b", say=lambda m: None)
    near = R.compare_reports(tmp_path / "a", tmp_path / "b")
    judged = near.cells[near.cells["basis"].str.contains("family-wise")]
    assert len(judged) == len(spread)
    k = R.family_tolerance(len(spread))
    # One seed's spread is a cell's own or the one from its instances, whichever is larger; with two seeds on
    # each side the difference of the means has that standard error (sqrt(1/2 + 1/2) = 1).
    spread_key = spread.set_index(R.KEY)[["sd", "instance_sd"]].max(axis=1)
    cells = near.cells.set_index(R.KEY)
    assert cells.loc[spread_key.index, "allowed"].to_numpy() == pytest.approx(k * spread_key.to_numpy())
    assert (spread["instance_sd"] > 0).all()
    assert near.reproduced, near.lines()
    assert f"{len(spread)} of {len(spread)} within 2 x (about 95 % expected by chance)" in near.lines()[0]
    # Against a rerun of one seed, the rerun's mean is noisier: the standard error is sqrt(1/2 + 1) times it.
    (means, committed_spread), (rerun_means, _) = R.read_report(tmp_path / "a"), R.read_report(tmp_path / "b")
    one = R.compare_means(means, rerun_means, committed_spread, None)
    ratio = one.cells.set_index(R.KEY).loc[spread_key.index, "se"] / spread_key
    assert ratio.to_numpy() == pytest.approx(np.sqrt(1.5))
    # An explicit tolerance is per cell, as stated.
    strict = R.compare_reports(tmp_path / "a", tmp_path / "b", tolerance=0.01)
    assert "0.01 x the seed spread's standard error" in strict.lines()[0] and not strict.reproduced
    (closest,) = [line for line in near.lines() if line.startswith("closest: ")]
    used = (near.cells["difference"].abs() / near.cells["allowed"]).max()
    assert closest.endswith(f", {used:.2f} of it")

    # One method 5 % worse on every instance and seed: far outside its spread.
    worse = [
        dict(r, cost=int(r["cost"] * 1.05)) if r["cost"] is not None and r["initializer"] == "nn" else r
        for r in two_seeds
    ]
    write_report(_store(tmp_path / "c.parquet", worse, meta), tmp_path / "c", say=lambda m: None)
    far = R.compare_reports(tmp_path / "a", tmp_path / "c")
    outside = far.cells[~far.cells["within"]]
    assert not far.reproduced and set(outside["method"]) >= {"pyvrp+nn"}
