"""Harness overhead of `olistvrp evaluate` outside solver and initializer calls, on the demo grid."""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

from olistvrp.cli.evaluate import parse_budgets, parse_names

DEMO_DATASET = Path("datasets") / "demo-sao-paulo" / "instances-test-n20.npz"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--dataset",
        type=Path,
        default=None,
        help=f"instances (default {DEMO_DATASET} if built by `olistvrp demo`, else 8 synthetic N=20)",
    )
    p.add_argument("--solvers", type=parse_names, default="all")
    p.add_argument("--initializers", type=parse_names, default="all")
    p.add_argument("--budgets", type=parse_budgets, default=(0.1, 0.2, 0.5, 1.0))
    p.add_argument("--limit", type=int, default=8, help="instances (default 8, as the demo)")
    p.add_argument("--workers", type=int, default=2)


def _cpu(usage: resource.struct_rusage) -> float:
    return usage.ru_utime + usage.ru_stime


def _idle(report, end: float) -> dict[str, float]:
    """Idle worker time from the job timeline: start-up, hand-offs, tail.

    Replacement workers (after a crash) get their own pid; a pid's idle time
    counts from the grid's start, so this splits the pool's idle time.
    """
    by_pid: dict[int, list[tuple[float, float]]] = {}
    for pid, start, stop in report.spans:
        by_pid.setdefault(pid, []).append((start, stop))
    startup = between = tail = 0.0
    for spans in by_pid.values():
        spans.sort()
        startup += max(0.0, spans[0][0] - report.started_at)
        between += sum(max(0.0, b[0] - a[1]) for a, b in zip(spans, spans[1:], strict=False))
        tail += max(0.0, end - spans[-1][1])
    n = max(1, len(report.spans) - len(by_pid))
    return {"startup": startup, "between": between, "tail": tail, "between_ms": 1000 * between / n}


def run(args: argparse.Namespace) -> int:
    from olistvrp.api import evaluate
    from olistvrp.evaluation.grid import load_instances

    with tempfile.TemporaryDirectory(prefix="olistvrp-bench-harness-") as tmp:
        dataset = args.dataset
        if dataset is None and DEMO_DATASET.exists():
            dataset = DEMO_DATASET
        if dataset is None:
            from olistvrp.formats.native import write_native
            from olistvrp.instances import synthetic

            print(f"{DEMO_DATASET} not built (run `olistvrp demo`): using 8 synthetic N=20 instances instead")
            dataset = write_native(Path(tmp) / "ds", synthetic.generate(20, args.limit, seed=0))
        instances = load_instances(dataset, args.limit)
        started = time.perf_counter()
        self_before = resource.getrusage(resource.RUSAGE_SELF)
        children_before = resource.getrusage(resource.RUSAGE_CHILDREN)
        report = evaluate(
            dataset,
            Path(tmp) / "results.parquet",
            solvers=args.solvers,
            initializers=args.initializers,
            budgets=args.budgets,
            seeds=(1,),
            workers=args.workers,
            limit=args.limit,
            instances=instances,
        )
        total = time.perf_counter() - started  # worker shutdown included
        # Workers are joined (reaped) by now, so their CPU time is in RUSAGE_CHILDREN.
        driver_cpu = _cpu(resource.getrusage(resource.RUSAGE_SELF)) - _cpu(self_before)
        workers_cpu = _cpu(resource.getrusage(resource.RUSAGE_CHILDREN)) - _cpu(children_before)
    capacity = total * report.workers
    idle = _idle(report, report.started_at + total)
    harness_cpu = driver_cpu + workers_cpu - report.busy_cpu_s
    runs = max(1, report.jobs + report.init_jobs)
    in_jobs = report.job_s - report.busy_s
    lines = [
        f"harness benchmark on {dataset}: {len(instances)} instances, budgets {list(args.budgets)} s, "
        f"{report.jobs} solver runs + {report.init_jobs} initializer runs, {report.workers} workers",
        "(timings on a shared machine are noisy; the ratio below compares the two sides of one run)",
        f"  wall time, start to compacted results        {total:9.2f} s",
        f"  worker time available (wall x workers)       {capacity:9.2f} s",
        f"  inside solver and initializer calls          {report.busy_s:9.2f} s",
        f"  in workers but outside those calls           {in_jobs:9.2f} s  (instance decoding, row building)",
        f"  driver setup before the first job            {report.setup_s:9.2f} s  (loading, planning, imports)",
        f"  idle workers, start-up, dispatch, writes     {capacity - report.job_s:9.2f} s, of which:",
        f"    before each worker's first job (start-up)  {idle['startup']:9.2f} s",
        f"    between jobs (hand-offs)                   {idle['between']:9.2f} s  "
        f"({idle['between_ms']:.1f} ms per job)",
        f"    after each worker's last job (tail, exit)  {idle['tail']:9.2f} s",
        f"  harness overhead = 1 - calls / available     {100 * (1 - report.busy_s / capacity):8.2f} %  (target < 5 %)",
        "CPU time (insensitive to other users of the cores):",
        f"  driver process                               {driver_cpu:9.2f} s",
        f"  worker processes (start-up included)         {workers_cpu:9.2f} s",
        f"  inside solver and initializer calls          {report.busy_cpu_s:9.2f} s",
        f"  harness CPU overhead = 1 - calls / all       "
        f"{100 * (1 - report.busy_cpu_s / (driver_cpu + workers_cpu)):8.2f} %",
        f"  harness CPU per run (driver + workers outside calls) {1000 * harness_cpu / runs:6.1f} ms",
        "Without other users of the cores the calls would take their wall time in CPU; estimate:",
        f"  harness CPU / (harness CPU + call wall time) {100 * harness_cpu / (harness_cpu + report.busy_s):8.2f} %",
    ]
    print("\n".join(lines))
    return 0
