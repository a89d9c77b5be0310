"""The harness and start-up benchmarks run end to end on real processes and print every figure with the
load average and the references of the same run (their values are never asserted: timings are not tests)."""

from __future__ import annotations

import pytest

from olistvrp.cli import main
from olistvrp.perf.harness import timeline

pytestmark = pytest.mark.slow


def test_the_harness_benchmark_prints_the_overhead_beside_the_load(capsys):
    assert main(["perf", "harness", "--limit", "3", "--budgets", "0.1", "--size", "20"]) == 0
    out = capsys.readouterr().out
    assert "load average" in out and "3 solver runs + 3 initializer runs on 2 workers" in out
    assert "harness overhead, worker time from its first job" in out and "start-up included" in out


def test_the_startup_benchmark_compares_each_command_with_references_of_the_same_run(capsys):
    assert main(["perf", "startup", "--repeat", "1", "--size", "20"]) == 0
    out = capsys.readouterr().out
    assert "load average" in out
    for name in ("python -c pass (reference)", "olistvrp --help", "olistvrp.solve in a new process"):
        assert name in out
    assert "<= 1.5 s" in out and "<= 0.3 s" in out and "x" in out.split("olistvrp evaluate ")[-1]


def test_the_timeline_splits_worker_time():
    spans = [(1, 10.0, 11.0), (1, 11.5, 12.0), (2, 10.5, 13.0)]
    line = timeline(spans, started_at=9.0, end=14.0)
    assert line["ready"] == (14.0 - 10.0) + (14.0 - 10.5)
    assert line["startup"] == 1.0 + 1.5 and line["between"] == 0.5 and line["tail"] == 2.0 + 1.0
    assert line["pool"] == 2 and line["between_ms"] == 500.0
