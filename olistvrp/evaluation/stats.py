"""Statistics over the results table (pure functions of DataFrames).

Definitions (the paper's, section 4.6):
- best-known cost of an instance: the lowest feasible, verified cost over all
  stored results (every method, budget and seed), optionally lowered by an
  external best-known file (a .sol must pass `best_known.check_entry`);
  gap = (cost - best) / best.
- mean gap per method and budget: over the instances on which EVERY compared
  method found a feasible solution (for every seed), with a 95% percentile
  bootstrap CI over instances; the number of excluded instances is reported.
- win ratio of an initializer against `random` (same solver, budget, seed):
  hierarchical, a feasible solution beats an infeasible one, then the lower
  cost wins; ties (equal cost, or both infeasible) are excluded.
- primal integral of a run (the 2021-22 DIMACS VRP challenge's score): the
  area under its incumbent curve over the budget T, relative to the best
  known cost BKS, with 1.1 x BKS before the first solution:
  PI = 100 * [sum_i v(i-1) (t_i - t(i-1)) + v(n) (T - t_n)] / (T * BKS) - 100.
- paired difference of a focus start (e.g. earli) against another start of the
  same solver: gap(focus) - gap(other) per instance, its mean with a bootstrap
  CI over instances, and how many instances each side won.
- seed-to-seed spread of a mean gap (two or more seeds): the sample standard
  deviation over seeds of each seed's mean gap over the same common instances,
  and its root mean square over the methods compared (the pooled spread).
- no interval is given from fewer than two values (it would be a point).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from olistvrp.core import numbers
from olistvrp.core.errors import read_csv_rows
from olistvrp.core.instance import Instance

UNIT = ["dataset", "instance"]  # what a CI resamples over
BASELINE = "random"


def method_label(solver: str, initializer: str) -> str:
    return solver if initializer == "none" else f"{solver}+{initializer}"


def with_methods(df: pd.DataFrame) -> pd.DataFrame:
    df = df.copy()
    df["method"] = [method_label(s, i) for s, i in zip(df["solver"], df["initializer"], strict=False)]
    return df


# -- bootstrap -------------------------------------------------------------------


def bootstrap_ci(
    values: Sequence[float], *, confidence: float = 0.95, n_resamples: int = 9999, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap CI of the mean; (nan, nan) from fewer than two values.

    Draws resample indices exactly as scipy.stats.bootstrap does (one
    `rng.integers(0, n, (n_resamples, n))` call on `np.random.default_rng(seed)`),
    so the two agree on the same data, seed and number of resamples (to the
    last bit or one ulp). Kept instead of calling scipy because it is measured
    faster for that same result (see docs/evaluation.md).
    """
    data = np.asarray(values, dtype=np.float64)
    if data.ndim != 1:
        raise ValueError(f"bootstrap_ci needs a 1-D sample, got shape {data.shape}")
    if data.size < 2:
        return (float("nan"), float("nan"))
    if np.all(data == data[0]):
        return (float(data[0]), float(data[0]))
    rng = np.random.default_rng(seed)
    index = rng.integers(0, data.size, (n_resamples, data.size))
    means = data[index].mean(axis=-1)
    alpha = (1 - confidence) / 2
    lo, hi = np.quantile(means, [alpha, 1 - alpha])
    return (float(lo), float(hi))


# -- best known and gaps ------------------------------------------------------------


