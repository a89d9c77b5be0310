"""The paper's figures, drawn from stored results alone (matplotlib, Agg).

Each `figure_*` function takes the prepared results (rows with `method`
and `gap`, see `prepare`) and returns `(Figure, caption)`, or `(None, why)`
when the results hold nothing the figure could show. Figure numbers follow the
EARLI paper. Every figure draws each start and solver in its one style
(olistvrp.reporting.styles); titles stay short (suite, N, solver) and the
provenance goes to the caption.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib.ticker
import numpy as np
import pandas as pd

from olistvrp.core.plotting import pyplot
from olistvrp.evaluation import stats
from olistvrp.reporting import maps
from olistvrp.reporting.styles import (
    LEARNED,
    OWN_START,
    Style,
    route_style,
    solver_order,
    solver_style,
    start_order,
    start_style,
)

plt = pyplot()

MAIN_TAGS = "{}"
MAX_GROUPS = 3  # (dataset, size) rows drawn in a figure
FOCUS = ("earli", "nn", "tnt", "qbl")  # which initializer a single-method figure shows, in preference
BAND_ALPHA = 0.15
BUDGET_COLOURS = ("#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9")  # series that are budgets
BUDGET_MARKERS = ("o", "s", "^", "D", "v")


def prepare(df: pd.DataFrame, external_best: Mapping[str, float] | None = None) -> pd.DataFrame:
    """Rows with `method`, `best_cost`, `gap`, and `customers` added."""
    df = stats.with_methods(df)
    df = stats.add_gaps(df, stats.best_known(df, external_best))
    df["customers"] = df["size"].astype(int) - 1
    return df


def main_rows(df: pd.DataFrame) -> pd.DataFrame:
    """The main experiment: untagged rows (tagged ones are sensitivity runs) or, if none, all."""
    untagged = df[df["tags"] == MAIN_TAGS]
    return untagged if not untagged.empty else df


# -- shared pieces -------------------------------------------------------------------------------


def short_name(dataset: str) -> str:
    """A dataset's name without its folder and content hash ('olist-geo-sao-paulo-osrm-v1')."""
    return Path(str(dataset)).name.split("@", 1)[0]


def _where(dataset: str, customers: int) -> str:
    return f"{short_name(dataset)}, N={int(customers) + 1}"


def _groups(df: pd.DataFrame) -> list[tuple[str, int]]:
    """The (dataset, size) pairs with most rows, at most MAX_GROUPS: one row of panels each."""
    counts = df.groupby(["dataset", "customers"]).size().sort_values(ascending=False, kind="mergesort")
    return list(counts.index[:MAX_GROUPS])


def _pct(values) -> np.ndarray:
    return 100 * np.asarray(values, dtype=float)


def _panels(cols: int, rows: int = 1, width: float = 4.4, height: float = 3.4):
    """A grid of panels laid out by matplotlib's constrained layout (no overlapping or clipped text)."""
    fig, axes = plt.subplots(
        rows, max(1, cols), figsize=(width * max(1, cols), height * rows), squeeze=False, layout="constrained"
    )
    return fig, axes


def _budget_style(k: int) -> Style:
    return Style(BUDGET_COLOURS[k % len(BUDGET_COLOURS)], BUDGET_MARKERS[k % len(BUDGET_MARKERS)])


def _label(start: str, solver: str) -> str:
    return "solver's own start" if start == OWN_START else start


def _line(ax, x, table: pd.DataFrame, value: str, label: str, style: Style, band: bool) -> bool:
    """A line, with its CI band when `band`; False (nothing drawn) when every value is missing."""
    keep = table[value].notna().to_numpy()
    if not keep.any():
        return False
    x = np.asarray(x, dtype=float)[keep]
    table = table[keep]
    ax.plot(x, _pct(table[value]), label=label, markersize=5, linewidth=1.6, **style.line())
    if band:
        ax.fill_between(x, _pct(table["ci_lo"]), _pct(table["ci_hi"]), color=style.color, alpha=BAND_ALPHA, lw=0)
    return True


def _log_ticks(ax, ticks) -> None:
    """A log x axis labelled with exactly `ticks` (the budgets run, not reference lines' x)."""
    ax.set_xscale("log")
    ticks = sorted({float(t) for t in ticks})
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())


def _empty(ax, why: str) -> None:
    ax.text(0.5, 0.5, why, transform=ax.transAxes, ha="center", va="center", fontsize=8, wrap=True)
    ax.set_xticks([])
    ax.set_yticks([])


def _legend(fig, axes) -> None:
    """One legend for the whole figure, below the panels: the series are the same in every panel."""
    handles: dict[str, Any] = {}
    for ax in np.ravel(axes):
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    if handles:
        fig.legend(
            list(handles.values()),
            list(handles),
            loc="outside lower center",
            ncols=min(len(handles), 5),
            fontsize=8,
            frameon=False,
        )


