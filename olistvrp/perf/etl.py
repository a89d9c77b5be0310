"""The pools stage at full Kaggle scale (~100k orders, ~1M geolocation rows), per-step timing."""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from olistvrp.core.paths import data_root
from olistvrp.etl.cities import resolve_city
from olistvrp.etl.pools.orders import build_pools
from olistvrp.etl.raw import TABLE_FILES
from olistvrp.instances.manifest import format_funnel
from olistvrp.perf._format import load_average, load_note, yardstick_note, yardstick_s

FULL_GEO_ROWS = 1_000_163  # rows of the complete Kaggle geolocation table
TIME_FORMAT = "%Y-%m-%d %H:%M:%S"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--source", type=Path, default=None, help="the complete tables (default $OLISTVRP_DATA/olist-full-partial)"
    )
    parser.add_argument("--scale", type=float, default=1.0, help="fraction of the orders to keep (default 1: all)")
    parser.add_argument(
        "--geo-rows", type=int, default=FULL_GEO_ROWS, help=f"geolocation rows to generate (default {FULL_GEO_ROWS:,})"
    )
    parser.add_argument("--city", default="sao-paulo", help="city preset (default sao-paulo)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the generated tables and of the build")
    parser.add_argument("--repeat", type=int, default=1, help="time the stage this many times; report the fastest")


def make_raw_folder(
    source: Path, folder: Path, *, scale: float = 1.0, geo_rows: int = FULL_GEO_ROWS, seed: int = 0
) -> dict[str, int]:
    """Write a complete raw folder at Kaggle scale into `folder`: the real
    customers, items, products and sellers of `source`; a generated orders table
    (one order per customer, order ids from the items, estimated delivery dates
    spread over 2016-09..2018-10) and the first-point-per-prefix geolocation
    expanded to `geo_rows` rows with seeded jitter (~500 m)."""
    if not 0 < scale <= 1:
        raise ValueError(f"--scale must be in (0, 1], got {scale}")
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    need = {
        "customers": source / "olist_customers_dataset.csv.gz",
        "items": source / "olist_order_items_dataset.csv.gz",
        "products": source / "olist_products_dataset.csv",
        "sellers": source / "olist_sellers_dataset.csv",
        "geo_first": source / "olist_geolocation_first_per_zip_prefix.csv.gz",
    }
    missing = [str(p) for p in need.values() if not p.exists()]
    if missing:
        raise FileNotFoundError(f"bench etl needs the complete tables: missing {', '.join(missing)} (set --source)")

    customers = pd.read_csv(need["customers"], dtype=str, keep_default_na=False)
    items = pd.read_csv(need["items"], dtype=str, keep_default_na=False)
    with_items = np.unique(items["order_id"].to_numpy(dtype=str))
    n_orders = len(customers)
    extra = n_orders - len(with_items)  # orders without items, as in Kaggle (775 of 99,441)
    if extra < 0:
        raise ValueError(f"{source}: fewer customers ({n_orders}) than orders with items ({len(with_items)})")
    extra_ids = np.array([f"{v:032x}" for v in rng.integers(0, 2**62, extra)]) if extra else np.array([], dtype=str)
    order_ids = np.concatenate([with_items, extra_ids])
    keep = int(round(scale * n_orders))
    pick = np.sort(rng.permutation(n_orders)[:keep])
    order_ids = order_ids[pick]
    customer_ids = customers["customer_id"].to_numpy(dtype=str)[rng.permutation(n_orders)[:keep]]
    if scale < 1:
        items = items[items["order_id"].isin(order_ids)]
        customers = customers[customers["customer_id"].isin(customer_ids)]
        items.to_csv(folder / TABLE_FILES["items"], index=False)
        customers.to_csv(folder / TABLE_FILES["customers"], index=False)
    else:
        for name in ("customers", "items"):
            os.symlink(need[name], folder / need[name].name)
    for name in ("products", "sellers"):
        os.symlink(need[name], folder / need[name].name)

    day0 = np.datetime64("2016-09-01")
    span = int((np.datetime64("2018-10-31") - day0) / np.timedelta64(1, "D"))
    estimated = day0 + rng.integers(0, span, keep).astype("timedelta64[D]")
    purchase = estimated.astype("datetime64[s]") - rng.integers(7 * 86400, 45 * 86400, keep).astype("timedelta64[s]")
    approved = purchase + rng.integers(600, 86400, keep).astype("timedelta64[s]")
    carrier = approved + rng.integers(86400, 5 * 86400, keep).astype("timedelta64[s]")
    delivered = carrier + rng.integers(86400, 20 * 86400, keep).astype("timedelta64[s]")
    fmt = lambda a: pd.Series(a.astype("datetime64[s]")).dt.strftime(TIME_FORMAT)  # noqa: E731
    orders = pd.DataFrame(
        {
            "order_id": order_ids,
            "customer_id": customer_ids,
            "order_status": "delivered",
            "order_purchase_timestamp": fmt(purchase),
            "order_approved_at": fmt(approved),
            "order_delivered_carrier_date": fmt(carrier),
            "order_delivered_customer_date": fmt(delivered),
            "order_estimated_delivery_date": fmt(estimated),
        }
    )
    orders.to_csv(folder / TABLE_FILES["orders"], index=False)

    first = pd.read_csv(need["geo_first"], dtype={"geolocation_zip_code_prefix": str})
    n_prefix = len(first)
    counts = 1 + rng.multinomial(max(geo_rows - n_prefix, 0), np.full(n_prefix, 1.0 / n_prefix))
    rows = np.repeat(np.arange(n_prefix), counts)
    geo = first.iloc[rows].reset_index(drop=True)
    jitter = rng.normal(0.0, 0.005, (len(geo), 2))
    jitter[np.r_[0, np.cumsum(counts)[:-1]]] = 0.0  # keep each prefix's real first point
    geo["geolocation_lat"] = np.round(geo["geolocation_lat"].to_numpy() + jitter[:, 0], 8)
    geo["geolocation_lng"] = np.round(geo["geolocation_lng"].to_numpy() + jitter[:, 1], 8)
    geo.to_csv(folder / TABLE_FILES["geolocation"], index=False)
    return {"orders": keep, "items": len(items), "customers": len(customers), "geolocation": len(geo)}


