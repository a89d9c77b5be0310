"""`reports/index.md` and the CSV tables, from a results file alone."""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import pandas as pd

from olistvrp.core.io import sweep_temporaries, write_bytes_atomic
from olistvrp.core.machine import describe
from olistvrp.core.plotting import save_figure_formats
from olistvrp.evaluation import stats
from olistvrp.evaluation.store import read_results
from olistvrp.reporting import figures
from olistvrp.reporting.maps import RoadGeometry

TABLES = (
    "mean_gap",
    "paired_difference",
    "primal_integral",
    "win_ratio",
    "feasibility",
    "cost_reduction",
    "best_known",
)
# The start the paired comparison centres on, unless the caller names another.
FOCUS = "earli"
GEOMETRY_CACHE = "route-geometry.json"  # kept from report to report in the same folder
MISSING = "-"
# What a report writes; anything else in the folder (a results file, the geometry cache) is kept.
_REPORT_FILE = re.compile(r"^(index\.md|fig\d+[a-z]?_[\w-]+\.(png|pdf|svg)|(" + "|".join(TABLES) + r")\.csv)$")
SCOPE = ["dataset", "customers"]


def _fmt_ci(mean: float, lo: float, hi: float, n: int, scale: float = 100.0, digits: int = 2) -> str:
    """'1.23 [0.98, 1.50]'; no interval from fewer than two values or without spread."""
    if pd.isna(mean):
        return MISSING
    value = f"{scale * mean:.{digits}f}"
    if n < 2 or pd.isna(lo):
        return f"{value} (n={n})"
    if lo == hi:
        return f"{value} (all {n} equal)"
    # A narrow interval gets the digits it needs to show its width, never "0.02 [0.02, 0.02]".
    while f"{scale * lo:.{digits}f}" == f"{scale * hi:.{digits}f}" and digits < 6:
        digits += 1
    return f"{value} [{scale * lo:.{digits}f}, {scale * hi:.{digits}f}]"


def _cell(value) -> str:
    if value is None or (not isinstance(value, str) and pd.isna(value)):
        return MISSING
    return str(value)


