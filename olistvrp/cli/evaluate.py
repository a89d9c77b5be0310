"""`olistvrp evaluate`: run the solver x initializer x budget x seed grid on a dataset."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from olistvrp.cli import _compat, _values
from olistvrp.cli._lists import comma_list
from olistvrp.core.registry import names_or_all
from olistvrp.evaluation import defaults

EXAMPLES = (
    "olistvrp evaluate --dataset datasets/sao-paulo --solvers pyvrp,hgs --initializers all --results results.parquet",
    "olistvrp evaluate --dataset bench.pkl --budgets 0.5,1,2 --seeds 0-4 --workers 2",
    "olistvrp evaluate --suite sp-roads-200 --solvers pyvrp --plugin my_initializer.py",
)


def parse_names(text: str) -> tuple[str, ...] | str:
    """`all`, or comma-separated names (the one reading: `olistvrp.core.registry.names_or_all`)."""
    try:
        return names_or_all(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


_budget_list = comma_list(float, "budgets in seconds", positive=True)


def parse_budgets(text: str) -> tuple[float, ...]:
    """Positive, finite budgets in seconds (nan and inf are refused before any journal is written)."""
    return _values.finite(_budget_list(text), "budgets in seconds", text)


def parse_seeds(text: str) -> tuple[int, ...]:
    """Comma-separated seeds; `a-b` is the inclusive range."""
    seeds: list[int] = []
    try:
        for part in (t.strip() for t in text.split(",")):
            if not part:
                continue
            if "-" in part[1:]:
                lo, hi = part.split("-", 1) if not part.startswith("-") else (part, part)
                seeds.extend(range(int(lo), int(hi) + 1))
            else:
                seeds.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(f"seeds must be integers like 1 or 0,1,2 or 0-4, got {text!r}") from None
    if not seeds:
        raise argparse.ArgumentTypeError("name at least one seed")
    for value in seeds:
        _values.seed(str(value))
    return tuple(seeds)


def parse_tag(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"a tag is KEY=VALUE, got {text!r}")
    try:
        parsed: object = int(value)
    except ValueError:
        try:
            parsed = float(value)
        except ValueError:
            parsed = value
    return key.strip(), parsed


def option_value(text: str) -> bool | int | float | str:
    """An initializer option's value, typed here once (the initializer is handed the typed value): `true` or
    `false`, an integer, a finite number, or the text itself (a path, a device, a name)."""
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    for cast in (int, float):
        try:
            value = cast(text)
        except ValueError:
            continue
        if cast is float and not math.isfinite(value):
            break  # "inf" and "nan" stay text; the initializer refuses them by name
        return value
    return text.strip()


def parse_init_option(text: str) -> tuple[str, str, bool | int | float | str]:
    target, sep, value = text.partition("=")
    name, dot, key = target.partition(".")
    if not sep or not dot or not name.strip() or not key.strip():
        raise argparse.ArgumentTypeError(
            f"an initializer option is NAME.KEY=VALUE (e.g. earli.checkpoint=m.pt), got {text!r}"
        )
    return name.strip(), key.strip(), option_value(value)


def init_options(args: argparse.Namespace) -> dict[str, dict[str, object]]:
    """--init-option values plus --checkpoint, as {initializer: {key: typed value}}."""
    options: dict[str, dict[str, object]] = {}
    for name, key, value in getattr(args, "init_option", []) or []:
        options.setdefault(name, {})[key] = value
    if getattr(args, "checkpoint", None) is not None:
        options.setdefault("earli", {})["checkpoint"] = str(args.checkpoint)
    return options


def add_grid_arguments(p: argparse.ArgumentParser) -> None:
    """Grid options, shared with `olistvrp demo` and `olistvrp perf harness`."""
    p.add_argument(
        "--solvers",
        type=parse_names,
        default=defaults.SOLVERS,
        help="comma list (pyvrp,hgs,ortools,deepaco,...) or all",
    )
    p.add_argument(
        "--initializers",
        type=parse_names,
        default=defaults.INITIALIZERS,
        help="comma list (random,nn,tnt,qbl,earli,savings,sweep) or all; 'none' = no injection",
    )
    p.add_argument(
        "--budgets",
        type=parse_budgets,
        default=defaults.BUDGETS,
        help="time budgets in seconds (default 0.5,1,2,5,10)",
    )
    p.add_argument(
        "--seeds", type=parse_seeds, default=defaults.SEEDS, help="seed values: 1, or 0,1,2, or 0-4 (default 1)"
    )
    p.add_argument(
        "--workers",
        type=int,
        default=defaults.WORKERS,
        help="local worker processes, at most one per core (default 2)",
    )
    p.add_argument(
        "--backend", choices=("local", "dask"), default=defaults.BACKEND, help="where runs execute (default local)"
    )
    p.add_argument(
        "--scheduler", default=None, help="Dask scheduler address for --backend dask, e.g. tcp://127.0.0.1:8786"
    )
    p.add_argument(
        "--n-init",
        type=_values.N_INIT,
        default=defaults.N_INIT,
        help="initial solutions asked of each initializer (default 8, the paper's)",
    )
    p.add_argument(
        "--checkpoint",
        type=Path,
        default=None,
        help="EARLI model checkpoint for the earli initializer (same as --init-option earli.checkpoint=PATH)",
    )
    p.add_argument(
        "--init-option",
        type=parse_init_option,
        action="append",
        default=[],
        metavar="NAME.KEY=VALUE",
        help="keyword option of one initializer, e.g. earli.checkpoint=PATH or earli.device=cuda; repeatable",
    )
    p.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE",
        help="import MODULE (a module name or a .py file) first, here and in every worker: the initializers "
        "and solvers it registers can be named (docs/plugins.md); repeatable",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("evaluate", help="run solvers x initializers x budgets x seeds on a dataset, appending results")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--dataset",
        type=Path,
        help="native dataset file/folder, folder of .vrp files, a published pickle, or a released suite's name",
    )
    where.add_argument(
        "--suite", default=None, help="a released benchmark suite by name, e.g. sp-roads-200 (`olistvrp suites`)"
    )
    add_grid_arguments(p)
    results = p.add_argument(
        "--results",
        type=Path,
        default=Path("results.parquet"),
        help="results parquet (default results.parquet); reruns skip stored rows",
    )
    _compat.renamed(p, "--out", results)
    p.add_argument(
        "--split",
        default=defaults.SPLIT,
        help="which split of a built dataset to evaluate: train, val, test (default) or all",
    )
    p.add_argument("--limit", type=int, default=None, help="use only the first N instances (of the split)")
    p.add_argument(
        "--best-known",
        type=Path,
        default=None,
        help="CSV name,cost or CVRPLIB .sol file/folder; stored in the results' metadata for `olistvrp report`",
    )
    p.add_argument(
        "--tag",
        type=parse_tag,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="label every row (part of the row key), e.g. train_size=40 or reg=capacity; repeatable",
    )
    p.set_defaults(func=run)


def grid_options(args: argparse.Namespace) -> dict:
    """The grid options of `add_grid_arguments` as keyword arguments of olistvrp.api.evaluate."""
    return {
        "solvers": args.solvers,
        "initializers": args.initializers,
        "budgets": args.budgets,
        "seeds": args.seeds,
        "workers": args.workers,
        "backend": args.backend,
        "scheduler": args.scheduler,
        "n_init": args.n_init,
        "init_options": init_options(args),
        "plugins": args.plugin,
        "progress": not args.no_progress,
    }


def _warn(message: str) -> None:
    print(f"olistvrp evaluate: {message}" if message.startswith("warning:") else message, file=sys.stderr, flush=True)


def summary(report, out: Path) -> str:
    lines = [
        f"wrote {report.rows_written} rows to {out} ({report.rows_skipped} were already stored)",
        f"  solver runs {report.jobs}, initializer runs {report.init_jobs}, failed rows {report.failed_rows} "
        f"(a solver or initializer raised, or a worker died or hung: {report.failed_jobs} worker failure(s)), "
        f"rows with an initializer fallback {report.fallbacks}",
        f"  wall {report.wall_s:.1f} s on {report.workers} worker(s); harness overhead outside solver and "
        f"initializer calls {100 * report.overhead:.1f}% of worker time",
    ]
    if report.skipped_solvers:
        lines.append("  skipped solvers: " + ", ".join(report.skipped_solvers))
    if report.skipped_initializers:
        lines.append("  skipped initializers: " + ", ".join(report.skipped_initializers))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from olistvrp.api import evaluate

    if args.suite is not None:
        from olistvrp.instances.suites import find_suite

        args.dataset = find_suite(args.suite).folder  # a name (or name@version) of a known suite
    report = evaluate(
        args.dataset,
        args.results,
        split=args.split,
        limit=args.limit,
        best_known=args.best_known,
        tags=dict(args.tag),
        say=_warn,
        **grid_options(args),
    )
    print(summary(report, args.results))
    return exit_status(args, report.dataset or os.path.normpath(str(args.dataset)))


def exit_status(args: argparse.Namespace, dataset: str) -> int:
    """1 while a stored row of this command's grid failed (a run raised, died or hung), else 0: rerunning
    the command retries them. Rows of other grids in the same file do not count."""
    from olistvrp.api import failed_rows

    failed = failed_rows(
        args.results,
        dataset,
        solvers=args.solvers,
        initializers=args.initializers,
        budgets=args.budgets,
        seeds=args.seeds,
        tags=dict(getattr(args, "tag", []) or []),
    )
    if failed.empty:
        return 0
    first = failed.iloc[0]
    print(
        f"olistvrp evaluate: {len(failed)} stored row(s) of {dataset} failed, e.g. {first['solver']}/"
        f"{first['initializer']} on {first['instance']}: {first['errors']}; rerun the same command to retry them",
        file=sys.stderr,
    )
    return 1
