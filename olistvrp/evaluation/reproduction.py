"""Does a rerun reproduce a committed result? The same rows, and means within the seed-to-seed spread.

Both sides are report folders (`mean_gap.csv`, and `seed_spread.csv` where the committed run had
two or more seeds). A mean is reproduced when it differs from the committed one by at most
`tolerance` x the committed seed-to-seed standard deviation of that cell, or of its solver and
budget pooled over the starts where that is larger (a cell's own spread from two or three seeds
may be near zero by chance). A cell the committed
run holds with one seed has no such spread: it is judged against the committed 95 % CI over
instances instead, a far looser test, and the comparison says so per row.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from olistvrp.core import numbers
from olistvrp.core.errors import read_csv_rows

KEY = ["dataset", "customers", "solver", "budget_s", "method"]
TOLERANCE = 2.0  # standard deviations: a rerun with as many seeds lands within 2 sd about 95 % of the time
SPREAD = "seed spread"
INTERVAL = "95% CI over instances (one seed: no spread)"


@dataclass(frozen=True)
class Reproduction:
    """The cell-by-cell comparison, and the rows only one side has."""

    cells: pd.DataFrame  # KEY + committed, rerun, difference, allowed, basis, within
    missing: pd.DataFrame  # KEY of committed rows the rerun lacks
    extra: pd.DataFrame  # KEY of rerun rows the committed run lacks

    @property
    def reproduced(self) -> bool:
        return self.missing.empty and self.extra.empty and bool(self.cells["within"].all())

    def lines(self) -> list[str]:
        """A summary, then every row that fails (missing, extra or outside its allowance)."""
        cells = self.cells
        by_basis = cells.groupby("basis")["within"].agg(["sum", "size"])
        out = [
            f"{len(cells)} cells in both; "
            + "; ".join(f"{int(r['sum'])} of {int(r['size'])} within {basis}" for basis, r in by_basis.iterrows())
        ]
        for what, rows in (("missing from the rerun", self.missing), ("not in the committed run", self.extra)):
            out += [f"{what}: {_key_text(r)}" for r in rows.to_dict("records")]
        out += [f"outside: {_cell_text(r)}" for r in cells[~cells["within"]].to_dict("records")]
        inside = cells[cells["within"] & (cells["allowed"] > 0)]
        if not inside.empty:  # how close a passing rerun came: the cell nearest its allowance
            used = (inside["difference"].abs() / inside["allowed"]).rename("used")
            r = inside.loc[used.idxmax()].to_dict()
            out.append(f"closest: {_cell_text(r)}, {used.max():.2f} of it")
        out.append("reproduced" if self.reproduced else "NOT reproduced")
        return out


def _cell_text(r: dict) -> str:
    return (
        f"{_key_text(r)}: committed {100 * r['committed']:.2f} %, rerun {100 * r['rerun']:.2f} %, "
        f"difference {100 * r['difference']:+.2f} points, allowed {100 * r['allowed']:.2f} ({r['basis']})"
    )


def _key_text(row: dict) -> str:
    return f"{row['dataset']} N-1={row['customers']} {row['method']} at {row['budget_s']:g} s"


def compare_means(
    committed: pd.DataFrame,
    rerun: pd.DataFrame,
    spread: pd.DataFrame | None = None,
    *,
    tolerance: float = TOLERANCE,
) -> Reproduction:
    """Compare two `mean_gap` tables cell by cell (pure)."""
    if tolerance <= 0:
        raise ValueError(f"tolerance must be positive, got {tolerance}")
    a = committed[[*KEY, "mean_gap", "ci_lo", "ci_hi"]].rename(columns={"mean_gap": "committed"})
    b = rerun[[*KEY, "mean_gap"]].rename(columns={"mean_gap": "rerun"})
    both = a.merge(b, on=KEY, how="outer", indicator=True)
    missing = both.loc[both["_merge"] == "left_only", KEY].reset_index(drop=True)
    extra = both.loc[both["_merge"] == "right_only", KEY].reset_index(drop=True)
    cells = both[both["_merge"] == "both"].drop(columns="_merge").reset_index(drop=True)
    if spread is not None and not spread.empty:
        cells = cells.merge(spread[[*KEY, "sd", "pooled_sd"]], on=KEY, how="left")
        cells["sd"] = cells[["sd", "pooled_sd"]].max(axis=1, skipna=False)
    else:
        cells["sd"] = np.nan
    cells["difference"] = cells["rerun"] - cells["committed"]
    has_spread = cells["sd"].notna()
    half_ci = np.where(
        cells["difference"] >= 0, cells["ci_hi"] - cells["committed"], cells["committed"] - cells["ci_lo"]
    )
    cells["allowed"] = np.where(has_spread, tolerance * cells["sd"], half_ci)
    cells["basis"] = np.where(has_spread, f"{tolerance:g} x {SPREAD}", INTERVAL)
    cells["within"] = cells["difference"].abs() <= cells["allowed"].fillna(0.0) + 1e-12
    columns = [*KEY, "committed", "rerun", "difference", "allowed", "basis", "within"]
    return Reproduction(cells[columns], missing, extra)


def _read_table(path: Path, what: str, numeric: list[str]) -> pd.DataFrame:
    """A report CSV read strictly: KEY and `numeric` columns, each bad value named by file, line and column."""
    _, rows = read_csv_rows(path, what, required=KEY + numeric)
    records = []
    for line, row in rows:
        record: dict[str, object] = {k: row[k] for k in ("dataset", "solver", "method")}
        for column in ("customers", "budget_s", *numeric):
            text = row[column].strip()
            where = f"{path}: line {line}, column {column!r}"
            if column in numeric and text in ("", "nan", "NaN"):
                record[column] = np.nan  # an interval from one value is stored empty
                continue
            record[column] = numbers.number(text, where, low=0 if column in ("customers", "budget_s") else None)
        records.append(record)
    table = pd.DataFrame.from_records(records, columns=KEY + numeric)
    return table.astype({"customers": int})


def read_report(folder: str | Path) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """A report folder's mean-gap table and, where it has one, its seed-spread table."""
    folder = Path(folder)
    means = _read_table(folder / "mean_gap.csv", "mean-gap table", ["mean_gap", "ci_lo", "ci_hi"])
    spread_file = folder / "seed_spread.csv"
    spread = _read_table(spread_file, "seed-spread table", ["sd", "pooled_sd"]) if spread_file.exists() else None
    return means, spread


def compare_reports(committed: str | Path, rerun: str | Path, *, tolerance: float = TOLERANCE) -> Reproduction:
    means, spread = read_report(committed)
    rerun_means, _ = read_report(rerun)
    return compare_means(means, rerun_means, spread, tolerance=tolerance)