def _markdown(table: pd.DataFrame) -> str:
    if table.empty:
        return "_(no rows)_\n"
    header = "| " + " | ".join(map(str, table.columns)) + " |"
    rule = "|" + "|".join("---" for _ in table.columns) + "|"
    lines = [header, rule] + ["| " + " | ".join(_cell(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def _write_csv(table: pd.DataFrame, path: Path) -> None:
    write_bytes_atomic(path, table.to_csv(index=False, float_format="%.6g").encode())


def tables(df: pd.DataFrame, focus: str = FOCUS) -> dict[str, pd.DataFrame]:
    """Every table per (dataset, size): results of different problems are never pooled."""
    main = figures.main_rows(df)
    # Each solver's initializers are compared on their own common set (as the
    # paper's Extended Data tables do); a complete pipeline forms its own set.
    scope = (*SCOPE, "solver", "budget_s")
    return {
        "mean_gap": stats.mean_gaps(main, scope=scope, by=("method",)),
        "paired_difference": stats.paired_differences(main, focus, scope=(*SCOPE, "solver")),
        "primal_integral": stats.mean_gaps(main, scope=scope, by=("method",), value="primal_integral").rename(
            columns={"mean_gap": "mean_primal_integral"}
        ),
        "win_ratio": stats.win_ratios(df, scope=(*SCOPE, "tags", "solver", "budget_s")),
        "feasibility": stats.feasibility(df, scope=(*SCOPE, "tags", "method", "budget_s")),
        "cost_reduction": stats.cost_reduction(df),
        "best_known": df.groupby(stats.UNIT)["best_cost"].first().reset_index(),
    }


def _budget_pivot(table: pd.DataFrame, index: list[str], cells: list[str]) -> pd.DataFrame:
    """One column per budget ("0.5 s"), "-" where a budget was not run."""
    pivot = table.assign(cell=cells).pivot_table(index=index, columns="budget_s", values="cell", aggfunc="first")
    pivot.columns = [f"{b:g} s" for b in pivot.columns]
    return pivot.reset_index().fillna(MISSING)


def _per_scope(table: pd.DataFrame, render: Callable[[pd.DataFrame], pd.DataFrame]) -> list[str]:
    """One sub-table per (dataset, size), each under its own heading."""
    if table.empty:
        return ["_(no rows)_", ""]
    lines = []
    for (dataset, customers), part in table.groupby(SCOPE, sort=True):
        lines += [f"**{dataset}**, N-1 = {customers} customers", "", _markdown(render(part.drop(columns=SCOPE)))]
    return lines


def _mean_cells(table: pd.DataFrame, column: str, scale: float, digits: int) -> list[str]:
    return [
        _fmt_ci(m, lo, hi, n, scale=scale, digits=digits)
        for m, lo, hi, n in zip(table[column], table["ci_lo"], table["ci_hi"], table["n_instances"], strict=False)
    ]


def _clear_dead_leftovers(out: Path) -> None:
    """Undo what a report killed in `out` left: its staging folder and temporaries go; the old report
    it had moved aside goes too, or comes back as `out` when the kill fell between the two renames
    of `_move_into_place` (it may hold the results file)."""
    for stale in sorted(out.parent.glob(f".{out.name}.staging-*")) + sorted(out.parent.glob(f".{out.name}.old-*")):
        pid = stale.name.rsplit("-", 1)[-1]
        if not pid.isdigit() or _alive(int(pid)):
            continue
        if stale.name.startswith(f".{out.name}.old-") and not out.exists():
            os.replace(stale, out)
        else:
            shutil.rmtree(stale, ignore_errors=True)
    sweep_temporaries(out, recursive=True)  # else carried over into the new report


def _stage(out: Path) -> Path:
    """A fresh staging folder beside `out`."""
    stage = out.parent / f".{out.name}.staging-{os.getpid()}"
    shutil.rmtree(stage, ignore_errors=True)
    stage.mkdir(parents=True)
    return stage


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _move_into_place(stage: Path, out: Path) -> None:
    """Swap the staged report in for `out` in two renames; files in `out` that
    are not part of a report (a results file, the geometry cache) carry over as
    hard links, so the old folder is never edited in place."""
    if out.exists():
        if not out.is_dir():
            raise ValueError(f"{out}: --out is a file, not a report folder")
        for entry in sorted(out.iterdir()):
            target = stage / entry.name
            if _REPORT_FILE.match(entry.name) or target.exists() or entry.name.startswith(f".{out.name}."):
                continue
            if entry.is_dir():
                shutil.copytree(entry, target, copy_function=_link_or_copy, symlinks=True)
            else:
                _link_or_copy(entry, target)
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        os.replace(out, old)
        os.replace(stage, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(stage, out)


def _link_or_copy(source, target) -> None:
    try:
        os.link(source, target)
    except OSError:  # a filesystem without hard links
        shutil.copy2(source, target)


def write_report(
    results: str | Path,
    out: str | Path,
    *,
    best_known_file: str | Path | None = None,
    instances: Sequence[str | Path] = (),
    osrm_url: str | None = None,
    focus: str = FOCUS,
    say: Callable[[str], None] = lambda m: print(m, file=sys.stderr, flush=True),
) -> dict[str, Path | str]:
    """Write every figure that has data (PNG, PDF, SVG), the CSV tables and index.md
    into a staging folder, then move it into place as `out`; returns figure name -> PNG path or skip note.

    `instances` (datasets) check the routes of best-known .sol files; without
    them the datasets named in the results are tried. `osrm_url` fetches road
    geometry for Figure 8 (cached in `out/route-geometry.json`). `focus` is the initializer
    the paired comparison sets against every other start (default earli).
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out}: --out is a file, not a report folder")
    _clear_dead_leftovers(out)
    df, meta = read_results(results)
    if df.empty:
        raise ValueError(f"{results}: holds no result rows")
    external: Mapping[str, float] | None = dict(meta.get("best_known", {})) or None
    if best_known_file:
        datasets = list(instances) or sorted(df["dataset"].unique())
        external = {**(external or {}), **stats.read_best_known_checked(best_known_file, datasets)}
    df = stats.add_primal_integrals(figures.prepare(df, external))
    stage = _stage(out)
    try:
        made, captions, drawing = _write_figures(df, meta, stage, out, osrm_url, say)
        parts = tables(df, focus)
        for name, table in parts.items():
            _write_csv(table, stage / f"{name}.csv")
        text = _index_text(results, df, meta, parts, made, captions, external is not None, focus)
        write_bytes_atomic(stage / "index.md", text.encode())
        _move_into_place(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    made = {k: (out / v.name if isinstance(v, Path) else v) for k, v in made.items()}
    say(f"report: {out / 'index.md'}" + (f" (Figure 8: {drawing})" if drawing else ""))
    return made


def _write_figures(df, meta, stage: Path, out: Path, osrm_url: str | None, say):
    made: dict[str, Path | str] = {}
    captions: dict[str, str] = {}
    road = None
    cached = out / GEOMETRY_CACHE
    if osrm_url or cached.exists():
        road = RoadGeometry(cached, osrm_url)
    drawing = ""
    for name, title, draw in figures.FIGURES:
        fig, caption = draw(df, meta, road) if draw is figures.figure_maps else draw(df)
        if fig is None:
            made[name] = caption
            say(f"report: {title}: skipped ({caption})")
            continue
        if draw is figures.figure_maps:
            drawing = "OSRM road geometry" if "along OSRM road geometry" in caption else "straight lines"
        paths = save_figure_formats(fig, stage / name)
        made[name], captions[name] = paths[0], caption
        say(f"report: {title}: {out / paths[0].name} (+ .pdf, .svg)")
    if road is not None:
        road.save(stage / GEOMETRY_CACHE)  # when nothing was fetched, the old cache carries over
    return made, captions, drawing


def _index_text(results, df, meta, parts, made, captions, has_external, focus: str = FOCUS) -> str:
    lines = ["# olistvrp evaluation report", ""]
    lines.append(
        f"Regenerated from `{results}` alone by `olistvrp report`. Gap = (cost - best) / best, where best is "
        "the lowest feasible cost over all stored results"
        + (" and the external best-known file" if has_external else "")
        + ". Every table is per dataset and problem size (N-1 customers); nothing is pooled across them. Means are "
        "over instances where every compared method had a value; intervals are 95% percentile bootstrap CIs over "
        "instances (9999 resamples, seed 0), given only from two or more values: `(n=1)` marks a single value, "
        "`(all n equal)` values without spread. `-` marks a cell with no data (e.g. a budget not run)."
    )
    lines.append("")
    lines.append("## Run summary")
    lines.append("")
    runs = meta.get("runs", [])
    summary = [
        ("result rows", len(df)),
        ("datasets", ", ".join(sorted(df["dataset"].unique()))),
        ("instances", df.groupby(stats.UNIT).ngroups),
        ("methods", ", ".join(sorted(df["method"].unique()))),
        ("budgets (s)", ", ".join(f"{b:g}" for b in sorted(df["budget_s"].unique()))),
        ("seeds", ", ".join(str(s) for s in sorted(df["seed"].unique()))),
        ("feasible rows", f"{int(df['feasible'].sum())} of {len(df)}"),
        ("rows answered from an anytime trace", int(df["trace_derived"].sum())),
        ("rows with an initializer fallback", int(df["fallback"].notna().sum())),
        ("rows with errors", int((df["errors"] != "[]").sum())),
        (
            "solvers skipped (unavailable)",
            "; ".join(f"{k}: {v}" for k, v in meta.get("skipped_solvers", {}).items()) or "none",
        ),
        (
            "initializers skipped (unavailable)",
            "; ".join(f"{k}: {v}" for k, v in meta.get("skipped_initializers", {}).items()) or "none",
        ),
        ("tag groups", ", ".join(sorted(df["tags"].unique()))),
        ("evaluate invocations", len(runs)),
    ]
    lines += ["| item | value |", "|---|---|"] + [f"| {k} | {v} |" for k, v in summary] + [""]
    lines += _machine_lines(runs)

    def gap_cells(part):
        return _budget_pivot(part, ["solver", "method"], _mean_cells(part, "mean_gap", 100.0, 2))

    lines += [
        "## Mean gap to best known (%), with 95% CI",
        "",
        "Untagged (main) runs. Each solver's methods are averaged over the instances where all of them were feasible; "
        "the counts below give the instances used and excluded.",
        "",
    ]
    lines += _per_scope(parts["mean_gap"], gap_cells)
    excl = parts["mean_gap"].groupby([*SCOPE, "solver", "budget_s"])[["n_instances", "excluded"]].max().reset_index()
    lines += ["Instances used / excluded per budget:", "", _markdown(excl)]

    lines += _paired_lines(parts["paired_difference"], focus)

    def integral_cells(part):
        return _budget_pivot(part, ["solver", "method"], _mean_cells(part, "mean_primal_integral", 1.0, 2))

    lines += [
        "## Primal integral (DIMACS), with 95% CI",
        "",
        "Per run, from its stored anytime trace: PI = 100 * [sum_i v(i-1) (t_i - t(i-1)) + v(n) (T - t_n)] / (T * BKS) - 100, "
        "the incumbent cost v integrated over the budget T relative to the best-known cost BKS, with v = 1.1 x BKS "
        "before the first solution (so 0 = the best known at once, 10 = nothing found). Times count from the start "
        "of the budget, initializer time included. Lower is better.",
        "",
    ]
    missing_traces = int(df["primal_integral"].isna().sum())
    if missing_traces:
        lines += [f"{missing_traces} rows hold a solution but no trace and have no primal integral.", ""]
    lines += _per_scope(parts["primal_integral"], integral_cells)

    lines += [
        "## Win ratio against the random start",
        "",
        "Hierarchical: feasible beats infeasible, then lower cost; ties (equal cost or both infeasible) excluded.",
        "",
    ]
    one_tag = df["tags"].nunique() == 1

    def win_cells(part):
        part = part.assign(
            win_ratio_pct=[
                _fmt_ci(m, lo, hi, w + l, digits=1)
                for m, lo, hi, w, l in zip(
                    part["win_ratio"], part["ci_lo"], part["ci_hi"], part["wins"], part["losses"], strict=False
                )
            ]
        )
        return part[
            ([] if one_tag else ["tags"])
            + ["solver", "budget_s", "initializer", "wins", "losses", "ties", "win_ratio_pct"]
        ]

    lines += _per_scope(parts["win_ratio"], win_cells)

    def feasible_cells(part):
        cells = [
            _fmt_ci(m, lo, hi, n, digits=1)
            for m, lo, hi, n in zip(part["feasible_rate"], part["ci_lo"], part["ci_hi"], part["n_runs"], strict=False)
        ]
        table = _budget_pivot(part, ["tags", "method"], cells)
        return table.drop(columns="tags") if one_tag else table

    lines += ["## Feasibility rate per budget (%)", ""]
    lines += _per_scope(parts["feasibility"], feasible_cells)

    lines += [
        "## Errors, fallbacks and notes",
        "",
        "Every distinct message stored in the results (measured numbers shown as #), with the number of rows that carry it.",
        "",
    ]
    messages = []
    for column in ("errors", "notes"):
        for text in df[column].dropna():
            messages.extend((column, m) for m in json.loads(text))
    messages.extend(("fallback", m) for m in df["fallback"].dropna())
    if messages:
        # Measured numbers (0.064 s, ...) would split one message into many.
        messages = [(kind, re.sub(r"\d+\.\d{2,}", "#", m)) for kind, m in messages]
        counted = pd.DataFrame(messages, columns=["kind", "message"]).value_counts().reset_index(name="rows")
        counted["message"] = counted["message"].str.slice(0, 200).str.replace("|", "/")
        lines.append(_markdown(counted.head(25)))
    else:
        lines.append("_(none)_\n")
    lines += ["## Figures", "", "Each figure is also written as vector PDF and SVG beside the PNG.", ""]
    for name, title, _ in figures.FIGURES:
        got = made[name]
        if isinstance(got, Path):
            lines += [
                f"### {title}",
                "",
                captions[name],
                "",
                f"![{title}]({got.name})",
                "",
                f"Vector: [{name}.pdf]({name}.pdf), [{name}.svg]({name}.svg).",
                "",
            ]
        else:
            lines += [f"### {title}", "", f"_Skipped: {got}._", ""]
    lines += ["## Tables (CSV)", ""]
    lines += [f"- [{name}.csv]({name}.csv)" for name in parts] + [""]
    return "\n".join(lines)


def _paired_lines(table: pd.DataFrame, focus: str) -> list[str]:
    """The focus start against each other start, paired per instance (two tables per dataset)."""
    lines = [f"## {focus} against each start, paired per instance", ""]
    if table.empty:
        return lines + [f"_No {focus} rows._", ""]
    lines += [
        f"Untagged runs. Per instance, gap with {focus} minus gap with the other start, in points (negative: "
        f"{focus} better), mean with a 95% bootstrap CI over the instances where both runs kept within their "
        f"budget, then the number of instances {focus} won and lost. An interval that holds 0 does not tell the "
        "two starts apart.",
        "",
    ]

    def cells(part):
        return [
            f"{_fmt_ci(m, lo, hi, n)}; {b} / {w}"
            for m, lo, hi, n, b, w in zip(
                part["mean_diff"],
                part["ci_lo"],
                part["ci_hi"],
                part["n_instances"],
                part["better"],
                part["worse"],
                strict=False,
            )
        ]

    same = table[table["budget_s"] == table["against_budget_s"]]
    longer = table[table["against"] == "none"]  # paired_differences never pairs with a shorter budget
    for (dataset, customers), part in same.groupby(SCOPE, sort=True):
        lines += [
            f"**{dataset}**, N-1 = {customers} customers: at the same budget",
            "",
            _markdown(
                _budget_pivot(part, ["solver", "against"], cells(part)).replace({"against": {"none": "own start"}})
            ),
        ]
        mine = longer[(longer["dataset"] == dataset) & (longer["customers"] == customers)]
        if (mine["budget_s"] < mine["against_budget_s"]).any():
            pivot = mine.assign(cell=cells(mine)).pivot_table(
                index=["solver", "budget_s"], columns="against_budget_s", values="cell", aggfunc="first"
            )
            pivot.columns = [f"own start {b:g} s" for b in pivot.columns]
            pivot = pivot.reset_index().rename(columns={"budget_s": f"{focus} budget (s)"}).fillna(MISSING)
            lines += [
                f"{focus} at one budget against the solver's own start at the same or a longer one:",
                "",
                _markdown(pivot),
            ]
    return lines


def _machine_lines(runs: list) -> list[str]:
    """The machine of every evaluate invocation, as stored with its results."""
    lines = ["## Machine", ""]
    rows = [
        (k + 1, run.get("dataset", MISSING), describe(run["machine"]))
        for k, run in enumerate(runs)
        if run.get("machine")
    ]
    if not rows:
        return lines + ["_Not recorded: these results were written by a version that did not store the machine._", ""]
    lines += [
        "Measured when each `olistvrp evaluate` invocation started; timings in the results ran under these conditions.",
        "",
    ]
    lines += ["| invocation | dataset | machine |", "|---|---|---|"] + [f"| {k} | {d} | {m} |" for k, d, m in rows]
    unrecorded = len(runs) - len(rows)
    if unrecorded:
        lines += ["", f"{unrecorded} earlier invocation(s) did not record the machine."]
    return lines + [""]
