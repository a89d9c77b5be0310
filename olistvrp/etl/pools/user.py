"""Bring-your-own orders: a user's orders and depots files -> the pools of a dataset.

Orders: `order_id, lat, lng, demand` (demand in mL, whole, 1 to 2**40),
`date` optional. Depots: `depot_id, lat, lng`. Either as .csv (.csv.gz) or
.parquet. Both files are validated with the Kaggle tables' column checks
(olistvrp.etl.raw): a missing or malformed column raises RawTableError naming the
file, the column and the first bad rows, before anything is written.

The area is the points' bounding box (a square around its centre, side the
longer edge plus 1 %), unless the caller gives a City. Splits: by date as for
the Olist orders when the orders have dates, else a seeded permutation. An
order at the exact location of an earlier one (by date, then order_id), or of
a depot, is dropped and counted, so no location is twice in an instance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from olistvrp.core.io import sha256_file
from olistvrp.core.numbers import QUANTITY_MAX, bad_integers
from olistvrp.core.version import __version__
from olistvrp.etl.cities import METRES_PER_DEG_LAT, METRES_PER_DEG_LNG_EQUATOR, City
from olistvrp.etl.pools.orders import (
    assign_splits,
    check_splits,
    first_at_each_location,
    not_at_a_depot,
    seeded_splits,
    split_cuts,
    write_pool_files,
)
from olistvrp.etl.pools.result import PoolsResult
from olistvrp.etl.raw import (
    LineNumbers,
    RawTableError,
    TableSource,
    TableSpec,
    read_csv_text,
    table_error,
    validate_table,
)
from olistvrp.etl.splits import DEFAULT_FRACTIONS, SPLITS
from olistvrp.instances.manifest import update_manifest

ORDERS_SPEC = TableSpec(
    "orders",
    required=("order_id", "lat", "lng", "demand"),
    optional=("date",),
    key=("order_id",),
    not_null=("order_id", "lat", "lng", "demand"),
    timestamps=("date",),
    numbers=("lat", "lng", "demand"),
)
DEPOTS_SPEC = TableSpec(
    "depots",
    required=("depot_id", "lat", "lng"),
    key=("depot_id",),
    not_null=("depot_id", "lat", "lng"),
    numbers=("lat", "lng"),
)


def _read_text_table(path: Path, spec: TableSpec) -> pa.Table:
    """The file's columns as text, whatever its format, so one validation serves csv and parquet."""
    if path.suffix == ".parquet":
        try:
            table = pq.read_table(path)
        except (OSError, pa.ArrowInvalid) as error:
            raise RawTableError(path.name, f"cannot be read as parquet ({error})") from None
        missing = [c for c in spec.required if c not in table.column_names]
        if missing:
            raise RawTableError(
                path.name,
                f"missing required column(s) {', '.join(repr(c) for c in missing)}; found {table.column_names}",
                column=missing[0],
            )
        use = [c for c in (*spec.required, *spec.optional) if c in table.column_names]
        if table.num_rows == 0:
            raise RawTableError(path.name, "holds no data rows")
        return pa.table({c: _as_text(table[c], path, c) for c in use})
    return read_csv_text(TableSource(path.name, path), spec)


def _as_text(column: pa.ChunkedArray, path: Path, name: str) -> pa.ChunkedArray:
    """One parquet column as text for the shared checks; a list, struct or map column is refused by name."""
    if pa.types.is_nested(column.type):
        raise RawTableError(path.name, f"holds {column.type} values, expected one value per row", column=name)
    try:
        return column.cast(pa.string())
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as error:
        raise RawTableError(path.name, f"{column.type} values cannot be read ({error})", column=name) from None


def read_user_table(path: str | Path, spec: TableSpec) -> pd.DataFrame:
    """A validated orders or depots file (RawTableError names file, column and first bad rows;
    rows are counted as CSV lines, the header being line 1)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file (--{spec.stem})")
    text = _read_text_table(path, spec)
    lines = None if path.suffix == ".parquet" else LineNumbers(TableSource(path.name, path))
    frame = validate_table(text, spec, path.name, lines)
    for column, limit in (("lat", 90), ("lng", 180)):
        bad = np.abs(frame[column].to_numpy()) > limit
        if bad.any():
            raise table_error(path.name, column, f"value(s) outside [-{limit}, {limit}]", text[column], bad, lines)
    if "demand" in frame:
        # Exact and in range before the cast: 1e30 would become INT64_MIN, 2.5 would become 2.
        demand = frame["demand"].to_numpy()
        bad = bad_integers(demand, low=1, high=QUANTITY_MAX)
        if bad.any():
            what = "value(s) are not positive whole millilitres"
            raise table_error(path.name, "demand", what, text["demand"], bad, lines)
        frame["demand"] = demand.astype(np.int64)
    if "date" in frame:
        missing = frame["date"].isna().to_numpy()
        if missing.any() and not missing.all():
            raise table_error(
                path.name,
                "date",
                "empty date(s) where other orders have one (give all or none)",
                text["date"],
                missing,
                lines,
            )
        if missing.all():
            frame = frame.drop(columns="date")
    for column in (spec.required[0],):
        frame[column] = frame[column].astype(str)
    return frame


def bounding_city(name: str, lat: np.ndarray, lng: np.ndarray) -> City:
    """The square area around the points' bounding box (1 % wider, at least 1 km)."""
    lat0 = (float(lat.min()) + float(lat.max())) / 2
    lng0 = (float(lng.min()) + float(lng.max())) / 2
    height = (lat.max() - lat.min()) * METRES_PER_DEG_LAT
    width = (lng.max() - lng.min()) * METRES_PER_DEG_LNG_EQUATOR * np.cos(np.radians(lat0))
    return City(name, lat0, lng0, box_km=max(1.0, float(max(height, width)) * 1.01 / 1000))