def read_best_known(path: str | Path, instances: Mapping[str, Instance] | None = None) -> dict[str, float]:
    """An external best-known file: CSV with columns name,cost; a CVRPLIB .sol
    (the instance name is the file stem); or a folder of .sol files.

    A .sol is a claim that can be checked, so it is: against its instance in
    `instances` (by name), every customer exactly once, every route within
    capacity, and the stated cost equal to the routes' recomputed cost. A .sol
    whose instance is not given is refused, never trusted unchecked.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such best-known file")
    if path.is_dir():
        found = {}
        for sol in sorted(path.glob("*.sol")):
            found.update(read_best_known(sol, instances))
        if not found:
            raise ValueError(f"{path}: folder holds no .sol files")
        return found
    if path.suffix.lower() == ".sol":
        return {path.stem: float(checked_solution_cost(path, (instances or {}).get(path.stem)))}
    # Read strictly: a row with more fields than the header would shift pandas' columns silently.
    _, rows = read_csv_rows(path, "best-known CSV", required=("name", "cost"))
    return {
        row["name"]: numbers.number(row["cost"], f"{path}: row {line}, column 'cost'", above=0) for line, row in rows
    }


def checked_solution_cost(path: Path, instance: Instance | None) -> int:
    """The cost of the .sol at `path` once its routes are checked against `instance`."""
    from olistvrp.formats.cvrplib import read_cvrplib_solution
    from olistvrp.instances.best_known import check_entry

    if instance is None:
        raise ValueError(
            f"{path}: best-known solution of instance {path.stem!r} cannot be checked: the instance is "
            "not among the loaded ones (give the dataset that holds it, e.g. `olistvrp report --dataset DATASET`)"
        )
    solution, stated = read_cvrplib_solution(path)
    problems = check_entry(instance, solution, stated)  # the one best-known rule, fleet budget included
    if problems:
        raise ValueError(f"{path}: {'; '.join(problems)}")
    return stated


def read_best_known_checked(path: str | Path, datasets: Sequence[str | Path]) -> dict[str, float]:
    """`read_best_known`, checking .sol files against the instances of `datasets`
    (loaded only when there is a .sol to check)."""
    path = Path(path)
    has_solutions = path.suffix.lower() == ".sol" or (path.is_dir() and any(path.glob("*.sol")))
    return read_best_known(path, instances_by_name(datasets) if has_solutions else None)


def instances_by_name(datasets: Sequence[str | Path]) -> dict[str, Instance]:
    """Every instance of the datasets (folders or files) that exist, by name."""
    from olistvrp.formats import load_any

    found: dict[str, Instance] = {}
    for dataset in datasets:
        if Path(dataset).exists():
            found.update({inst.name: inst for inst in load_any(dataset)})
    return found


def best_known(df: pd.DataFrame, external: Mapping[str, float] | None = None) -> pd.Series:
    """Lowest feasible cost per (dataset, instance), merged with `external` by instance name."""
    # Only verified answers: a trace-derived row counts through its source run's verification.
    verified = df["verified"].fillna(False).astype(bool) if "verified" in df else True
    feasible = df[df["feasible"].astype(bool) & df["cost"].notna() & verified]
    best = feasible.groupby(UNIT)["cost"].min().astype(float)
    if external:
        outside = pd.Series(
            [external.get(name, np.inf) for name in best.index.get_level_values("instance")], index=best.index
        )
        best = np.minimum(best, outside)
    return best.rename("best_cost")


def add_gaps(df: pd.DataFrame, best: pd.Series) -> pd.DataFrame:
    """`gap` = (cost - best) / best for feasible rows, NaN otherwise."""
    out = df.drop(columns=["best_cost", "gap"], errors="ignore").join(best, on=UNIT)
    ok = out["feasible"].astype(bool) & out["cost"].notna()
    if "over_budget" in out:  # a run that ended past its budget's tolerance does not answer that budget
        ok &= ~out["over_budget"].fillna(False).astype(bool)
    out["gap"] = np.where(ok, (out["cost"].astype(float) - out["best_cost"]) / out["best_cost"], np.nan)
    return out


# -- mean gaps ----------------------------------------------------------------------


def mean_gaps(
    df: pd.DataFrame,
    *,
    scope: Sequence[str] = ("budget_s",),
    by: Sequence[str] = ("method",),
    seed: int = 0,
    n_resamples: int = 9999,
    value: str = "gap",
) -> pd.DataFrame:
    """Mean `value` (the gap, or the primal integral) with a bootstrap CI per
    `by` within each `scope` group; the mean is named `mean_gap` either way.

    Within a scope group, only instances where every method (every `by`
    value present in the group) has a value on every stored seed count.
    """
    records = []
    scope, by = list(scope), list(by)
    for scope_key, group in df.groupby(scope, sort=True) if scope else [((), df)]:
        common, total = _common_units(group, by, value)
        for method_key, rows in group.groupby(by, sort=True):
            rows = rows[[u in common for u in zip(*(rows[c] for c in UNIT), strict=False)]]
            values = rows.groupby(UNIT)[value].mean().to_numpy()
            lo, hi = bootstrap_ci(values, seed=seed, n_resamples=n_resamples)
            records.append(
                {
                    **dict(zip(scope, _as_tuple(scope_key), strict=False)),
                    **dict(zip(by, _as_tuple(method_key), strict=False)),
                    "mean_gap": float(values.mean()) if values.size else float("nan"),
                    "ci_lo": lo,
                    "ci_hi": hi,
                    "n_instances": int(values.size),
                    "excluded": int(total - len(common)),
                }
            )
    return pd.DataFrame.from_records(
        records, columns=[*scope, *by, "mean_gap", "ci_lo", "ci_hi", "n_instances", "excluded"]
    )


def _common_units(group: pd.DataFrame, by: list[str], value: str) -> tuple[set, int]:
    """The units (instances) where every `by` value of the group has `value` on every stored row, and
    how many units the group has in all."""
    n_methods = group.groupby(by, sort=True).ngroups
    per = group.groupby(UNIT + by)[value].agg(lambda g: g.notna().all())
    ok_units = per.groupby(level=list(range(len(UNIT)))).agg(lambda s, n=n_methods: bool(s.all()) and len(s) == n)
    return set(ok_units.index[ok_units.to_numpy()]), len(ok_units)


def seed_spread(
    df: pd.DataFrame, *, scope: Sequence[str] = ("budget_s",), by: Sequence[str] = ("method",), value: str = "gap"
) -> pd.DataFrame:
    """How much the mean gap moves from seed to seed: per `by` within each `scope` group run with two or
    more seeds, the mean `value` of each seed over the group's common instances (those `mean_gaps`
    averages over), their sample standard deviation (`sd`) and their lowest and highest value, and
    `pooled_sd`: the root mean variance over every `by` value of the scope group (one estimate per
    group from all its methods' seeds, steadier than one cell's from a few seeds), and `instance_sd`: the
    same standard deviation of one seed's mean estimated from the instances' own seed-to-seed variation
    (the root of the mean per-instance variance over seeds over the number of instances; seeds run
    independently per instance, so it has (seeds - 1) x instances degrees of freedom where `sd` has
    seeds - 1). These are the spread a rerun's means are judged against; groups with one seed have no
    row."""
    records: list[dict[str, Any]] = []
    scope, by = list(scope), list(by)
    columns = [
        *scope,
        *by,
        "n_seeds",
        "seeds",
        "seed_means",
        "sd",
        "pooled_sd",
        "instance_sd",
        "lowest",
        "highest",
        "n_instances",
    ]
    for scope_key, group in df.groupby(scope, sort=True) if scope else [((), df)]:
        common, _ = _common_units(group, by, value)
        first = len(records)
        for method_key, rows in group.groupby(by, sort=True):
            rows = rows[[u in common for u in zip(*(rows[c] for c in UNIT), strict=False)]]
            per_seed = rows.groupby("seed")[value].mean().sort_index()
            if len(per_seed) < 2:
                continue
            per_instance = rows.groupby([*UNIT, "seed"])[value].mean().groupby(level=list(range(len(UNIT))))
            variance = per_instance.var(ddof=1).dropna()
            records.append(
                {
                    **dict(zip(scope, _as_tuple(scope_key), strict=False)),
                    **dict(zip(by, _as_tuple(method_key), strict=False)),
                    "n_seeds": int(len(per_seed)),
                    "seeds": " ".join(str(int(s)) for s in per_seed.index),
                    "seed_means": " ".join(f"{m:.6g}" for m in per_seed.to_numpy()),
                    "sd": float(per_seed.std(ddof=1)),
                    "instance_sd": float(np.sqrt(variance.mean() / len(variance))) if len(variance) else float("nan"),
                    "lowest": float(per_seed.min()),
                    "highest": float(per_seed.max()),
                    "n_instances": int(rows.groupby(UNIT).ngroups),
                }
            )
        pooled = float(np.sqrt(np.mean([r["sd"] ** 2 for r in records[first:]]))) if len(records) > first else 0.0
        for record in records[first:]:
            record["pooled_sd"] = pooled
    return pd.DataFrame.from_records(records, columns=columns)


def _as_tuple(key) -> tuple:
    return key if isinstance(key, tuple) else (key,)


# -- win ratio ----------------------------------------------------------------------


def hierarchical_outcome(feasible_a: bool, cost_a: float, feasible_b: bool, cost_b: float) -> int:
    """+1 when A wins, -1 when B wins, 0 for a tie (feasibility first, then cost)."""
    if feasible_a != feasible_b:
        return 1 if feasible_a else -1
    if not feasible_a:
        return 0
    if cost_a < cost_b:
        return 1
    if cost_a > cost_b:
        return -1
    return 0


def win_ratios(
    df: pd.DataFrame,
    *,
    baseline: str = BASELINE,
    scope: Sequence[str] = ("tags", "solver", "budget_s"),
    seed: int = 0,
    n_resamples: int = 9999,
) -> pd.DataFrame:
    """Win ratio of each initializer against `baseline` (same solver, budget, seed, instance)."""
    scope = list(scope)
    columns = [*scope, "initializer", "wins", "losses", "ties", "win_ratio", "ci_lo", "ci_hi"]
    records = []
    pair_on = list(dict.fromkeys([*scope, *UNIT, "seed"]))  # scope may name a UNIT column too
    base = df.loc[df["initializer"] == baseline, [*pair_on, "feasible", "cost"]]
    candidates = df[df["initializer"].ne(baseline) & df["initializer"].ne("none")]
    for key, group in candidates.groupby([*scope, "initializer"], sort=True):
        key = _as_tuple(key)
        scope_key, initializer = key[:-1], key[-1]
        joined = group.merge(
            base.rename(columns={"feasible": "feasible_base", "cost": "cost_base"}), on=pair_on, how="inner"
        )
        if joined.empty:
            continue
        outcome = np.array(
            [
                hierarchical_outcome(bool(fa), ca, bool(fb), cb)
                for fa, ca, fb, cb in zip(
                    joined["feasible"], joined["cost"], joined["feasible_base"], joined["cost_base"], strict=False
                )
            ],
            dtype=np.int64,
        )
        decisive = outcome[outcome != 0]
        wins, losses = int((decisive > 0).sum()), int((decisive < 0).sum())
        lo, hi = bootstrap_ci((decisive > 0).astype(float), seed=seed, n_resamples=n_resamples)
        records.append(
            {
                **dict(zip(scope, _as_tuple(scope_key), strict=False)),
                "initializer": initializer,
                "wins": wins,
                "losses": losses,
                "ties": int((outcome == 0).sum()),
                "win_ratio": wins / decisive.size if decisive.size else float("nan"),
                "ci_lo": lo,
                "ci_hi": hi,
            }
        )
    return pd.DataFrame.from_records(records, columns=columns)


# -- feasibility and per-instance reduction -------------------------------------------


def feasibility(
    df: pd.DataFrame, *, scope: Sequence[str] = ("tags", "method", "budget_s"), seed: int = 0, n_resamples: int = 9999
) -> pd.DataFrame:
    """Share of runs with a feasible solution, with a bootstrap CI over runs."""
    records = []
    for key, group in df.groupby(list(scope), sort=True):
        values = group["feasible"].astype(float).to_numpy()
        lo, hi = bootstrap_ci(values, seed=seed, n_resamples=n_resamples)
        records.append(
            {
                **dict(zip(scope, _as_tuple(key), strict=False)),
                "feasible_rate": float(values.mean()),
                "ci_lo": lo,
                "ci_hi": hi,
                "n_runs": int(values.size),
            }
        )
    return pd.DataFrame.from_records(records, columns=[*scope, "feasible_rate", "ci_lo", "ci_hi", "n_runs"])


def cost_reduction(df: pd.DataFrame, *, baseline: str = BASELINE, scope: Sequence[str] = ("tags",)) -> pd.DataFrame:
    """Per instance: (cost with `baseline` - cost with the initializer) / cost with `baseline`,
    where both are feasible; mean over seeds. Positive = the initializer is better."""
    keys = [*scope, "solver", "budget_s", *UNIT, "seed"]
    base = df.loc[(df["initializer"] == baseline) & df["feasible"].astype(bool), [*keys, "cost"]]
    other = df[df["initializer"].ne(baseline) & df["initializer"].ne("none") & df["feasible"].astype(bool)]
    joined = other.merge(base.rename(columns={"cost": "cost_base"}), on=keys, how="inner")
    joined["reduction"] = (joined["cost_base"].astype(float) - joined["cost"].astype(float)) / joined[
        "cost_base"
    ].astype(float)
    out = (
        joined.groupby([*scope, "solver", "budget_s", "initializer", *UNIT], sort=True)["reduction"]
        .mean()
        .reset_index()
    )
    return out


def paired_differences(
    df: pd.DataFrame,
    focus: str,
    *,
    scope: Sequence[str] = ("solver",),
    seed: int = 0,
    n_resamples: int = 9999,
) -> pd.DataFrame:
    """The `focus` initializer against every other start of the same solver, paired per instance:
    gap(focus) - gap(other) (mean over seeds; negative = focus better), with a bootstrap CI over
    instances and the counts of instances where focus was better / worse / level. Every start is
    compared at the focus's budget; the solver's own start ("none") also at every longer budget,
    which asks whether the focus start reaches in b seconds what the solver alone reaches in b'.
    Only instances where both runs kept within their budget with a feasible solution count."""
    scope = list(scope)
    columns = [
        *scope,
        "budget_s",
        "against",
        "against_budget_s",
        "mean_diff",
        "ci_lo",
        "ci_hi",
        "n_instances",
        "better",
        "worse",
        "level",
    ]
    per = df.groupby([*scope, "initializer", "budget_s", *UNIT], sort=True)["gap"].mean()
    records = []
    for key, group in per.groupby(level=list(range(len(scope))), sort=True) if scope else [((), per)]:
        group = group.droplevel(list(range(len(scope)))) if scope else group
        starts = group.index.get_level_values("initializer")
        if focus not in starts:
            continue
        mine = group.xs(focus, level="initializer")
        others = {other: group.xs(other, level="initializer") for other in sorted(set(starts) - {focus})}
        for budget in sorted(mine.index.get_level_values("budget_s").unique()):
            a = mine.xs(budget, level="budget_s")
            for other, theirs in others.items():
                for b in sorted(theirs.index.get_level_values("budget_s").unique()):
                    if b < budget or (b > budget and other != "none"):
                        continue
                    both = pd.concat([a, theirs.xs(b, level="budget_s")], axis=1, join="inner").dropna()
                    if both.empty:
                        continue
                    diff = (both.iloc[:, 0] - both.iloc[:, 1]).to_numpy(dtype=np.float64)
                    lo, hi = bootstrap_ci(diff, seed=seed, n_resamples=n_resamples)
                    records.append(
                        {
                            **dict(zip(scope, _as_tuple(key), strict=False)),
                            "budget_s": budget,
                            "against": other,
                            "against_budget_s": b,
                            "mean_diff": float(diff.mean()),
                            "ci_lo": lo,
                            "ci_hi": hi,
                            "n_instances": int(diff.size),
                            "better": int((diff < 0).sum()),
                            "worse": int((diff > 0).sum()),
                            "level": int((diff == 0).sum()),
                        }
                    )
    return pd.DataFrame.from_records(records, columns=columns)


def tag_values(df: pd.DataFrame, name: str) -> pd.Series:
    """The value of tag `name` per row (None where absent)."""
    return df["tags"].map(lambda t: json.loads(t).get(name) if t else None)


# -- anytime traces: primal integral and time to target ----------------------------------


def incumbent_curve(trace_json: str | None, budget_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(times, incumbent costs) of a stored trace within the budget: the running
    minimum of the best-feasible costs, at the moments it changed."""
    points = sorted((float(t), float(c)) for t, c in json.loads(trace_json or "[]") if float(t) <= budget_s + 1e-9)
    times: list[float] = []
    costs: list[float] = []
    for t, c in points:
        if not costs or c < costs[-1]:
            times.append(max(0.0, t))
            costs.append(c)
    return np.asarray(times), np.asarray(costs)