def _counts(table: pd.DataFrame) -> str:
    """'8 instances' or '7-8 instances (up to 1 excluded)': the common sets differ per budget."""
    if table.empty:
        return "no instances"
    lo, hi, excluded = int(table["n_instances"].min()), int(table["n_instances"].max()), int(table["excluded"].max())
    used = f"{hi}" if lo == hi else f"{lo}-{hi}"
    return f"{used} instances" + (f" (up to {excluded} excluded)" if excluded else "")


def _columns(df: pd.DataFrame) -> tuple[list[str], list[str]]:
    """Solvers that took other starts (one panel each, own start as reference), and complete pipelines
    (solvers run only from their own start: one shared panel)."""
    with_starts = solver_order(df.loc[df["initializer"] != OWN_START, "solver"].unique())
    pipelines = solver_order(set(df["solver"]) - set(with_starts))
    return with_starts, pipelines


def _panel_rows(here: pd.DataFrame, column: str, pipelines: list[str]) -> pd.DataFrame:
    if column == PIPELINES:
        return here[here["solver"].isin(pipelines)]
    return here[here["solver"] == column]


PIPELINES = "complete pipelines"


def _budget_near(df: pd.DataFrame, target: float = 1.0) -> float:
    budgets = np.array(sorted(df["budget_s"].unique()))
    return float(budgets[np.argmin(np.abs(np.log(budgets / target)))])


def _series(table: pd.DataFrame, column: str):
    """(solver, start, style, label) of each line of a panel, in the fixed legend order."""
    if column == PIPELINES:
        for solver in solver_order(table["solver"].unique()):
            yield solver, OWN_START, solver_style(solver), solver
        return
    for start in start_order(table["initializer"].unique()):
        yield column, start, start_style(start), _label(start, column)


# -- Figure 3: gap vs time budget, and each start against the own start ----------------------------


def figure_gap_vs_budget(df: pd.DataFrame, focus: str = LEARNED):
    df = main_rows(df)
    if df.empty:
        return None, "no results"
    if df["budget_s"].nunique() < 2:
        return None, "needs at least two budgets"
    with_starts, pipelines = _columns(df)
    columns = with_starts + ([PIPELINES] if pipelines else [])
    groups = _groups(df)
    paired = {g: _paired_to_own(df[(df["dataset"] == g[0]) & (df["customers"] == g[1])]) for g in groups}
    has_pairs = any(not p.empty for p in paired.values())
    rows_per_group = 2 if has_pairs else 1
    fig, axes = _panels(len(columns), rows=rows_per_group * len(groups))
    counts = []
    for r, (dataset, customers) in enumerate(groups):
        here = df[(df["dataset"] == dataset) & (df["customers"] == customers)]
        for c, column in enumerate(columns):
            ax = axes[rows_per_group * r, c]
            rows = _panel_rows(here, column, pipelines)
            by = ("solver",) if column == PIPELINES else ("initializer",)
            table = stats.mean_gaps(rows, scope=("budget_s",), by=by)
            drawn = False
            focus_here = focus in set(table.get("initializer", ()))
            for solver, start, style, label in _series(table, column):
                key = "solver" if column == PIPELINES else "initializer"
                part = table[table[key] == (solver if column == PIPELINES else start)].sort_values("budget_s")
                # Bands only where they stay readable: the focus start's and the own start's.
                band = column == PIPELINES or start == focus or (start == OWN_START and not focus_here)
                drawn |= _line(ax, part["budget_s"], part, "mean_gap", label, style, band)
            ax.set_title(f"{column}, {_where(dataset, customers)}", fontsize=9)
            ax.set_ylabel("mean gap to best known (%)", fontsize=8)
            ax.set_xlabel("time budget (s)", fontsize=8)
            if drawn:
                _log_ticks(ax, table["budget_s"])
                counts.append(f"{column} on {dataset}: {_counts(table)}")
            else:
                _empty(ax, "no instance where every start was feasible")
            ax.grid(alpha=0.3)
            if has_pairs:
                _paired_panel(axes[rows_per_group * r + 1, c], paired[(dataset, customers)], column)
    _legend(fig, axes)
    fig.suptitle("Gap vs time budget", fontsize=11)
    return fig, (
        "Top: mean gap to the best-known cost vs time budget, one panel per solver, one line per start; the solver's "
        f"own start is the black dashed line; bands (95% bootstrap CI over instances) for {focus} and the own start "
        "only. Bottom: each start minus the solver's own start, paired per instance (percentage points; below 0 = "
        "better than the own start), mean with a 95% bootstrap CI. Means over the instances where every line of the "
        "panel was feasible: " + "; ".join(counts) + "."
    )


