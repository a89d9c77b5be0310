from __future__ import annotations

import argparse
import json

import pytest

from olistvrp.perf import deepaco_heatmap as deepaco


def _row(instance, method, cost, budget=1.0, settings=None):
    return {
        "settings": settings or {},
        "instance": instance,
        "method": method,
        "budget_s": budget,
        "cost": cost,
        "trace": [[0.1, cost]] if cost else [],
        "iterations": 3,
    }


def test_summary_gaps_are_to_the_best_run_and_the_paired_difference_has_a_ci():
    rows = [
        _row("a", "learned", 100),
        _row("a", "uniform", 110),
        _row("b", "learned", 200),
        _row("b", "uniform", 200),
        _row("c", "learned", 300),
        _row("c", "uniform", 303),
        _row("c", "pyvrp", 297),
    ]
    s = deepaco.summarise(rows, seed=0)["1"]
    assert s["n_instances"] == 3
    assert s["learned"]["mean_gap_pct"] == pytest.approx((0 + 0 + 100 * (300 / 297 - 1)) / 3)
    assert s["uniform"]["mean_gap_pct"] == pytest.approx((10 + 0 + 100 * (303 / 297 - 1)) / 3)
    d = s["uniform_minus_learned_pct"]
    assert d["learned_better"] == 2 and d["ties"] == 1 and d["ci95"][0] <= d["mean"] <= d["ci95"][1]


def test_infeasible_runs_are_counted_not_averaged():
    rows = [_row("a", "learned", 100), _row("a", "uniform", None), _row("b", "learned", 50), _row("b", "uniform", 55)]
    s = deepaco.summarise(rows, seed=0)["1"]
    assert s["uniform"]["no_feasible_solution"] == 1 and s["uniform"]["mean_gap_pct"] == pytest.approx(10.0)


def test_resume_file_with_other_settings_or_garbage_is_refused(tmp_path):
    path = tmp_path / "results.jsonl"
    path.write_text(json.dumps(_row("a", "learned", 1, settings={"n": 2})) + "\n")
    assert len(deepaco._read_done(path, {"n": 2})) == 1
    with pytest.raises(ValueError, match="other settings"):
        deepaco._read_done(path, {"n": 3})
    path.write_text("{not json\n")
    with pytest.raises(ValueError, match="line 1 is not JSON"):
        deepaco._read_done(path, {"n": 2})


def test_bad_budgets_are_rejected():
    with pytest.raises(ValueError, match="--budgets"):
        deepaco._budgets("1,x")
    with pytest.raises(ValueError, match="positive"):
        deepaco._budgets("0")
    p = argparse.ArgumentParser()
    deepaco.add_arguments(p)
    assert p.parse_args([]).size == 100
