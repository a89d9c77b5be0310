"""Order pools: validated raw tables -> located, dated orders with demands, and depots.

One pure function per step (demands, zip-prefix location draw, area, date
window, deduplication, split), all vectorised with numpy; `build_pools` is
the I/O edge that reads the raw folder and writes the files of the `pools`
stage (docs/contracts.md) atomically, with its manifest section.

Policies (docs/etl.md explains them):
- an item whose product has no dimensions gets the median item volume;
- an order without items gets the median order volume (as the reference
  does), or is dropped with `orders_without_items="drop"`;
- volumes are clipped to [1 mL, 100 L] and rounded up to whole millilitres;
- an order's location is one geolocation row of its customer's zip prefix,
  drawn uniformly with the build's seed; prefixes without geolocation drop
  the order (counted);
- orders at an exact location already taken by an earlier order (by date,
  then order_id) are dropped (counted);
- the window is start <= order_estimated_delivery_date < start + days; the
  splits cut it at dates so that no date is in two splits.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from tqdm import tqdm

from olistvrp.core.io import atomic_path, sha256_file
from olistvrp.core.plotting import save_figure
from olistvrp.core.version import __version__
from olistvrp.etl.cities import City
from olistvrp.etl.pools.result import DemandStats, PoolsResult
from olistvrp.etl.raw import read_raw
from olistvrp.etl.splits import DEFAULT_DAYS, DEFAULT_FRACTIONS, DEFAULT_START, SPLITS, WITHOUT_ITEMS_POLICIES
from olistvrp.instances.manifest import update_manifest

CLIP_ML = 100_000

POOL_SCHEMA = pa.schema(
    [
        ("order_id", pa.string()),
        ("zip_prefix", pa.string()),
        ("lat", pa.float64()),
        ("lng", pa.float64()),
        ("x", pa.float64()),
        ("y", pa.float64()),
        ("demand", pa.int64()),
        ("date", pa.timestamp("ns")),
    ]
)
DEPOT_SCHEMA = pa.schema(
    [
        ("seller_id", pa.string()),
        ("zip_prefix", pa.string()),
        ("lat", pa.float64()),
        ("lng", pa.float64()),
        ("x", pa.float64()),
        ("y", pa.float64()),
    ]
)


# ---------------------------------------------------------------- demands


def order_demands(
    orders: pd.DataFrame,
    items: pd.DataFrame,
    products: pd.DataFrame,
    *,
    without_items: str = "median",
    clip_ml: int = CLIP_ML,
) -> tuple[pd.DataFrame, DemandStats]:
    """Demand of every order in millilitres: columns `order_id`, `demand` (int64).

    Volume = sum over items of length x height x width (cm3 = mL). Rows in
    the order of `orders`; orders without items are dropped when
    `without_items == "drop"`.
    """
    if without_items not in WITHOUT_ITEMS_POLICIES:
        raise ValueError(f"orders without items: policy must be one of {WITHOUT_ITEMS_POLICIES}, got {without_items!r}")
    dims = products.set_index("product_id")[["product_length_cm", "product_height_cm", "product_width_cm"]]
    pos = dims.index.get_indexer(items["product_id"])
    cube = dims.to_numpy(dtype=np.float64).prod(axis=1)
    volume = np.where(pos >= 0, cube[np.maximum(pos, 0)], np.nan)
    unknown = np.isnan(volume)
    item_median = float(np.median(volume[~unknown])) if (~unknown).any() else math.nan
    if unknown.any() and math.isnan(item_median):
        raise ValueError("no item has product dimensions: cannot impute the unknown volumes")
    volume[unknown] = item_median

    # Sum per order with a sorted-key reduction (no per-group Python).
    codes, uniq = pd.factorize(items["order_id"], sort=True)
    per_order = np.bincount(codes, weights=volume, minlength=len(uniq)) if len(uniq) else np.zeros(0)
    where = pd.Index(uniq).get_indexer(orders["order_id"])
    has_items = where >= 0
    order_volume = np.where(has_items, per_order[np.maximum(where, 0)], np.nan)
    order_median = float(np.median(per_order)) if per_order.size else math.nan
    n_without = int((~has_items).sum())
    if without_items == "median":
        if n_without and math.isnan(order_median):
            raise ValueError("no order has items: cannot give the orders without items a median volume")
        order_volume[~has_items] = order_median
        keep = np.ones(len(orders), dtype=bool)
    else:
        keep = has_items
    order_volume = order_volume[keep]
    # Clipped as floats, then cast: a huge volume (sides of 3,000,000 cm) must not wrap around int64 first.
    clipped_high = int((order_volume > clip_ml).sum())
    raised = int((order_volume <= 0).sum())
    demand = np.clip(np.ceil(order_volume), 1, clip_ml).astype(np.int64)
    stats = DemandStats(int(unknown.sum()), item_median, n_without, order_median, clipped_high, raised)
    frame = pd.DataFrame({"order_id": orders["order_id"].to_numpy()[keep], "demand": demand})
    return frame, stats


# ---------------------------------------------------------------- locations


@dataclass(frozen=True)
class ZipIndex:
    """Geolocation rows grouped by zip prefix: rows of prefix `prefixes[k]` are
    `lat/lng[starts[k] : starts[k] + counts[k]]`. Sorted by (prefix, lat, lng),
    so a draw does not depend on the row order of the file."""

    prefixes: np.ndarray  # int64, sorted unique
    starts: np.ndarray
    counts: np.ndarray
    lat: np.ndarray
    lng: np.ndarray

    @classmethod
    def from_geolocation(cls, geolocation: pd.DataFrame) -> ZipIndex:
        prefix = _prefix_codes(geolocation["geolocation_zip_code_prefix"])
        lat = geolocation["geolocation_lat"].to_numpy(dtype=np.float64)
        lng = geolocation["geolocation_lng"].to_numpy(dtype=np.float64)
        order = np.lexsort((lng, lat, prefix))
        prefix, lat, lng = prefix[order], lat[order], lng[order]
        uniq, starts, counts = np.unique(prefix, return_index=True, return_counts=True)
        return cls(uniq, starts, counts, lat, lng)

    def draw(
        self, prefixes: pd.Series | np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One uniformly drawn (lat, lng) per query prefix: (lat, lng, found).

        Unfound prefixes get NaN and consume no random numbers."""
        codes = _prefix_codes(prefixes)
        k = np.searchsorted(self.prefixes, codes)
        k_clip = np.minimum(k, max(len(self.prefixes) - 1, 0))
        found = (
            (k < len(self.prefixes)) & (self.prefixes[k_clip] == codes)
            if len(self.prefixes)
            else np.zeros(len(codes), bool)
        )
        lat = np.full(len(codes), np.nan)
        lng = np.full(len(codes), np.nan)
        kf = k_clip[found]
        row = self.starts[kf] + rng.integers(0, self.counts[kf])
        lat[found] = self.lat[row]
        lng[found] = self.lng[row]
        return lat, lng, found


