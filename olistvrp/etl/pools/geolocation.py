"""Geolocation pools: every distinct geolocation point of the city area as a customer.

The order pools keep one point per order, and few orders fall on a small road
extract. A geolocation pool instead takes every distinct (lat, lng) of the raw
folder's geolocation table plus any extra geolocation files, inside the city
area. Those points are real addresses' zip-prefix locations, not orders: they
carry no date, so the splits are a seeded permutation cut at the requested
fractions, and each point's demand is drawn with the seed from the city's
real order volumes (orders with items, the same millilitre rule as the order
pools, olistvrp.etl.pools.orders.order_demands). Depots are the sellers, located as in
the order pools (the same stream: the same seed gives the same depots).

Random streams, numpy SeedSequence(seed).spawn(4): [0] the zip-prefix draw of
the orders whose volumes make the distribution (as the order pools), [1] the
sellers (as the order pools), [2] the demand draw, [3] the split permutation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from olistvrp.core.io import sha256_file
from olistvrp.core.version import __version__
from olistvrp.etl.cities import City
from olistvrp.etl.pools.orders import (
    CLIP_ML,
    DemandStats,
    StepClock,
    ZipIndex,
    check_splits,
    locate_depots,
    not_at_a_depot,
    order_demands,
    seeded_splits,
    write_pool_files,
)
from olistvrp.etl.pools.result import PoolsResult
from olistvrp.etl.raw import SPECS, TableSource, read_raw, read_table
from olistvrp.etl.splits import DEFAULT_FRACTIONS, SPLITS
from olistvrp.instances.manifest import update_manifest

LOCATIONS_NOTE = (
    "customers are distinct geolocation points (zip-prefix locations of the geolocation tables), not orders; "
    "they have no date, and each point's demand is drawn from the city's real order volumes"
)


def read_geolocation_file(path: str | Path) -> pd.DataFrame:
    """An extra geolocation table (.csv or .csv.gz, the Kaggle geolocation columns), validated
    like the raw one: a bad file raises RawTableError naming file, column and lines."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"--geolocation {path}: no such file")
    return read_table(TableSource(path.name, path), SPECS["geolocation"])


def distinct_points(tables: Sequence[pd.DataFrame], city: City) -> tuple[pd.DataFrame, list[tuple[str, int]]]:
    """Distinct (lat, lng) in the area with a zip prefix and an id, sorted by id.

    A point listed under several prefixes keeps the smallest. Ids are
    `geo-<prefix>-<k>`, k counting the prefix's points by (lat, lng): they
    depend only on the set of points, not on the row order of the files."""
    rows = pd.concat(
        [t[["geolocation_zip_code_prefix", "geolocation_lat", "geolocation_lng"]] for t in tables], ignore_index=True
    ).set_axis(["zip_prefix", "lat", "lng"], axis=1)
    funnel = [("geolocation rows read", len(rows))]
    rows = rows[city.in_area(rows["lat"].to_numpy(), rows["lng"].to_numpy())]
    funnel.append(("in area", len(rows)))
    rows = rows.sort_values(["lat", "lng", "zip_prefix"], kind="stable").drop_duplicates(["lat", "lng"], keep="first")
    funnel.append(("distinct points", len(rows)))
    rows = rows.sort_values(["zip_prefix", "lat", "lng"], kind="stable", ignore_index=True)
    rank = rows.groupby("zip_prefix", sort=False).cumcount().to_numpy()
    rows.insert(0, "order_id", [f"geo-{p}-{k:04d}" for p, k in zip(rows["zip_prefix"], rank, strict=False)])
    return rows, funnel


def city_volumes(
    raw, zips: ZipIndex, city: City, rng: np.random.Generator, clip_ml: int = CLIP_ML
) -> tuple[np.ndarray, DemandStats]:
    """Demands (mL) of the real orders with items whose customer is located in the area
    (the order pools' zip-prefix draw and millilitre rule, every date), sorted by order_id."""
    orders = raw.orders.sort_values("order_id", kind="stable", ignore_index=True)
    demands, stats = order_demands(orders, raw.items, raw.products, without_items="drop", clip_ml=clip_ml)
    orders = orders[orders["order_id"].isin(demands["order_id"])].reset_index(drop=True)
    prefix = orders["customer_id"].map(raw.customers.set_index("customer_id")["customer_zip_code_prefix"])
    lat, lng, found = zips.draw(prefix, rng)
    inside = found & city.in_area(lat, lng)
    return demands["demand"].to_numpy()[inside], stats


