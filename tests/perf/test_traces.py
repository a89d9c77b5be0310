import argparse
import json

import pytest

from olistvrp.perf import traces


def _args(tmp_path, **kw):
    parser = argparse.ArgumentParser()
    traces.add_arguments(parser)
    args = parser.parse_args([])
    base = dict(solvers="pyvrp", sizes="30", instances=1, seeds=2, long=0.4, short="0.15", out=tmp_path)
    base.update(kw)
    for k, v in base.items():
        setattr(args, k, v)
    return args


def test_trace_bench_writes_pairs_summary_and_plot(tmp_path, capsys):
    assert traces.run(_args(tmp_path)) == 0
    data = json.loads((tmp_path / "bench-traces.json").read_text())
    assert (tmp_path / "bench-traces.png").stat().st_size > 0
    [row] = data["rows"]
    assert row["solver"] == "pyvrp" and row["budget_s"] == 0.15 and row["pairs"] == 2
    for rec in data["records"]:
        assert rec["run_verified"] and rec["long_verified"]
        assert rec["long_cost"] <= rec["trace_cost"]  # the trace is the long run's best so far
    assert "trace-run" in capsys.readouterr().out


def test_summary_compares_trace_to_runs():
    recs = [
        {"solver": "s", "budget_s": 1.0, "instance": "a", "run_cost": 100, "trace_cost": 101, "run_total_s": 1.0},
        {"solver": "s", "budget_s": 1.0, "instance": "a", "run_cost": 102, "trace_cost": 102, "run_total_s": 1.0},
        {"solver": "s", "budget_s": 1.0, "instance": "a", "run_cost": 100, "trace_cost": None, "run_total_s": 1.1},
    ]
    [row] = traces.summarise(recs)
    assert row["answered"] == 2 and row["equal_share"] == 0.5
    assert row["mean_trace_minus_run_pct"] == pytest.approx(0.5)
    assert row["max_run_total_s"] == 1.1


def test_bad_budgets_are_refused(tmp_path):
    with pytest.raises(ValueError, match="below --long"):
        traces.run(_args(tmp_path, short="0.5", long=0.4))
    with pytest.raises(ValueError, match="--short"):
        traces.run(_args(tmp_path, short="x"))
