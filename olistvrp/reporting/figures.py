"""The paper's figures, drawn from stored results alone (matplotlib, Agg).

Each `figure_*` function takes the prepared results (rows with `method`
and `gap`, see `prepare`) and returns `(Figure, caption)`, or `(None, why)`
when the results hold no data for it. Figure numbers follow the EARLI paper.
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

plt = pyplot()

MAIN_TAGS = "{}"
MAX_GROUPS = 3  # (dataset, size) rows drawn in Figure 3
PIPELINE_STYLE = {"color": "black", "linestyle": "--"}
FOCUS = ("earli", "nn", "tnt", "qbl")  # which initializer a single-method figure shows, in preference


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


# Okabe & Ito's colourblind-safe palette, each colour paired with its own marker,
# so lines stay apart in grey print too.
PALETTE = ("#0072B2", "#E69F00", "#009E73", "#CC79A7", "#D55E00", "#56B4E9", "#F0E442", "#000000")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def _styles(names: list[str]) -> dict[str, dict[str, Any]]:
    """name -> {color, marker}, distinct for up to eight names (then repeating)."""
    return {
        name: {"color": PALETTE[i % len(PALETTE)], "marker": MARKERS[i % len(MARKERS)]} for i, name in enumerate(names)
    }


def _groups(df: pd.DataFrame) -> list[tuple[str, int]]:
    """The (dataset, size) pairs with most rows, at most MAX_GROUPS: one row of panels each."""
    counts = df.groupby(["dataset", "customers"]).size().sort_values(ascending=False, kind="mergesort")
    return list(counts.index[:MAX_GROUPS])


def _where(dataset: str, customers: int) -> str:
    return f"{Path(str(dataset)).name} N-1={customers}"


def _pct(values) -> np.ndarray:
    return 100 * np.asarray(values, dtype=float)


def _panels(n: int, width: float = 4.6, height: float = 3.6, rows: int = 1):
    cols = max(1, -(-n // rows))
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)
    return fig, axes


def _band(ax, x, table: pd.DataFrame, value: str, label: str, **style) -> bool:
    """A line with its CI band; False (nothing drawn) when every value is missing."""
    keep = table[value].notna().to_numpy()
    if not keep.any():
        return False
    x = np.asarray(x)[keep]
    table = table[keep]
    style.setdefault("marker", "o")
    line = ax.plot(x, _pct(table[value]), label=label, **style)[0]
    ax.fill_between(x, _pct(table["ci_lo"]), _pct(table["ci_hi"]), color=line.get_color(), alpha=0.18, linewidth=0)
    return True


def _finish(ax, drawn: bool, log_x: bool, why: str = "no instance where every method was feasible", ticks=()) -> None:
    """Legend, grid, and on a log x axis exactly `ticks` (the data's x values:
    collecting them from the drawn lines would take in reference lines too)."""
    if drawn:
        if log_x:
            ax.set_xscale("log")
            ticks = sorted({float(t) for t in ticks})
            ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
            ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, why, transform=ax.transAxes, ha="center", va="center", fontsize=9, wrap=True)
    ax.grid(alpha=0.3)


def _counts(table: pd.DataFrame) -> str:
    """'8 instances' or '7-8 instances (up to 1 excluded)': the common sets differ per budget."""
    if table.empty:
        return "no instances"
    lo, hi, excluded = int(table["n_instances"].min()), int(table["n_instances"].max()), int(table["excluded"].max())
    used = f"{hi}" if lo == hi else f"{lo}-{hi}"
    return f"{used} instances" + (f" (up to {excluded} excluded)" if excluded else "")


def _solver_groups(df: pd.DataFrame) -> tuple[list[str], pd.DataFrame]:
    """Solvers that take initial solutions, and the complete pipelines' rows."""
    pipelines = df[df["initializer"] == "none"]
    solvers = sorted(df.loc[df["initializer"] != "none", "solver"].unique())
    return solvers, pipelines


