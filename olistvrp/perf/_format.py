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
