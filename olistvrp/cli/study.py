"""`olistvrp study run FILE`: a study end to end (best-known, grids, report), resumable; `--dry-run` plans it;
`olistvrp study compare`: whether a rerun reproduces a committed result."""

from __future__ import annotations

import argparse
from pathlib import Path

EXAMPLES = (
    "olistvrp study list",
    "olistvrp study run studies/smoke-sample-roads-50.toml --dry-run",
    "olistvrp study compare docs/results-headline-sp-roads-200 reports/studies/headline-sp-roads-200",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("study", help="run a study file end to end (best-known, evaluate, report), or list studies")
    p.set_defaults(func=run_list, folder=Path("studies"))
    actions = p.add_subparsers(dest="action", metavar="ACTION")
    run = actions.add_parser("run", help="run a study file; a rerun resumes where a stop left it")
    run.add_argument("file", type=Path, help="a study file (TOML), e.g. studies/smoke-sample-roads-50.toml")
    run.add_argument("--out", type=Path, default=None, help="result folder (default reports/studies/<study name>/)")
    run.add_argument(
        "--dry-run", action="store_true", help="print the runs it would do and their CPU-seconds; run nothing"
    )
    run.add_argument("--workers", type=int, default=None, help="worker processes (default: the study's)")
    run.add_argument("--no-report", action="store_true", help="stop after the grids (no figures)")
    run.add_argument("--no-progress", action="store_true", help="no progress bars")
    run.set_defaults(func=run_study)
    ls = actions.add_parser("list", help="the study files of a folder, with their status")
    ls.add_argument("folder", type=Path, nargs="?", default=Path("studies"), help="default studies/")
    ls.set_defaults(func=run_list)
    cmp = actions.add_parser(
        "compare", help="does a rerun reproduce a committed result? the same rows, means within the seed spread"
    )
    cmp.add_argument("committed", type=Path, help="the committed result folder, e.g. docs/results-headline-...")
    cmp.add_argument("rerun", type=Path, help="the rerun's result folder (its report written)")
    cmp.add_argument(
        "--tolerance",
        type=float,
        default=2.0,
        help="allowed difference, in committed seed-to-seed standard deviations (default 2)",
    )
    cmp.set_defaults(func=run_compare)


def run_list(args: argparse.Namespace) -> int:
    from olistvrp.evaluation.studies import list_studies, study_summary

    studies = list_studies(args.folder)
    for study in studies:
        print(study_summary(study))
    if not studies:
        print(f"{args.folder}: no study files (*.toml)")
    return 0 if studies else 1


def run_compare(args: argparse.Namespace) -> int:
    from olistvrp.evaluation.reproduction import compare_reports

    result = compare_reports(args.committed, args.rerun, tolerance=args.tolerance)
    for line in result.lines():
        print(line)
    return 0 if result.reproduced else 1


def run_study(args: argparse.Namespace) -> int:
    import shlex

    from olistvrp.evaluation.studies import plan_study, read_study
    from olistvrp.evaluation.studies import run_study as run

    study = read_study(args.file)
    out = args.out or Path("reports") / "studies" / study.name
    if args.dry_run:
        for line in plan_study(study, out, workers=args.workers).lines():
            print(line)
        return 0
    parts = ["olistvrp", "study", "run", str(args.file)] + (["--out", str(args.out)] if args.out else [])
    run(
        study,
        out,
        workers=args.workers,
        progress=not args.no_progress,
        report=not args.no_report,
        command=shlex.join(parts),
    )
    return 0