def build_geolocation_pools(
    raw_dir: str | Path,
    out_dir: str | Path,
    city: City,
    seed: int,
    *,
    geolocation_files: Sequence[str | Path] = (),
    split_fractions: Sequence[float] = DEFAULT_FRACTIONS,
    clip_ml: int = CLIP_ML,
    progress: bool = True,
) -> PoolsResult:
    """Build the pools of `city` from geolocation points; nothing is written unless every input
    validates and every split is non-empty."""
    rng_orders, rng_depots, rng_demand, rng_split = (
        np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(4)
    )
    step = StepClock(5, f"geolocation pools {city.name}", progress)
    try:
        raw = read_raw(raw_dir)
        extra = [read_geolocation_file(p) for p in geolocation_files]
        inputs = {Path(p).name: sha256_file(p) for p in raw.input_files()}
        inputs.update({Path(p).name: sha256_file(p) for p in geolocation_files})
        step("read and validate")

        zips = ZipIndex.from_geolocation(raw.geolocation)
        volumes, stats = city_volumes(raw, zips, city, rng_orders, clip_ml)
        if volumes.size == 0:
            raise ValueError(f"no order with items is located in the area of {city.name}: no demand distribution")
        depots, depot_funnel = locate_depots(raw.sellers, zips, city, rng_depots)
        if depots.empty:
            raise ValueError(f"no seller lies in the area of {city.name}: no depot can be placed")
        step("volumes and depots")

        pool, funnel = distinct_points([raw.geolocation, *extra], city)
        pool = not_at_a_depot(pool, depots)
        funnel.append(("not at a depot", len(pool)))
        if pool.empty:
            raise ValueError(
                f"no geolocation point lies in the area of {city.name}: check --city / --center / --box-km"
            )
        pool["demand"] = rng_demand.choice(volumes, size=len(pool))
        pool["date"] = pd.Series(pd.NaT, index=pool.index, dtype="datetime64[ns]")
        pool["x"], pool["y"] = city.to_local(pool["lat"].to_numpy(), pool["lng"].to_numpy())
        step("points and demands")

        part = seeded_splits(len(pool), split_fractions, rng_split)
        funnel += check_splits(part, "geolocation points", "enlarge the area or add --geolocation files")
        step("split")

        out_dir = Path(out_dir)
        outputs = write_pool_files(out_dir, pool, part, depots)
        update_manifest(
            out_dir,
            "pools",
            {
                "package_version": __version__,
                "locations": "geolocation",
                "locations_note": LOCATIONS_NOTE,
                "parameters": {
                    "raw_dir": str(raw_dir),
                    "geolocation_files": [str(p) for p in geolocation_files],
                    "city": asdict(city),
                    "seed": int(seed),
                    "split_fractions": [float(f) for f in split_fractions],
                    "split_rule": "seeded permutation of the points (sorted by id) cut at round(f_train n), "
                    "round((f_train + f_val) n)",
                    "demand_draw": f"uniform with replacement over the {volumes.size:,} demands of the real orders "
                    "with items located in the area (every date; item volumes l x h x w, items without "
                    "dimensions at the item median, clipped to [1 mL, clip_ml])",
                    "clip_ml": int(clip_ml),
                    "random_streams": "numpy SeedSequence(seed).spawn(4): [order locations for the volumes, "
                    "sellers by seller_id, demands, split permutation]",
                },
                "ranges": None,
                "inputs": inputs,
                "funnel": [[name, int(n)] for name, n in funnel],
                "depot_funnel": [[name, int(n)] for name, n in depot_funnel],
                "demand": {**asdict(stats), "orders_in_distribution": int(volumes.size)},
                "outputs": outputs,
            },
        )
        step("write")
    finally:
        step.bar.close()
    return PoolsResult(
        out_dir=out_dir,
        source="geolocation",
        pools={name: out_dir / f"pool-{name}.parquet" for name in SPLITS},
        depots=out_dir / "depots.parquet",
        funnel=tuple(funnel),
        depot_funnel=tuple(depot_funnel),
        split_rule=f"seeded permutation at {','.join(f'{f:g}' for f in split_fractions)}",
        volumes=int(volumes.size),
        demand=stats,
        timings=tuple(step.timings),
    )