def _prefix_codes(values: pd.Series | np.ndarray) -> np.ndarray:
    # Validated 5-digit strings -> integers: sorting and searching ints is fast.
    array = (
        pa.array(values) if isinstance(values, pd.Series) else pa.array(np.asarray(values, dtype=object), pa.string())
    )
    return pc.cast(array, pa.int64()).to_numpy(zero_copy_only=False).astype(np.int64)


# ---------------------------------------------------------------- window and splits


def date_window(dates: np.ndarray, start: pd.Timestamp, days: int) -> np.ndarray:
    """start <= date < start + days."""
    dates = np.asarray(dates, dtype="datetime64[ns]")
    lo = np.datetime64(pd.Timestamp(start).as_unit("ns").to_datetime64())
    hi = lo + np.timedelta64(int(days), "D")
    return (dates >= lo) & (dates < hi)


def split_cuts(dates: np.ndarray, fractions: Sequence[float]) -> tuple[pd.Timestamp, pd.Timestamp]:
    """Cut dates (d1, d2) so that train = date < d1, val = d1 <= date < d2, test = date >= d2
    hold about the given fractions of the orders; ties on a date stay together."""
    fractions = _check_fractions(fractions)
    ordered = np.sort(np.asarray(dates, dtype="datetime64[ns]"))
    n = ordered.size
    if n == 0:
        raise ValueError("no orders left to split")
    cuts = []
    for share in (fractions[0], fractions[0] + fractions[1]):
        i = int(round(share * n))
        cuts.append(pd.Timestamp(ordered[i]) if i < n else pd.Timestamp(ordered[-1]) + pd.Timedelta(days=1))
    return cuts[0], cuts[1]


