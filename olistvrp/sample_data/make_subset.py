"""How the embedded sample was made (kept for reproducibility; not imported by the package).

    python olistvrp/sample_data/make_subset.py /path/to/data/olist olistvrp/sample_data/olist

Keeps the orders whose customer zip prefix has a geolocation row inside the
central Sao Paulo OSM extract's header box (the only place their driving times
can be computed offline), their customers, items and products, the sellers of
those items and every seller located inside the same box, and all geolocation
rows of the zip prefixes kept. Same Kaggle file names and columns, gzip with a
zero timestamp so that the files are byte-identical on every run.
"""

from __future__ import annotations

import gzip
import sys
from pathlib import Path

import pandas as pd

# sao-paulo-centro.osm.pbf header box (olistvrp/roads/extracts.json): min_lng, min_lat, max_lng, max_lat
BOX = (-46.7081, -23.5954, -46.5818, -23.4643)
TABLES = ("customers", "geolocation", "order_items", "orders", "products", "sellers")


def _read(src: Path, name: str) -> pd.DataFrame:
    return pd.read_csv(src / f"olist_{name}_dataset.csv", dtype=str, keep_default_na=False)


def _write(frame: pd.DataFrame, path: Path) -> None:
    data = frame.to_csv(index=False, lineterminator="\n").encode()
    with open(path, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", mtime=0, compresslevel=9, filename="") as gz:
        gz.write(data)


def subset(src: Path, dest: Path) -> dict[str, int]:
    t = {name: _read(src, name) for name in TABLES}
    geo = t["geolocation"]
    lat, lng = geo["geolocation_lat"].astype(float), geo["geolocation_lng"].astype(float)
    inside = (lng >= BOX[0]) & (lng <= BOX[2]) & (lat >= BOX[1]) & (lat <= BOX[3])
    prefixes = set(geo.loc[inside, "geolocation_zip_code_prefix"])
    customers = t["customers"][t["customers"]["customer_zip_code_prefix"].isin(prefixes)]
    orders = t["orders"][t["orders"]["customer_id"].isin(set(customers["customer_id"]))]
    items = t["order_items"][t["order_items"]["order_id"].isin(set(orders["order_id"]))]
    products = t["products"][t["products"]["product_id"].isin(set(items["product_id"]))]
    sellers = t["sellers"][
        t["sellers"]["seller_id"].isin(set(items["seller_id"])) | t["sellers"]["seller_zip_code_prefix"].isin(prefixes)
    ]
    customers = customers[customers["customer_id"].isin(set(orders["customer_id"]))]
    keep = set(customers["customer_zip_code_prefix"]) | set(sellers["seller_zip_code_prefix"])
    geo = geo[geo["geolocation_zip_code_prefix"].isin(keep)]
    out = {
        "customers": customers,
        "geolocation": geo,
        "order_items": items,
        "orders": orders,
        "products": products,
        "sellers": sellers,
    }
    dest.mkdir(parents=True, exist_ok=True)
    for name, frame in out.items():
        _write(frame, dest / f"olist_{name}_dataset.csv.gz")
    translation = src / "product_category_name_translation.csv"
    if translation.exists():
        _write(
            pd.read_csv(translation, dtype=str, keep_default_na=False),
            dest / "product_category_name_translation.csv.gz",
        )
    return {name: len(frame) for name, frame in out.items()}


if __name__ == "__main__":
    print(subset(Path(sys.argv[1]), Path(sys.argv[2])))