def _budget_near(df: pd.DataFrame, target: float = 1.0) -> float:
    budgets = np.array(sorted(df["budget_s"].unique()))
    return float(budgets[np.argmin(np.abs(np.log(budgets / target)))])


def _ordered(table: pd.DataFrame) -> pd.DataFrame:
    """Rows in the legend order: random, nn, tnt, qbl, earli, savings, sweep, others, pipelines last."""
    order = _initializer_order(table["initializer"].unique())
    rank = table["initializer"].map(lambda n: len(order) if n == "none" else order.index(n))
    return table.assign(_rank=rank).sort_values(["_rank", "solver"], kind="mergesort").drop(columns="_rank")


def _initializer_order(names) -> list[str]:
    order = ["random", "nn", "tnt", "qbl", "earli", "savings", "sweep"]
    return sorted(set(names), key=lambda n: (order.index(n) if n in order else len(order), n))


# -- Figure 3: gap vs time budget --------------------------------------------------------------


def figure_gap_vs_budget(df: pd.DataFrame):
    df = main_rows(df)
    solvers, pipelines = _solver_groups(df)
    if not solvers and pipelines.empty:
        return None, "no results"
    if df["budget_s"].nunique() < 2:
        return None, "needs at least two budgets"
    # One panel per solver (its initializers compared on a common set of instances);
    # complete pipelines (deepaco) share one panel, as they have no initializer.
    # One row of panels per (dataset, size): gaps of different problems are not pooled.
    groups = _groups(df)
    columns = solvers + (["complete pipelines"] if not pipelines.empty else [])
    fig, axes = _panels(len(columns) * len(groups), rows=len(groups))
    styles = _styles(_initializer_order(df["initializer"].unique()))
    for r, (dataset, customers) in enumerate(groups):
        here = df[(df["dataset"] == dataset) & (df["customers"] == customers)]
        for c, title in enumerate(columns):
            ax = axes[r, c]
            if title == "complete pipelines":
                rows = here[here["initializer"] == "none"]
            else:
                rows = here[(here["solver"] == title) & (here["initializer"] != "none")]
            table = stats.mean_gaps(rows, scope=("budget_s",), by=("solver", "initializer"))
            drawn = False
            for (name, init), part in _ordered(table).groupby(["solver", "initializer"], sort=False):
                part = part.sort_values("budget_s")
                style = dict(styles[init]) if init != "none" else {}
                drawn |= _band(ax, part["budget_s"], part, "mean_gap", name if init == "none" else init, **style)
            ax.set_xlabel("time budget (s, log scale)")
            ax.set_ylabel("mean gap to best known (%)")
            ax.set_title(f"{title}, {_where(dataset, customers)}\n{_counts(table)}", fontsize=10)
            _finish(
                ax,
                drawn,
                log_x=True,
                why="no rows" if rows.empty else "no instance where every method was feasible",
                ticks=table["budget_s"],
            )
    fig.suptitle("Gap vs time budget (paper Fig. 3);\nbands: 95% bootstrap CI over instances", fontsize=10)
    fig.tight_layout()
    return fig, (
        "Mean gap to the best-known cost vs time budget, one panel per solver, one line per initializer "
        "(instances where every line of the panel was feasible; the title gives how many were excluded)."
    )


# -- Figure 4: initializers vs problem size ----------------------------------------------------


