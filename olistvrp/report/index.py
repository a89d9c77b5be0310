"""`reports/index.md` and the CSV tables, from a results file alone."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Callable, Mapping

import pandas as pd

from olistvrp.evaluate import stats
from olistvrp.evaluate.store import read_results
from olistvrp.io import write_bytes_atomic
from olistvrp.plotting import save_figure
from olistvrp.report import figures


def _fmt_ci(mean: float, lo: float, hi: float, scale: float = 100.0, digits: int = 2) -> str:
    if pd.isna(mean):
        return "n/a"
    return f"{scale * mean:.{digits}f} [{scale * lo:.{digits}f}, {scale * hi:.{digits}f}]"


def _markdown(table: pd.DataFrame) -> str:
    if table.empty:
        return "_(no rows)_\n"
    header = "| " + " | ".join(map(str, table.columns)) + " |"
    rule = "|" + "|".join("---" for _ in table.columns) + "|"
    lines = [header, rule] + ["| " + " | ".join(str(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def _write_csv(table: pd.DataFrame, path: Path) -> None:
    write_bytes_atomic(path, table.to_csv(index=False, float_format="%.6g").encode())


def tables(df: pd.DataFrame) -> dict[str, pd.DataFrame]:
    main = figures.main_rows(df)
    # Each solver's initializers are compared on their own common set (as the
    # paper's Extended Data tables do); a complete pipeline forms its own set.
    mean_gap = stats.mean_gaps(main, scope=("dataset", "customers", "solver", "budget_s"), by=("method",))
    return {
        "mean_gap": mean_gap,
        "win_ratio": stats.win_ratios(df, scope=("tags", "solver", "budget_s")),
        "feasibility": stats.feasibility(df, scope=("tags", "method", "budget_s")),
        "cost_reduction": stats.cost_reduction(df),
        "best_known": df.groupby(stats.UNIT)["best_cost"].first().reset_index(),
    }


def _gap_pivot(mean_gap: pd.DataFrame) -> pd.DataFrame:
    table = mean_gap.assign(cell=[_fmt_ci(m, lo, hi) for m, lo, hi in zip(mean_gap["mean_gap"], mean_gap["ci_lo"], mean_gap["ci_hi"])])
    pivot = table.pivot_table(index=["dataset", "customers", "method"], columns="budget_s", values="cell", aggfunc="first")
    pivot.columns = [f"{b:g} s" for b in pivot.columns]
    return pivot.reset_index()


def write_report(
    results: str | Path,
    out: str | Path,
    *,
    best_known_file: str | Path | None = None,
    say: Callable[[str], None] = lambda m: print(m, file=sys.stderr, flush=True),
) -> dict[str, Path | str]:
    """Write every figure that has data, the CSV tables and index.md; returns figure name -> path or skip note."""
    out = Path(out)
    df, meta = read_results(results)
    if df.empty:
        raise ValueError(f"{results}: holds no result rows")
    external: Mapping[str, float] | None = dict(meta.get("best_known", {})) or None
    if best_known_file:
        external = {**(external or {}), **stats.read_best_known(best_known_file)}
    df = figures.prepare(df, external)
    out.mkdir(parents=True, exist_ok=True)

    made: dict[str, Path | str] = {}
    captions: dict[str, str] = {}
    for name, title, draw in figures.FIGURES:
        fig, caption = draw(df, meta) if draw is figures.figure_maps else draw(df)
        if fig is None:
            made[name] = caption
            say(f"report: {title}: skipped ({caption})")
            continue
        path = out / f"{name}.png"
        save_figure(fig, path, dpi=120)
        made[name], captions[name] = path, caption
        say(f"report: {title}: {path}")

    parts = tables(df)
    for name, table in parts.items():
        _write_csv(table, out / f"{name}.csv")
    text = _index_text(results, df, meta, parts, made, captions, external is not None)
    write_bytes_atomic(out / "index.md", text.encode())
    say(f"report: {out / 'index.md'}")
    return made


def _index_text(results, df, meta, parts, made, captions, has_external) -> str:
    lines = ["# olistvrp evaluation report", ""]
    lines.append(f"Regenerated from `{results}` alone by `olistvrp report`. Gap = (cost - best) / best, where best is "
                 "the lowest feasible cost over all stored results" + (" and the external best-known file" if has_external else "")
                 + ". Means are over instances where every compared method was feasible; intervals are 95% percentile "
                 "bootstrap CIs over instances (9999 resamples, seed 0).")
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
        ("solvers skipped (unavailable)", "; ".join(f"{k}: {v}" for k, v in meta.get("skipped_solvers", {}).items()) or "none"),
        ("initializers skipped (unavailable)", "; ".join(f"{k}: {v}" for k, v in meta.get("skipped_initializers", {}).items()) or "none"),
        ("tag groups", ", ".join(sorted(df["tags"].unique()))),
        ("evaluate invocations", len(runs)),
    ]
    lines += ["| item | value |", "|---|---|"] + [f"| {k} | {v} |" for k, v in summary] + [""]

    lines += ["## Mean gap to best known (%), with 95% CI", "",
              "Untagged (main) runs. Each solver's methods are averaged over the instances where all of them were feasible; "
              "`excluded` counts the instances left out.", ""]
    lines.append(_markdown(_gap_pivot(parts["mean_gap"])) if not parts["mean_gap"].empty else "_(no rows)_\n")
    excl = parts["mean_gap"].groupby(["dataset", "customers", "solver", "budget_s"])[["n_instances", "excluded"]].max().reset_index()
    lines += ["Instances used / excluded per budget:", "", _markdown(excl)]

    lines += ["## Win ratio against the random start", "",
              "Hierarchical: feasible beats infeasible, then lower cost; ties (equal cost or both infeasible) excluded.", ""]
    wr = parts["win_ratio"]
    if not wr.empty:
        wr = wr.assign(win_ratio_pct=[_fmt_ci(m, lo, hi, digits=1) for m, lo, hi in zip(wr["win_ratio"], wr["ci_lo"], wr["ci_hi"])])
        wr = wr[["tags", "solver", "budget_s", "initializer", "wins", "losses", "ties", "win_ratio_pct"]]
    lines.append(_markdown(wr))

    lines += ["## Feasibility rate per budget (%)", ""]
    fe = parts["feasibility"]
    if not fe.empty:
        fe = fe.assign(rate_pct=[_fmt_ci(m, lo, hi, digits=1) for m, lo, hi in zip(fe["feasible_rate"], fe["ci_lo"], fe["ci_hi"])])
        fe = fe.pivot_table(index=["tags", "method"], columns="budget_s", values="rate_pct", aggfunc="first")
        fe.columns = [f"{b:g} s" for b in fe.columns]
        fe = fe.reset_index()
    lines.append(_markdown(fe))

    lines += ["## Errors, fallbacks and notes", "",
              "Every distinct message stored in the results (measured numbers shown as #), with the number of rows that carry it.", ""]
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
    lines += ["## Figures", ""]
    for name, title, _ in figures.FIGURES:
        got = made[name]
        if isinstance(got, Path):
            lines += [f"### {title}", "", captions[name], "", f"![{title}]({got.name})", ""]
        else:
            lines += [f"### {title}", "", f"_Skipped: {got}._", ""]
    lines += ["## Tables (CSV)", ""]
    lines += [f"- [{name}.csv]({name}.csv)" for name in parts] + [""]
    return "\n".join(lines)
