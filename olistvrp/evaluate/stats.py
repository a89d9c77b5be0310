"""Statistics over the results table (pure functions of DataFrames).

Definitions (the paper's, section 4.6):
- best-known cost of an instance: the lowest feasible cost over all stored
  results (every method, budget and seed), optionally lowered by an external
  best-known file; gap = (cost - best) / best.
- mean gap per method and budget: over the instances on which EVERY compared
  method found a feasible solution (for every seed), with a 95% percentile
  bootstrap CI over instances; the number of excluded instances is reported.
- win ratio of an initializer against `random` (same solver, budget, seed):
  hierarchical, a feasible solution beats an infeasible one, then the lower
  cost wins; ties (equal cost, or both infeasible) are excluded.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

UNIT = ["dataset", "instance"]  # what a CI resamples over
BASELINE = "random"


def method_label(solver: str, initializer: str) -> str:
    return solver if initializer == "none" else f"{solver}+{initializer}"


def with_methods(df: pd.DataFrame) -> pd.DataFrame:
    df = df.copy()
    df["method"] = [method_label(s, i) for s, i in zip(df["solver"], df["initializer"])]
    return df


# -- bootstrap -------------------------------------------------------------------


def bootstrap_ci(
    values: Sequence[float], *, confidence: float = 0.95, n_resamples: int = 9999, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap CI of the mean.

    Draws resample indices exactly as scipy.stats.bootstrap does (one
    `rng.integers(0, n, (n_resamples, n))` call on `np.random.default_rng(seed)`),
    so the two agree on the same data, seed and number of resamples.
    """
    data = np.asarray(values, dtype=np.float64)
    if data.ndim != 1:
        raise ValueError(f"bootstrap_ci needs a 1-D sample, got shape {data.shape}")
    if data.size == 0:
        return (float("nan"), float("nan"))
    if data.size == 1 or np.all(data == data[0]):
        return (float(data[0]), float(data[0]))
    rng = np.random.default_rng(seed)
    index = rng.integers(0, data.size, (n_resamples, data.size))
    means = data[index].mean(axis=-1)
    alpha = (1 - confidence) / 2
    lo, hi = np.quantile(means, [alpha, 1 - alpha])
    return (float(lo), float(hi))


# -- best known and gaps ------------------------------------------------------------