def _check_fractions(fractions: Sequence[float]) -> tuple[float, float, float]:
    values = tuple(float(f) for f in fractions)
    if len(values) != 3 or any(not f > 0 for f in values) or abs(sum(values) - 1) > 1e-6:
        raise ValueError(f"split fractions must be three positive numbers summing to 1, got {list(fractions)}")
    return values  # type: ignore[return-value]


def assign_splits(dates: np.ndarray, d1: pd.Timestamp, d2: pd.Timestamp) -> np.ndarray:
    """0 = train, 1 = val, 2 = test."""
    dates = np.asarray(dates, dtype="datetime64[ns]")
    return (dates >= np.datetime64(d1.as_unit("ns"))).astype(np.int8) + (
        dates >= np.datetime64(d2.as_unit("ns"))
    ).astype(np.int8)


def seeded_splits(n: int, fractions: Sequence[float], rng: np.random.Generator) -> np.ndarray:
    """0 = train, 1 = val, 2 = test for `n` undated points: a seeded permutation cut at
    round(f_train * n) and round((f_train + f_val) * n), so the shares are exact."""
    fractions = _check_fractions(fractions)
    c1 = int(round(fractions[0] * n))
    c2 = int(round((fractions[0] + fractions[1]) * n))
    part = np.empty(n, dtype=np.int8)
    order = rng.permutation(n)
    part[order[:c1]], part[order[c1:c2]], part[order[c2:]] = 0, 1, 2
    return part


def check_splits(part: np.ndarray, what: str, hint: str) -> list[tuple[str, int]]:
    """Rows per split for the funnel; an empty split is an error naming `what` and `hint`."""
    counts = [(name, int((part == k).sum())) for k, name in enumerate(SPLITS)]
    empty = [name for name, n in counts if n == 0]
    if empty:
        raise ValueError(f"split(s) {', '.join(empty)} would be empty ({len(part)} {what} after filtering): {hint}")
    return counts


def write_pool_files(
    out_dir: str | Path, pool: pd.DataFrame, part: np.ndarray, depots: pd.DataFrame
) -> dict[str, object]:
    """pool-<split>.parquet (rows where part == split index) and depots.parquet, atomically;
    returns the manifest's `outputs` (file -> rows, sha256)."""
    out_dir = Path(out_dir)
    outputs: dict[str, object] = {}
    for k, name in enumerate(SPLITS):
        path = out_dir / f"pool-{name}.parquet"
        outputs[path.name] = _write_parquet(pool[part == k], POOL_SCHEMA, path)
    outputs["depots.parquet"] = _write_parquet(depots, DEPOT_SCHEMA, out_dir / "depots.parquet")
    return outputs


def first_at_each_location(lat: np.ndarray, lng: np.ndarray) -> np.ndarray:
    """Mask keeping the first row at each exact (lat, lng); rows must come in priority order."""
    frame = pd.DataFrame({"lat": lat, "lng": lng})
    return ~frame.duplicated(keep="first").to_numpy()


