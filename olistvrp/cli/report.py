"""`olistvrp report`: figures, tables, index.md and index.html from a results file alone."""

from __future__ import annotations

import argparse
from pathlib import Path

from olistvrp.cli import _compat

EXAMPLES = (
    "olistvrp report --results results.parquet --out reports/",
    "olistvrp report --results results.parquet --best-known bks.csv --osrm-url http://127.0.0.1:5000",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="regenerate figures, CSV tables, index.md and index.html from a results parquet")
    results = p.add_argument(
        "--results",
        type=Path,
        required=True,
        help="results parquet written by olistvrp evaluate (or its .parts journal)",
    )
    _compat.positional(p, results)
    p.add_argument(
        "--out",
        type=Path,
        default=Path("reports"),
        help="report folder (default reports/); written in a staging folder and moved into place",
    )
    p.add_argument(
        "--best-known",
        type=Path,
        default=None,
        help="external best-known costs (CSV name,cost or CVRPLIB .sol file/folder), merged with the results' own",
    )
    dataset = p.add_argument(
        "--dataset",
        type=Path,
        action="append",
        default=[],
        help="dataset holding the instances of the --best-known .sol files, to check their routes "
        "(repeatable; default: the datasets named in the results)",
    )
    _compat.renamed(p, "--instances", dataset)
    p.add_argument(
        "--osrm-url",
        default=None,
        help="osrm-routed to draw Figure 8 along road geometry (cached in OUT/route-geometry.json); "
        "without it, one is started over the local OSM extract that covers the instances, else straight lines",
    )
    p.add_argument(
        "--focus",
        default="earli",
        help="initializer set against every other start, paired per instance (default earli)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from olistvrp.api import report

    made = report(
        args.results,
        args.out,
        best_known=args.best_known,
        instances=args.dataset,
        osrm_url=args.osrm_url,
        focus=args.focus,
    )
    print(
        f"wrote {made.index} and {made.index.with_suffix('.html')}: {len(made.figures)} figures (PNG, PDF, SVG), "
        f"{len(made.skipped)} skipped for lack of data"
    )
    return 0
