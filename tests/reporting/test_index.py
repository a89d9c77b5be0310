"""The report from stored results alone: every figure that has data, skip notes for
the others, tables and CSVs. Results are hand-made so that each figure has data."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from olistvrp.evaluation import stats
from olistvrp.evaluation.store import COLUMNS, ResultStore, read_results
from olistvrp.reporting import figures
from olistvrp.reporting.index import write_report

ALL = [name for name, _, _ in figures.FIGURES]


def make_rows(rng: np.random.Generator) -> tuple[list[dict], dict]:
    rows, geometry = [], {}

    def add(dataset, city, size, k, solver, init, budget, cost, feasible=True, tags="{}", provenance="{}", **extra):
        name = f"{city}-n{size}-{k}"
        n = size - 1
        routes = [list(range(1, n // 2 + 1)), list(range(n // 2 + 1, n + 1))]
        geometry[f"{dataset}::{name}"] = {
            "x": rng.random(size).round(3).tolist(),
            "y": rng.random(size).round(3).tolist(),
        }
        row = {c: None for c in COLUMNS}
        row.update(
            dataset=dataset,
            instance=name,
            solver=solver,
            initializer=init,
            budget_s=budget,
            seed=1,
            tags=tags,
            city=city,
            split="test",
            size=size,
            capacity=100,
            fleet=2,
            fleet_lower_bound=2,
            cost_unit="s",
            provenance=provenance,
            cost=int(cost) if feasible else None,
            feasible=feasible,
            n_routes=2 if feasible else None,
            verified=feasible,
            trace_derived=budget < 2,
            run_budget_s=2.0,
            errors="[]",
            notes="[]",
            init_s=0.01,
            init_n_solutions=1,
            init_meets_fleet=1,
            solver_s=budget,
            wall_s=budget,
            routes=json.dumps(routes) if feasible else None,
            versions="{}",
            trace=json.dumps([[0.01, int(cost * 1.05)], [budget / 2, int(cost)]]) if feasible else "[]",
            init_best_cost=extra.get("init_cost"),
            init_best_routes=extra.get("init_routes"),
            init_n_candidates=extra.get("n_candidates"),
        )
        if "meets" in extra:
            row["init_meets_fleet"] = extra["meets"]
        rows.append(row)

    for dataset, city, _prov in (("sp", "sao-paulo", "{}"), ("rio", "rio", "{}")):
        for size in (21, 51):
            for k in range(6):
                base = 1000 * size * (1 + 0.1 * k)
                for budget in (0.5, 1.0, 2.0):
                    shrink = 1 - 0.02 * np.log2(budget / 0.5)
                    for init, factor in (("random", 1.05), ("nn", 1.03), ("earli", 1.0), ("none", 1.04)):
                        feasible = not (init == "random" and k == 0 and budget == 0.5)
                        add(
                            dataset,
                            city,
                            size,
                            k,
                            "pyvrp",
                            init,
                            budget,
                            base * factor * shrink * rng.uniform(1, 1.01),
                            feasible,
                        )
                    add(dataset, city, size, k, "deepaco", "none", budget, base * 1.2 * shrink)
    for alpha in (0.0, 0.5):
        prov = json.dumps({"distortion": "barrel" if alpha else None, "alpha": alpha})
        for k in range(5):
            for init, factor in (("random", 1.05), ("earli", 1.0)):
                add(f"syn{alpha}", "synthetic", 21, k, "pyvrp", init, 1.0, 5000 * factor * (1 + alpha), provenance=prov)
    for train_size in (40, 400):
        for k in range(5):
            tags = json.dumps({"train_size": train_size}, separators=(",", ":"))
            add(
                "sp",
                "sao-paulo",
                21,
                k,
                "pyvrp",
                "earli",
                1.0,
                21000 * (1 + 0.1 * k) * (1.02 if train_size == 40 else 1.0),
                tags=tags,
            )
    for reg in ("capacity", "vehicle"):
        for lam in (0, 8):
            tags = json.dumps({"lambda": lam, "reg": reg}, sort_keys=True, separators=(",", ":"))
            for k in range(5):
                add(
                    "sp",
                    "sao-paulo",
                    21,
                    k,
                    "pyvrp",
                    "earli",
                    1.0,
                    21000 * (1 + 0.1 * k),
                    tags=tags,
                    init_cost=int(23000 * (1 + 0.1 * k) * (1 + lam / 100)),
                    init_routes=2,
                    n_candidates=8,
                    meets=8 - 4 * (lam == 0) - (reg == "vehicle"),
                )
    return rows, {"instances": geometry, "runs": [{"hand-made": True}], "skipped_solvers": {"cuopt": "no GPU"}}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    path = tmp_path_factory.mktemp("res") / "results.parquet"
    rows, meta = make_rows(np.random.default_rng(0))
    store = ResultStore(path)
    store.append(rows, "hand-made")
    store.save_meta(meta)
    store.compact()
    return path


@pytest.fixture(scope="module")
def report(results, tmp_path_factory):
    out = tmp_path_factory.mktemp("reports")
    return out, write_report(results, out, say=lambda m: None)


def test_every_figure_with_data_is_written(report):
    out, made = report
    missing = [name for name in ALL if not (out / f"{name}.png").exists()]
    assert missing == [], {name: made[name] for name in missing}
    index = (out / "index.md").read_text()
    for name in ALL:
        assert f"({name}.png)" in index
    for table in (
        "mean_gap",
        "paired_difference",
        "seed_spread",
        "primal_integral",
        "win_ratio",
        "feasibility",
        "cost_reduction",
        "best_known",
    ):
        assert (out / f"{table}.csv").exists() and f"({table}.csv)" in index
    assert "One seed per run (seed 1): no seed-to-seed spread" in index
    for name in ALL:  # vector versions beside every PNG
        assert (out / f"{name}.pdf").read_bytes().startswith(b"%PDF") and b"<svg" in (out / f"{name}.svg").read_bytes()
    assert "cuopt: no GPU" in index  # skipped solvers are reported


def test_tables_hold_the_statistics(report):
    out, _ = report
    gap = pd.read_csv(out / "mean_gap.csv")
    pyvrp = gap[
        (gap["dataset"] == "sp") & (gap["customers"] == 20) & (gap["budget_s"] == 0.5) & (gap["solver"] == "pyvrp")
    ]
    # instance 0 has no feasible random start at 0.5 s: excluded for all three pyvrp methods
    assert set(pyvrp["n_instances"]) == {5} and set(pyvrp["excluded"]) == {1}
    by_method = pyvrp.set_index("method")["mean_gap"]
    assert by_method["pyvrp+earli"] < by_method["pyvrp+nn"] < by_method["pyvrp+random"]
    wins = pd.read_csv(out / "win_ratio.csv")
    earli = wins[(wins["tags"] == "{}") & (wins["initializer"] == "earli") & (wins["budget_s"] == 0.5)]
    # one row per (dataset, size), never pooled: 2 cities x 2 sizes, 6 instances each
    assert earli["win_ratio"].tolist() == [1.0] * 4 and earli["wins"].tolist() == [6] * 4
    assert set(zip(earli["dataset"], earli["customers"], strict=False)) == {
        ("sp", 20),
        ("sp", 50),
        ("rio", 20),
        ("rio", 50),
    }
    assert (out / "index.md").read_text().count("pyvrp+earli") >= 1
    paired = pd.read_csv(out / "paired_difference.csv")
    against_nn = paired[
        (paired["dataset"] == "sp")
        & (paired["customers"] == 20)
        & (paired["solver"] == "pyvrp")
        & (paired["budget_s"] == 0.5)
        & (paired["against"] == "nn")
    ]
    assert len(against_nn) == 1 and against_nn["mean_diff"].iloc[0] < 0  # earli is the better start in these rows
    assert "## earli against each start, paired per instance" in (out / "index.md").read_text()


def test_the_paired_comparison_centres_on_the_start_asked_for(results, tmp_path):
    write_report(results, tmp_path / "nn", focus="nn", say=lambda m: None)
    index = (tmp_path / "nn" / "index.md").read_text()
    assert "## nn against each start, paired per instance" in index and "## earli against" not in index
    paired = pd.read_csv(tmp_path / "nn" / "paired_difference.csv")
    assert "nn" not in set(paired["against"]) and "earli" in set(paired["against"])
    against_earli = paired[(paired["against"] == "earli") & (paired["solver"] == "pyvrp")]
    assert (against_earli["mean_diff"] > 0).all()  # the mirror image of earli against nn
    write_report(results, tmp_path / "none", focus="deepaco", say=lambda m: None)
    assert "_No deepaco rows._" in (tmp_path / "none" / "index.md").read_text()


def test_report_skips_what_has_no_data_and_is_deterministic(tmp_path):
    rows, meta = make_rows(np.random.default_rng(1))
    only = [
        r for r in rows if r["dataset"] == "sp" and r["tags"] == "{}" and r["size"] == 21 and r["initializer"] != "nn"
    ]
    store = ResultStore(tmp_path / "small.parquet")
    store.append(only, "x")
    store.save_meta({"instances": meta["instances"]})
    store.compact()
    made_a = write_report(tmp_path / "small.parquet", tmp_path / "a", say=lambda m: None)
    write_report(tmp_path / "small.parquet", tmp_path / "b", say=lambda m: None)
    # One problem size: Figure 4 would be a column of dots, so it is skipped too, with the reason.
    for name in (
        "fig4_gap_vs_size",
        "fig6_distortion",
        "fig7_cities",
        "fig9_train_size",
        "fig10_capacity_regularisation",
    ):
        assert isinstance(made_a[name], str) and not (tmp_path / "a" / f"{name}.png").exists()
    assert "N=21 only" in made_a["fig4_gap_vs_size"]
    index = (tmp_path / "a" / "index.md").read_text()
    assert index.count("_Skipped:") == 5 and "fig3_gap_vs_budget.png" in index
    assert "5 skipped for lack of data" in index
    for name in (
        "index.md",
        "index.html",
        "leaderboard.csv",
        "mean_gap.csv",
        "fig3_gap_vs_budget.png",
        "fig3_gap_vs_budget.pdf",
        "fig3_gap_vs_budget.svg",
    ):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_empty_or_missing_results_are_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_report(tmp_path / "none.parquet", tmp_path / "out")
    store = ResultStore(tmp_path / "empty.parquet")
    store.compact()
    with pytest.raises(ValueError, match="holds no result rows"):
        write_report(tmp_path / "empty.parquet", tmp_path / "out")
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="file: --out is a file, not a report folder"):
        write_report(tmp_path / "empty.parquet", tmp_path / "file")


def test_stored_and_given_best_known_lower_the_best(tmp_path):
    rows, meta = make_rows(np.random.default_rng(2))
    rows = [r for r in rows if r["dataset"] == "sp" and r["tags"] == "{}" and r["size"] == 21]
    store = ResultStore(tmp_path / "r.parquet")
    store.append(rows, "x")
    store.save_meta({"best_known": {"sao-paulo-n21-0": 1000.0}})
    store.compact()
    extra = tmp_path / "bk.csv"
    extra.write_text("name,cost\nsao-paulo-n21-1,2000\n")
    write_report(tmp_path / "r.parquet", tmp_path / "out", best_known_file=extra, say=lambda m: None)
    best = pd.read_csv(tmp_path / "out" / "best_known.csv").set_index("instance")["best_cost"]
    assert best["sao-paulo-n21-0"] == 1000.0 and best["sao-paulo-n21-1"] == 2000.0
    assert best["sao-paulo-n21-2"] > 20000
    assert "and the external best-known file" in (tmp_path / "out" / "index.md").read_text()


def _snapshot(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_report_into_an_old_report_folder_is_staged_and_moved_into_place(results, tmp_path, monkeypatch):
    out = tmp_path / "out"
    write_report(results, out, say=lambda m: None)
    (out / "results.parquet").write_bytes(results.read_bytes())  # a results file kept beside its report
    assert (out / "fig6_distortion.png").exists()
    rows, meta = make_rows(np.random.default_rng(1))
    small = ResultStore(tmp_path / "small.parquet")
    small.append([r for r in rows if r["dataset"] == "sp" and r["tags"] == "{}"], "x")
    small.save_meta({"instances": meta["instances"]})
    small.compact()
    write_report(small.path, out, say=lambda m: None)
    # No mix: the earlier report's Figure 6 is gone with it; files that are no report's stay.
    assert not any(out.glob("fig6_distortion.*")) and (out / "results.parquet").read_bytes() == results.read_bytes()
    before = _snapshot(out)

    def broken(df):
        raise RuntimeError("figure failed half-way")

    monkeypatch.setattr(figures, "FIGURES", figures.FIGURES[:2] + (("fig99_broken", "broken", broken),))
    with pytest.raises(RuntimeError, match="half-way"):
        write_report(results, out, say=lambda m: None)
    assert _snapshot(out) == before  # the old report, untouched
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".out.")] == []  # no staging folder left


def test_figure_5a_log_axis_ticks_are_the_budgets(results):
    df = figures.prepare(read_results(results)[0])
    fig, _ = figures.figure_win_ratio(df)
    for ax in fig.axes:
        if ax.get_lines():
            # Not the 50 % reference line's [0, 1]: only the budgets run.
            assert ax.get_xscale() == "log" and list(ax.get_xticks()) == [0.5, 1.0, 2.0]
            assert [t.get_text() for t in ax.get_xticklabels()] == ["0.5", "1", "2"]
    figures.plt.close(fig)


def test_one_style_per_start_and_solver_whatever_the_data_order(results):
    from olistvrp.reporting import styles

    assert styles.start_style("earli").color == styles.VERMILION
    assert styles.start_style("none") == styles.OWN_START_STYLE and styles.OWN_START_STYLE.linestyle == "--"
    starts = [styles.start_style(n) for n in ("random", "nn", "tnt", "qbl", "earli", "savings", "sweep", "none")]
    assert len({s.color for s in starts}) == len(starts) and len({s.marker for s in starts[:-1]}) == len(starts) - 1
    solvers = [styles.solver_style(n) for n in ("pyvrp", "hgs", "ortools", "cuopt", "deepaco")]
    assert len({s.marker for s in solvers}) == len(solvers)
    assert not {s.color for s in solvers} & {s.color for s in starts}  # one legend holds both in Figure 3
    assert not {s.marker for s in solvers} & {s.marker for s in starts}
    assert styles.start_style("my-plugin") == styles.start_style("my-plugin")  # unregistered: fixed by its name

    def colours(df):
        fig, _ = figures.figure_gap_vs_budget(df)
        found = {line.get_label(): line.get_color() for ax in fig.axes for line in ax.get_lines()}
        figures.plt.close(fig)
        return found

    df = figures.prepare(read_results(results)[0])
    some = df[df["initializer"].isin(["earli", "none"])]  # earli first in the file, or with others before it
    full, reordered = colours(df), colours(some.iloc[::-1])
    assert full["earli"] == reordered["earli"] == styles.VERMILION
    assert full["solver's own start"] == reordered["solver's own start"] == "#000000"


def test_figure_3_pairs_each_start_with_the_own_start_in_the_same_panel(results):
    df = figures.prepare(read_results(results)[0])
    fig, caption = figures.figure_gap_vs_budget(df)
    top = [ax for ax in fig.axes if ax.get_title().startswith("pyvrp, ")]
    assert top and all("solver's own start" in [line.get_label() for line in ax.get_lines()] for ax in top)
    # Bands only for the learned start: one filled area per top panel, not one per line.
    assert all(len(ax.collections) == 1 for ax in top)
    paired = [ax for ax in fig.axes if ax.get_title() == "pyvrp: start minus own start"]
    assert len(paired) == len(top)
    earli = next(c for c in paired[0].containers if c.get_label() == "earli")
    ys = earli.lines[0].get_ydata()
    assert len(ys) == 3 and (np.asarray(ys) < 0).all()  # earli (factor 1.0) beats the own start (1.04)
    assert "start minus the solver's own start" in caption
    assert all("@" not in ax.get_title() and len(ax.get_title()) < 60 for ax in fig.axes)
    figures.plt.close(fig)


def test_no_figure_has_clipped_or_overlapping_text(results):
    from tests.reporting._layout import text_problems

    df, meta = read_results(results)
    df = stats.add_primal_integrals(figures.prepare(df))
    for name, _, draw in figures.FIGURES:
        fig, _ = draw(df, meta) if draw is figures.figure_maps else draw(df)
        assert fig is not None, name
        assert text_problems(fig) == [], name
        figures.plt.close(fig)


def test_figure_10_draws_points_with_intervals_not_a_line(results):
    df = figures.prepare(read_results(results)[0])
    fig, _ = figures.figure_capacity_regularisation(df)
    for ax in fig.axes:
        assert all(line.get_linestyle() in ("None", "none", "") for line in ax.get_lines() if line.get_marker())
        assert len(ax.containers) == 4  # two regularisations x two lambda settings, each with error bars
    figures.plt.close(fig)


def test_figure_11_leaves_out_a_panel_where_no_run_reached_the_target(results):
    df = figures.prepare(read_results(results)[0])
    never = json.dumps([[0.01, 10**9]])
    slow = df.assign(trace=[never if s == "deepaco" else t for s, t in zip(df["solver"], df["trace"], strict=True)])
    fig, caption = figures.figure_time_to_target(slow)
    assert not any(ax.get_title().startswith("deepaco") for ax in fig.axes)
    assert "Not drawn (no run reached it): deepaco" in caption
    figures.plt.close(fig)
    fig, why = figures.figure_time_to_target(df.assign(trace=never))
    assert fig is None and "no run came within" in why


def test_figure_7_does_not_count_synthetic_as_a_city(results):
    df = figures.prepare(read_results(results)[0])
    one_city = df[df["city"].isin(["sao-paulo", "synthetic"])]
    fig, why = figures.figure_cities(one_city)
    assert fig is None and "two or more cities" in why
    fig, _ = figures.figure_cities(df[df["city"].isin(["sao-paulo", "rio", "synthetic"])])
    labels = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    assert labels == ["rio", "sao-paulo"]
    figures.plt.close(fig)


def _map_rows(spreads: dict[str, float]) -> tuple[pd.DataFrame, dict]:
    rows, geometry = [], {}
    for name, spread in spreads.items():
        geometry[f"d::{name}"] = {
            "lat": [-23.55, -23.54, -23.56, -23.53, -23.57],
            "lng": [-46.63, -46.62, -46.64, -46.61, -46.65],
        }
        for init, factor in (("random", 1 + spread), ("nn", 1.0), ("earli", 1 + spread / 2)):
            row = {c: None for c in COLUMNS}
            row.update(
                dataset="d",
                instance=name,
                solver="pyvrp",
                initializer=init,
                budget_s=1.0,
                seed=1,
                tags="{}",
                city="sao-paulo",
                size=5,
                cost=int(1000 * factor),
                feasible=True,
                cost_unit="s",
                trace="[]",
                routes=json.dumps([[1, 2], [3, 4]]),
                provenance="{}",
                errors="[]",
                notes="[]",
            )
            rows.append(row)
    return figures.prepare(pd.DataFrame(rows)), {"instances": geometry}


def test_figure_8_shows_the_instance_where_methods_differ_most(tmp_path):
    df, meta = _map_rows({"a": 0.0, "b": 0.30, "c": 0.05})
    fig, caption = figures.figure_maps(df, meta)
    # No own start stored: the cheapest and the costliest start, said so.
    assert "on b of d" in caption and "with nn and with random (+30.0 %)" in caption
    assert "no learned start stored beside the solver's own start" in caption
    assert "straight lines between stops (no road geometry available)" in caption
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0].startswith("pyvrp + nn: 1000 s") and titles[1].startswith("pyvrp + random: 1300 s")
    figures.plt.close(fig)


def test_figure_8_sets_the_learned_start_against_the_own_start(tmp_path):
    df, meta = _map_rows({"a": 0.0, "b": 0.30, "c": 0.05})
    own = df[df["initializer"] == "random"].assign(initializer="none", cost=lambda d: d["cost"] + 10)
    fig, caption = figures.figure_maps(pd.concat([df, own], ignore_index=True), meta)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles[0].startswith("pyvrp + earli") and titles[1].startswith("pyvrp, own start")
    assert caption.startswith("Learned start vs the solver's own start") and "on b of d" in caption
    assert all(ax.get_xlabel() == "km east of the depot" for ax in fig.axes[:2])
    figures.plt.close(fig)


def test_figure_8_follows_cached_road_geometry(tmp_path):
    from olistvrp.reporting.maps import RoadGeometry

    df, meta = _map_rows({"b": 0.3})
    geo = meta["instances"]["d::b"]
    points = lambda route: [(geo["lng"][n], geo["lat"][n]) for n in [0, *route, 0]]  # noqa: E731
    cache = {}
    for route in ([1, 2], [3, 4]):
        stops = points(route)
        # a road polyline with a bend between every pair of stops
        line = [list(stops[0])]
        for (_x0, y0), (x1, y1) in zip(stops, stops[1:], strict=False):
            line += [[x1, y0], [x1, y1]]
        cache[";".join(f"{x:.6f},{y:.6f}" for x, y in stops)] = line
    (tmp_path / "route-geometry.json").write_text(json.dumps(cache))
    fig, caption = figures.figure_maps(df, meta, RoadGeometry(tmp_path / "route-geometry.json"))
    assert "along OSRM road geometry" in caption
    drawn = [len(line.get_xdata()) for line in fig.axes[0].get_lines()]
    assert 7 in drawn  # the cached polylines (1 + 2 per leg), not the 4-point straight route
    figures.plt.close(fig)
    partial = RoadGeometry(tmp_path / "none.json")  # no cache, no server: straight lines, said so
    fig, caption = figures.figure_maps(df, meta, partial)
    assert "straight lines" in caption
    figures.plt.close(fig)


def test_a_narrow_interval_shows_the_digits_of_its_width():
    from olistvrp.reporting.index import _fmt_ci

    assert _fmt_ci(0.00021, 0.000201, 0.000219, 16) == "0.02 [0.020, 0.022]"
    assert _fmt_ci(0.01, 0.01, 0.01, 4) == "1.00 (all 4 equal)"
    assert _fmt_ci(0.01, float("nan"), float("nan"), 1) == "1.00 (n=1)"


def test_figure_3_draws_its_band_for_the_focus_start(results):
    import matplotlib.colors as mcolors

    df = figures.prepare(read_results(results)[0])
    for focus in ("earli", "nn"):
        fig, caption = figures.figure_gap_vs_budget(df, focus=focus)
        top = [ax for ax in fig.axes if ax.get_title().startswith("pyvrp, ")]
        for ax in top:
            (band,) = ax.collections
            line = next(line for line in ax.get_lines() if line.get_label() == focus)
            assert mcolors.same_color(band.get_facecolor()[0][:3], mcolors.to_rgb(line.get_color()))
        assert f"for {focus} and the own start" in caption
