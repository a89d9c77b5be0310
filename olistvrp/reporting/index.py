"""The report folder from a results file alone: `index.md`, `index.html`, the CSV tables and the figures.

The page is built once as a list of blocks (headings, text, tables, figures)
and rendered twice: as Markdown and as a self-contained HTML page
(olistvrp.reporting.webpage). Every name that comes from the results (datasets,
instances, starts, messages) is escaped by the renderer, never trusted as markup.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from olistvrp.core.io import sweep_temporaries, write_bytes_atomic
from olistvrp.core.machine import describe
from olistvrp.core.plotting import save_figure, save_figure_formats
from olistvrp.evaluation import stats
from olistvrp.evaluation.store import read_results
from olistvrp.reporting import figures, maps, webpage
from olistvrp.reporting.leaderboard import leaderboard
from olistvrp.reporting.maps import RoadGeometry

TABLES = (
    "leaderboard",
    "mean_gap",
    "seed_spread",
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
_REPORT_FILE = re.compile(r"^(index\.(md|html)|fig\d+[a-z]?_[\w-]+\.(png|pdf|svg)|(" + "|".join(TABLES) + r")\.csv)$")
SCOPE = ["dataset", "customers"]


# -- the page as blocks --------------------------------------------------------------------------


@dataclass(frozen=True)
class Heading:
    level: int
    text: str  # plain text: escaped when rendered


@dataclass(frozen=True)
class Text:
    """A paragraph: `template` is authored Markdown (code spans in backticks); `names` are
    user-given values put into its `{}` fields, escaped for each output."""

    template: str
    names: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Table:
    frame: pd.DataFrame
    label: str = ""  # a bold line above the table (plain text)


@dataclass(frozen=True)
class FigureBlock:
    figure: webpage.Figure


_MD_SPECIAL = re.compile(r"([\\`*_{}\[\]()<>#|!~])")


def md_escape(value) -> str:
    """Text that Markdown shows as written: every markup character backslash-escaped, one line."""
    return _MD_SPECIAL.sub(r"\\\1", " ".join(str(value).split()))


def _md_text(text: str) -> str:
    """Plain text for Markdown: as it is when it holds no markup (numbers, intervals like "1.23 [0.98, 1.50]",
    words), else escaped."""
    return text if _MD_PLAIN.fullmatch(text) and "](" not in text else md_escape(text)


_MD_PLAIN = re.compile(r"[-A-Za-z0-9.,\s\[\]()=;:/%+']*")


def _cell_md(value) -> str:
    return _md_text(_cell(value))


def render_markdown(blocks: Sequence[Any]) -> str:
    lines: list[str] = []
    for block in blocks:
        if isinstance(block, Heading):
            lines += ["#" * block.level + " " + _md_text(block.text), ""]
        elif isinstance(block, Text):
            lines += [block.template.format(**{k: md_escape(v) for k, v in block.names.items()}), ""]
        elif isinstance(block, Table):
            if block.label:
                lines += [f"**{md_escape(block.label)}**", ""]
            lines += [_markdown(block.frame)]
        else:
            fig = block.figure
            lines += [f"### {_md_text(fig.title)}", ""]
            if fig.path is None:
                lines += [f"_Skipped: {md_escape(fig.why)}._", ""]
            else:
                name = fig.path.stem
                lines += [
                    md_escape(fig.caption),
                    "",
                    f"![{md_escape(fig.title)}]({fig.path.name})",
                    "",
                    f"Vector: [{name}.pdf]({name}.pdf), [{name}.svg]({name}.svg).",
                    "",
                ]
    return "\n".join(lines)


def render_html(blocks: Sequence[Any], title: str) -> str:
    """The same blocks as one self-contained page: level-2 headings start the sections."""
    sections: list[list[Any]] = []
    intro: list[str] = []
    for block in blocks:
        if isinstance(block, Heading) and block.level == 2:
            sections.append([block.text, []])
            continue
        if isinstance(block, Heading) and block.level == 1:
            continue  # the page's title
        html = _block_html(block, table_id=f"t{sum(len(s[1]) for s in sections)}")
        (sections[-1][1] if sections else intro).append(html)
    anchors = [(re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-"), text, "".join(body)) for text, body in sections]
    return webpage.page(title, "".join(intro), anchors)


def _block_html(block: Any, table_id: str) -> str:
    if isinstance(block, Heading):
        return f"<h{block.level}>{webpage.esc(block.text)}</h{block.level}>"
    if isinstance(block, Text):
        text = webpage.esc(block.template)
        text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
        text = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", text)
        text = re.sub(r"(?<!\w)_([^_]+)_(?!\w)", r"<em>\1</em>", text)
        text = re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", r'<a href="\2">\1</a>', text)  # the authored links (CSVs)
        return "<p>" + text.format(**{k: webpage.esc(v) for k, v in block.names.items()}) + "</p>"
    if isinstance(block, Table):
        label = f"<p><b>{webpage.esc(block.label)}</b></p>" if block.label else ""
        return label + webpage.table(block.frame, table_id)
    return webpage.figure(block.figure)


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
    header = "| " + " | ".join(_cell_md(c) for c in table.columns) + " |"
    rule = "|" + "|".join("---" for _ in table.columns) + "|"
    body = ["| " + " | ".join(_cell_md(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join([header, rule, *body]) + "\n"


def _write_csv(table: pd.DataFrame, path: Path) -> None:
    write_bytes_atomic(path, table.to_csv(index=False, float_format="%.6g").encode())


def tables(df: pd.DataFrame, focus: str = FOCUS) -> dict[str, pd.DataFrame]:
    """Every table per (dataset, size): results of different problems are never pooled."""
    main = figures.main_rows(df)
    # Each solver's initializers are compared on their own common set (as the
    # paper's Extended Data tables do); a complete pipeline forms its own set.
    scope = (*SCOPE, "solver", "budget_s")
    return {
        "leaderboard": leaderboard(main),
        "mean_gap": stats.mean_gaps(main, scope=scope, by=("method",)),
        "seed_spread": stats.seed_spread(main, scope=scope, by=("method",)),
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


def _scope_label(dataset, customers) -> str:
    return f"{dataset}, N-1 = {customers} customers"


def _per_scope(table: pd.DataFrame, render: Callable[[pd.DataFrame], pd.DataFrame]) -> list[Any]:
    """One sub-table per (dataset, size), each under its own label."""
    if table.empty:
        return [Text("_(no rows)_")]
    return [
        Table(render(part.drop(columns=SCOPE)), _scope_label(dataset, customers))
        for (dataset, customers), part in table.groupby(SCOPE, sort=True)
    ]


def _mean_cells(table: pd.DataFrame, column: str, scale: float, digits: int) -> list[str]:
    return [
        _fmt_ci(m, lo, hi, n, scale=scale, digits=digits)
        for m, lo, hi, n in zip(table[column], table["ci_lo"], table["ci_hi"], table["n_instances"], strict=True)
    ]


def failed_rows(df: pd.DataFrame) -> pd.Series:
    """Whether each row is a run that did not finish (a solver or an initializer raised, died or hung)."""
    if "failed" in df.columns:
        return df["failed"].fillna(False).astype(bool)
    from olistvrp.evaluation.store import is_failed  # stores written before rows carried `failed`

    return pd.Series([is_failed(e) for e in df["errors"]], index=df.index, dtype=bool)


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
    """Write every figure that has data (PNG, PDF, SVG), the CSV tables, index.md and index.html
    into a staging folder, then move it into place as `out`.

    Parameters
    ----------
    results
        A results parquet written by `olistvrp evaluate` (or its .parts journal).
    out
        The report folder; replaced as a whole, files that are no report's (a results file) are kept.
    best_known_file, instances
        External best-known costs, and the datasets whose instances check their .sol routes
        (default: the datasets named in the results).
    osrm_url
        An osrm-routed for Figure 8's road geometry (cached in `out/route-geometry.json`); without it
        one is started over the local OSM extract that covers the instances, when there is one.
    focus
        The initializer the paired comparison sets against every other start (default earli).
    say
        Where progress and skip reasons go (stderr by default).

    Returns
    -------
    dict
        Figure name -> its PNG path, or the reason it was skipped.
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
        made, captions, drawing = _write_figures(df, meta, stage, out, osrm_url, say, focus)
        parts = tables(df, focus)
        for name, table in parts.items():
            _write_csv(table, stage / f"{name}.csv")
        blocks = _blocks(results, df, meta, parts, made, captions, external is not None, focus)
        write_bytes_atomic(stage / "index.md", render_markdown(blocks).encode())
        write_bytes_atomic(stage / "index.html", render_html(blocks, TITLE).encode())
        _move_into_place(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    made = {k: (out / v.name if isinstance(v, Path) else v) for k, v in made.items()}
    say(f"report: {out / 'index.md'}, {out / 'index.html'}" + (f" (Figure 8: {drawing})" if drawing else ""))
    return made


TITLE = "olistvrp evaluation report"


def _points(df: pd.DataFrame, meta: Mapping[str, Any]) -> tuple[list[float], list[float]]:
    """Every (lng, lat) of the instances in the results (none for planar instances)."""
    lng: list[float] = []
    lat: list[float] = []
    wanted = {f"{d}::{i}" for d, i in zip(df["dataset"], df["instance"], strict=True)}
    for key, geo in meta.get("instances", {}).items():
        if key in wanted and "lat" in geo:
            lng += [float(v) for v in geo["lng"]]
            lat += [float(v) for v in geo["lat"]]
    return lng, lat


def _write_figures(df, meta, stage: Path, out: Path, osrm_url: str | None, say, focus: str = FOCUS):
    made: dict[str, Path | str] = {}
    captions: dict[str, str] = {}
    lng, lat = _points(df, meta)
    pbf = maps.local_extract(lng, lat) if lng else None
    server = None
    if osrm_url is None and pbf is not None and df["routes"].notna().any():
        server = maps.osrm_for(pbf, say)
        osrm_url = server.url if server is not None else None
    cached = out / GEOMETRY_CACHE
    road = RoadGeometry(cached, osrm_url) if osrm_url or cached.exists() else None
    drawing = ""
    try:
        for name, title, draw in figures.FIGURES:
            # Figure 8 (the map) also takes the results' metadata, the road geometry and the extract.
            if draw is figures.figure_maps:
                fig, caption = draw(df, meta, road, pbf)  # type: ignore[call-arg]
            elif draw in figures.FOCUSED:
                fig, caption = draw(df, focus=focus)  # type: ignore[call-arg]
            else:
                fig, caption = draw(df)  # type: ignore[call-arg]
            if fig is None:
                made[name] = caption
                say(f"report: {title}: skipped ({caption})")
                continue
            if draw is figures.figure_maps:
                drawing = "OSRM road geometry" if "along OSRM road geometry" in caption else "straight lines"
            paths = (
                _save_map(fig, stage / name) if draw is figures.figure_maps else save_figure_formats(fig, stage / name)
            )
            made[name], captions[name] = paths[0], caption
            say(f"report: {title}: {out / paths[0].name} (+ .pdf, .svg)")
        if road is not None:
            road.save(stage / GEOMETRY_CACHE)  # when nothing was fetched, the old cache carries over
    finally:
        if server is not None:
            server.stop()
    return made, captions, drawing


# A map's road layer is a raster even in PDF and SVG: a lower resolution there keeps every file small
# (the routes and text stay vector); the PNG gets a 256-colour palette (lossless for line art this sparse).
MAP_DPI = {"png": 150, "pdf": 100, "svg": 100}


def _save_map(fig, stem: Path) -> list[Path]:
    from PIL import Image

    paths = [
        save_figure(fig, stem.with_name(f"{stem.name}.{fmt}"), dpi=dpi, close=False) for fmt, dpi in MAP_DPI.items()
    ]
    figures.plt.close(fig)
    with Image.open(paths[0]) as image:
        quantized = image.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    buffer = io.BytesIO()
    quantized.save(buffer, format="PNG", optimize=True)
    write_bytes_atomic(paths[0], buffer.getvalue())
    return paths


def _summary(df: pd.DataFrame, meta: Mapping[str, Any], made: Mapping[str, Any]) -> pd.DataFrame:
    runs = meta.get("runs", [])
    failed = failed_rows(df)
    init_failed = failed & df["errors"].fillna("").str.contains("initializer", regex=False)
    drawn = sum(isinstance(v, Path) for v in made.values())
    items = [
        ("result rows", len(df)),
        ("datasets", ", ".join(sorted(df["dataset"].unique()))),
        ("instances", df.groupby(stats.UNIT).ngroups),
        ("methods", ", ".join(sorted(df["method"].unique()))),
        ("budgets (s)", ", ".join(f"{b:g}" for b in sorted(df["budget_s"].unique()))),
        ("seeds", ", ".join(str(s) for s in sorted(df["seed"].unique()))),
        ("feasible rows", f"{int(df['feasible'].sum())} of {len(df)}"),
        (
            "failed rows (a run raised, died or hung)",
            f"{int(failed.sum())} ({int(init_failed.sum())} of an initializer)",
        ),
        ("rows answered from an anytime trace", int(df["trace_derived"].fillna(False).astype(bool).sum())),
        ("rows with an initializer fallback", int(df["fallback"].notna().sum())),
        ("rows over their budget", int(df["over_budget"].fillna(False).astype(bool).sum())),
        ("rows with errors", int((df["errors"].fillna("[]") != "[]").sum())),
        ("figures", f"{drawn} drawn, {len(made) - drawn} skipped for lack of data"),
        ("solvers skipped (unavailable)", _pairs(meta.get("skipped_solvers", {}))),
        ("initializers skipped (unavailable)", _pairs(meta.get("skipped_initializers", {}))),
        ("tag groups", ", ".join(sorted(df["tags"].unique()))),
        ("evaluate invocations", len(runs)),
    ]
    return pd.DataFrame(items, columns=["item", "value"]).astype(str)


def _pairs(mapping: Mapping[str, Any]) -> str:
    return "; ".join(f"{k}: {v}" for k, v in mapping.items()) or "none"


def _leaderboard_blocks(table: pd.DataFrame) -> list[Any]:
    blocks: list[Any] = [
        Heading(2, "Leaderboard"),
        Text(
            "Untagged runs. The starts of each solver ranked by mean primal integral at the longest budget every "
            "start ran (lower is better; ties by the mean gap there), with the mean gap (%) at every budget, the win "
            "ratio (%) against the solver's own start at that budget (wins / losses), and the rows that fell back "
            "to another start or overran their budget. 95% bootstrap CIs over instances."
        ),
    ]
    if table.empty:
        return [*blocks, Text("_(no rows)_")]
    gap_columns = sorted((c for c in table.columns if c.startswith("gap@")), key=lambda c: float(c[4:]))
    for (dataset, customers, solver), part in table.groupby(["dataset", "customers", "solver"], sort=True):
        longest = float(part["budget_s"].iloc[0])
        rows = pd.DataFrame(
            {
                "rank": part["rank"],
                "start": part["start"].replace({"none": "own start"}),
                f"primal integral ({longest:g} s)": [
                    _fmt_ci(m, lo, hi, n, scale=1.0)
                    for m, lo, hi, n in zip(part["pi"], part["pi_lo"], part["pi_hi"], part["n_instances"], strict=True)
                ],
            }
        )
        for column in gap_columns:
            b = column[4:]
            rows[f"gap {b} s"] = [
                _fmt_ci(m, lo, hi, 2)
                for m, lo, hi in zip(part[column], part[f"gap_lo@{b}"], part[f"gap_hi@{b}"], strict=True)
            ]
        rows["win vs own start"] = [
            MISSING if s == "none" else f"{_fmt_ci(w, lo, hi, a + b, digits=1)} ({a} / {b})"
            for s, w, lo, hi, a, b in zip(
                part["start"],
                part["win_ratio"],
                part["win_lo"],
                part["win_hi"],
                part["wins"],
                part["losses"],
                strict=True,
            )
        ]
        rows["fallbacks"] = part["fallbacks"].to_numpy()
        rows["overruns"] = part["overruns"].to_numpy()
        blocks.append(Table(rows.reset_index(drop=True), f"{_scope_label(dataset, customers)}, {solver}"))
    return blocks


def _blocks(results, df, meta, parts, made, captions, has_external, focus: str = FOCUS) -> list[Any]:
    blocks: list[Any] = [Heading(1, TITLE)]
    blocks.append(
        Text(
            "Regenerated from {results} alone by `olistvrp report`. Gap = (cost - best) / best, where best is "
            "the lowest feasible cost over all stored results"
            + (" and the external best-known file" if has_external else "")
            + ". Every table is per dataset and problem size (N-1 customers); nothing is pooled across them. Means are "
            "over instances where every compared method had a value; intervals are 95% percentile bootstrap CIs over "
            "instances (9999 resamples, seed 0), given only from two or more values: `(n=1)` marks a single value, "
            "`(all n equal)` values without spread. `-` marks a cell with no data (e.g. a budget not run).",
            {"results": str(results)},
        )
    )
    blocks += [Heading(2, "Run summary"), Table(_summary(df, meta, made))]
    blocks += _machine_blocks(meta.get("runs", []))
    blocks += _leaderboard_blocks(parts["leaderboard"])

    def gap_cells(part):
        return _budget_pivot(part, ["solver", "method"], _mean_cells(part, "mean_gap", 100.0, 2))

    blocks += [
        Heading(2, "Mean gap to best known (%), with 95% CI"),
        Text(
            "Untagged (main) runs. Each solver's methods are averaged over the instances where all of them were "
            "feasible; the counts below give the instances used and excluded."
        ),
        *_per_scope(parts["mean_gap"], gap_cells),
    ]
    excl = parts["mean_gap"].groupby([*SCOPE, "solver", "budget_s"])[["n_instances", "excluded"]].max().reset_index()
    blocks += [Table(excl, "Instances used / excluded per budget")]
    blocks += _spread_blocks(parts["seed_spread"], df)
    blocks += _paired_blocks(parts["paired_difference"], focus)

    def integral_cells(part):
        return _budget_pivot(part, ["solver", "method"], _mean_cells(part, "mean_primal_integral", 1.0, 2))

    blocks += [
        Heading(2, "Primal integral (DIMACS), with 95% CI"),
        Text(
            "Per run, from its stored anytime trace: PI = 100 x (sum over i of v(i-1) (t(i) - t(i-1)) + v(n) "
            "(T - t(n))) / (T x BKS) - 100, the incumbent cost v integrated over the budget T relative to the "
            "best-known cost BKS, with v = 1.1 x BKS before the first solution (so 0 = the best known at once, 10 = "
            "nothing found). Times count from the start of the budget, initializer time included. Lower is better."
        ),
    ]
    missing_traces = int(df["primal_integral"].isna().sum())
    if missing_traces:
        blocks.append(Text(f"{missing_traces} rows hold a solution but no trace and have no primal integral."))
    blocks += _per_scope(parts["primal_integral"], integral_cells)

    one_tag = df["tags"].nunique() == 1

    def win_cells(part):
        cells = [
            _fmt_ci(m, lo, hi, w + l_, digits=1)
            for m, lo, hi, w, l_ in zip(
                part["win_ratio"], part["ci_lo"], part["ci_hi"], part["wins"], part["losses"], strict=True
            )
        ]
        columns = ([] if one_tag else ["tags"]) + ["solver", "budget_s", "initializer", "wins", "losses", "ties"]
        return part.assign(win_ratio_pct=cells)[[*columns, "win_ratio_pct"]]

    blocks += [
        Heading(2, "Win ratio against the random start"),
        Text(
            "Hierarchical: feasible beats infeasible, then lower cost; ties (equal cost or both infeasible) excluded."
        ),
        *_per_scope(parts["win_ratio"], win_cells),
    ]

    def feasible_cells(part):
        cells = [
            _fmt_ci(m, lo, hi, n, digits=1)
            for m, lo, hi, n in zip(part["feasible_rate"], part["ci_lo"], part["ci_hi"], part["n_runs"], strict=True)
        ]
        table = _budget_pivot(part, ["tags", "method"], cells)
        return table.drop(columns="tags") if one_tag else table

    blocks += [Heading(2, "Feasibility rate per budget (%)"), *_per_scope(parts["feasibility"], feasible_cells)]
    blocks += _message_blocks(df)
    blocks += [Heading(2, "Figures"), Text("Each figure is also written as vector PDF and SVG beside the PNG.")]
    for name, title, _ in figures.FIGURES:
        got = made[name]
        if isinstance(got, Path):
            blocks.append(FigureBlock(webpage.Figure(name, title, captions[name], path=got)))
        else:
            blocks.append(FigureBlock(webpage.Figure(name, title, why=got)))
    blocks += [Heading(2, "Tables (CSV)"), Text(" ".join(f"[{name}.csv]({name}.csv)" for name in parts))]
    return blocks


def _spread_blocks(table: pd.DataFrame, df: pd.DataFrame) -> list[Any]:
    """How far the mean gap moved from seed to seed: what a rerun's means are judged against."""
    blocks: list[Any] = [Heading(2, "Seed-to-seed spread of the mean gap (points)")]
    if table.empty:
        seeds = ", ".join(str(s) for s in sorted(df["seed"].unique()))
        return [
            *blocks,
            Text(
                "One seed per run (seed {seeds}): no seed-to-seed spread; the intervals above are over instances.",
                {"seeds": seeds},
            ),
        ]
    blocks.append(
        Text(
            "Per method and budget, the standard deviation of one seed's mean gap over the same instances as the "
            "table above: from the seed means, then from the instances' own seed-to-seed variation (root mean "
            "per-instance variance over seeds, over the number of instances: many more degrees of freedom), then "
            "(lowest to highest seed mean). `olistvrp study compare` judges a rerun's means against the larger "
            "of the two."
        )
    )

    def cells(part):
        spread = [
            f"{100 * sd:.2f} / {100 * f:.2f} ({100 * lo:.2f} to {100 * hi:.2f})"
            for sd, f, lo, hi in zip(part["sd"], part["instance_sd"], part["lowest"], part["highest"], strict=True)
        ]
        return _budget_pivot(part, ["solver", "method"], spread)

    return [*blocks, *_per_scope(table, cells)]


def _message_blocks(df: pd.DataFrame) -> list[Any]:
    blocks: list[Any] = [
        Heading(2, "Errors, fallbacks and notes"),
        Text(
            "Every distinct message stored in the results (measured numbers shown as #), with the number of rows "
            "that carry it."
        ),
    ]
    messages: list[tuple[str, object]] = []
    for column in ("errors", "notes"):
        for text in df[column].dropna():
            messages.extend((column, m) for m in json.loads(text))
    messages.extend(("fallback", m) for m in df["fallback"].dropna())
    if not messages:
        return [*blocks, Text("_(none)_")]
    # Measured numbers (0.064 s, ...) would split one message into many.
    messages = [(kind, re.sub(r"\d+\.\d{2,}", "#", str(m))) for kind, m in messages]
    counted = pd.DataFrame(messages, columns=["kind", "message"]).value_counts().reset_index(name="rows")
    counted["message"] = counted["message"].str.slice(0, 200)
    return [*blocks, Table(counted.head(25))]


def _paired_blocks(table: pd.DataFrame, focus: str) -> list[Any]:
    """The focus start against each other start, paired per instance (two tables per dataset)."""
    blocks: list[Any] = [Heading(2, f"{focus} against each start, paired per instance")]
    if table.empty:
        return [*blocks, Text("_No {focus} rows._", {"focus": focus})]
    blocks.append(
        Text(
            "Untagged runs. Per instance, gap with {focus} minus gap with the other start, in points (negative: "
            "{focus} better), mean with a 95% bootstrap CI over the instances where both runs kept within their "
            "budget, then the number of instances {focus} won and lost. An interval that holds 0 does not tell the "
            "two starts apart.",
            {"focus": focus},
        )
    )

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
                strict=True,
            )
        ]

    same = table[table["budget_s"] == table["against_budget_s"]]
    longer = table[table["against"] == "none"]  # paired_differences never pairs with a shorter budget
    for (dataset, customers), part in same.groupby(SCOPE, sort=True):
        pivot = _budget_pivot(part, ["solver", "against"], cells(part)).replace({"against": {"none": "own start"}})
        blocks.append(Table(pivot, f"{_scope_label(dataset, customers)}: at the same budget"))
        mine = longer[(longer["dataset"] == dataset) & (longer["customers"] == customers)]
        if (mine["budget_s"] < mine["against_budget_s"]).any():
            pivot = mine.assign(cell=cells(mine)).pivot_table(
                index=["solver", "budget_s"], columns="against_budget_s", values="cell", aggfunc="first"
            )
            pivot.columns = [f"own start {b:g} s" for b in pivot.columns]
            pivot = pivot.reset_index().rename(columns={"budget_s": f"{focus} budget (s)"}).fillna(MISSING)
            blocks.append(
                Table(pivot, f"{focus} at one budget against the solver's own start at the same or a longer one")
            )
    return blocks


def _machine_blocks(runs: list) -> list[Any]:
    """The machine of every evaluate invocation, as stored with its results."""
    blocks: list[Any] = [Heading(2, "Machine")]
    rows = [
        (k + 1, run.get("dataset", MISSING), describe(run["machine"]))
        for k, run in enumerate(runs)
        if run.get("machine")
    ]
    if not rows:
        return [
            *blocks,
            Text("_Not recorded: these results were written by a version that did not store the machine._"),
        ]
    blocks += [
        Text(
            "Measured when each `olistvrp evaluate` invocation started; timings in the results ran under these "
            "conditions."
        ),
        Table(pd.DataFrame(rows, columns=["invocation", "dataset", "machine"])),
    ]
    unrecorded = len(runs) - len(rows)
    if unrecorded:
        blocks.append(Text(f"{unrecorded} earlier invocation(s) did not record the machine."))
    return blocks