def _paired_to_own(rows: pd.DataFrame) -> pd.DataFrame:
    """gap(start) - gap(own start) per instance and budget, its mean and CI, per (solver, start)."""
    table = stats.paired_differences(rows, OWN_START, scope=("solver",))
    table = table[table["budget_s"] == table["against_budget_s"]]
    # paired_differences centres on the own start: flip the sign so that each start is measured against it.
    return table.assign(mean_diff=-table["mean_diff"], ci_lo=-table["ci_hi"], ci_hi=-table["ci_lo"])


def _paired_panel(ax, table: pd.DataFrame, column: str) -> None:
    mine = table[table["solver"] == column] if column != PIPELINES else table.iloc[0:0]
    if mine.empty:
        ax.axis("off")
        return
    starts = start_order(mine["against"].unique())
    budgets = sorted(mine["budget_s"].unique())
    ax.axhline(0, **{**start_style(OWN_START).line(), "marker": None}, linewidth=1.2, label=_label(OWN_START, column))
    for k, start in enumerate(starts):
        part = mine[mine["against"] == start].sort_values("budget_s")
        shift = np.exp(0.08 * (k - (len(starts) - 1) / 2))  # side by side on the log axis
        mean, lo, hi = _pct(part["mean_diff"]), _pct(part["ci_lo"]), _pct(part["ci_hi"])
        err = np.vstack([mean - np.where(np.isnan(lo), mean, lo), np.where(np.isnan(hi), mean, hi) - mean])
        style = start_style(start)
        ax.errorbar(
            part["budget_s"] * shift,
            mean,
            yerr=err,
            fmt=style.marker,
            color=style.color,
            markersize=4,
            capsize=2,
            linewidth=1,
            label=start,
        )
    _log_ticks(ax, budgets)
    ax.set_title(f"{column}: start minus own start", fontsize=9)
    ax.set_ylabel("gap difference (points)", fontsize=8)
    ax.set_xlabel("time budget (s)", fontsize=8)
    ax.grid(alpha=0.3)


# -- Figure 4: starts vs problem size ----------------------------------------------------------------


def figure_gap_vs_size(df: pd.DataFrame, budget: float | None = None, focus: str = LEARNED):
    df = main_rows(df)
    if df.empty:
        return None, "no results"
    budget = _budget_near(df) if budget is None else budget
    rows = df[df["budget_s"] == budget]
    sizes_per = rows.groupby("dataset")["customers"].nunique()
    datasets = [d for d in sizes_per.sort_values(ascending=False, kind="mergesort").index if sizes_per[d] > 1]
    if not datasets:
        sizes = ", ".join(str(int(c) + 1) for c in sorted(rows["customers"].unique()))
        return None, f"needs two or more problem sizes of one dataset (these results hold N={sizes} only)"
    datasets = datasets[:MAX_GROUPS]
    with_starts, pipelines = _columns(rows)
    columns = with_starts + ([PIPELINES] if pipelines else [])
    fig, axes = _panels(len(columns), rows=len(datasets))
    for r, dataset in enumerate(datasets):
        here = rows[rows["dataset"] == dataset]
        for ax, column in zip(axes[r], columns, strict=False):
            part_rows = _panel_rows(here, column, pipelines)
            by = ("solver",) if column == PIPELINES else ("initializer",)
            table = stats.mean_gaps(part_rows, scope=("customers",), by=by)
            drawn = False
            for solver, start, style, label in _series(table, column):
                key, value = ("solver", solver) if column == PIPELINES else ("initializer", start)
                part = table[table[key] == value].sort_values("customers")
                drawn |= _line(ax, part["customers"] + 1, part, "mean_gap", label, style, band=start == focus)
            sizes_here = sorted(int(c) + 1 for c in part_rows["customers"].unique())
            ax.set_xticks(sizes_here, [str(c) for c in sizes_here])
            ax.set_title(f"{column}, {short_name(dataset)}, {budget:g} s", fontsize=9)
            ax.set_xlabel("N (customers + depot)", fontsize=8)
            ax.set_ylabel("mean gap to best known (%)", fontsize=8)
            if not drawn:
                _empty(ax, "no instance where every start was feasible")
            ax.grid(alpha=0.3)
    _legend(fig, axes)
    fig.suptitle("Starts vs problem size", fontsize=11)
    return fig, f"Mean gap per start vs problem size at the {budget:g} s budget; band: {focus}'s 95% CI."


# -- Figure 5a: win ratio vs budget ----------------------------------------------------------------


