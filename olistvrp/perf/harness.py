"""Harness overhead of `olistvrp evaluate` outside solver and initializer calls (local pool or Dask)."""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path
from typing import Any

from olistvrp.cli.evaluate import parse_budgets, parse_names
from olistvrp.evaluation import defaults
from olistvrp.perf._format import load_average, load_note

TARGETS = {"local": ((48, 3.0), (10, 10.0)), "dask": ((0, 5.0),)}  # (at least this many runs, overhead %)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dataset", type=Path, default=None, help="instances (default: --limit synthetic ones of --size)")
    p.add_argument("--size", type=int, default=50, help="nodes of the synthetic instances (default 50)")
    p.add_argument("--solvers", type=parse_names, default=["pyvrp"])
    p.add_argument("--initializers", type=parse_names, default=["nn"])
    p.add_argument("--budgets", type=parse_budgets, default=(0.5,))
    p.add_argument("--limit", type=int, default=48, help="instances: solver runs with one solver, start and budget")
    p.add_argument("--workers", type=int, default=defaults.WORKERS)
    p.add_argument(
        "--backend",
        choices=("local", "dask"),
        default="local",
        help="dask: a LocalCluster of --workers one-thread processes on loopback, started first",
    )


def _cpu(usage: resource.struct_rusage) -> float:
    return usage.ru_utime + usage.ru_stime


def timeline(spans: list[tuple[int, float, float]], started_at: float, end: float) -> dict[str, float]:
    """Worker time from the job timeline (epoch seconds), all workers together.

    `ready`: from each worker's first job to the end of the grid (the time it
    was there to work); `startup`: before each worker's first job; `between`:
    gaps between its jobs (hand-offs); `tail`: after its last job. A worker
    replaced after a crash has its own pid, so it counts as another worker.
    """
    by_pid: dict[int, list[tuple[float, float]]] = {}
    for pid, start, stop in spans:
        by_pid.setdefault(pid, []).append((start, stop))
    ready = startup = between = tail = 0.0
    for pid_spans in by_pid.values():
        pid_spans.sort()
        ready += max(0.0, end - pid_spans[0][0])
        startup += max(0.0, pid_spans[0][0] - started_at)
        between += sum(max(0.0, b[0] - a[1]) for a, b in zip(pid_spans, pid_spans[1:], strict=False))
        tail += max(0.0, end - pid_spans[-1][1])
    hand_offs = max(1, len(spans) - len(by_pid))
    return {"ready": ready, "startup": startup, "between": between, "tail": tail,
            "between_ms": 1000 * between / hand_offs, "pool": len(by_pid)}  # fmt: skip


def _dataset(args: argparse.Namespace, tmp: Path) -> Path:
    if args.dataset is not None:
        return args.dataset
    from olistvrp.formats.native import write_native
    from olistvrp.instances import synthetic

    return write_native(tmp / "ds", synthetic.generate(args.size, args.limit, seed=0))


def _cluster(workers: int) -> Any:
    from distributed import LocalCluster

    from olistvrp.core.machine import WORKER_THREAD_ENV

    os.environ.update(WORKER_THREAD_ENV)  # the cluster's workers run single-threaded, as the local pool's do
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                        dashboard_address=None)  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from contextlib import nullcontext

    from olistvrp.api import evaluate

    before = load_average()
    with tempfile.TemporaryDirectory(prefix="olistvrp-bench-harness-") as tmp:
        dataset = _dataset(args, Path(tmp))
        with _cluster(args.workers) if args.backend == "dask" else nullcontext() as cluster:
            scheduler = cluster.scheduler_address if cluster is not None else None
            started = time.perf_counter()
            self_before = resource.getrusage(resource.RUSAGE_SELF)
            children_before = resource.getrusage(resource.RUSAGE_CHILDREN)
            report = evaluate(dataset, Path(tmp) / "results.parquet", solvers=args.solvers,
                              initializers=args.initializers, budgets=args.budgets, seeds=(1,),
                              workers=args.workers, backend=args.backend, scheduler=scheduler, limit=args.limit,
                              progress=False, say=lambda message: None)  # fmt: skip
            total = time.perf_counter() - started  # worker shutdown included
            driver_cpu = _cpu(resource.getrusage(resource.RUSAGE_SELF)) - _cpu(self_before)
            # Local workers are joined (reaped) by now, so their CPU time is in RUSAGE_CHILDREN.
            workers_cpu = _cpu(resource.getrusage(resource.RUSAGE_CHILDREN)) - _cpu(children_before)
    after = load_average()
    print("\n".join(summary(args, report, total, driver_cpu, workers_cpu, dataset, load_note(before, after))))
    return 0


def summary(args: argparse.Namespace, report: Any, total: float, driver_cpu: float, workers_cpu: float,
            dataset: Path, load: str) -> list[str]:  # fmt: skip
    """The printed table; every share compares two sides of the same run."""
    end = report.started_at + report.wall_s
    line = timeline(report.spans, report.started_at, end)
    capacity = total * report.workers
    in_jobs = report.job_s - report.busy_s
    steady = 100 * (1 - report.busy_s / line["ready"]) if line["ready"] else float("nan")
    overall = 100 * (1 - report.busy_s / capacity) if capacity else float("nan")
    runs = max(1, report.jobs + report.init_jobs)
    targets = [t for at_least, t in TARGETS[args.backend] if report.jobs >= at_least]
    target = f"(target < {targets[0]:g} %)" if targets else ""
    lines = [
        f"harness benchmark, {args.backend} backend, {load}",
        f"  {dataset}: budgets {list(args.budgets)} s, {report.jobs} solver runs + {report.init_jobs} initializer "
        f"runs on {report.workers} workers",
        "  (shares compare two sides of one run, so they hold under load better than the seconds)",
        f"  wall time, evaluate() call to its return            {total:9.2f} s",
        f"  inside solver and initializer calls (all workers)   {report.busy_s:9.2f} s",
        f"  in jobs, outside those calls                        {in_jobs:9.2f} s  (decoding, row building)",
        f"  before the first job, per worker (start-up)         {line['startup'] / max(1, line['pool']):9.2f} s",
        f"  between jobs (hand-offs)                            {line['between']:9.2f} s  "
        f"({line['between_ms']:.1f} ms per hand-off)",
        f"  after each worker's last job (tail, compaction)     {line['tail']:9.2f} s",
        f"  harness overhead, worker time from its first job    {steady:8.2f} %  {target}",
        f"  overhead of all worker time, start-up included      {overall:8.2f} %",
        f"  start-up share: (wall x workers - ready) / all      "
        f"{100 * (capacity - line['ready']) / capacity if capacity else float('nan'):8.2f} %",
    ]
    if workers_cpu > 0:  # local workers: their CPU time is known
        harness_cpu = driver_cpu + workers_cpu - report.busy_cpu_s
        lines += [
            "CPU time (insensitive to other users of the cores):",
            f"  driver {driver_cpu:.2f} s, workers {workers_cpu:.2f} s (start-up included), "
            f"inside calls {report.busy_cpu_s:.2f} s",
            f"  harness CPU per run (driver + workers outside calls)  {1000 * harness_cpu / runs:6.1f} ms",
        ]
    return lines