def _plain_read(folder: Path) -> float:
    """Baseline: pandas read_csv of the six files with default options, nothing else."""
    clock = time.perf_counter()
    for path in sorted(folder.iterdir()):
        pd.read_csv(path)
    return time.perf_counter() - clock


def run(args: argparse.Namespace) -> int:
    source = args.source
    if source is None:
        root = data_root()
        if root is None:
            raise FileNotFoundError("bench etl: set OLISTVRP_DATA or pass --source (the olist-full-partial folder)")
        source = root / "olist-full-partial"
    city = resolve_city(args.city)
    load_before, yardstick = load_average(), yardstick_s()
    with tempfile.TemporaryDirectory(prefix="olistvrp-bench-etl-") as tmp:
        raw_dir, out_dir = Path(tmp) / "raw", Path(tmp) / "out"
        clock = time.perf_counter()
        sizes = make_raw_folder(source, raw_dir, scale=args.scale, geo_rows=args.geo_rows, seed=args.seed)
        print(
            f"generated raw tables in {time.perf_counter() - clock:.1f} s (not timed below): "
            + ", ".join(f"{k} {v:,}" for k, v in sizes.items())
        )
        best = None
        for _ in range(max(1, args.repeat)):
            clock = time.perf_counter()
            result = build_pools(raw_dir, out_dir, city, args.seed, progress=False)
            total = time.perf_counter() - clock
            if best is None or total < best[0]:
                best = (total, result)
        baseline = _plain_read(raw_dir)
    total, result = best
    print(format_funnel(list(result.funnel), title=f"orders ({city.name})"))
    print(format_funnel(list(result.depot_funnel), title="depots"))
    width = max(len(name) for name, _ in result.timings)
    print(f"\n{'step':<{width}}  {'seconds':>8}  {'share':>6}")
    for name, seconds in result.timings:
        print(f"{name:<{width}}  {seconds:8.2f}  {seconds / total:6.1%}")
    print(f"{'total pools stage':<{width}}  {total:8.2f}  (target < 30 s)")
    print(f"{'baseline: plain read_csv':<{width}}  {baseline:8.2f}  stage / baseline = {total / baseline:.2f}x")
    print(
        f"{load_note(load_before, load_average())}; {yardstick_note(yardstick)}: "
        f"the stage took {total / yardstick:,.0f} yd"
    )
    return 0