def figure_gap_vs_size(df: pd.DataFrame, budget: float | None = None):
    df = main_rows(df)
    if df.empty:
        return None, "no results"
    budget = _budget_near(df) if budget is None else budget
    rows = df[df["budget_s"] == budget]
    solvers, pipelines = _solver_groups(rows)
    panels = solvers or sorted(pipelines["solver"].unique())
    datasets = list(rows.groupby("dataset").size().sort_values(ascending=False, kind="mergesort").index[:MAX_GROUPS])
    fig, axes = _panels(len(panels) * len(datasets), rows=len(datasets))
    styles = _styles(_initializer_order(df["initializer"].unique()))
    for r, dataset in enumerate(datasets):
        here = rows[rows["dataset"] == dataset]
        for ax, solver in zip(axes[r], panels, strict=False):
            part_rows = pd.concat(
                [
                    here[(here["solver"] == solver) & (here["initializer"] != "none")],
                    here[here["initializer"] == "none"],
                ]
            )
            table = stats.mean_gaps(part_rows, scope=("customers",), by=("solver", "initializer"))
            drawn = False
            for (name, init), part in _ordered(table).groupby(["solver", "initializer"], sort=False):
                part = part.sort_values("customers")
                style = dict(PIPELINE_STYLE) if init == "none" else dict(styles[init])
                drawn |= _band(ax, part["customers"], part, "mean_gap", name if init == "none" else init, **style)
            ax.set_xlabel("customers per instance (N - 1)")
            ax.set_ylabel("mean gap to best known (%)")
            ax.set_title(f"{solver} at a {budget:g} s budget, {Path(str(dataset)).name}", fontsize=10)
            _finish(ax, drawn, log_x=False)
            sizes_here = sorted(int(c) for c in part_rows["customers"].unique())
            ax.set_xticks(sizes_here, [str(c) for c in sizes_here])
            if len(sizes_here) == 1:
                ax.set_xlim(sizes_here[0] - 1, sizes_here[0] + 1)
        for ax in list(axes[r])[len(panels) :]:
            ax.axis("off")
    sizes = sorted(rows["customers"].unique())
    fig.suptitle(f"Initializers vs problem size (paper Fig. 4);\nsizes {', '.join(map(str, sizes))}")
    fig.tight_layout()
    note = "" if len(sizes) > 1 else " Only one problem size in these results, so each line is a single point."
    return fig, f"Mean gap per initializer vs number of customers at the {budget:g} s budget.{note}"


# -- Figure 5a: win ratio vs budget -------------------------------------------------------------


def figure_win_ratio(df: pd.DataFrame):
    df = main_rows(df)
    table = stats.win_ratios(df, scope=("dataset", "customers", "solver", "budget_s"))
    table = table[table["wins"] + table["losses"] > 0]
    if table.empty:
        return None, "needs an initializer besides `random` with decisive comparisons against it"
    solvers = sorted(table["solver"].unique())
    groups = [g for g in _groups(df) if ((table["dataset"] == g[0]) & (table["customers"] == g[1])).any()]
    fig, axes = _panels(len(solvers) * len(groups), rows=len(groups))
    styles = _styles(_initializer_order(df["initializer"].unique()))
    for r, (dataset, customers) in enumerate(groups):
        here = table[(table["dataset"] == dataset) & (table["customers"] == customers)]
        for ax, solver in zip(axes[r], solvers, strict=False):
            drawn = False
            for init, part in _ordered(here[here["solver"] == solver]).groupby("initializer", sort=False):
                part = part.sort_values("budget_s")
                drawn |= _band(ax, part["budget_s"], part, "win_ratio", init, **styles[init])
            ax.axhline(50, color="grey", linestyle=":", linewidth=1)
            ax.set_ylim(0, 100)
            ax.set_xlabel("time budget (s, log scale)")
            ax.set_ylabel("wins vs random start (% of decisive)")
            ax.set_title(f"{solver}, {_where(dataset, customers)}", fontsize=10)
            _finish(
                ax, drawn, log_x=here["budget_s"].nunique() > 1, ticks=here["budget_s"], why="no decisive comparison"
            )
    fig.suptitle("Win ratio vs the random start (paper Fig. 5a);\nties excluded", fontsize=10)
    fig.tight_layout()
    return fig, "Share of decisive instances where the initializer beats `random` (feasible first, then cost), 95% CI."


