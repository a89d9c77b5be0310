"""Does a rerun reproduce a committed result? The same rows, and means within the seed-to-seed spread.

Both sides are report folders (`mean_gap.csv`, and `seed_spread.csv` where a run had two or more
seeds). A cell's spread is the standard deviation of one seed's mean gap: the larger of the committed
spread of its seed means and the one estimated from its instances' seed-to-seed variation (steady
where a cell's own, from two or three seeds, may come out near zero by chance). The committed mean
averages n_c seeds and the rerun's n_r, so their difference has the standard error
spread x sqrt(1/n_c + 1/n_r). Every cell must lie within `tolerance` standard errors. By default the
tolerance is family-wise: the normal quantile at which a true reproduction passes every one of the
table's m cells 95 % of the time (Bonferroni, 1 - 0.025/m: 2.87 for 12 cells, 3.08 for 24, 3.48
for 100); at 2 standard errors about 1 cell in 20 lands outside by chance, and the comparison
counts those as well. A cell the committed run holds with one seed has no such spread: it is
judged against the committed 95 % CI over instances instead, a far looser test, and the comparison
says so per row.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from olistvrp.core import numbers
from olistvrp.core.errors import read_csv_rows

KEY = ["dataset", "customers", "solver", "budget_s", "method"]
FAMILY_ALPHA = 0.05  # the chance that a true reproduction fails one cell or more, with the default tolerance
CELL_TOLERANCE = 2.0  # standard errors: the per-cell count the comparison also gives (about 95 % within)
SPREAD = "seed spread"
INTERVAL = "95% CI over instances (one seed: no spread)"


def family_tolerance(n_cells: int, alpha: float = FAMILY_ALPHA) -> float:
    """The standard errors within which all of `n_cells` independent normal differences lie with chance
    1 - alpha (Bonferroni)."""
    from scipy.stats import norm

    return float(norm.ppf(1 - alpha / (2 * max(int(n_cells), 1))))


@dataclass(frozen=True)
class Reproduction:
    """The cell-by-cell comparison, and the rows only one side has."""

    cells: pd.DataFrame  # KEY + committed, rerun, difference, se, allowed, basis, within
    missing: pd.DataFrame  # KEY of committed rows the rerun lacks
    extra: pd.DataFrame  # KEY of rerun rows the committed run lacks

    @property
    def reproduced(self) -> bool:
        return self.missing.empty and self.extra.empty and bool(self.cells["within"].all())

    def lines(self) -> list[str]:
        """A summary, then every row that fails (missing, extra or outside its allowance)."""
        cells = self.cells
        by_basis = cells.groupby("basis")["within"].agg(["sum", "size"])
        counts = [f"{int(r['sum'])} of {int(r['size'])} within {basis}" for basis, r in by_basis.iterrows()]
        judged = cells[cells["se"].notna()]
        if not judged.empty:  # the per-cell rate, to set beside the ~95 % that chance gives
            near = int((judged["difference"].abs() <= CELL_TOLERANCE * judged["se"] + 1e-12).sum())
            counts.append(f"{near} of {len(judged)} within {CELL_TOLERANCE:g} x (about 95 % expected by chance)")
        out = [f"{len(cells)} cells in both; " + "; ".join(counts)]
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


def _spread_sd(spread: pd.DataFrame) -> pd.Series:
    """One seed's mean-gap standard deviation per cell: the larger of the cell's own and the one from its
    instances (a report written before `instance_sd` existed gives its solver's pooled one instead)."""
    floor = spread["instance_sd"] if "instance_sd" in spread else spread["pooled_sd"]
    return pd.concat([spread["sd"], floor], axis=1).max(axis=1, skipna=False)


def compare_means(
    committed: pd.DataFrame,
    rerun: pd.DataFrame,
    spread: pd.DataFrame | None = None,
    rerun_spread: pd.DataFrame | None = None,
    *,
    tolerance: float | None = None,
) -> Reproduction:
    """Compare two `mean_gap` tables cell by cell (pure). `spread` is the committed seed-spread table,
    `rerun_spread` the rerun's (for its seed counts: a cell it lacks ran one seed); `tolerance` in
    standard errors of the difference, by default the family-wise one for the cells judged on spread."""
    if tolerance is not None and tolerance <= 0:
        raise ValueError(f"tolerance must be positive, got {tolerance}")
    a = committed[[*KEY, "mean_gap", "ci_lo", "ci_hi"]].rename(columns={"mean_gap": "committed"})
    b = rerun[[*KEY, "mean_gap"]].rename(columns={"mean_gap": "rerun"})
    both = a.merge(b, on=KEY, how="outer", indicator=True)
    missing = both.loc[both["_merge"] == "left_only", KEY].reset_index(drop=True)
    extra = both.loc[both["_merge"] == "right_only", KEY].reset_index(drop=True)
    cells = both[both["_merge"] == "both"].drop(columns="_merge").reset_index(drop=True)
    if spread is not None and not spread.empty:
        cells = cells.merge(spread[KEY].assign(sd=_spread_sd(spread), n_c=spread["n_seeds"]), on=KEY, how="left")
    else:
        cells = cells.assign(sd=np.nan, n_c=np.nan)
    n_r = (
        cells[KEY].merge(rerun_spread[[*KEY, "n_seeds"]], on=KEY, how="left")["n_seeds"].fillna(1).to_numpy()
        if rerun_spread is not None and not rerun_spread.empty
        else np.ones(len(cells))
    )
    cells["se"] = cells["sd"] * np.sqrt(1 / cells["n_c"] + 1 / n_r)
    cells["difference"] = cells["rerun"] - cells["committed"]
    has_spread = cells["se"].notna()
    k = family_tolerance(int(has_spread.sum())) if tolerance is None else float(tolerance)
    half_ci = np.where(
        cells["difference"] >= 0, cells["ci_hi"] - cells["committed"], cells["committed"] - cells["ci_lo"]
    )
    cells["allowed"] = np.where(has_spread, k * cells["se"], half_ci)
    basis = f"{k:.2f} x the {SPREAD}'s standard error" + (
        f" ({100 * FAMILY_ALPHA:g} % family-wise)" if tolerance is None else ""
    )
    cells["basis"] = np.where(has_spread, basis, INTERVAL)
    cells["within"] = cells["difference"].abs() <= cells["allowed"].fillna(0.0) + 1e-12
    columns = [*KEY, "committed", "rerun", "difference", "se", "allowed", "basis", "within"]
    return Reproduction(cells[columns], missing, extra)


def _read_table(path: Path, what: str, numeric: list[str], optional: tuple[str, ...] = ()) -> pd.DataFrame:
    """A report CSV read strictly: KEY and `numeric` columns (and those of `optional` the file has), each
    bad value named by file, line and column."""
    header, rows = read_csv_rows(path, what, required=KEY + numeric)
    numeric = numeric + [c for c in optional if c in header]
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
    spread = (
        _read_table(spread_file, "seed-spread table", ["n_seeds", "sd", "pooled_sd"], optional=("instance_sd",))
        if spread_file.exists()
        else None
    )
    return means, spread


def compare_reports(committed: str | Path, rerun: str | Path, *, tolerance: float | None = None) -> Reproduction:
    means, spread = read_report(committed)
    rerun_means, rerun_spread = read_report(rerun)
    return compare_means(means, rerun_means, spread, rerun_spread, tolerance=tolerance)
