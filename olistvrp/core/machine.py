"""Facts about the machine a run used (CPU model, cores, load, threads), so
that stored timings can be read against the hardware and load they ran under."""

from __future__ import annotations

import importlib.util
import os
import platform
import sys
from pathlib import Path
from typing import Any


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name ('unknown' where the platform does not say)."""
    try:
        for line in cpuinfo.read_text(errors="replace").splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Model", "Hardware") and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def usable_cores() -> int:
    """Cores this process may run on (its affinity mask, else the machine's count)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def torch_threads() -> int | None:
    """The intra-op thread count torch uses in this process (None without torch).

    Nothing in the evaluation sets it, so worker processes use this same
    default; torch is imported for it (about a second, once per run).
    """
    torch = sys.modules.get("torch")
    if torch is None:
        if importlib.util.find_spec("torch") is None:
            return None
        import torch
    return int(torch.get_num_threads())


def machine_facts() -> dict[str, Any]:
    """A JSON-ready record of the machine now."""
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = None
    return {
        "cpu_model": cpu_model(),
        "logical_cores": os.cpu_count(),
        "usable_cores": usable_cores(),
        "load_average_1_5_15": load,
        "torch_threads": torch_threads(),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "platform": platform.platform(),
        "python": platform.python_version(),
    }


def describe(facts: dict[str, Any]) -> str:
    """One line, e.g. 'AMD EPYC 7B13, 2 of 2 cores, load 1.62 / 0.80 / 0.33, torch threads: 2'."""
    load = facts.get("load_average_1_5_15")
    torch = facts.get("torch_threads")
    return (
        f"{facts.get('cpu_model', 'unknown')}, {facts.get('usable_cores', '?')} of {facts.get('logical_cores', '?')} cores, "
        f"load {' / '.join(f'{x:.2f}' for x in load) if load else 'unknown'}, "
        f"torch threads: {torch if torch is not None else 'no torch'}"
        + (f", OMP_NUM_THREADS={facts['omp_num_threads']}" if facts.get("omp_num_threads") else "")
    )