# -- Figure 5b: per-instance cost reduction -------------------------------------------------------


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
    solvers = sorted(table["solver"].unique())
    budgets = sorted(table["budget_s"].unique())
    if len(budgets) > 3:
        budgets = [budgets[0], budgets[len(budgets) // 2], budgets[-1]]
    fig, axes = _panels(len(solvers))
    styles = _styles([f"{b:g}" for b in budgets])
    for ax, solver in zip(axes.flat, solvers, strict=False):
        for budget in budgets:
            values = np.sort(
                table[(table["solver"] == solver) & (table["budget_s"] == budget)]["reduction"].to_numpy()
            )[::-1]
            if values.size:
                ax.plot(
                    np.arange(1, values.size + 1),
                    _pct(values),
                    markersize=3,
                    linewidth=1,
                    label=f"{budget:g} s",
                    **styles[f"{budget:g}"],
                )
        ax.axhline(0, color="grey", linewidth=1)
        ax.set_xlabel("test instance (sorted by reduction)")
        ax.set_ylabel(f"cost reduction of {focus} vs random (%)")
        ax.set_title(solver)
        ax.grid(alpha=0.3)
        ax.legend(title="budget", fontsize=8)
    for ax in list(axes.flat)[len(solvers) :]:
        ax.axis("off")
    fig.suptitle(f"Per-instance cost reduction of {focus} (paper Fig. 5b);\nabove 0 = better than random", fontsize=10)
    fig.tight_layout()
    return fig, f"(cost with random - cost with {focus}) / cost with random, per instance where both were feasible."


# -- Figures 6 and 7: domain shift -----------------------------------------------------------------


def _shift_figure(df: pd.DataFrame, column: str, label: str, title: str):
    budget = _budget_near(df)
    rows = df[df["budget_s"] == budget]
    solvers, pipelines = _solver_groups(rows)
    panels = solvers or sorted(pipelines["solver"].unique())
    fig, axes = _panels(len(panels))
    styles = _styles(_initializer_order(df["initializer"].unique()))
    hatches = dict(zip(styles, ("", "//", "..", "xx", "\\\\", "oo", "++", "--"), strict=False))
    # The undistorted / reference level first, then the others in order.
    levels = sorted(rows[column].unique(), key=lambda v: (v != "none", str(type(v)), _natural(v)))
    for ax, solver in zip(axes.flat, panels, strict=False):
        part_rows = pd.concat([rows[(rows["solver"] == solver) & (rows["initializer"] != "none")], pipelines])
        table = stats.mean_gaps(part_rows, scope=(column,), by=("solver", "initializer"))
        methods = list(_ordered(table).groupby(["solver", "initializer"], sort=False).groups)
        width = 0.8 / max(1, len(methods))
        for k, (name, init) in enumerate(methods):
            part = table[(table["solver"] == name) & (table["initializer"] == init)].set_index(column).reindex(levels)
            x = np.arange(len(levels)) + (k - (len(methods) - 1) / 2) * width
            mean = _pct(part["mean_gap"])
            err = np.vstack([mean - _pct(part["ci_lo"]), _pct(part["ci_hi"]) - mean])
            colour = "black" if init == "none" else styles[init]["color"]
            ax.bar(
                x,
                mean,
                width=width,
                yerr=err,
                capsize=2,
                color=colour,
                alpha=0.85,
                edgecolor="white",
                hatch=hatches.get(init, ""),
                label=name if init == "none" else init,
            )
        ax.set_xticks(np.arange(len(levels)), [str(v) for v in levels])
        ax.set_xlabel(label)
        ax.set_ylabel("mean gap to best known (%)")
        ax.set_title(f"{solver} at a {budget:g} s budget")
        ax.grid(alpha=0.3, axis="y")
        ax.legend(title="initializer", fontsize=8)
    for ax in list(axes.flat)[len(panels) :]:
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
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
    fig = _shift_figure(df, "distortion_level", "distortion (kind, alpha)", "Distorted test instances (paper Fig. 6)")
    return fig, "Mean gap per initializer at each distortion strength; error bars: 95% bootstrap CI."


def figure_cities(df: pd.DataFrame):
    df = main_rows(df)
    # Synthetic instances have no city: they are not a level of the domain shift.
    df = df[df["city"].notna() & (df["city"] != "synthetic")]
    if df["city"].nunique() < 2:
        return (
            None,
            "needs results on two or more cities (e.g. evaluate a Rio dataset with a Sao Paulo agent into the same file)",
        )
    fig = _shift_figure(df, "city", "test city", "Domain shift across cities (paper Fig. 7)")
    return fig, "Mean gap per initializer per test city; error bars: 95% bootstrap CI."


# -- Figure 8: sample solution maps ---------------------------------------------------------------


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


def figure_maps(df: pd.DataFrame, meta: Mapping[str, Any], road_geometry: Any = None):
    """The instance where the methods differ most, cheapest and costliest method
    side by side; routes along OSRM road geometry when `road_geometry` (a
    report.maps.RoadGeometry) has it for every route, straight lines otherwise."""
    df = main_rows(df)
    geometry = meta.get("instances", {})
    with_routes = df[df["routes"].notna() & df["feasible"].astype(bool)]
    with_routes = with_routes[
        [f"{d}::{i}" in geometry for d, i in zip(with_routes["dataset"], with_routes["instance"], strict=False)]
    ]
    if with_routes.empty or with_routes["initializer"].nunique() < 2:
        return None, "needs stored routes of two initializers on the same instance, with coordinates"
    budget = _budget_near(with_routes)
    found = most_different(with_routes[with_routes["budget_s"] == budget])
    if found is None:
        return None, "no instance has stored routes of two methods at the same budget"
    (solver, dataset, instance), group = found
    per = group.sort_values(["cost", "initializer"], kind="mergesort").drop_duplicates("initializer")
    pair = [per.iloc[0], per.iloc[-1]]
    geo = geometry[f"{dataset}::{instance}"]
    use_lat = "lat" in geo
    xs = np.asarray(geo["lng"] if use_lat else geo["x"])
    ys = np.asarray(geo["lat"] if use_lat else geo["y"])
    paths = {}
    if use_lat and road_geometry is not None:
        for row in pair:
            for k, route in enumerate(json.loads(row["routes"])):
                nodes = [0, *route, 0]
                paths[(row["initializer"], k)] = road_geometry.route([(float(xs[n]), float(ys[n])) for n in nodes])
    on_roads = bool(paths) and all(p is not None for p in paths.values())
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), squeeze=False)
    for ax, row in zip(axes.flat, pair, strict=False):
        init = row["initializer"]
        routes = json.loads(row["routes"])
        for k, route in enumerate(routes):
            nodes = [0, *route, 0]
            colour = PALETTE[k % len(PALETTE)]
            if on_roads:
                line = np.asarray(paths[(init, k)])
                ax.plot(line[:, 0], line[:, 1], "-", color=colour, linewidth=1.0)
                ax.plot(
                    xs[route], ys[route], linestyle="none", color=colour, marker=MARKERS[k % len(MARKERS)], markersize=4
                )
            else:
                ax.plot(
                    xs[nodes],
                    ys[nodes],
                    "-",
                    color=colour,
                    linewidth=1.2,
                    marker=MARKERS[k % len(MARKERS)],
                    markersize=4,
                )
        ax.plot(xs[0], ys[0], marker="s", color="black", markersize=9, linestyle="none", label="depot")
        ax.set_title(
            f"{solver} + {init}: cost {int(row['cost'])} {row['cost_unit']}, {len(routes)} routes", fontsize=10
        )
        ax.set_xlabel("longitude (deg)" if use_lat else "x (local units)")
        ax.set_ylabel("latitude (deg)" if use_lat else "y (local units)")
        ax.set_aspect("equal" if not use_lat else 1 / np.cos(np.deg2rad(float(np.mean(ys)))))
        ax.legend(fontsize=8, loc="best")
    spread = 100 * (pair[1]["cost"] - pair[0]["cost"]) / pair[0]["cost"]
    drawing = (
        "routes along OSRM road geometry" if on_roads else "straight lines between stops (no road geometry available)"
    )
    fig.suptitle(f"{instance} at a {budget:g} s budget (paper Fig. 8)\n{drawing}; costs are the matrix's", fontsize=10)
    fig.tight_layout()
    return fig, (
        f"The instance where the methods differ most: {solver} with {pair[0]['initializer']} (cheapest) and with "
        f"{pair[-1]['initializer']} (costliest, +{spread:.1f} %) on {instance} of {Path(str(dataset)).name} "
        f"({budget:g} s). Drawn as {drawing}."
    )


