"""`olistvrp perf init` runs end to end on tiny sizes (figures are not asserted: benchmarks measure, tests don't)."""

from __future__ import annotations

import argparse
import json

import pytest

from olistvrp.perf import init as bench_init


def _args(tmp_path, **changes):
    parser = argparse.ArgumentParser()
    bench_init.add_arguments(parser)
    argv = ["--sizes", "20,30", "--instances", "2", "--repeats", "1", "--out", str(tmp_path)]
    for key, value in changes.items():
        argv += [f"--{key}", value]
    return parser.parse_args(argv)


def test_bench_writes_table_json_and_plot(tmp_path, capsys):
    assert bench_init.run(_args(tmp_path)) == 0
    out = capsys.readouterr().out
    assert "ms/sol" in out and "tnt" in out and "qbl" in out
    stored = json.loads((tmp_path / "bench-init.json").read_text())
    rows = stored["rows"]
    assert {(r["name"], r["n_solutions"]) for r in rows} == {
        ("random", 8),
        ("nn", 1),
        ("nn", 8),
        ("tnt", 8),
        ("qbl", 8),
        ("savings", 1),
        ("savings", 8),
        ("sweep", 8),
    }
    assert all(r["size"] in (20, 30) for r in rows)
    nn1 = [r for r in rows if (r["name"], r["n_solutions"]) == ("nn", 1)]
    assert all(r["cost_vs_nn"] == 1.0 for r in nn1)
    assert all(r["mean_cost"] is None for r in rows if r["name"] == "random")
    assert (tmp_path / "bench-init.png").stat().st_size > 0


@pytest.mark.parametrize(
    "option, value, message",
    [
        ("cases", "nn", "NAME:N_SOLUTIONS"),
        ("cases", "lhs:8", "unknown initializer"),
        ("sizes", "a,b", "--sizes"),
        ("sizes", "1", ">= 2"),
    ],
)
def test_bench_rejects_bad_options(tmp_path, option, value, message):
    with pytest.raises(ValueError, match=message):
        bench_init.run(_args(tmp_path, **{option: value}))


def test_bench_gap_to_a_pyvrp_reference(tmp_path, capsys):
    args = _args(tmp_path, cases="nn:1,savings:2,sweep:2", **{"pyvrp-s": "0.2"})
    assert bench_init.run(args) == 0
    rows = json.loads((tmp_path / "bench-init.json").read_text())["rows"]
    for row in rows:
        assert 0.0 <= row["instances_within_fleet_share"] <= 1.0
        if row["instances_within_fleet_share"]:
            # On 20-30 nodes PyVRP is near optimal: no start beats it by more than noise.
            assert row["mean_best_gap_to_pyvrp"] > -0.02
    assert "gap%" in capsys.readouterr().out