def locate_depots(
    sellers: pd.DataFrame, zips: ZipIndex, city: City, rng: np.random.Generator
) -> tuple[pd.DataFrame, list[tuple[str, int]]]:
    """Sellers located by the same zip-prefix draw, kept inside the area, sorted by seller_id."""
    sellers = sellers.sort_values("seller_id", kind="stable", ignore_index=True)
    lat, lng, found = zips.draw(sellers["seller_zip_code_prefix"], rng)
    depots = pd.DataFrame(
        {
            "seller_id": sellers["seller_id"].to_numpy(),
            "zip_prefix": sellers["seller_zip_code_prefix"].to_numpy(),
            "lat": lat,
            "lng": lng,
        }
    )
    funnel = [("sellers read", len(depots))]
    depots = depots[found]
    funnel.append(("sellers located", len(depots)))
    depots = depots[city.in_area(depots["lat"].to_numpy(), depots["lng"].to_numpy())].reset_index(drop=True)
    funnel.append(("depots in area", len(depots)))
    depots["x"], depots["y"] = city.to_local(depots["lat"].to_numpy(), depots["lng"].to_numpy())
    return depots, funnel


# ---------------------------------------------------------------- the stage


class StepClock:
    """A progress bar over a stage's steps that also times them: call it with each finished step's name."""

    def __init__(self, total: int, desc: str, progress: bool) -> None:
        self.timings: list[tuple[str, float]] = []
        self.bar = tqdm(total=total, desc=desc, unit="step", disable=not progress, leave=False)
        self._clock = time.perf_counter()

    def __call__(self, name: str) -> None:
        now = time.perf_counter()
        self.timings.append((name, now - self._clock))
        self._clock = now
        self.bar.set_postfix_str(name)
        self.bar.update()


def not_at_a_depot(pool: pd.DataFrame, depots: pd.DataFrame) -> pd.DataFrame:
    """The pool rows whose exact (lat, lng) is no depot's: one location twice in an instance would be a
    zero-cost pair the benchmark does not mean."""
    at_depot = pd.MultiIndex.from_arrays([pool["lat"], pool["lng"]]).isin(
        pd.MultiIndex.from_arrays([depots["lat"], depots["lng"]])
    )
    return pool[~at_depot].reset_index(drop=True)


