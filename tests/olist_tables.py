"""A tiny, valid set of the six Kaggle tables (same names and columns), written
as text so that tests can corrupt single cells. Around the Sao Paulo centre,
with the cases the pools stage must handle: zip prefixes that lost their
leading zero, a prefix without geolocation, one far outside the area, orders
outside the date window, orders without items and a product without
dimensions."""

from __future__ import annotations

import gzip
import io
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

from olistvrp.etl.raw import TABLE_FILES

CENTER = (-23.533773, -46.625290)
N_ORDERS = 120
UNLOCATED = "55555"  # no geolocation rows
FAR = "69000"  # Manaus: located, outside any Sao Paulo box


def make_tables(seed: int = 0) -> dict[str, pd.DataFrame]:
    rng = np.random.default_rng(seed)
    prefixes = [f"{1000 + 7 * k:05d}" for k in range(20)]  # 01000, 01007, ...: written without the 0
    geo_rows = []
    for p in prefixes:
        base = rng.normal(0, 0.05, 2)
        for _ in range(6):
            lat, lng = CENTER[0] + base[0] + rng.normal(0, 0.01), CENTER[1] + base[1] + rng.normal(0, 0.01)
            geo_rows.append((p, lat, lng))
    geo_rows += [(FAR, -3.1 + rng.normal(0, 0.01), -60.0 + rng.normal(0, 0.01)) for _ in range(3)]
    geolocation = pd.DataFrame(geo_rows, columns=["geolocation_zip_code_prefix", "geolocation_lat", "geolocation_lng"])
    geolocation["geolocation_city"] = "sao paulo"
    geolocation["geolocation_state"] = "SP"

    n = N_ORDERS
    zips = rng.choice(prefixes, n).astype(object)
    zips[:4] = UNLOCATED
    zips[4:8] = FAR
    customers = pd.DataFrame(
        {
            "customer_id": [f"c{k:04d}" for k in range(n)],
            "customer_unique_id": [f"u{k:04d}" for k in range(n)],
            "customer_zip_code_prefix": zips,
            "customer_city": "sao paulo",
            "customer_state": "SP",
        }
    )
    day0 = np.datetime64("2016-12-01")
    estimated = day0 + rng.integers(0, 700, n).astype("timedelta64[D]")
    purchase = estimated.astype("datetime64[s]") - rng.integers(86400 * 5, 86400 * 30, n).astype("timedelta64[s]")
    fmt = lambda a: pd.Series(a.astype("datetime64[s]")).dt.strftime("%Y-%m-%d %H:%M:%S")  # noqa: E731
    orders = pd.DataFrame(
        {
            "order_id": [f"o{k:04d}" for k in rng.permutation(n)],
            "customer_id": customers["customer_id"],
            "order_status": "delivered",
            "order_purchase_timestamp": fmt(purchase),
            "order_approved_at": fmt(purchase + np.timedelta64(3600, "s")),
            "order_delivered_carrier_date": "",
            "order_delivered_customer_date": "",
            "order_estimated_delivery_date": fmt(estimated),
        }
    )
    products = pd.DataFrame(
        {
            "product_id": [f"p{k:02d}" for k in range(12)],
            "product_category_name": "bebes",
            "product_weight_g": rng.integers(100, 5000, 12),
            "product_length_cm": rng.integers(5, 60, 12).astype(object),
            "product_height_cm": rng.integers(2, 40, 12).astype(object),
            "product_width_cm": rng.integers(5, 50, 12).astype(object),
        }
    )
    products.loc[11, ["product_length_cm", "product_height_cm", "product_width_cm"]] = ""
    sellers = pd.DataFrame(
        {
            "seller_id": [f"s{k:02d}" for k in range(10)],
            "seller_zip_code_prefix": [*rng.choice(prefixes, 9), FAR],
            "seller_city": "sao paulo",
            "seller_state": "SP",
        }
    )
    rows = []
    for order in orders["order_id"][: n - 10]:  # the last 10 orders have no items
        for item in range(1, 1 + int(rng.integers(1, 3))):
            rows.append(
                (
                    order,
                    item,
                    f"p{int(rng.integers(0, 12)):02d}",
                    f"s{int(rng.integers(0, 10)):02d}",
                    "2017-05-01 10:00:00",
                    10.0,
                    5.0,
                )
            )
    items = pd.DataFrame(
        rows,
        columns=[
            "order_id",
            "order_item_id",
            "product_id",
            "seller_id",
            "shipping_limit_date",
            "price",
            "freight_value",
        ],
    )
    return {
        "orders": orders,
        "customers": customers,
        "items": items,
        "products": products,
        "sellers": sellers,
        "geolocation": geolocation,
    }


def _csv(frame: pd.DataFrame) -> str:
    return frame.to_csv(index=False)


def write_raw(folder: Path, tables: dict[str, pd.DataFrame] | None = None, *, kind: str = "csv", seed: int = 0) -> Path:
    """Write the tables as `.csv`, `.csv.gz` or one zip (`kind`); returns `folder`."""
    tables = tables if tables is not None else make_tables(seed)
    folder.mkdir(parents=True, exist_ok=True)
    # Zip prefixes lose their leading zeros, as in the Kaggle files.
    texts = {}
    for name, frame in tables.items():
        frame = frame.copy()
        for column in frame.columns:
            if column.endswith("zip_code_prefix"):
                frame[column] = [v.lstrip("0") if isinstance(v, str) and v.isdigit() else v for v in frame[column]]
        texts[name] = _csv(frame)
    if kind == "zip":
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
            for name, text in texts.items():
                zf.writestr(TABLE_FILES[name], text)
        (folder / "brazilian-ecommerce.zip").write_bytes(buffer.getvalue())
    else:
        for name, text in texts.items():
            path = folder / (TABLE_FILES[name] + (".gz" if kind == "gz" else ""))
            if kind == "gz":
                path.write_bytes(gzip.compress(text.encode(), mtime=0))
            else:
                path.write_text(text)
    return folder


def zip_bytes(tables: dict[str, pd.DataFrame] | None = None, prefix: str = "") -> bytes:
    """The tables as a Kaggle-like zip in memory (members optionally under `prefix`/)."""
    tables = tables if tables is not None else make_tables()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, frame in tables.items():
            zf.writestr(prefix + TABLE_FILES[name], _csv(frame))
    return buffer.getvalue()


def corrupt(folder: Path, table: str, row: int, column: str, value: str) -> Path:
    """Set one cell of a written `.csv` table (data row `row`, 0-based) to `value`."""
    path = folder / TABLE_FILES[table]
    frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    frame.loc[row, column] = value
    path.write_text(frame.to_csv(index=False))
    return path
