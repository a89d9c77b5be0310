"""Statistics on hand-made result tables: bootstrap vs scipy, gaps, exclusions, win ratios."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.stats import bootstrap

from olistvrp.core.instance import solution_cost
from olistvrp.evaluation import stats
from olistvrp.evaluation.store import read_results
from tests.conftest import make_random_instance

ROOT = Path(__file__).resolve().parents[2]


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
    theirs = bootstrap(
        (data,),
        np.mean,
        method="percentile",
        n_resamples=999,
        confidence_level=confidence,
        rng=np.random.default_rng(seed),
    ).confidence_interval
    assert mine == pytest.approx((theirs.low, theirs.high), rel=1e-12, abs=1e-15)
    assert mine[0] < data.mean() < mine[1]


def test_bootstrap_ci_degenerate_samples():
    assert np.isnan(stats.bootstrap_ci([])[0])
    # No interval from a single value: it would print as "25.0 [25.0, 25.0]".
    assert all(np.isnan(stats.bootstrap_ci([0.25])))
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
    table = rows(
        [
            ("i1", "s", "nn", 1.0, 1, True, 10),
            ("i1", "s", "random", 1.0, 1, False, None),  # win (feasibility)
            ("i2", "s", "nn", 1.0, 1, True, 9),
            ("i2", "s", "random", 1.0, 1, True, 12),  # win (cost)
            ("i3", "s", "nn", 1.0, 1, True, 12),
            ("i3", "s", "random", 1.0, 1, True, 12),  # tie
            ("i4", "s", "nn", 1.0, 1, False, None),
            ("i4", "s", "random", 1.0, 1, False, None),  # tie
            ("i5", "s", "nn", 1.0, 1, False, None),
            ("i5", "s", "random", 1.0, 1, True, 20),  # loss
            ("i1", "s", "nn", 2.0, 1, True, 10),
            ("i1", "s", "random", 2.0, 1, True, 9),  # loss at 2 s
        ]
    )
    out = stats.win_ratios(table, scope=("solver", "budget_s")).set_index("budget_s")
    assert out.loc[1.0, ["wins", "losses", "ties"]].tolist() == [2, 1, 2]
    assert out.loc[1.0, "win_ratio"] == pytest.approx(2 / 3)
    assert 0 <= out.loc[1.0, "ci_lo"] <= 2 / 3 <= out.loc[1.0, "ci_hi"] <= 1
    assert out.loc[2.0, ["wins", "losses", "ties", "win_ratio"]].tolist() == [0, 1, 0, 0.0]
    assert "random" not in set(out["initializer"])


def test_win_ratio_pairs_by_seed_not_across_solvers():
    table = rows(
        [
            ("i1", "a", "nn", 1.0, 1, True, 10),
            ("i1", "a", "random", 1.0, 1, True, 11),
            ("i1", "a", "nn", 1.0, 2, True, 12),
            ("i1", "a", "random", 1.0, 2, True, 11),
            ("i1", "b", "random", 1.0, 1, True, 1),  # another solver's random start: never compared with a's
        ]
    )
    out = stats.win_ratios(table, scope=("solver", "budget_s"))
    assert len(out) == 1 and out.iloc[0][["wins", "losses"]].tolist() == [1, 1]


def test_best_known_gap_and_external_merge():
    table = rows(
        [
            ("i1", "s", "random", 1.0, 1, True, 110),
            ("i1", "s", "nn", 1.0, 1, True, 100),
            ("i1", "s", "nn", 2.0, 1, False, 50),  # infeasible costs never set the best
            ("i2", "s", "random", 1.0, 1, True, 200),
        ]
    )
    best = stats.best_known(table)
    assert best.loc[("d", "i1")] == 100 and best.loc[("d", "i2")] == 200
    merged = stats.best_known(table, {"i2": 160.0, "other": 1.0})
    assert merged.loc[("d", "i2")] == 160 and merged.loc[("d", "i1")] == 100
    gaps = stats.add_gaps(table, merged)
    assert gaps.loc[0, "gap"] == pytest.approx(0.1)
    assert np.isnan(gaps.loc[2, "gap"])
    assert gaps.loc[3, "gap"] == pytest.approx(0.25)


def test_mean_gap_excludes_instances_where_any_method_failed():
    table = rows(
        [
            ("i1", "s", "random", 1.0, 1, True, 110),
            ("i1", "s", "nn", 1.0, 1, True, 100),
            ("i2", "s", "random", 1.0, 1, True, 100),
            ("i2", "s", "nn", 1.0, 1, True, 120),
            ("i3", "s", "random", 1.0, 1, True, 100),
            ("i3", "s", "nn", 1.0, 1, False, None),  # excluded
        ]
    )
    table = stats.add_gaps(table, stats.best_known(table))
    out = stats.mean_gaps(table, scope=("budget_s",), by=("method",)).set_index("method")
    assert out["n_instances"].tolist() == [2, 2] and out["excluded"].tolist() == [1, 1]
    assert out.loc["s+nn", "mean_gap"] == pytest.approx((0 + 0.2) / 2)
    assert out.loc["s+random", "mean_gap"] == pytest.approx((0.1 + 0) / 2)


def test_seed_spread_is_the_spread_of_per_seed_means_over_the_common_instances():
    table = rows(
        [
            ("i1", "s", "nn", 1.0, 1, True, 100),
            ("i1", "s", "nn", 1.0, 2, True, 110),
            ("i2", "s", "nn", 1.0, 1, True, 120),
            ("i2", "s", "nn", 1.0, 2, True, 100),
            ("i1", "s", "random", 1.0, 1, True, 130),
            ("i1", "s", "random", 1.0, 2, True, 100),
            ("i2", "s", "random", 1.0, 1, True, 100),
            ("i2", "s", "random", 1.0, 2, True, 100),
            ("i3", "s", "nn", 1.0, 1, True, 100),
            ("i3", "s", "nn", 1.0, 2, True, 100),
            ("i3", "s", "random", 1.0, 1, True, 100),
            ("i3", "s", "random", 1.0, 2, False, None),  # i3 leaves the common set for both methods
            ("i1", "s", "nn", 2.0, 1, True, 100),  # one seed at 2 s: no spread row
        ]
    )
    table = stats.add_gaps(table, stats.best_known(table))
    out = stats.seed_spread(table, scope=("budget_s",), by=("method",)).set_index("method")
    assert out["budget_s"].tolist() == [1.0, 1.0] and out["n_instances"].tolist() == [2, 2]
    # nn: seed 1 gaps (0, 0.2) -> 0.1, seed 2 gaps (0.1, 0) -> 0.05
    assert out.loc["s+nn", "seeds"] == "1 2" and out.loc["s+nn", "seed_means"] == "0.1 0.05"
    assert out.loc["s+nn", "sd"] == pytest.approx(np.std([0.1, 0.05], ddof=1))
    assert (out.loc["s+nn", "lowest"], out.loc["s+nn", "highest"]) == pytest.approx((0.05, 0.1))
    assert out.loc["s+random", "seed_means"] == "0.15 0"  # seed 1 (0.3, 0), seed 2 (0, 0)
    pooled = np.sqrt((np.var([0.1, 0.05], ddof=1) + np.var([0.15, 0.0], ddof=1)) / 2)
    assert out["pooled_sd"].tolist() == pytest.approx([pooled, pooled])
    # From the instances: nn moved 0 -> 0.1 on i1 and 0.2 -> 0 on i2 (variances 0.005, 0.02), over 2 instances.
    assert out.loc["s+nn", "instance_sd"] == pytest.approx(np.sqrt((0.005 + 0.02) / 2 / 2))
    assert out.loc["s+random", "instance_sd"] == pytest.approx(np.sqrt((0.045 + 0.0) / 2 / 2))


def test_paired_differences_pair_instances_and_compare_the_own_start_at_longer_budgets():
    table = rows(
        [
            ("i1", "s", "earli", 1.0, 1, True, 100),
            ("i1", "s", "nn", 1.0, 1, True, 110),
            ("i2", "s", "earli", 1.0, 1, True, 105),
            ("i2", "s", "nn", 1.0, 1, True, 100),
            ("i3", "s", "earli", 1.0, 1, True, 100),
            ("i3", "s", "nn", 1.0, 1, False, None),  # unpaired: dropped
            ("i1", "s", "none", 1.0, 1, True, 120),
            ("i2", "s", "none", 1.0, 1, True, 120),
            ("i3", "s", "none", 1.0, 1, True, 120),
            ("i1", "s", "none", 2.0, 1, True, 100),
            ("i2", "s", "none", 2.0, 1, True, 100),
            ("i3", "s", "none", 2.0, 1, True, 100),
            ("i1", "s", "nn", 2.0, 1, True, 100),
            ("i2", "s", "nn", 2.0, 1, True, 100),  # a longer nn run: not compared
        ]
    )
    table = stats.add_gaps(table, stats.best_known(table))  # best 100 on every instance
    out = stats.paired_differences(table, "earli", scope=("solver",))
    pairs = {(a, b): r for a, b, r in zip(out["against"], out["against_budget_s"], out.itertuples(), strict=False)}
    assert set(pairs) == {("nn", 1.0), ("none", 1.0), ("none", 2.0)}
    nn = pairs[("nn", 1.0)]
    assert nn.n_instances == 2 and (nn.better, nn.worse, nn.level) == (1, 1, 0)
    assert nn.mean_diff == pytest.approx(((0 - 0.1) + (0.05 - 0)) / 2)
    own = pairs[("none", 1.0)]
    assert (own.better, own.worse) == (3, 0) and own.mean_diff == pytest.approx((-0.2 - 0.15 - 0.2) / 3)
    assert own.ci_lo <= own.mean_diff <= own.ci_hi < 0
    longer = pairs[("none", 2.0)]  # earli at 1 s against the solver alone at 2 s
    assert (longer.better, longer.worse, longer.level) == (0, 1, 2) and longer.mean_diff == pytest.approx(0.05 / 3)
    assert stats.paired_differences(table, "savings").empty  # no such start: nothing to compare


def test_cost_reduction_and_feasibility():
    table = rows(
        [
            ("i1", "s", "random", 1.0, 1, True, 100),
            ("i1", "s", "earli", 1.0, 1, True, 90),
            ("i2", "s", "random", 1.0, 1, False, None),
            ("i2", "s", "earli", 1.0, 1, True, 90),
        ]
    )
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
    sol = stats.read_best_known_checked(cvrplib_dir / "X-n101-k25.sol", [cvrplib_dir])
    assert sol == {"X-n101-k25": 27591.0}
    assert len(stats.read_best_known_checked(cvrplib_dir, [cvrplib_dir])) == 3


# -- best-known .sol files are checked against their instances --------------------------------


def _write_sol(path: Path, routes: list[list[int]], cost: int) -> Path:
    path.write_text(
        "".join(f"Route #{k + 1}: {' '.join(map(str, r))}\n" for k, r in enumerate(routes)) + f"Cost {cost}\n"
    )
    return path


def test_best_known_sol_is_checked_against_its_instance(tmp_path):
    inst = make_random_instance(size=8, seed=3, capacity=50).replace(name="tiny")
    routes = [[1, 2, 3], [4, 5, 6, 7]]
    true_cost = solution_cost(inst, routes)
    good = _write_sol(tmp_path / "tiny.sol", routes, true_cost)
    assert stats.read_best_known(good, {"tiny": inst}) == {"tiny": float(true_cost)}
    (tmp_path / "twice").mkdir()
    twice = _write_sol(tmp_path / "twice" / "tiny.sol", [[1, 2, 3], [3, 4, 5, 6, 7]], true_cost)
    with pytest.raises(
        ValueError, match=r"twice/tiny\.sol: not a feasible solution of tiny: customers visited more than once: \[3\]"
    ):
        stats.read_best_known(twice, {"tiny": inst})
    heavy = inst.replace(capacity=int(inst.demand[[4, 5, 6, 7]].sum()) - 1, fleet=8)
    with pytest.raises(ValueError, match=r"route 1 carries \d+ > capacity"):
        stats.read_best_known(good, {"tiny": heavy})
    (tmp_path / "low").mkdir()
    _write_sol(tmp_path / "low" / "tiny.sol", routes, true_cost - 1)
    with pytest.raises(ValueError, match=rf"states cost {true_cost - 1}, but its routes cost {true_cost} on tiny"):
        stats.read_best_known(tmp_path / "low", {"tiny": inst})
    with pytest.raises(ValueError, match="cannot be checked: the instance is not among the loaded ones"):
        stats.read_best_known(good)
    # The fleet budget is part of the best-known rule (best_known.check_entry), here as in `olistvrp bks`.
    with pytest.raises(ValueError, match="2 routes exceed the fleet budget of 1"):
        stats.read_best_known(good, {"tiny": inst.replace(fleet=1, capacity=10_000)})


def test_best_known_costs_come_only_from_verified_rows():
    df = pd.DataFrame(
        {
            "dataset": ["d"] * 3,
            "instance": ["a"] * 3,
            "feasible": [True, True, True],
            "cost": [100, 1, 90],
            "verified": [True, False, True],
        }
    )
    assert stats.best_known(df).tolist() == [90.0]  # the unverified claim of cost 1 is not a best-known cost


def test_report_refuses_an_invalid_best_known_sol(tmp_path):
    """Where gaps are measured: `olistvrp report --best-known` with a .sol that undercuts its own routes."""
    from olistvrp.formats.native import write_native
    from olistvrp.reporting.index import write_report

    inst = make_random_instance(size=8, seed=3, capacity=50).replace(name="tiny")
    dataset = tmp_path / "ds"
    write_native(dataset, [inst])
    results = _results_of(tmp_path, dataset, "tiny")
    routes = [[1, 2, 3], [4, 5, 6, 7]]
    cost = solution_cost(inst, routes)
    low = _write_sol(tmp_path / "tiny.sol", routes, cost // 2)
    with pytest.raises(ValueError, match=r"tiny\.sol: states cost"):
        write_report(results, tmp_path / "out", best_known_file=low, instances=[dataset], say=lambda m: None)
    assert not (tmp_path / "out").exists()
    _write_sol(low, routes, cost)
    write_report(results, tmp_path / "out", best_known_file=low, instances=[dataset], say=lambda m: None)
    assert (tmp_path / "out" / "index.md").exists()


def _results_of(tmp_path: Path, dataset: Path, name: str) -> Path:
    """A one-row results file on `name` of `dataset` (hand-made row, real store)."""
    from olistvrp.evaluation.store import COLUMNS, ResultStore

    row = {c: None for c in COLUMNS}
    row.update(
        dataset=str(dataset),
        instance=name,
        solver="pyvrp",
        initializer="random",
        budget_s=1.0,
        seed=1,
        tags="{}",
        city="synthetic",
        split="test",
        size=8,
        capacity=50,
        fleet=4,
        fleet_lower_bound=1,
        cost_unit="u",
        provenance="{}",
        cost=10**6,
        feasible=True,
        n_routes=2,
        verified=True,
        trace_derived=False,
        run_budget_s=1.0,
        errors="[]",
        notes="[]",
        trace="[[0.1, 1000000]]",
        versions="{}",
    )
    store = ResultStore(tmp_path / "results.parquet")
    store.append([row], "one")
    store.compact()
    return store.path


# -- results with only the random start -----------------------------------------------------------


def test_random_only_results_give_empty_comparisons_not_a_crash():
    """Used to raise "'tags' is both an index level and a column label" (cost_reduction's join)."""
    df, _ = read_results(ROOT / "docs" / "results-distortion" / "results.parquet")
    df = stats.with_methods(df[df["initializer"] == "random"])
    assert stats.cost_reduction(df).empty
    assert stats.win_ratios(df).empty
    assert stats.win_ratios(df, scope=("dataset", "tags", "solver", "budget_s")).empty
    assert len(stats.feasibility(df)) == 2


# -- anytime traces ---------------------------------------------------------------------------------


def test_primal_integral_by_hand():
    # T = 10, BKS = 100: 110 x 2 s before the first solution, 120 x 3 s, 100 x 5 s -> 1080 / 1000 -> 8 %.
    times, costs = stats.incumbent_curve(json.dumps([[2.0, 120], [5.0, 100], [4.0, 130], [11.0, 90]]), 10.0)
    assert times.tolist() == [2.0, 5.0] and costs.tolist() == [120.0, 100.0]  # 130 is no improvement, 11 s is past T
    assert stats.primal_integral(times, costs, 10.0, 100.0) == pytest.approx(8.0)
    assert stats.primal_integral(np.array([0.0]), np.array([100.0]), 10.0, 100.0) == pytest.approx(0.0)
    assert stats.primal_integral(np.array([]), np.array([]), 10.0, 100.0) == pytest.approx(10.0)
    table = pd.DataFrame(
        {
            "trace": ["[[2, 120], [5, 100]]", "[]", "[]"],
            "budget_s": [10.0] * 3,
            "best_cost": [100.0, 100.0, 100.0],
            "feasible": [True, False, True],
        }
    )
    got = stats.add_primal_integrals(table)["primal_integral"].tolist()
    assert got[:2] == pytest.approx([8.0, 10.0]) and np.isnan(got[2])  # a solution without a trace: unknown
    ttt = stats.time_to_target(table.assign(best_cost=[110.0, 100.0, 100.0]), 0.1)
    assert ttt.tolist() == [2.0, np.inf, np.inf]
