"""`olistvrp report`: figures, tables and index.md from a results file alone."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="regenerate figures, CSV tables and index.md from a results parquet")
    p.add_argument("results", type=Path, help="results parquet written by olistvrp evaluate (or its .parts journal)")
    p.add_argument("--out", type=Path, default=Path("reports"), help="report folder (default reports/)")
    p.add_argument("--best-known", type=Path, default=None,
                   help="external best-known costs (CSV name,cost or CVRPLIB .sol file/folder), merged with the results' own")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from olistvrp.report.index import write_report

    made = write_report(args.results, args.out, best_known_file=args.best_known)
    drawn = sum(1 for v in made.values() if isinstance(v, Path))
    print(f"wrote {args.out / 'index.md'}: {drawn} figures, {len(made) - drawn} skipped for lack of data")
    return 0
