"""`olistvrp perf savings` runs end to end on a small size (benchmarks measure, tests do not)."""

from __future__ import annotations

import argparse

from olistvrp.perf import savings as bench_savings


def test_bench_prints_both_ways_with_the_load_and_the_ratio(capsys):
    parser = argparse.ArgumentParser()
    bench_savings.add_arguments(parser)
    args = parser.parse_args(["--size", "40", "--instances", "2", "--repeats", "1", "--candidates", "3"])
    assert bench_savings.run(args) == 0  # 0: the kernel gave the reference's solutions on every instance
    out = capsys.readouterr().out
    assert "load average" in out and "ratio = reference time / kernel time" in out
    rows = [line for line in out.splitlines() if line.startswith(("3 constructions", "initializer, 3"))]
    assert len(rows) == 2 and all(line.rstrip().endswith("yes") for line in rows)