def build_pools(
    raw_dir: str | Path,
    out_dir: str | Path,
    city: City,
    seed: int,
    *,
    start: str = DEFAULT_START,
    days: int = DEFAULT_DAYS,
    split_fractions: Sequence[float] = DEFAULT_FRACTIONS,
    split_dates: tuple[str, str] | None = None,
    without_items: str = "median",
    clip_ml: int = CLIP_ML,
    progress: bool = True,
) -> PoolsResult:
    """Read `raw_dir`, build the pools of `city` and write them to `out_dir`.

    Nothing is written unless every table validates and every split is non-empty.
    """
    try:
        start_ts = pd.Timestamp(start)
    except ValueError:
        raise ValueError(f"--start: not a date: {start!r} (use YYYY-MM-DD)") from None
    if int(days) <= 0:
        raise ValueError(f"--days must be positive, got {days}")
    fractions = _check_fractions(split_fractions)
    explicit = _parse_cuts(split_dates, start_ts, int(days)) if split_dates is not None else None
    if without_items not in WITHOUT_ITEMS_POLICIES:
        raise ValueError(f"orders without items: policy must be one of {WITHOUT_ITEMS_POLICIES}, got {without_items!r}")
    rng_orders, rng_depots = (np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(2))

    step = StepClock(8, f"pools {city.name}", progress)
    try:
        raw = read_raw(raw_dir)
        step("read and validate")
        hashes = {Path(p).name: sha256_file(p) for p in raw.input_files()}
        step("hash inputs")
        orders, demands, stats, funnel = _orders_with_demands(raw, without_items, clip_ml)
        step("demands")
        zips = ZipIndex.from_geolocation(raw.geolocation)
        pool = _located_orders(raw, orders, demands, zips, rng_orders)
        funnel.append(("located", len(pool)))
        step("locate orders")
        pool, kept = _in_area_and_window(pool, city, start_ts, int(days))
        funnel.extend(kept)
        step("area, window, dedupe")
        part, (d1, d2) = _split_by_date(pool, city, funnel, fractions, explicit)
        funnel.extend((name, int((part == k).sum())) for k, name in enumerate(SPLITS))
        step("split")
        depots, depot_funnel = locate_depots(raw.sellers, zips, city, rng_depots)
        if depots.empty:
            raise ValueError(f"no seller lies in the area of {city.name}: no depot can be placed")
        step("depots")

        # Every check has passed: only now touch the output folder.
        out_dir = Path(out_dir)
        outputs = write_pool_files(out_dir, pool, part, depots)
        cuts = (str(d1.date()), str(d2.date()))
        parameters = {
            "raw_dir": str(raw_dir),
            "city": asdict(city),
            "seed": int(seed),
            "start": str(start_ts.date()),
            "days": int(days),
            "split_fractions": list(fractions) if explicit is None else None,
            "split_dates": list(split_dates) if split_dates is not None else None,
            "orders_without_items": without_items,
            "clip_ml": int(clip_ml),
        }
        update_manifest(
            out_dir,
            "pools",
            _pools_section(parameters, start_ts, int(days), cuts, hashes, funnel, depot_funnel, stats, outputs),
        )
        step("write")
    finally:
        step.bar.close()
    return PoolsResult(
        out_dir=out_dir,
        source="orders",
        pools={name: out_dir / f"pool-{name}.parquet" for name in SPLITS},
        depots=out_dir / "depots.parquet",
        funnel=tuple(funnel),
        depot_funnel=tuple(depot_funnel),
        split_rule=f"by date: val from {cuts[0]}, test from {cuts[1]}",
        cuts=cuts,
        demand=stats,
        timings=tuple(step.timings),
    )


def _orders_with_demands(raw, without_items: str, clip_ml: int):
    """The orders in a canonical order (so that the draws depend only on the contents), their demands,
    the demand statistics and the funnel's first two counts."""
    orders = raw.orders.sort_values("order_id", kind="stable", ignore_index=True)
    funnel = [("read", len(orders))]
    demands, stats = order_demands(orders, raw.items, raw.products, without_items=without_items, clip_ml=clip_ml)
    if without_items == "drop":
        orders = orders[orders["order_id"].isin(demands["order_id"])].reset_index(drop=True)
    # Under the median policy nothing is dropped here: the label says so.
    funnel.append(("with items" if without_items == "drop" else "with items or median", len(orders)))
    return orders, demands, stats, funnel


def _located_orders(
    raw, orders: pd.DataFrame, demands: pd.DataFrame, zips: ZipIndex, rng: np.random.Generator
) -> pd.DataFrame:
    """One row per order whose customer's zip prefix has a geolocation row: a location drawn from those rows."""
    prefix = orders["customer_id"].map(raw.customers.set_index("customer_id")["customer_zip_code_prefix"])
    lat, lng, found = zips.draw(prefix, rng)
    return pd.DataFrame(
        {
            "order_id": orders["order_id"].to_numpy(),
            "zip_prefix": prefix.to_numpy(),
            "lat": lat,
            "lng": lng,
            "demand": demands["demand"].to_numpy(),
            "date": orders["order_estimated_delivery_date"].to_numpy(dtype="datetime64[ns]"),
        }
    )[found]


