"""Savings: the compiled join against the Python reference, side by side, same instances and seeds, one run."""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from olistvrp.perf._format import load_average, load_note

TARGET_8_N500_S = 0.030  # 8 constructions at N = 500 on one thread


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--size", type=int, default=500, help="instance size N (nodes incl. the depot)")
    parser.add_argument("--instances", type=int, default=4, help="synthetic instances (generate(N, k, seed + N))")
    parser.add_argument("--candidates", type=int, default=8, help="constructions per call")
    parser.add_argument("--repeats", type=int, default=7, help="timed calls per instance and way (median reported)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the instances and of the savings draws")


def _constructions(instance, n: int, seed: int, reference: bool) -> list:
    """The draws of `savings_population` without its fleet repair: the construction alone."""
    from olistvrp.initializers.savings import LAMBDA_RANGE, NOISE, clarke_wright

    rng = np.random.default_rng(seed)
    out = [clarke_wright(instance, reference=reference)]
    for _ in range(n - 1):
        lam = float(rng.uniform(*LAMBDA_RANGE))
        out.append(clarke_wright(instance, lam, NOISE, rng, reference))
    return out


def _timed(call: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median wall and CPU seconds of `repeats` calls."""
    walls, cpus = [], []
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        call()
        cpus.append(time.process_time() - c)
        walls.append(time.perf_counter() - w)
    return statistics.median(walls), statistics.median(cpus)


def run(args: argparse.Namespace) -> int:
    from olistvrp.initializers import savings
    from olistvrp.instances.synthetic import generate

    if args.size < 2 or args.instances < 1 or args.candidates < 1 or args.repeats < 1:
        raise ValueError("--size must be >= 2, --instances, --candidates and --repeats >= 1")
    load_before = load_average()
    compile_s = savings.warm_up()  # outside every timed call
    instances = generate(args.size, args.instances, args.seed + args.size)
    k = args.candidates
    cases = {
        f"{k} constructions": lambda inst, ref: _constructions(inst, k, args.seed, ref),
        f"initializer, {k} candidates (fleet repair included)": lambda inst, ref: savings.savings_population(
            inst, k, args.seed, reference=ref
        )[0],
    }
    rows = []
    for label, case in cases.items():
        same = True
        figures: dict[bool, list[tuple[float, float]]] = {True: [], False: []}
        for inst in instances:
            same &= case(inst, True) == case(inst, False)
            for ref in (True, False):  # interleaved: both ways see the same load
                figures[ref].append(_timed(lambda c=case, i=inst, r=ref: c(i, r), args.repeats))
        ref_wall = statistics.median(f[0] for f in figures[True])
        ker_wall = statistics.median(f[0] for f in figures[False])
        ref_cpu = statistics.median(f[1] for f in figures[True])
        ker_cpu = statistics.median(f[1] for f in figures[False])
        rows.append((label, ref_wall, ker_wall, ref_cpu, ker_cpu, same))
    load_after = load_average()

    print(
        f"perf savings: N = {args.size}, {args.instances} synthetic instances, {k} candidates, median of "
        f"{args.repeats} calls per instance; kernel compile or cache load {compile_s:.2f} s (before timing, "
        f"not in any figure); {load_note(load_before, load_after)}"
    )
    head = f"{'case':<52} {'reference ms':>13} {'kernel ms':>10} {'ratio':>7} {'cpu ratio':>9}  same solutions"
    print(head)
    print("-" * len(head))
    for label, ref_wall, ker_wall, ref_cpu, ker_cpu, same in rows:
        print(
            f"{label:<52} {ref_wall * 1e3:>13.1f} {ker_wall * 1e3:>10.1f} {ref_wall / ker_wall:>6.1f}x "
            f"{ref_cpu / max(ker_cpu, 1e-9):>8.1f}x  {'yes' if same else 'NO'}"
        )
    if args.size == 500 and k == 8:
        print(f"target: {k} constructions at N = 500 within {TARGET_8_N500_S * 1e3:.0f} ms on one thread")
    print("ratio = reference time / kernel time, both measured in this run (compare ratios, not seconds)")
    return 0 if all(r[5] for r in rows) else 1