def figure_win_ratio(df: pd.DataFrame, focus: str = LEARNED):
    df = main_rows(df)
    table = stats.win_ratios(df, scope=("dataset", "customers", "solver", "budget_s"))
    table = table[table["wins"] + table["losses"] > 0]
    if table.empty:
        return None, "needs an initializer besides `random` with decisive comparisons against it"
    solvers = solver_order(table["solver"].unique())
    groups = [g for g in _groups(df) if ((table["dataset"] == g[0]) & (table["customers"] == g[1])).any()]
    fig, axes = _panels(len(solvers), rows=len(groups))
    for r, (dataset, customers) in enumerate(groups):
        here = table[(table["dataset"] == dataset) & (table["customers"] == customers)]
        for ax, solver in zip(axes[r], solvers, strict=False):
            mine = here[here["solver"] == solver]
            drawn = False
            for start in start_order(mine["initializer"].unique()):
                part = mine[mine["initializer"] == start].sort_values("budget_s")
                drawn |= _line(ax, part["budget_s"], part, "win_ratio", start, start_style(start), start == focus)
            ax.axhline(50, color="grey", linestyle=":", linewidth=1)
            ax.set_ylim(0, 100)
            ax.set_xlabel("time budget (s)", fontsize=8)
            ax.set_ylabel("wins vs random start (%)", fontsize=8)
            ax.set_title(f"{solver}, {_where(dataset, customers)}", fontsize=9)
            if drawn and mine["budget_s"].nunique() > 1:
                _log_ticks(ax, mine["budget_s"])
            elif not drawn:
                _empty(ax, "no decisive comparison")
            ax.grid(alpha=0.3)
    _legend(fig, axes)
    fig.suptitle("Win ratio vs the random start", fontsize=11)
    return fig, (
        "Share of decisive instances where the start beats `random` with the same solver, budget and seed "
        "(feasible first, then cost; ties excluded); band: the learned start's 95% bootstrap CI."
    )


# -- Figure 5b: per-instance cost reduction ------------------------------------------------------------


def _focus(initializers) -> str | None:
    for name in FOCUS:
        if name in set(initializers):
            return name
    return None