def _in_area_and_window(
    pool: pd.DataFrame, city: City, start: pd.Timestamp, days: int
) -> tuple[pd.DataFrame, list[tuple[str, int]]]:
    """The orders in the city's area and date window, the first one at each location, with local x, y."""
    kept = []
    pool = pool[city.in_area(pool["lat"].to_numpy(), pool["lng"].to_numpy())]
    kept.append(("in area", len(pool)))
    pool = pool[date_window(pool["date"].to_numpy(), start, days)]
    kept.append(("in window", len(pool)))
    pool = pool.sort_values(["date", "order_id"], kind="stable", ignore_index=True)
    pool = pool[first_at_each_location(pool["lat"].to_numpy(), pool["lng"].to_numpy())].reset_index(drop=True)
    kept.append(("deduplicated", len(pool)))
    x, y = city.to_local(pool["lat"].to_numpy(), pool["lng"].to_numpy())
    pool["x"], pool["y"] = x, y
    return pool, kept


def _split_by_date(
    pool: pd.DataFrame,
    city: City,
    funnel: Sequence[tuple[str, int]],
    fractions: Sequence[float],
    explicit: tuple[pd.Timestamp, pd.Timestamp] | None,
) -> tuple[np.ndarray, tuple[pd.Timestamp, pd.Timestamp]]:
    """Each order's split (0 train, 1 val, 2 test) by its date, and the two cut dates; an empty split is an error."""
    if pool.empty:
        steps = ", ".join(f"{name} {n:,}" for name, n in funnel)
        raise ValueError(
            f"no orders left for {city.name} after the filters ({steps}): check --city / --center / --box-km "
            "and --start / --days against the data"
        )
    d1, d2 = explicit if explicit is not None else split_cuts(pool["date"].to_numpy(), fractions)
    part = assign_splits(pool["date"].to_numpy(), d1, d2)
    empty = [name for k, name in enumerate(SPLITS) if not (part == k).any()]
    if empty:
        raise ValueError(
            f"split(s) {', '.join(empty)} would be empty ({len(pool)} orders after filtering; cut dates "
            f"{d1.date()} and {d2.date()}): widen the window or change --split-dates / --split-fractions"
        )
    return part, (d1, d2)


def _pools_section(
    parameters: dict[str, Any],
    start: pd.Timestamp,
    days: int,
    cuts: tuple[str, str],
    hashes: dict[str, str],
    funnel: Sequence[tuple[str, int]],
    depot_funnel: Sequence[tuple[str, int]],
    stats: DemandStats,
    outputs: dict,
) -> dict[str, Any]:
    """The manifest's `pools` section: parameters, date ranges, input hashes, funnels, demand rules, outputs."""
    end = (start + pd.Timedelta(days=days)).date()
    parameters = {
        **parameters,
        "items_without_dimensions": "item-median",
        "location_draw": "uniform over the zip prefix's geolocation rows (sorted by prefix, lat, lng), "
        "numpy SeedSequence(seed).spawn(2): [orders by order_id, sellers by seller_id]",
    }
    order = (
        "raw_dir",
        "city",
        "seed",
        "start",
        "days",
        "split_fractions",
        "split_dates",
        "orders_without_items",
        "items_without_dimensions",
        "clip_ml",
        "location_draw",
    )
    return {
        "package_version": __version__,
        "parameters": {key: parameters[key] for key in order},
        "ranges": {
            "train": [str(start.date()), cuts[0]],
            "val": [cuts[0], cuts[1]],
            "test": [cuts[1], str(end)],
            "rule": "start inclusive, end exclusive, by order_estimated_delivery_date",
        },
        "inputs": hashes,
        "funnel": [[name, int(n)] for name, n in funnel],
        "depot_funnel": [[name, int(n)] for name, n in depot_funnel],
        "demand": asdict(stats),
        "outputs": outputs,
    }


