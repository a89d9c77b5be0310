"""`olistvrp bench NAME`: performance benchmarks (never timing assertions in tests).

Each benchmark is a module in olistvrp/perf/ with `add_arguments(parser)`,
`run(args)` and a one-line docstring."""

from __future__ import annotations

import argparse
import importlib
import pkgutil


def add_parser(sub: argparse._SubParsersAction) -> None:
    import olistvrp.perf as bench

    p = sub.add_parser(
        "bench", help="performance benchmarks (etl, matrix, sampling_speed, solvers, init, earli_inference, ...)"
    )
    bench_sub = p.add_subparsers(dest="bench", metavar="NAME", required=True)
    for info in sorted(pkgutil.iter_modules(bench.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"olistvrp.perf.{info.name}")
        doc = (module.__doc__ or "").strip().splitlines()
        bp = bench_sub.add_parser(info.name, help=doc[0] if doc else None)
        module.add_arguments(bp)
        bp.set_defaults(func=module.run)