# -- Figure 11: time to target ----------------------------------------------------------------------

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
    solvers = sorted(rows["solver"].unique())
    fig, axes = _panels(len(solvers) * len(groups), rows=len(groups))
    styles = _styles(_initializer_order(df["initializer"].unique()))
    for r, (dataset, customers) in enumerate(groups):
        here = rows[(rows["dataset"] == dataset) & (rows["customers"] == customers)]
        for ax, solver in zip(axes[r], solvers, strict=False):
            drawn = False
            part_rows = here[here["solver"] == solver]
            for init, part in _ordered(part_rows).groupby("initializer", sort=False):
                horizon = float(part["budget_s"].max())
                times = np.sort(part["ttt"].to_numpy())
                reached = times[np.isfinite(times)]
                left = 0.01 * horizon  # log axis: t = 0 is drawn at 1 % of the budget
                x = np.concatenate([[left], np.maximum(reached, left), [horizon]])
                y = np.concatenate([[0.0], np.arange(1, reached.size + 1), [reached.size]]) / times.size
                style = dict(PIPELINE_STYLE) if init == "none" else dict(styles[init])
                label = solver if init == "none" else init
                ax.step(
                    x,
                    100 * y,
                    where="post",
                    label=f"{label} ({reached.size}/{times.size})",
                    **style,
                    markevery=list(range(1, reached.size + 1)) if reached.size else [],
                    markersize=4,
                )
                drawn = True
            ax.set_xscale("log")
            ax.set_ylim(-2, 102)
            ax.set_xlabel("time since the budget started (s, log scale)")
            ax.set_ylabel(f"runs within {100 * target_gap:g} % of best known (%)")
            ax.set_title(f"{solver}, {_where(dataset, customers)}", fontsize=10)
            _finish(ax, drawn, log_x=False, why="no traces")
        for ax in list(axes[r])[len(solvers) :]:
            ax.axis("off")
    fig.suptitle(f"Time to target: within {100 * target_gap:g} % of the best-known cost", fontsize=10)
    fig.tight_layout()
    return fig, (
        f"Share of runs (at each method's largest budget, every instance and seed) whose incumbent came within "
        f"{100 * target_gap:g} % of the best-known cost by time t, from the stored anytime traces; the legend "
        "gives how many runs reached it."
    )


