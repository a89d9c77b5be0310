"""Shared formatting for the benchmarks' printed tables."""

from __future__ import annotations

from typing import Any


def cell(value: Any, spec: str) -> str:
    """`value` formatted with `spec`, or a right-aligned dash where it is missing."""
    width = int(spec.split(".")[0])
    return f"{'-':>{width}}" if value is None else format(value, spec)


def load_average() -> list[float] | None:
    """The 1/5/15-minute load averages (None where the OS has none): printed beside timings."""
    import os

    return list(os.getloadavg()) if hasattr(os, "getloadavg") else None


def load_note(before: list[float] | None, after: list[float] | None = None) -> str:
    """'load average 1.2/0.9/0.7 (1/5/15 min) before, 1.9/1.0/0.7 after': printed beside every timing."""
    if before is None:
        return "load average: not available on this OS"
    text = f"load average {'/'.join(f'{x:.1f}' for x in before)} (1/5/15 min)"
    if after is not None:
        text += f" before, {'/'.join(f'{x:.1f}' for x in after)} after"
    return text


def ratio(value: float | None, reference: float | None, spec: str = "6.2f") -> str:
    """`value / reference` as 'N.NNx' (a dash where either is missing or the reference is 0)."""
    width = int(spec.split(".")[0])
    if value is None or not reference:
        return f"{'-':>{width + 1}}"
    return f"{format(value / reference, spec)}x"


def yardstick_s(repeat: int = 5) -> float:
    """Median seconds of a fixed one-thread workload (a numpy sort of 2^18 floats and a 100,000-step Python
    loop): a reference measured in the same run, so that a figure can also be given as a multiple of it
    (`in_yardsticks`), which moves far less with the machine and its load than seconds do."""
    import statistics
    import time

    import numpy as np

    values = np.random.default_rng(0).random(2**18)
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        np.sort(values)
        total = 0
        for k in range(100_000):
            total += k & 7
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def in_yardsticks(seconds: float | None, yardstick: float) -> str:
    """'12.3 yd': `seconds` as a multiple of this run's `yardstick_s()` (a dash where missing)."""
    return "-" if seconds is None or not yardstick else f"{seconds / yardstick:,.1f} yd"


def yardstick_note(yardstick: float) -> str:
    return f"yardstick {yardstick * 1e3:.1f} ms (yd: a fixed numpy sort + Python loop timed in this run)"
