"""`olistvrp submit check RESULTS --study FILE`: re-verify a submission's routes and costs on the suite's own files."""

from __future__ import annotations

import argparse
from pathlib import Path

EXAMPLES = ("olistvrp submit check results.parquet --study studies/smoke-sample-roads-50.toml",)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("submit", help="check a submission (results of `olistvrp evaluate` on a suite + its study file)")
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    check = actions.add_parser("check", help="re-verify every row: routes, cost, suite version, budget overruns")
    check.add_argument(
        "results", type=Path, help="results parquet written by `olistvrp evaluate` / `olistvrp study run`"
    )
    check.add_argument("--study", type=Path, required=True, help="the study file the results answer")
    check.set_defaults(func=run_check)


def run_check(args: argparse.Namespace) -> int:
    from olistvrp.evaluation.submissions import check_submission

    verdict = check_submission(args.results, args.study)
    for line in verdict.lines():
        print(line)
    if verdict.ok:
        print(f"accepted: every row of {args.results} checks against {verdict.suite}")
        return 0
    rows = sorted({p.row for p in verdict.problems})
    print(f"refused: {len(rows)} of {verdict.rows} rows fail (first: row {rows[0]})")
    return 1