# -- Figures 9 and 10: sensitivity runs (tagged) ---------------------------------------------------


def figure_train_size(df: pd.DataFrame):
    df = df.copy()
    df["train_size"] = stats.tag_values(df, "train_size")
    rows = df[df["train_size"].notna()]
    if rows["train_size"].nunique() < 2:
        return None, "needs runs tagged with two or more train_size values (olistvrp evaluate --tag train_size=N)"
    rows = rows.assign(train_size=rows["train_size"].astype(float))
    solvers = sorted(rows["solver"].unique())
    fig, axes = _panels(len(solvers))
    budgets = sorted(rows["budget_s"].unique())
    styles = _styles([f"{b:g}" for b in budgets])
    for ax, solver in zip(axes.flat, solvers, strict=False):
        part_rows = rows[rows["solver"] == solver]
        table = stats.mean_gaps(part_rows, scope=("budget_s",), by=("train_size",))
        drawn = False
        for budget, part in table.groupby("budget_s"):
            part = part.sort_values("train_size")
            drawn |= _band(ax, part["train_size"], part, "mean_gap", f"{budget:g} s", **styles[f"{budget:g}"])
        ax.set_xlabel("training instances (log scale)")
        ax.set_ylabel("mean gap to best known (%)")
        ax.set_title(solver)
        _finish(ax, drawn, log_x=True, ticks=table["train_size"])
    fig.suptitle("Sensitivity to the training-set size (paper Fig. 9)")
    fig.tight_layout()
    return fig, "Mean gap of runs tagged train_size=N vs N, one line per budget; bands: 95% bootstrap CI."


