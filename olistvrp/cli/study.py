"""`olistvrp study run FILE`: a study end to end (best-known, grids, report), resumable; `--dry-run` plans it;
`olistvrp study report FILE`: its report rewritten from the stored results; `olistvrp study compare`:
whether a rerun reproduces a committed result."""

from __future__ import annotations

import argparse
from pathlib import Path

EXAMPLES = (
    "olistvrp study list",
    "olistvrp study run studies/smoke-sample-roads-50.toml --dry-run",
    "olistvrp study compare docs/results-headline-sp-roads-200 reports/studies/headline-sp-roads-200",
    "olistvrp study reproduce studies/smoke-sample-roads-50.toml",
    "olistvrp study report studies/smoke-sample-roads-50.toml --out docs/results-smoke-sample-roads-50",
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
    rpt = actions.add_parser(
        "report",
        help="rewrite a study folder's report from its stored results, running nothing (after suites improve)",
    )
    rpt.add_argument("file", type=Path, help="the study file the folder was run from")
    rpt.add_argument("--out", type=Path, default=None, help="the study's folder (default reports/studies/<name>/)")
    rpt.set_defaults(func=run_report)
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
        default=None,
        help="allowed difference, in standard errors from the committed seed-to-seed spread (default: the "
        "family-wise bound that a true reproduction passes on every cell 95 %% of the time, 3.08 for 24 cells)",
    )
    cmp.set_defaults(func=run_compare)
    rep = actions.add_parser(
        "reproduce", help="rerun a committed study into a fresh folder and compare it with the committed result"
    )
    rep.add_argument("file", type=Path, help="a study file, e.g. studies/headline-sp-roads-200.toml")
    rep.add_argument(
        "--committed",
        type=Path,
        default=None,
        help="the committed result folder (default: the docs/results-* folder of this study)",
    )
    rep.add_argument("--out", type=Path, default=None, help="the rerun's folder (default reports/reproduce/<name>/)")
    rep.add_argument("--tolerance", type=float, default=None, help="as for compare (default: family-wise)")
    rep.add_argument("--workers", type=int, default=None, help="worker processes (default: the study's)")
    rep.add_argument("--dry-run", action="store_true", help="print the runs a reproduction does; run nothing")
    rep.add_argument("--no-progress", action="store_true", help="no progress bars")
    rep.set_defaults(func=run_reproduce)


def run_list(args: argparse.Namespace) -> int:
    from olistvrp.evaluation.studies import committed_folder, list_studies, study_summary

    studies = list_studies(args.folder)
    for study in studies:
        folder = committed_folder(study)
        print(study_summary(study) + (f"; committed result: {folder}" if folder else ""))
    if not studies:
        print(f"{args.folder}: no study files (*.toml)")
    return 0 if studies else 1


def run_compare(args: argparse.Namespace) -> int:
    from olistvrp.evaluation.reproduction import compare_reports

    result = compare_reports(args.committed, args.rerun, tolerance=args.tolerance)
    for line in result.lines():
        print(line)
    return 0 if result.reproduced else 1


def _run_into(args: argparse.Namespace, study, out: Path, action: str) -> bool:
    """Run (or with --dry-run only plan) a study into `out`, recording the command line; False on a dry run."""
    import shlex

    from olistvrp.evaluation.studies import plan_study
    from olistvrp.evaluation.studies import run_study as run

    if args.dry_run:
        for line in plan_study(study, out, workers=args.workers).lines():
            print(line)
        return False
    parts = ["olistvrp", "study", action, str(args.file)] + (["--out", str(args.out)] if args.out else [])
    run(
        study,
        out,
        workers=args.workers,
        progress=not args.no_progress,
        report=not getattr(args, "no_report", False),
        command=shlex.join(parts),
    )
    return True


def run_study(args: argparse.Namespace) -> int:
    from olistvrp.evaluation.studies import read_study

    study = read_study(args.file)
    _run_into(args, study, args.out or Path("reports") / "studies" / study.name, "run")
    return 0


def run_report(args: argparse.Namespace) -> int:
    from olistvrp.evaluation.studies import read_study, report_study

    study = read_study(args.file)
    report_study(study, args.out or Path("reports") / "studies" / study.name)
    return 0


def run_reproduce(args: argparse.Namespace) -> int:
    from olistvrp.evaluation.reproduction import compare_reports
    from olistvrp.evaluation.studies import StudyError, check_reproducible, committed_folder, read_study

    study = read_study(args.file)
    committed = args.committed or committed_folder(study)
    if committed is None:
        raise StudyError(f"{args.file}: no committed result folder (docs/results-*/study.toml) names {study.name}")
    check_reproducible(study, committed)
    out = args.out or Path("reports") / "reproduce" / study.name
    if not _run_into(args, study, out, "reproduce"):
        return 0
    result = compare_reports(committed, out, tolerance=args.tolerance)
    for line in result.lines():
        print(line)
    return 0 if result.reproduced else 1