def figure_cost_reduction(df: pd.DataFrame):
    df = main_rows(df)
    table = stats.cost_reduction(df)
    focus = _focus(table["initializer"].unique()) if not table.empty else None
    if focus is None:
        return None, "needs feasible runs of `random` and of another initializer on the same instances"
    table = table[table["initializer"] == focus]
    solvers = solver_order(table["solver"].unique())
    budgets = sorted(table["budget_s"].unique())
    if len(budgets) > 3:
        budgets = [budgets[0], budgets[len(budgets) // 2], budgets[-1]]
    fig, axes = _panels(len(solvers))
    for ax, solver in zip(axes.flat, solvers, strict=False):
        for k, budget in enumerate(budgets):
            values = table[(table["solver"] == solver) & (table["budget_s"] == budget)]["reduction"].to_numpy()
            values = np.sort(values)[::-1]
            if values.size:
                ax.plot(
                    np.arange(1, values.size + 1),
                    _pct(values),
                    markersize=3,
                    linewidth=1,
                    label=f"{budget:g} s",
                    **_budget_style(k).line(),
                )
        ax.axhline(0, color="grey", linewidth=1)
        ax.set_xlabel("test instance (sorted by reduction)", fontsize=8)
        ax.set_ylabel(f"{focus} vs random: cost reduction (%)", fontsize=8)
        ax.set_title(solver, fontsize=9)
        ax.grid(alpha=0.3)
    _legend(fig, axes)
    fig.suptitle(f"Per-instance cost reduction of {focus}", fontsize=11)
    return fig, (
        f"(cost with random - cost with {focus}) / cost with random, per instance where both were feasible; "
        "above 0: better than random. One line per budget."
    )


# -- Figures 6 and 7: domain shift ---------------------------------------------------------------------


def _shift_figure(df: pd.DataFrame, column: str, label: str, title: str):
    budget = _budget_near(df)
    rows = df[df["budget_s"] == budget]
    with_starts, pipelines = _columns(rows)
    columns = with_starts + ([PIPELINES] if pipelines else [])
    # The undistorted / reference level first, then the others in order.
    levels = sorted(rows[column].unique(), key=lambda v: (v != "none", str(type(v)), _natural(v)))
    fig, axes = _panels(len(columns))
    for ax, panel in zip(axes.flat, columns, strict=False):
        by = ("solver",) if panel == PIPELINES else ("initializer",)
        table = stats.mean_gaps(_panel_rows(rows, panel, pipelines), scope=(column,), by=by)
        series = list(_series(table, panel))
        width = 0.8 / max(1, len(series))
        for k, (solver, start, style, name) in enumerate(series):
            key, value = ("solver", solver) if panel == PIPELINES else ("initializer", start)
            part = table[table[key] == value].set_index(column).reindex(levels)
            x = np.arange(len(levels)) + (k - (len(series) - 1) / 2) * width
            mean = _pct(part["mean_gap"])
            err = np.vstack([mean - _pct(part["ci_lo"]), _pct(part["ci_hi"]) - mean])
            ax.bar(
                x,
                mean,
                width=width,
                yerr=np.nan_to_num(err),
                capsize=2,
                color=style.color,
                alpha=0.9,
                edgecolor="white",
                label=name,
            )
        ax.set_xticks(np.arange(len(levels)), [str(v) for v in levels], fontsize=8)
        ax.set_xlabel(label, fontsize=8)
        ax.set_ylabel("mean gap to best known (%)", fontsize=8)
        ax.set_title(f"{panel}, {budget:g} s", fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    _legend(fig, axes)
    fig.suptitle(title, fontsize=11)
    return fig


def _natural(value):
    """Sort key that puts 'barrel 0.5' before 'barrel 0.25' only where the numbers say so."""
    if isinstance(value, str):
        return tuple((0, float(t)) if t.replace(".", "", 1).isdigit() else (1, t) for t in value.split())
    return ((0, value),)


def figure_distortion(df: pd.DataFrame):
    df = main_rows(df).copy()
    prov = df["provenance"].map(lambda p: json.loads(p) if p else {})
    df["distortion_level"] = [
        "none" if not p.get("distortion") else f"{p['distortion']} {float(p.get('alpha', 0)):g}" for p in prov
    ]
    if df["distortion_level"].nunique() < 2:
        return None, "needs instances at two or more distortion strengths (olistvrp synth --distortion)"
    fig = _shift_figure(df, "distortion_level", "distortion (kind, strength)", "Distorted test instances")
    return fig, "Mean gap per start at each distortion strength; error bars: 95% bootstrap CI."


def figure_cities(df: pd.DataFrame):
    df = main_rows(df)
    # Synthetic instances have no city: they are not a level of the domain shift.
    df = df[df["city"].notna() & (df["city"] != "synthetic")]
    if df["city"].nunique() < 2:
        return None, (
            "needs results on two or more cities "
            "(e.g. evaluate a Rio dataset with a Sao Paulo agent into the same file)"
        )
    fig = _shift_figure(df, "city", "test city", "Domain shift across cities")
    return fig, "Mean gap per start per test city; error bars: 95% bootstrap CI."


# -- Figure 8: sample solution maps ------------------------------------------------------------------


def most_different(rows: pd.DataFrame) -> tuple[tuple[str, str, str], pd.DataFrame] | None:
    """The (solver, dataset, instance) whose stored solutions differ most in cost
    across initializers (spread / cheapest), with its rows; None without two methods."""
    best, best_spread = None, -1.0
    for key, group in rows.groupby(["solver", "dataset", "instance"], sort=True):
        per = group.groupby("initializer")["cost"].min()
        if len(per) < 2:
            continue
        spread = float((per.max() - per.min()) / per.min())
        if spread > best_spread:  # ties keep the first in sorted order: deterministic
            best, best_spread = (key, group), spread
    return best


def _map_pair(rows: pd.DataFrame) -> tuple[tuple[str, str, str], list[pd.Series], str] | None:
    """The learned start and the solver's own start on the instance where they differ most; else the
    cheapest and costliest start on the instance where the starts differ most (said in the caption)."""
    both = rows[rows["initializer"].isin([LEARNED, OWN_START])]
    found = most_different(both)
    if found is not None:
        (solver, dataset, instance), group = found
        pick = {i: g.sort_values("cost", kind="mergesort").iloc[0] for i, g in group.groupby("initializer")}
        return (solver, dataset, instance), [pick[LEARNED], pick[OWN_START]], "learned start vs the solver's own start"
    found = most_different(rows)
    if found is None:
        return None
    key, group = found
    per = group.sort_values(["cost", "initializer"], kind="mergesort").drop_duplicates("initializer")
    why = "cheapest vs costliest start (no learned start stored beside the solver's own start)"
    return key, [per.iloc[0], per.iloc[-1]], why


def figure_maps(df: pd.DataFrame, meta: Mapping[str, Any], road_geometry: Any = None, pbf: Path | None = None):
    """Two solutions of one instance side by side near a 1 s budget: the learned start against the
    solver's own start where both are stored. Routes follow OSRM road geometry when `road_geometry`
    (a reporting.maps.RoadGeometry) has every route, else straight lines (said so); the car roads of
    `pbf` (default: the local extract covering the instance) are drawn underneath, in km."""
    df = main_rows(df)
    geometry = meta.get("instances", {})
    with_routes = df[df["routes"].notna() & df["feasible"].astype(bool)]
    keys = [f"{d}::{i}" in geometry for d, i in zip(with_routes["dataset"], with_routes["instance"], strict=True)]
    with_routes = with_routes[keys]
    if with_routes.empty or with_routes["initializer"].nunique() < 2:
        return None, "needs stored routes of two initializers on the same instance, with coordinates"
    budget = _budget_near(with_routes)
    chosen = _map_pair(with_routes[with_routes["budget_s"] == budget])
    if chosen is None:
        return None, "no instance has stored routes of two methods at the same budget"
    (solver, dataset, instance), pair, compared = chosen
    geo = geometry[f"{dataset}::{instance}"]
    use_lat = "lat" in geo
    lng = np.asarray(geo["lng"] if use_lat else geo["x"], dtype=float)
    lat = np.asarray(geo["lat"] if use_lat else geo["y"], dtype=float)
    paths: dict[tuple[str, int], Any] = {}
    if use_lat and road_geometry is not None:
        for row in pair:
            for k, route in enumerate(json.loads(row["routes"])):
                stops = [(float(lng[n]), float(lat[n])) for n in [0, *route, 0]]
                paths[(row["initializer"], k)] = road_geometry.route(stops)
    on_roads = bool(paths) and all(p is not None for p in paths.values())
    origin = (float(lng[0]), float(lat[0]))
    project = (lambda x, y: maps.to_km(x, y, origin)) if use_lat else (lambda x, y: (np.asarray(x), np.asarray(y)))
    xs, ys = project(lng, lat)
    roads, pbf_name = [], None
    if use_lat:
        pad = 0.1 * max(np.ptp(lng), np.ptp(lat), 0.005)
        bbox = (lng.min() - pad, lat.min() - pad, lng.max() + pad, lat.max() + pad)
        pbf = pbf if pbf is not None else maps.local_extract(lng, lat)
        if pbf is not None:
            roads = [np.column_stack(project(line[:, 0], line[:, 1])) for line in maps.road_network(pbf, bbox)]
            pbf_name = Path(pbf).name
    span = max(np.ptp(xs), np.ptp(ys), 1e-9)
    # The panels' height follows the instance's shape (equal axes), plus room for the labels.
    shape = float(np.clip((np.ptp(ys) + 0.12 * span) / (np.ptp(xs) + 0.12 * span), 0.5, 1.6))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8 * shape + 1.0), squeeze=False, layout="constrained")
    for ax, row in zip(axes.flat, pair, strict=True):
        init = row["initializer"]
        routes = json.loads(row["routes"])
        if roads:
            from matplotlib.collections import LineCollection

            # Rasterized and without antialiasing: thousands of road segments would make a huge vector file.
            layer = LineCollection(
                roads, colors="#dadada", linewidths=0.5, zorder=0, rasterized=True, antialiased=False
            )
            ax.add_collection(layer)
        for k, route in enumerate(routes):
            nodes = [0, *route, 0]
            style = route_style(k)
            if on_roads:
                line = np.asarray(paths[(init, k)])
                px, py = project(line[:, 0], line[:, 1])
            else:
                px, py = xs[nodes], ys[nodes]
            ax.plot(px, py, linewidth=1.1, **style)
            ax.plot(xs[route], ys[route], linestyle="none", marker="o", markersize=2.5, color=style["color"])
        ax.plot(xs[0], ys[0], marker="s", color="black", markersize=8, linestyle="none", label="depot", zorder=5)
        name = f"{solver}, own start" if init == OWN_START else f"{solver} + {init}"
        ax.set_title(f"{name}: {int(row['cost'])} {row['cost_unit']}, {len(routes)} routes", fontsize=9)
        ax.set_xlabel("km east of the depot" if use_lat else "x", fontsize=8)
        ax.set_ylabel("km north of the depot" if use_lat else "y", fontsize=8)
        margin = 0.06 * span
        ax.set_xlim(xs.min() - margin, xs.max() + margin)
        ax.set_ylim(ys.min() - margin, ys.max() + margin)
        ax.set_aspect("equal")
        if use_lat:
            _scale_bar(ax, span)
    spread = 100 * (pair[1]["cost"] - pair[0]["cost"]) / pair[0]["cost"]
    drawing = (
        "routes along OSRM road geometry" if on_roads else "straight lines between stops (no road geometry available)"
    )
    under = f"car roads of {pbf_name} underneath" if pbf_name else "no road network underneath (no local OSM extract)"
    fig.suptitle(f"{short_name(dataset)}: {instance}, {budget:g} s", fontsize=11)
    return fig, (
        f"{compared.capitalize()}: {solver} with {_words(pair[0]['initializer'])} and with "
        f"{_words(pair[1]['initializer'])} ({spread:+.1f} %) on {instance} of {dataset} ({budget:g} s), the "
        f"instance where they differ most. Drawn as {drawing}; {under}; costs are the matrix's."
    )


def _words(start: str) -> str:
    return "its own start" if start == OWN_START else start


def _scale_bar(ax, span_km: float) -> None:
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    length = next((v for v in (0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50) if v >= span_km / 6), 100)
    ax.add_artist(
        AnchoredSizeBar(
            ax.transData,
            length,
            f"{length:g} km",
            "lower right",
            pad=0.4,
            frameon=True,
            size_vertical=span_km / 300,
            fontproperties={"size": 7},
        )
    )


# -- Figure 11: time to target -------------------------------------------------------------------------

TARGET_GAP = 0.01


def figure_time_to_target(df: pd.DataFrame, target_gap: float = TARGET_GAP):
    """Share of runs whose incumbent came within `target_gap` of the best known
    by time t, from the anytime traces of the runs at each method's largest budget."""
    df = main_rows(df)
    longest = df["budget_s"] == df.groupby(["dataset", "solver", "initializer"])["budget_s"].transform("max")
    rows = df[longest & df["best_cost"].notna()]
    rows = rows[[t not in (None, "[]") for t in rows["trace"]]]
    if rows.empty:
        return None, "needs stored anytime traces"
    rows = rows.assign(ttt=stats.time_to_target(rows, target_gap))
    groups = [g for g in _groups(df) if ((rows["dataset"] == g[0]) & (rows["customers"] == g[1])).any()]
    panels = []  # (dataset, customers, solver) where a run reached the target: an all-zero panel shows nothing
    for dataset, customers in groups:
        here = rows[(rows["dataset"] == dataset) & (rows["customers"] == customers)]
        panels += [
            (dataset, customers, s)
            for s in solver_order(here["solver"].unique())
            if np.isfinite(here.loc[here["solver"] == s, "ttt"]).any()
        ]
    if not panels:
        return None, f"no run came within {100 * target_gap:g} % of the best-known cost"
    fig, axes = _panels(len(panels))
    for ax, (dataset, customers, solver) in zip(axes.flat, panels, strict=True):
        mine = rows[(rows["dataset"] == dataset) & (rows["customers"] == customers) & (rows["solver"] == solver)]
        for start in start_order(mine["initializer"].unique()):
            part = mine[mine["initializer"] == start]
            horizon = float(part["budget_s"].max())
            times = np.sort(part["ttt"].to_numpy())
            reached = times[np.isfinite(times)]
            left = 0.01 * horizon  # log axis: t = 0 is drawn at 1 % of the budget
            x = np.concatenate([[left], np.maximum(reached, left), [horizon]])
            y = np.concatenate([[0.0], np.arange(1, reached.size + 1), [reached.size]]) / times.size
            style = start_style(start)
            ax.step(
                x,
                100 * y,
                where="post",
                label=_label(start, solver),
                markersize=3,
                **style.line(),
                markevery=list(range(1, reached.size + 1)) if reached.size else [],
            )
        ax.set_xscale("log")
        ax.set_ylim(-2, 102)
        ax.set_xlabel("time since the budget started (s)", fontsize=8)
        ax.set_ylabel(f"runs within {100 * target_gap:g} % (%)", fontsize=8)
        ax.set_title(f"{solver}, {_where(dataset, customers)}", fontsize=9)
        ax.grid(alpha=0.3)
    _legend(fig, axes)
    fig.suptitle(f"Time to target ({100 * target_gap:g} % of the best known)", fontsize=11)
    dropped = [
        f"{s} on {short_name(d)}"
        for d, c in groups
        for s in solver_order(rows["solver"].unique())
        if (d, c, s) not in panels and ((rows["dataset"] == d) & (rows["solver"] == s)).any()
    ]
    return fig, (
        f"Share of runs (at each method's largest budget, every instance and seed) whose incumbent came within "
        f"{100 * target_gap:g} % of the best-known cost by time t, from the stored anytime traces."
        + (f" Not drawn (no run reached it): {', '.join(dropped)}." if dropped else "")
    )


# -- Figures 9 and 10: sensitivity runs (tagged) ---------------------------------------------------------


def figure_train_size(df: pd.DataFrame):
    df = df.copy()
    df["train_size"] = stats.tag_values(df, "train_size")
    rows = df[df["train_size"].notna()]
    if rows["train_size"].nunique() < 2:
        return None, "needs runs tagged with two or more train_size values (olistvrp evaluate --tag train_size=N)"
    rows = rows.assign(train_size=rows["train_size"].astype(float))
    solvers = solver_order(rows["solver"].unique())
    fig, axes = _panels(len(solvers))
    for ax, solver in zip(axes.flat, solvers, strict=False):
        table = stats.mean_gaps(rows[rows["solver"] == solver], scope=("budget_s",), by=("train_size",))
        for k, (budget, part) in enumerate(table.groupby("budget_s")):
            part = part.sort_values("train_size")
            _line(ax, part["train_size"], part, "mean_gap", f"{budget:g} s", _budget_style(k), band=True)
        _log_ticks(ax, table["train_size"])
        ax.set_xlabel("training instances", fontsize=8)
        ax.set_ylabel("mean gap to best known (%)", fontsize=8)
        ax.set_title(solver, fontsize=9)
        ax.grid(alpha=0.3)
    _legend(fig, axes)
    fig.suptitle("Training-set size", fontsize=11)
    return fig, "Mean gap of runs tagged train_size=N vs N, one line per budget; bands: 95% bootstrap CI."


def _mean_ci(values) -> tuple[float, float, float]:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if not values.size:
        return (np.nan, np.nan, np.nan)
    lo, hi = stats.bootstrap_ci(values)
    return float(values.mean()), lo, hi


def _errors(mean: float, lo: float, hi: float) -> list[list[float]]:
    return [[0.0 if np.isnan(lo) else 100 * (mean - lo)], [0.0 if np.isnan(hi) else 100 * (hi - mean)]]


def figure_capacity_regularisation(df: pd.DataFrame):
    """Left: fleet compliance of the raw candidates (before gating: gated starts keep within the
    fleet by construction, so their route counts say nothing) against the best start's gap.
    Right: the same settings against the solver's final gap at each run's largest budget.
    Each setting is a point with 95% bootstrap CIs over instances (no line: the settings have no order)."""
    df = df.copy()
    df["reg"] = stats.tag_values(df, "reg")
    df["lambda"] = stats.tag_values(df, "lambda")
    rows = df[df["reg"].notna() & df["lambda"].notna() & (df["init_n_candidates"].fillna(0) > 0)]
    if len(rows.groupby(["reg", "lambda"])) < 2:
        return None, (
            "needs runs tagged reg=capacity|vehicle and lambda=X for two or more settings "
            "(--tag reg=capacity --tag lambda=8)"
        )
    # Each run's largest stored budget (trace-answered shorter budgets are rows of the same run).
    run = ["tags", "dataset", "instance", "seed", "solver", "initializer"]
    final = rows[rows["budget_s"] == rows.groupby(run)["budget_s"].transform("max")]
    # One start per (instance, seed, setting): the initializer's output, not the solver's.
    starts = rows.drop_duplicates(["tags", "dataset", "instance", "seed", "initializer"])
    starts = starts.assign(
        over_fleet=1 - starts["init_meets_fleet"].astype(float) / starts["init_n_candidates"].astype(float),
        start_gap=(starts["init_best_cost"].astype(float) - starts["best_cost"]) / starts["best_cost"],
    )
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.6), layout="constrained")
    for k, (reg, part) in enumerate(starts.groupby("reg", sort=True)):
        style = _budget_style(k)
        for j, (lam, points) in enumerate(part.groupby("lambda", sort=True)):
            x, x_lo, x_hi = _mean_ci(points.groupby(stats.UNIT)["over_fleet"].mean())
            ends = final[(final["reg"] == reg) & (final["lambda"] == lam)].groupby(stats.UNIT)["gap"].mean()
            for ax, values in ((left, points.groupby(stats.UNIT)["start_gap"].mean()), (right, ends)):
                y, y_lo, y_hi = _mean_ci(values)
                if np.isnan(y):
                    continue
                ax.errorbar(
                    [100 * x],
                    [100 * y],
                    xerr=_errors(x, x_lo, x_hi),
                    yerr=_errors(y, y_lo, y_hi),
                    fmt=style.marker,
                    color=style.color,
                    markersize=5,
                    capsize=2,
                    linewidth=1,
                    label=f"{reg} regularisation" if j == 0 else None,
                )
                ax.annotate(f"λ={lam}", (100 * x, 100 * y), fontsize=7, xytext=(4, 4), textcoords="offset points")
    budgets = sorted(final["budget_s"].unique())
    for ax, ylabel in (
        (left, "best fleet-feasible start: mean gap (%)"),
        (right, f"after the solver ({', '.join(f'{b:g}' for b in budgets)} s): mean gap (%)"),
    ):
        ax.set_xlabel("candidates over the fleet budget (%)", fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(alpha=0.3)
    _legend(fig, [left, right])
    fig.suptitle("Vehicles vs cost of the learned starts", fontsize=11)
    return fig, (
        "Each point: one regularisation setting (tag lambda), mean over its instances with 95% bootstrap CIs in "
        "both directions. x: share of the decoded candidates that need more vehicles than the fleet budget (dropped "
        "by the harness); left y: the best kept start (a nearest-neighbour fallback where none was kept); right y: "
        "the solver's result at its largest budget."
    )


FIGURES = (
    ("fig3_gap_vs_budget", "Figure 3: gap vs time budget", figure_gap_vs_budget),
    ("fig4_gap_vs_size", "Figure 4: starts vs problem size", figure_gap_vs_size),
    ("fig5a_win_ratio", "Figure 5a: win ratio vs budget", figure_win_ratio),
    ("fig5b_cost_reduction", "Figure 5b: per-instance cost reduction", figure_cost_reduction),
    ("fig6_distortion", "Figure 6: distortion strengths", figure_distortion),
    ("fig7_cities", "Figure 7: domain shift across cities", figure_cities),
    ("fig8_maps", "Figure 8: sample solution maps", figure_maps),
    ("fig9_train_size", "Figure 9: training-set size", figure_train_size),
    ("fig10_capacity_regularisation", "Figure 10: capacity-regularisation trade-off", figure_capacity_regularisation),
    ("fig11_time_to_target", "Figure 11: time to target", figure_time_to_target),
)
# The figures that draw a band for one start take the report's focus start (`report --focus`).
FOCUSED = (figure_gap_vs_budget, figure_gap_vs_size, figure_win_ratio)