def primal_integral(times: np.ndarray, costs: np.ndarray, budget_s: float, best: float) -> float:
    """DIMACS primal integral (%): 0 when the best-known cost is found at once,
    10 when nothing is found within the budget (1.1 x best all along)."""
    edges = np.concatenate([[0.0], np.minimum(times, budget_s), [budget_s]])
    values = np.concatenate([[1.1 * best], costs])
    area = float(np.sum(values * np.diff(edges)))
    return 100 * area / (budget_s * best) - 100


def add_primal_integrals(df: pd.DataFrame) -> pd.DataFrame:
    """`primal_integral` per row from its stored trace (needs `best_cost`).

    NaN where the row holds a feasible solution but no trace (the curve is
    unknown), or no best-known cost exists for the instance.
    """
    values = []
    for trace, budget, best, feasible in zip(
        df["trace"], df["budget_s"], df["best_cost"], df["feasible"], strict=False
    ):
        times, costs = incumbent_curve(trace, float(budget))
        if pd.isna(best) or (costs.size == 0 and bool(feasible)):
            values.append(float("nan"))
        else:
            values.append(primal_integral(times, costs, float(budget), float(best)))
    return df.assign(primal_integral=values)


def time_to_target(df: pd.DataFrame, target_gap: float) -> pd.Series:
    """Seconds until each run's incumbent came within `target_gap` of the
    best-known cost (inf when it never did within its budget)."""
    found = []
    for trace, budget, best in zip(df["trace"], df["budget_s"], df["best_cost"], strict=False):
        times, costs = incumbent_curve(trace, float(budget))
        hit = np.flatnonzero(costs <= (1 + target_gap) * best) if not pd.isna(best) else np.array([], dtype=int)
        found.append(float(times[hit[0]]) if hit.size else float("inf"))
    return pd.Series(found, index=df.index, name="time_to_target")