def figure_capacity_regularisation(df: pd.DataFrame):
    """Left: fleet compliance of the raw candidates (before gating: gated starts keep within the
    fleet by construction, so their route counts say nothing) against the best start's gap.
    Right: the same settings against the solver's final gap at each run's largest budget."""
    df = df.copy()
    df["reg"] = stats.tag_values(df, "reg")
    df["lambda"] = stats.tag_values(df, "lambda")
    rows = df[df["reg"].notna() & df["lambda"].notna() & (df["init_n_candidates"].fillna(0) > 0)]
    if len(rows.groupby(["reg", "lambda"])) < 2:
        return (
            None,
            "needs runs tagged reg=capacity|vehicle and lambda=X for two or more settings (--tag reg=capacity --tag lambda=8)",
        )
    final = rows[rows["budget_s"] == rows["run_budget_s"]]
    # One start per (instance, seed, setting): the initializer's output, not the solver's.
    starts = rows.drop_duplicates(["tags", "dataset", "instance", "seed", "initializer"])
    starts = starts.assign(
        over_fleet=1 - starts["init_meets_fleet"].astype(float) / starts["init_n_candidates"].astype(float),
        start_gap=(starts["init_best_cost"].astype(float) - starts["best_cost"]) / starts["best_cost"],
    )
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    styles = _styles(sorted(rows["reg"].unique()))
    for reg, part in starts.groupby("reg", sort=True):
        points = part.groupby("lambda").agg(x=("over_fleet", "mean"), start=("start_gap", "mean")).reset_index()
        ends = final[final["reg"] == reg].groupby("lambda")["gap"].mean()
        points["end"] = points["lambda"].map(ends)
        points = points.sort_values("x")
        for ax, column in ((left, "start"), (right, "end")):
            ax.plot(_pct(points["x"]), _pct(points[column]), label=f"{reg} regularisation", **styles[reg])
            for _, p in points.iterrows():
                ax.annotate(
                    f"λ={p['lambda']}",
                    (100 * p["x"], 100 * p[column]),
                    fontsize=7,
                    xytext=(3, 3),
                    textcoords="offset points",
                )
    budgets = sorted(final["budget_s"].unique())
    for ax, ylabel in (
        (left, "mean gap of the best fleet-feasible start (%)"),
        (right, f"mean gap after the solver, {', '.join(f'{b:g}' for b in budgets)} s (%)"),
    ):
        ax.set_xlabel("candidates over the fleet budget (%)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Vehicles vs cost of the learned starts (paper Fig. 10)")
    fig.tight_layout()
    return fig, (
        "Each point: one regularisation setting (tag lambda), averaged over its instances. x: share of the "
        "decoded candidates that need more vehicles than the fleet budget (dropped by the harness); "
        "left y: the best kept start (a nearest-neighbour fallback where none was kept); right y: the "
        "solver's result at its largest budget."
    )


FIGURES = (
    ("fig3_gap_vs_budget", "Figure 3: gap vs time budget", figure_gap_vs_budget),
    ("fig4_gap_vs_size", "Figure 4: initializers vs problem size", figure_gap_vs_size),
    ("fig5a_win_ratio", "Figure 5a: win ratio vs budget", figure_win_ratio),
    ("fig5b_cost_reduction", "Figure 5b: per-instance cost reduction", figure_cost_reduction),
    ("fig6_distortion", "Figure 6: distortion strengths", figure_distortion),
    ("fig7_cities", "Figure 7: domain shift across cities", figure_cities),
    ("fig8_maps", "Figure 8: sample solution maps", figure_maps),
    ("fig9_train_size", "Figure 9: training-set size", figure_train_size),
    ("fig10_capacity_regularisation", "Figure 10: capacity-regularisation trade-off", figure_capacity_regularisation),
    ("fig11_time_to_target", "Figure 11: time to target", figure_time_to_target),
)