def _parse_cuts(split_dates: Sequence[str], start: pd.Timestamp, days: int) -> tuple[pd.Timestamp, pd.Timestamp]:
    if len(split_dates) != 2:
        raise ValueError(f"--split-dates needs two dates D1,D2 (val starts at D1, test at D2), got {list(split_dates)}")
    try:
        d1, d2 = (pd.Timestamp(d) for d in split_dates)
    except ValueError:
        raise ValueError(f"--split-dates: not dates: {list(split_dates)} (use YYYY-MM-DD)") from None
    end = start + pd.Timedelta(days=days)
    if not start < d1 < d2 < end:
        raise ValueError(
            f"--split-dates must satisfy start {start.date()} < D1 < D2 < end {end.date()}, "
            f"got {d1.date()}, {d2.date()}"
        )
    return d1, d2


def _write_parquet(frame: pd.DataFrame, schema: pa.Schema, path: Path) -> dict[str, object]:
    """Deterministic parquet: fixed schema, no index, no pandas metadata; atomic."""
    table = pa.Table.from_pandas(frame[schema.names], schema=schema, preserve_index=False).replace_schema_metadata(None)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd", write_statistics=True)
    return {"rows": table.num_rows, "sha256": sha256_file(path)}


def read_pool(out_dir: str | Path, split: str) -> pd.DataFrame:
    """One split's pool as a DataFrame (columns as in docs/contracts.md)."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    path = Path(out_dir) / f"pool-{split}.parquet"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: run `olistvrp build --stage pools` first")
    return pd.read_parquet(path)


def read_depots(out_dir: str | Path) -> pd.DataFrame:
    path = Path(out_dir) / "depots.parquet"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: run `olistvrp build --stage pools` first")
    return pd.read_parquet(path)


def plot_pools(out_dir: str | Path, path: str | Path | None = None) -> Path:
    """A look at the built pools (`pools.png`): where the orders and depots are,
    the demand distribution and the orders per week of each split."""
    from olistvrp.core.plotting import pyplot

    plt = pyplot()

    out_dir = Path(out_dir)
    pools = {split: read_pool(out_dir, split) for split in SPLITS}
    depots = read_depots(out_dir)
    fig, (ax_map, ax_demand, ax_time) = plt.subplots(1, 3, figsize=(16, 5))
    colours = {"train": "tab:blue", "val": "tab:orange", "test": "tab:green"}
    for split, pool in pools.items():
        ax_map.scatter(pool["x"] / 1000, pool["y"] / 1000, s=2, c=colours[split], label=f"{split} ({len(pool):,})")
        if pool["date"].notna().any():
            weekly = pool.set_index("date")["order_id"].resample("W").count()
            ax_time.plot(weekly.index, weekly.to_numpy(), c=colours[split], label=split)
    ax_map.scatter(
        depots["x"] / 1000, depots["y"] / 1000, s=8, marker="^", c="black", label=f"depots ({len(depots):,})"
    )
    ax_map.set(xlabel="x (km east of the centre)", ylabel="y (km north)", title="orders and depots")
    ax_map.set_aspect("equal")
    ax_map.legend(markerscale=3, fontsize=8)
    demand = np.concatenate([p["demand"].to_numpy() for p in pools.values()]) / 1000
    ax_demand.hist(demand, bins=50, color="tab:gray")
    ax_demand.set(xlabel="demand (L, clipped at 100)", ylabel="orders", title=f"demand (mean {demand.mean():.1f} L)")
    if any(p["date"].notna().any() for p in pools.values()):
        ax_time.set(xlabel="estimated delivery date", ylabel="orders per week", title="splits by date")
        ax_time.legend(fontsize=8)
        fig.autofmt_xdate()
    else:  # undated points (geolocation, or user orders without dates): seeded splits
        ax_time.bar(list(pools), [len(p) for p in pools.values()], color=[colours[s] for s in pools])
        ax_time.set(xlabel="split", ylabel="points", title="undated points: seeded splits")
    fig.tight_layout()
    target = Path(path) if path is not None else out_dir / "pools.png"
    save_figure(fig, target, dpi=100)
    return target
