"""The leaderboard: the starts ranked per (dataset, size, solver).

Rank by mean primal integral at the longest budget every start ran (ties: mean gap there),
with the mean gap at every budget, the win ratio against the solver's own
start, and how many rows fell back or overran their budget. Every mean is over
the instances where every start of the group had a value (as in the tables).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from olistvrp.evaluation import stats
from olistvrp.reporting.styles import OWN_START, start_order

GROUP = ["dataset", "customers", "solver"]


def leaderboard(df: pd.DataFrame) -> pd.DataFrame:
    """One row per (dataset, customers, solver, start), ranked within each group.

    Parameters
    ----------
    df
        Prepared main-experiment rows (`gap`, `primal_integral`, `customers` added).

    Returns
    -------
    pd.DataFrame
        Columns: the group, `rank`, `start`, `budget_s` (the longest), `pi`, `pi_lo`, `pi_hi`,
        `gap@<b>`, `gap_lo@<b>`, `gap_hi@<b>` per budget, `win_ratio`, `win_lo`, `win_hi`,
        `wins`, `losses`, `fallbacks`, `overruns`, `rows`, `n_instances`.
    """
    records = []
    for key, rows in df.groupby(GROUP, sort=True):
        # The longest budget every start ran (a stray longer run of one start ranks nothing).
        per_start = [set(b) for b in rows.groupby("initializer")["budget_s"].unique()]
        common = set.intersection(*per_start)
        longest = float(max(common) if common else rows["budget_s"].max())
        at_end = rows[rows["budget_s"] == longest]
        pi = stats.mean_gaps(at_end, scope=(), by=("initializer",), value="primal_integral").set_index("initializer")
        gaps = stats.mean_gaps(rows, scope=("budget_s",), by=("initializer",))
        wins = stats.win_ratios(at_end, baseline=OWN_START, scope=()).set_index("initializer")
        for start in start_order(rows["initializer"].unique()):
            mine = rows[rows["initializer"] == start]
            record = {**dict(zip(GROUP, key, strict=True)), "start": start, "budget_s": longest}
            p = pi.loc[start] if start in pi.index else None
            record.update(
                pi=_get(p, "mean_gap"),
                pi_lo=_get(p, "ci_lo"),
                pi_hi=_get(p, "ci_hi"),
                n_instances=int(_get(p, "n_instances", 0)),
            )
            for budget, g in gaps[gaps["initializer"] == start].groupby("budget_s"):
                g = g.iloc[0]
                record.update(
                    {
                        f"gap@{budget:g}": g["mean_gap"],
                        f"gap_lo@{budget:g}": g["ci_lo"],
                        f"gap_hi@{budget:g}": g["ci_hi"],
                    }
                )
            w = wins.loc[start] if start in wins.index else None
            record.update(
                win_ratio=_get(w, "win_ratio"),
                win_lo=_get(w, "ci_lo"),
                win_hi=_get(w, "ci_hi"),
                wins=int(_get(w, "wins", 0)),
                losses=int(_get(w, "losses", 0)),
                fallbacks=int(mine["fallback"].notna().sum()),
                overruns=int(mine["over_budget"].fillna(False).astype(bool).sum()),
                rows=len(mine),
            )
            records.append(record)
    table = pd.DataFrame.from_records(records)
    if table.empty:
        return table
    # Missing primal integrals rank last; equal ones by the gap at the longest budget.
    end_gap = [r.get(f"gap@{r['budget_s']:g}", np.nan) for r in records]
    table["_pi"] = table["pi"].fillna(np.inf)
    table["_gap"] = pd.Series(end_gap, index=table.index, dtype=float).fillna(np.inf)
    table = table.sort_values([*GROUP, "_pi", "_gap", "start"], kind="mergesort")
    table.insert(len(GROUP), "rank", table.groupby(GROUP).cumcount() + 1)
    return table.drop(columns=["_pi", "_gap"]).reset_index(drop=True)


def _get(row, column: str, default=np.nan):
    return default if row is None or pd.isna(row[column]) else row[column]
