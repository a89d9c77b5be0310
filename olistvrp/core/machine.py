"""Facts about the machine a run used (CPU model, cores, load, threads), so
that stored timings can be read against the hardware and load they ran under."""

from __future__ import annotations

import importlib.util
import os
import platform
import sys
from collections.abc import Iterable, Mapping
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


# One solver process per core: the evaluation's worker processes run numeric libraries single-threaded.
WORKER_THREAD_ENV = {
    k: "1" for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS")
}


def worker_env(env: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment a worker process runs with: `env` (default this process's) plus `WORKER_THREAD_ENV`."""
    return {**(os.environ if env is None else env), **WORKER_THREAD_ENV}


def physical_cores(cpus: Iterable[int] | None = None, sysfs: Path = Path("/sys/devices/system/cpu")) -> int:
    """Physical cores among `cpus` (default: those this process may run on); hyper-threads of one core count once.

    Where the topology is not readable, every logical CPU counts as a core."""
    if cpus is None:
        cpus = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else range(os.cpu_count() or 1)
    cores = set()
    for cpu in cpus:
        topology = sysfs / f"cpu{cpu}" / "topology"
        try:
            package = (topology / "physical_package_id").read_text().strip()
            cores.add((package, (topology / "core_id").read_text().strip()))
        except OSError:
            cores.add(("cpu", str(cpu)))
    return max(1, len(cores))


def _positive_int(text: str | None) -> int | None:
    try:
        value = int(str(text).strip())
    except ValueError:
        return None
    return value if value > 0 else None


def torch_threads(env: Mapping[str, str] | None = None) -> int | None:
    """The intra-op thread count torch uses in a process with environment `env` (None without torch).

    torch is not imported for it (that takes seconds): its rule is applied
    instead: MKL_NUM_THREADS, else OMP_NUM_THREADS (a positive integer), at
    most the machine's logical CPUs; else the physical cores the process may
    run on (tests/core/test_machine.py checks it against a real torch). A torch already
    imported here answers itself when `env` is None (a program may have called
    `torch.set_num_threads`).
    """
    torch = sys.modules.get("torch")
    if env is None and torch is not None and hasattr(torch, "get_num_threads"):
        return int(torch.get_num_threads())
    if torch is None and importlib.util.find_spec("torch") is None:
        return None
    env = os.environ if env is None else env
    for name in ("MKL_NUM_THREADS", "OMP_NUM_THREADS"):
        value = _positive_int(env.get(name))
        if value is not None:
            return min(value, os.cpu_count() or value)
    return physical_cores()


def machine_facts(env: Mapping[str, str] | None = None) -> dict[str, Any]:
    """A JSON-ready record of the machine now, and of the thread settings of a process with environment
    `env` (default this one's; `worker_env()` for the evaluation's workers). Imports nothing heavy."""
    env = os.environ if env is None else env
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = None
    return {
        "cpu_model": cpu_model(),
        "logical_cores": os.cpu_count(),
        "usable_cores": usable_cores(),
        "load_average_1_5_15": load,
        "torch_threads": torch_threads(None if env is os.environ else env),
        "omp_num_threads": env.get("OMP_NUM_THREADS"),
        "platform": platform.platform(),
        "python": platform.python_version(),
    }


def describe(facts: dict[str, Any]) -> str:
    """One line, e.g. 'AMD EPYC 7B13, 2 of 2 cores, load 1.62 / 0.80 / 0.33, torch threads: 2'."""
    load = facts.get("load_average_1_5_15")
    torch = facts.get("torch_threads")
    return (
        f"{facts.get('cpu_model', 'unknown')}, "
        f"{facts.get('usable_cores', '?')} of {facts.get('logical_cores', '?')} cores, "
        f"load {' / '.join(f'{x:.2f}' for x in load) if load else 'unknown'}, "
        f"torch threads: {torch if torch is not None else 'no torch'}"
        + (f", OMP_NUM_THREADS={facts['omp_num_threads']}" if facts.get("omp_num_threads") else "")
    )