def build_user_pools(
    orders_path: str | Path,
    depots_path: str | Path,
    out_dir: str | Path,
    seed: int,
    *,
    city: City | None = None,
    name: str | None = None,
    split_fractions: Sequence[float] = DEFAULT_FRACTIONS,
) -> PoolsResult:
    """Validate both files, place them in the area and write the pools; nothing is written on any error."""
    orders_path, depots_path = Path(orders_path), Path(depots_path)
    orders = read_user_table(orders_path, ORDERS_SPEC)
    depots_in = read_user_table(depots_path, DEPOTS_SPEC)
    if city is None:
        lat = np.concatenate([orders["lat"].to_numpy(), depots_in["lat"].to_numpy()])
        lng = np.concatenate([orders["lng"].to_numpy(), depots_in["lng"].to_numpy()])
        city = bounding_city(name or orders_path.stem, lat, lng)
        area = "bounding box of the orders and depots"
    else:
        area = "given city area"

    funnel = [("orders read", len(orders))]
    depot_funnel = [("depots read", len(depots_in))]
    depots = depots_in[city.in_area(depots_in["lat"].to_numpy(), depots_in["lng"].to_numpy())]
    depots = depots.sort_values("depot_id", kind="stable", ignore_index=True)
    depot_funnel.append(("depots in area", len(depots)))
    if depots.empty:
        raise ValueError(f"{depots_path.name}: no depot lies in the area of {city.name}")
    depots = pd.DataFrame(
        {"seller_id": depots["depot_id"], "zip_prefix": "", "lat": depots["lat"], "lng": depots["lng"]}
    )
    depots["x"], depots["y"] = city.to_local(depots["lat"].to_numpy(), depots["lng"].to_numpy())

    pool = orders[city.in_area(orders["lat"].to_numpy(), orders["lng"].to_numpy())]
    funnel.append(("in area", len(pool)))
    dated = "date" in pool
    if dated:
        pool = pool.sort_values(["date", "order_id"], kind="stable", ignore_index=True)
    else:
        pool = pool.sort_values("order_id", kind="stable", ignore_index=True).assign(date=pd.NaT)
        pool["date"] = pool["date"].astype("datetime64[ns]")
    pool = pool[first_at_each_location(pool["lat"].to_numpy(), pool["lng"].to_numpy())]
    funnel.append(("distinct locations", len(pool)))
    pool = not_at_a_depot(pool, depots)
    funnel.append(("not at a depot", len(pool)))
    if pool.empty:
        raise ValueError(f"{orders_path.name}: no order left in the area of {city.name} ({funnel})")
    pool["zip_prefix"] = ""
    pool["x"], pool["y"] = city.to_local(pool["lat"].to_numpy(), pool["lng"].to_numpy())

    if dated:
        d1, d2 = split_cuts(pool["date"].to_numpy(), split_fractions)
        part = assign_splits(pool["date"].to_numpy(), d1, d2)
        split_rule = f"by date: val from {d1.date()}, test from {d2.date()}"
    else:
        part = seeded_splits(len(pool), split_fractions, np.random.default_rng(np.random.SeedSequence(int(seed))))
        split_rule = "no dates: seeded permutation of the orders (sorted by order_id)"
    funnel += check_splits(part, f"orders of {orders_path.name}", "add orders or change --split-fractions")

    out_dir = Path(out_dir)
    outputs = write_pool_files(out_dir, pool, part, depots)
    update_manifest(
        out_dir,
        "pools",
        {
            "package_version": __version__,
            "locations": "user",
            "locations_note": f"customers are the orders of {orders_path.name} (the user's order ids), depots "
            f"those of {depots_path.name}; demands as given (mL)",
            "parameters": {
                "orders": str(orders_path),
                "depots": str(depots_path),
                "city": asdict(city),
                "area": area,
                "seed": int(seed),
                "split_fractions": [float(f) for f in split_fractions],
                "split_rule": split_rule,
            },
            "ranges": None,
            "inputs": {orders_path.name: sha256_file(orders_path), depots_path.name: sha256_file(depots_path)},
            "funnel": [[step, int(n)] for step, n in funnel],
            "depot_funnel": [[step, int(n)] for step, n in depot_funnel],
            "outputs": outputs,
        },
    )
    return PoolsResult(
        out_dir=out_dir,
        source="user",
        pools={s: out_dir / f"pool-{s}.parquet" for s in SPLITS},
        depots=out_dir / "depots.parquet",
        funnel=tuple(funnel),
        depot_funnel=tuple(depot_funnel),
        split_rule=split_rule,
        city=city,
    )
