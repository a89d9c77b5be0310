"""Statistics on hand-made result tables: bootstrap vs scipy, gaps, exclusions, win ratios."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import bootstrap

from olistvrp.evaluate import stats


def rows(records: list[tuple]) -> pd.DataFrame:
    """(instance, solver, initializer, budget, seed, feasible, cost) tuples -> a results-like table."""
    df = pd.DataFrame(records, columns=["instance", "solver", "initializer", "budget_s", "seed", "feasible", "cost"])
    df["dataset"] = "d"
    df["tags"] = "{}"
    df["cost"] = df["cost"].astype(float)
    return stats.with_methods(df)


@pytest.mark.parametrize("n, seed, confidence", [(37, 3, 0.95), (8, 0, 0.9), (200, 11, 0.95)])
def test_bootstrap_ci_agrees_with_scipy(n, seed, confidence):
    data = np.random.default_rng(100 + n).gamma(2.0, 0.01, size=n)
    mine = stats.bootstrap_ci(data, confidence=confidence, n_resamples=999, seed=seed)
    theirs = bootstrap((data,), np.mean, method="percentile", n_resamples=999, confidence_level=confidence,
                       rng=np.random.default_rng(seed)).confidence_interval
    assert mine == pytest.approx((theirs.low, theirs.high), rel=1e-12, abs=1e-15)
    assert mine[0] < data.mean() < mine[1]


def test_bootstrap_ci_degenerate_samples():
    assert np.isnan(stats.bootstrap_ci([])[0])
    assert stats.bootstrap_ci([0.25]) == (0.25, 0.25)
    assert stats.bootstrap_ci([0.1, 0.1, 0.1]) == (0.1, 0.1)
    with pytest.raises(ValueError):
        stats.bootstrap_ci(np.zeros((2, 2)))


@pytest.mark.parametrize(
    "a, b, expected",
    [
        ((True, 10), (False, np.nan), 1),  # feasible beats infeasible whatever the cost
        ((False, 5), (True, 100), -1),
        ((True, 9), (True, 10), 1),
        ((True, 11), (True, 10), -1),
        ((True, 10), (True, 10), 0),  # perfect tie
        ((False, 3), (False, 7), 0),  # both infeasible: a tie, costs ignored
    ],
)
def test_hierarchical_outcome(a, b, expected):
    assert stats.hierarchical_outcome(*a, *b) == expected


def test_win_ratio_counts_ties_and_infeasibility():
    table = rows([
        ("i1", "s", "nn", 1.0, 1, True, 10), ("i1", "s", "random", 1.0, 1, False, None),   # win (feasibility)
        ("i2", "s", "nn", 1.0, 1, True, 9), ("i2", "s", "random", 1.0, 1, True, 12),       # win (cost)
        ("i3", "s", "nn", 1.0, 1, True, 12), ("i3", "s", "random", 1.0, 1, True, 12),      # tie
        ("i4", "s", "nn", 1.0, 1, False, None), ("i4", "s", "random", 1.0, 1, False, None),  # tie
        ("i5", "s", "nn", 1.0, 1, False, None), ("i5", "s", "random", 1.0, 1, True, 20),   # loss
        ("i1", "s", "nn", 2.0, 1, True, 10), ("i1", "s", "random", 2.0, 1, True, 9),       # loss at 2 s
    ])
    out = stats.win_ratios(table, scope=("solver", "budget_s")).set_index("budget_s")
    assert out.loc[1.0, ["wins", "losses", "ties"]].tolist() == [2, 1, 2]
    assert out.loc[1.0, "win_ratio"] == pytest.approx(2 / 3)
    assert 0 <= out.loc[1.0, "ci_lo"] <= 2 / 3 <= out.loc[1.0, "ci_hi"] <= 1
    assert out.loc[2.0, ["wins", "losses", "ties", "win_ratio"]].tolist() == [0, 1, 0, 0.0]
    assert "random" not in set(out["initializer"])


def test_win_ratio_pairs_by_seed_not_across_solvers():
    table = rows([
        ("i1", "a", "nn", 1.0, 1, True, 10), ("i1", "a", "random", 1.0, 1, True, 11),
        ("i1", "a", "nn", 1.0, 2, True, 12), ("i1", "a", "random", 1.0, 2, True, 11),
        ("i1", "b", "random", 1.0, 1, True, 1),  # another solver's random start: never compared with a's
    ])
    out = stats.win_ratios(table, scope=("solver", "budget_s"))
    assert len(out) == 1 and out.iloc[0][["wins", "losses"]].tolist() == [1, 1]


def test_best_known_gap_and_external_merge():
    table = rows([
        ("i1", "s", "random", 1.0, 1, True, 110), ("i1", "s", "nn", 1.0, 1, True, 100),
        ("i1", "s", "nn", 2.0, 1, False, 50),  # infeasible costs never set the best
        ("i2", "s", "random", 1.0, 1, True, 200),
    ])
    best = stats.best_known(table)
    assert best.loc[("d", "i1")] == 100 and best.loc[("d", "i2")] == 200
    merged = stats.best_known(table, {"i2": 160.0, "other": 1.0})
    assert merged.loc[("d", "i2")] == 160 and merged.loc[("d", "i1")] == 100
    gaps = stats.add_gaps(table, merged)
    assert gaps.loc[0, "gap"] == pytest.approx(0.1)
    assert np.isnan(gaps.loc[2, "gap"])
    assert gaps.loc[3, "gap"] == pytest.approx(0.25)


def test_mean_gap_excludes_instances_where_any_method_failed():
    table = rows([
        ("i1", "s", "random", 1.0, 1, True, 110), ("i1", "s", "nn", 1.0, 1, True, 100),
        ("i2", "s", "random", 1.0, 1, True, 100), ("i2", "s", "nn", 1.0, 1, True, 120),
        ("i3", "s", "random", 1.0, 1, True, 100), ("i3", "s", "nn", 1.0, 1, False, None),  # excluded
    ])
    table = stats.add_gaps(table, stats.best_known(table))
    out = stats.mean_gaps(table, scope=("budget_s",), by=("method",)).set_index("method")
    assert out["n_instances"].tolist() == [2, 2] and out["excluded"].tolist() == [1, 1]
    assert out.loc["s+nn", "mean_gap"] == pytest.approx((0 + 0.2) / 2)
    assert out.loc["s+random", "mean_gap"] == pytest.approx((0.1 + 0) / 2)


def test_cost_reduction_and_feasibility():
    table = rows([
        ("i1", "s", "random", 1.0, 1, True, 100), ("i1", "s", "earli", 1.0, 1, True, 90),
        ("i2", "s", "random", 1.0, 1, False, None), ("i2", "s", "earli", 1.0, 1, True, 90),
    ])
    red = stats.cost_reduction(table)
    assert len(red) == 1 and red.iloc[0]["reduction"] == pytest.approx(0.1)
    feas = stats.feasibility(table, scope=("method", "budget_s")).set_index("method")
    assert feas.loc["s+random", "feasible_rate"] == 0.5 and feas.loc["s+earli", "feasible_rate"] == 1.0


def test_read_best_known_formats_and_errors(tmp_path, cvrplib_dir):
    good = tmp_path / "bk.csv"
    good.write_text("name,cost\na,10\nb,12.5\n")
    assert stats.read_best_known(good) == {"a": 10.0, "b": 12.5}
    bad = tmp_path / "bad.csv"
    bad.write_text("name,cost\na,10\nb,oops\n")
    with pytest.raises(ValueError, match=r"row 3, column 'cost'"):
        stats.read_best_known(bad)
    with pytest.raises(ValueError, match="name,cost"):
        (tmp_path / "cols.csv").write_text("x,y\n1,2\n")
        stats.read_best_known(tmp_path / "cols.csv")
    sol = stats.read_best_known(cvrplib_dir / "X-n101-k25.sol")
    assert sol == {"X-n101-k25": 27591.0}
    assert len(stats.read_best_known(cvrplib_dir)) == 3