def read_best_known(path: str | Path) -> dict[str, float]:
    """An external best-known file: CSV with columns name,cost; a CVRPLIB .sol
    (the instance name is the file stem); or a folder of .sol files."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such best-known file")
    if path.is_dir():
        found = {}
        for sol in sorted(path.glob("*.sol")):
            found.update(read_best_known(sol))
        if not found:
            raise ValueError(f"{path}: folder holds no .sol files")
        return found
    if path.suffix.lower() == ".sol":
        for lineno, line in enumerate(path.read_text().splitlines(), 1):
            if line.strip().lower().startswith("cost"):
                parts = line.split()
                try:
                    return {path.stem: float(parts[1])}
                except (IndexError, ValueError):
                    raise ValueError(f"{path}:{lineno}: cannot read the cost from {line!r}") from None
        raise ValueError(f"{path}: no 'Cost' line in the .sol file")
    table = pd.read_csv(path)
    for column in ("name", "cost"):
        if column not in table.columns:
            raise ValueError(f"{path}: best-known CSV needs columns name,cost; missing {column!r}")
    cost = pd.to_numeric(table["cost"], errors="coerce")
    bad = np.flatnonzero(cost.isna().to_numpy() | (cost <= 0).to_numpy())
    if bad.size:
        row = int(bad[0])
        raise ValueError(f"{path}: row {row + 2}, column 'cost': {table['cost'].iloc[row]!r} is not a positive number")
    return dict(zip(table["name"].astype(str), cost.astype(float)))


def best_known(df: pd.DataFrame, external: Mapping[str, float] | None = None) -> pd.Series:
    """Lowest feasible cost per (dataset, instance), merged with `external` by instance name."""
    feasible = df[df["feasible"].astype(bool) & df["cost"].notna()]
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
) -> pd.DataFrame:
    """Mean gap with a bootstrap CI per `by` within each `scope` group.

    Within a scope group, only instances where every method (every `by`
    value present in the group) is feasible on every stored seed count.
    """
    records = []
    scope, by = list(scope), list(by)
    for scope_key, group in df.groupby(scope, sort=True) if scope else [((), df)]:
        methods = group.groupby(by, sort=True)
        n_methods = methods.ngroups
        per = group.groupby(UNIT + by)["gap"].agg(lambda g: g.notna().all())
        ok_units = per.groupby(level=list(range(len(UNIT)))).agg(lambda s: bool(s.all()) and len(s) == n_methods)
        common = set(ok_units.index[ok_units.to_numpy()])
        total = len(ok_units)
        for method_key, rows in methods:
            rows = rows[[u in common for u in zip(*(rows[c] for c in UNIT))]]
            values = rows.groupby(UNIT)["gap"].mean().to_numpy()
            lo, hi = bootstrap_ci(values, seed=seed, n_resamples=n_resamples)
            records.append(
                {
                    **dict(zip(scope, _as_tuple(scope_key))),
                    **dict(zip(by, _as_tuple(method_key))),
                    "mean_gap": float(values.mean()) if values.size else float("nan"),
                    "ci_lo": lo,
                    "ci_hi": hi,
                    "n_instances": int(values.size),
                    "excluded": int(total - len(common)),
                }
            )
    return pd.DataFrame.from_records(records, columns=[*scope, *by, "mean_gap", "ci_lo", "ci_hi", "n_instances", "excluded"])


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
    pair_on = [*scope, *UNIT, "seed"]
    base = df[df["initializer"] == baseline].set_index(pair_on)
    candidates = df[df["initializer"].ne(baseline) & df["initializer"].ne("none")]
    for key, group in candidates.groupby([*scope, "initializer"], sort=True):
        key = _as_tuple(key)
        scope_key, initializer = key[:-1], key[-1]
        joined = group.join(base[["feasible", "cost"]].add_suffix("_base"), on=pair_on, how="inner")
        if joined.empty:
            continue
        outcome = np.array(
            [
                hierarchical_outcome(bool(fa), ca, bool(fb), cb)
                for fa, ca, fb, cb in zip(joined["feasible"], joined["cost"], joined["feasible_base"], joined["cost_base"])
            ],
            dtype=np.int64,
        )
        decisive = outcome[outcome != 0]
        wins, losses = int((decisive > 0).sum()), int((decisive < 0).sum())
        lo, hi = bootstrap_ci((decisive > 0).astype(float), seed=seed, n_resamples=n_resamples)
        records.append(
            {
                **dict(zip(scope, _as_tuple(scope_key))),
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
        records.append({**dict(zip(scope, _as_tuple(key))), "feasible_rate": float(values.mean()), "ci_lo": lo, "ci_hi": hi, "n_runs": int(values.size)})
    return pd.DataFrame.from_records(records, columns=[*scope, "feasible_rate", "ci_lo", "ci_hi", "n_runs"])


def cost_reduction(df: pd.DataFrame, *, baseline: str = BASELINE) -> pd.DataFrame:
    """Per instance: (cost with `baseline` - cost with the initializer) / cost with `baseline`,
    where both are feasible; mean over seeds. Positive = the initializer is better."""
    keys = ["tags", "solver", "budget_s", *UNIT, "seed"]
    base = df[(df["initializer"] == baseline) & df["feasible"].astype(bool)].set_index(keys)["cost"].rename("cost_base")
    other = df[df["initializer"].ne(baseline) & df["initializer"].ne("none") & df["feasible"].astype(bool)]
    joined = other.join(base, on=keys, how="inner")
    joined["reduction"] = (joined["cost_base"].astype(float) - joined["cost"].astype(float)) / joined["cost_base"].astype(float)
    out = joined.groupby(["tags", "solver", "budget_s", "initializer", *UNIT], sort=True)["reduction"].mean().reset_index()
    return out


def tag_values(df: pd.DataFrame, name: str) -> pd.Series:
    """The value of tag `name` per row (None where absent)."""
    return df["tags"].map(lambda t: json.loads(t).get(name) if t else None)
