"""The report from stored results alone: every figure that has data, skip notes for
the others, tables and CSVs. Results are hand-made so that each figure has data."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from olistvrp.evaluate.store import COLUMNS, ResultStore
from olistvrp.report import figures
from olistvrp.report.index import write_report

ALL = [name for name, _, _ in figures.FIGURES]


def make_rows(rng: np.random.Generator) -> tuple[list[dict], dict]:
    rows, geometry = [], {}

    def add(dataset, city, size, k, solver, init, budget, cost, feasible=True, tags="{}", provenance="{}", **extra):
        name = f"{city}-n{size}-{k}"
        n = size - 1
        routes = [list(range(1, n // 2 + 1)), list(range(n // 2 + 1, n + 1))]
        geometry[f"{dataset}::{name}"] = {"x": rng.random(size).round(3).tolist(), "y": rng.random(size).round(3).tolist()}
        row = {c: None for c in COLUMNS}
        row.update(dataset=dataset, instance=name, solver=solver, initializer=init, budget_s=budget, seed=1, tags=tags,
                   city=city, split="test", size=size, capacity=100, fleet=2, fleet_lower_bound=2, cost_unit="s",
                   provenance=provenance, cost=int(cost) if feasible else None, feasible=feasible,
                   n_routes=2 if feasible else None, verified=feasible, trace_derived=budget < 2, run_budget_s=2.0,
                   errors="[]", notes="[]", init_s=0.01, init_n_solutions=1, init_meets_fleet=1, solver_s=budget,
                   wall_s=budget, routes=json.dumps(routes) if feasible else None, trace="[]", versions="{}",
                   init_best_cost=extra.get("init_cost"), init_best_routes=extra.get("init_routes"))
        rows.append(row)

    for dataset, city, prov in (("sp", "sao-paulo", "{}"), ("rio", "rio", "{}")):
        for size in (21, 51):
            for k in range(6):
                base = 1000 * size * (1 + 0.1 * k)
                for budget in (0.5, 1.0, 2.0):
                    shrink = 1 - 0.02 * np.log2(budget / 0.5)
                    for init, factor in (("random", 1.05), ("nn", 1.03), ("earli", 1.0)):
                        feasible = not (init == "random" and k == 0 and budget == 0.5)
                        add(dataset, city, size, k, "pyvrp", init, budget, base * factor * shrink * rng.uniform(1, 1.01), feasible)
                    add(dataset, city, size, k, "deepaco", "none", budget, base * 1.2 * shrink)
    for alpha in (0.0, 0.5):
        prov = json.dumps({"distortion": "barrel" if alpha else None, "alpha": alpha})
        for k in range(5):
            for init, factor in (("random", 1.05), ("earli", 1.0)):
                add(f"syn{alpha}", "synthetic", 21, k, "pyvrp", init, 1.0, 5000 * factor * (1 + alpha), provenance=prov)
    for train_size in (40, 400):
        for k in range(5):
            tags = json.dumps({"train_size": train_size}, separators=(",", ":"))
            add("sp", "sao-paulo", 21, k, "pyvrp", "earli", 1.0, 21000 * (1 + 0.1 * k) * (1.02 if train_size == 40 else 1.0), tags=tags)
    for reg in ("capacity", "vehicle"):
        for lam in (0, 8):
            tags = json.dumps({"lambda": lam, "reg": reg}, sort_keys=True, separators=(",", ":"))
            for k in range(5):
                add("sp", "sao-paulo", 21, k, "pyvrp", "earli", 1.0, 21000 * (1 + 0.1 * k), tags=tags,
                    init_cost=int(23000 * (1 + 0.1 * k) * (1 + lam / 100)), init_routes=2 + (lam == 0) + (reg == "vehicle"))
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
    for table in ("mean_gap", "win_ratio", "feasibility", "cost_reduction", "best_known"):
        assert (out / f"{table}.csv").exists() and f"({table}.csv)" in index
    assert "cuopt: no GPU" in index  # skipped solvers are reported


def test_tables_hold_the_statistics(report):
    out, _ = report
    gap = pd.read_csv(out / "mean_gap.csv")
    pyvrp = gap[(gap["dataset"] == "sp") & (gap["customers"] == 20) & (gap["budget_s"] == 0.5) & (gap["solver"] == "pyvrp")]
    # instance 0 has no feasible random start at 0.5 s: excluded for all three pyvrp methods
    assert set(pyvrp["n_instances"]) == {5} and set(pyvrp["excluded"]) == {1}
    by_method = pyvrp.set_index("method")["mean_gap"]
    assert by_method["pyvrp+earli"] < by_method["pyvrp+nn"] < by_method["pyvrp+random"]
    wins = pd.read_csv(out / "win_ratio.csv")
    earli = wins[(wins["tags"] == "{}") & (wins["initializer"] == "earli") & (wins["budget_s"] == 0.5)]
    assert earli["win_ratio"].tolist() == [1.0] and earli["wins"].tolist() == [24]  # 2 cities x 2 sizes x 6
    assert (out / "index.md").read_text().count("pyvrp+earli") >= 1


def test_report_skips_what_has_no_data_and_is_deterministic(tmp_path):
    rows, meta = make_rows(np.random.default_rng(1))
    only = [r for r in rows if r["dataset"] == "sp" and r["tags"] == "{}" and r["size"] == 21 and r["initializer"] != "nn"]
    store = ResultStore(tmp_path / "small.parquet")
    store.append(only, "x")
    store.save_meta({"instances": meta["instances"]})
    store.compact()
    made_a = write_report(tmp_path / "small.parquet", tmp_path / "a", say=lambda m: None)
    write_report(tmp_path / "small.parquet", tmp_path / "b", say=lambda m: None)
    for name in ("fig6_distortion", "fig7_cities", "fig9_train_size", "fig10_capacity_regularisation"):
        assert isinstance(made_a[name], str) and not (tmp_path / "a" / f"{name}.png").exists()
    index = (tmp_path / "a" / "index.md").read_text()
    assert index.count("_Skipped:") == 4 and "fig3_gap_vs_budget.png" in index
    for name in ("index.md", "mean_gap.csv", "fig3_gap_vs_budget.png"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_empty_or_missing_results_are_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_report(tmp_path / "none.parquet", tmp_path / "out")
    store = ResultStore(tmp_path / "empty.parquet")
    store.compact()
    with pytest.raises(ValueError, match="holds no result rows"):
        write_report(tmp_path / "empty.parquet", tmp_path / "out")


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
