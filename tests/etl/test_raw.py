from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from olistvrp.etl.raw import TABLE_FILES, RawTableError, find_sources, read_raw
from tests.olist_tables import FAR, corrupt, make_tables, write_raw, zip_bytes


@pytest.fixture
def raw_dir(tmp_path: Path) -> Path:
    return write_raw(tmp_path / "raw")


def test_reads_csv_gz_and_zip_alike(tmp_path: Path) -> None:
    tables = {kind: read_raw(write_raw(tmp_path / kind, kind=kind)) for kind in ("csv", "gz", "zip")}
    for name in ("orders", "customers", "items", "products", "sellers", "geolocation"):
        pd.testing.assert_frame_equal(getattr(tables["csv"], name), getattr(tables["gz"], name))
        pd.testing.assert_frame_equal(getattr(tables["csv"], name), getattr(tables["zip"], name))
    assert tables["zip"].labels["orders"] == "brazilian-ecommerce.zip:olist_orders_dataset.csv"
    assert [p.name for p in tables["zip"].input_files()] == ["brazilian-ecommerce.zip"]
    assert len(tables["gz"].input_files()) == 6


def test_zip_with_a_folder_prefix_and_any_name(tmp_path: Path) -> None:
    folder = tmp_path / "raw"
    folder.mkdir()
    (folder / "download.zip").write_bytes(zip_bytes(prefix="brazilian-ecommerce/"))
    raw = read_raw(folder)
    assert len(raw.orders) == len(make_tables()["orders"])


def test_types_and_zip_prefixes_normalised(raw_dir: Path) -> None:
    # The files were written with leading zeros dropped ("1000" for 01000).
    assert "\n1000," in (raw_dir / TABLE_FILES["geolocation"]).read_text()
    raw = read_raw(raw_dir)
    for frame, column in (
        (raw.customers, "customer_zip_code_prefix"),
        (raw.sellers, "seller_zip_code_prefix"),
        (raw.geolocation, "geolocation_zip_code_prefix"),
    ):
        values = frame[column].astype(str)
        assert values.str.fullmatch(r"\d{5}").all(), column
    assert "01000" in set(raw.geolocation["geolocation_zip_code_prefix"])
    assert FAR in set(raw.geolocation["geolocation_zip_code_prefix"])
    assert raw.orders["order_estimated_delivery_date"].dtype == "datetime64[ns]"
    assert raw.orders["order_delivered_carrier_date"].isna().all()  # empty cells stay missing
    assert raw.products["product_length_cm"].dtype == np.float64
    assert raw.products["product_length_cm"].isna().sum() == 1  # the product without dimensions


def test_missing_folder_says_how_to_fix(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"does not exist.*--raw-dir"):
        read_raw(tmp_path / "nowhere")


def test_missing_file_is_named(raw_dir: Path) -> None:
    (raw_dir / TABLE_FILES["sellers"]).unlink()
    with pytest.raises(FileNotFoundError) as error:
        read_raw(raw_dir)
    assert "olist_sellers_dataset.csv" in str(error.value)
    assert "not found" in str(error.value) and "--raw-dir" in str(error.value)


def test_missing_column_is_named(raw_dir: Path) -> None:
    path = raw_dir / TABLE_FILES["orders"]
    pd.read_csv(path, dtype=str).drop(columns="order_estimated_delivery_date").to_csv(path, index=False)
    with pytest.raises(RawTableError) as error:
        read_raw(raw_dir)
    message = str(error.value)
    assert message.startswith("olist_orders_dataset.csv: ")
    assert "order_estimated_delivery_date" in message and "missing required column" in message
    assert error.value.column == "order_estimated_delivery_date"


def test_unparseable_timestamp_names_file_column_line_and_value(raw_dir: Path) -> None:
    corrupt(raw_dir, "orders", 7, "order_estimated_delivery_date", "next tuesday")
    with pytest.raises(RawTableError) as error:
        read_raw(raw_dir)
    message = str(error.value)
    assert "olist_orders_dataset.csv" in message
    assert "order_estimated_delivery_date" in message
    assert "not timestamps" in message
    assert "line 9: 'next tuesday'" in message  # header is line 1, data row 7 is line 9
    assert error.value.lines == (9,)


def test_non_numeric_dimension(raw_dir: Path) -> None:
    corrupt(raw_dir, "products", 2, "product_height_cm", "tall")
    with pytest.raises(
        RawTableError,
        match=r"olist_products_dataset\.csv: column 'product_height_cm': 1 value\(s\) are not numbers: line 4: 'tall'",
    ):
        read_raw(raw_dir)


def test_negative_dimension(raw_dir: Path) -> None:
    corrupt(raw_dir, "products", 0, "product_width_cm", "-3")
    with pytest.raises(RawTableError, match=r"olist_products_dataset\.csv: column 'product_width_cm': 1 negative"):
        read_raw(raw_dir)


def test_bad_zip_prefix(raw_dir: Path) -> None:
    corrupt(raw_dir, "customers", 10, "customer_zip_code_prefix", "12a45")
    with pytest.raises(RawTableError) as error:
        read_raw(raw_dir)
    assert "olist_customers_dataset.csv" in str(error.value)
    assert "customer_zip_code_prefix" in str(error.value) and "'12a45'" in str(error.value)
    assert "not zip code prefixes" in str(error.value)


def test_bad_latitude(raw_dir: Path) -> None:
    corrupt(raw_dir, "geolocation", 3, "geolocation_lat", "123.5")
    with pytest.raises(RawTableError, match=r"olist_geolocation_dataset\.csv: column 'geolocation_lat'.*outside"):
        read_raw(raw_dir)


def test_empty_required_value(raw_dir: Path) -> None:
    corrupt(raw_dir, "orders", 0, "customer_id", "")
    with pytest.raises(RawTableError, match=r"olist_orders_dataset\.csv: column 'customer_id': 1 empty value"):
        read_raw(raw_dir)


@pytest.mark.parametrize(
    ("table", "column", "key"),
    [
        ("orders", "order_id", "order_id"),
        ("customers", "customer_id", "customer_id"),
        ("products", "product_id", "product_id"),
        ("sellers", "seller_id", "seller_id"),
        ("items", "order_item_id", "order_id, order_item_id"),
    ],
)
def test_duplicate_key(raw_dir: Path, table: str, column: str, key: str) -> None:
    tables = make_tables()
    frame = tables[table]
    if table == "items":
        # Second item of an order renumbered as its first.
        dup = frame.index[frame["order_item_id"] == 2][0]
        frame.loc[dup, "order_item_id"] = 1
    else:
        frame.loc[5, column] = frame.loc[4, column]
    write_raw(raw_dir, tables)
    with pytest.raises(RawTableError) as error:
        read_raw(raw_dir)
    message = str(error.value)
    assert TABLE_FILES[table] in message
    assert f"column {key!r}" in message and "must be unique" in message


def test_reference_to_unknown_customer(raw_dir: Path) -> None:
    corrupt(raw_dir, "orders", 3, "customer_id", "ghost")
    with pytest.raises(
        RawTableError,
        match=r"olist_orders_dataset\.csv: column 'customer_id'.*name no row of olist_customers_dataset\.csv.*'ghost'",
    ):
        read_raw(raw_dir)


def test_many_bad_lines_are_summarised(raw_dir: Path) -> None:
    path = raw_dir / TABLE_FILES["geolocation"]
    frame = pd.read_csv(path, dtype=str)
    frame.loc[:19, "geolocation_lng"] = "x"
    frame.to_csv(path, index=False)
    with pytest.raises(RawTableError, match=r"20 value\(s\) are not numbers: line 2: 'x'.*\(and 15 more\)"):
        read_raw(raw_dir)


def test_broken_zip_and_broken_gzip(tmp_path: Path) -> None:
    folder = tmp_path / "z"
    folder.mkdir()
    (folder / "brazilian-ecommerce.zip").write_bytes(b"not a zip")
    with pytest.raises(RawTableError, match="brazilian-ecommerce.zip: not a readable zip"):
        read_raw(folder)
    gz = write_raw(tmp_path / "g", kind="gz")
    (gz / (TABLE_FILES["orders"] + ".gz")).write_bytes(b"\x1f\x8b garbage")
    with pytest.raises(RawTableError, match=r"olist_orders_dataset\.csv\.gz: cannot be read as CSV"):
        read_raw(gz)


def test_csv_wins_over_zip(tmp_path: Path) -> None:
    folder = write_raw(tmp_path / "raw", kind="zip")
    write_raw(folder)
    sources = find_sources(folder)
    assert sources["orders"].label == "olist_orders_dataset.csv"
    (folder / TABLE_FILES["orders"]).unlink()
    assert find_sources(folder)["orders"].label == "brazilian-ecommerce.zip:olist_orders_dataset.csv"


def test_error_inside_zip_names_the_member(tmp_path: Path) -> None:
    tables = make_tables()
    tables["products"].loc[1, "product_length_cm"] = "??"
    folder = tmp_path / "raw"
    folder.mkdir()
    (folder / "brazilian-ecommerce.zip").write_bytes(zip_bytes(tables))
    with pytest.raises(
        RawTableError, match=r"brazilian-ecommerce\.zip:olist_products_dataset\.csv: column 'product_length_cm'"
    ):
        read_raw(folder)
    with zipfile.ZipFile(folder / "brazilian-ecommerce.zip") as zf:  # the input is left as it was
        assert len(zf.namelist()) == 6


@pytest.mark.realdata
def test_real_sample(olist_dir: Path, tmp_path: Path) -> None:
    raw = read_raw(olist_dir)
    assert len(raw.orders) == 8135 and len(raw.customers) == 8135
    assert len(raw.items) == 8365 and len(raw.products) == 5460
    assert len(raw.sellers) == 1610 and len(raw.geolocation) == 45928
    assert raw.geolocation["geolocation_zip_code_prefix"].astype(str).str.fullmatch(r"\d{5}").all()
    assert raw.orders["order_estimated_delivery_date"].notna().all()
    # The same tables zipped read the same.
    archive = tmp_path / "brazilian-ecommerce.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        for name in TABLE_FILES.values():
            zf.write(olist_dir / name, name)
    zipped = read_raw(archive)
    pd.testing.assert_frame_equal(raw.orders, zipped.orders)
    shutil.rmtree(tmp_path, ignore_errors=True)


def test_malformed_csv_row(raw_dir: Path) -> None:
    path = raw_dir / TABLE_FILES["sellers"]
    path.write_text(path.read_text() + "s99,01000,sao paulo,SP,one field too many\n")
    with pytest.raises(RawTableError, match=r"olist_sellers_dataset\.csv: cannot be read as CSV .*columns"):
        read_raw(raw_dir)


def test_empty_file(raw_dir: Path) -> None:
    (raw_dir / TABLE_FILES["products"]).write_text("")
    with pytest.raises(RawTableError, match=r"olist_products_dataset\.csv: cannot be read as CSV"):
        read_raw(raw_dir)


def test_line_numbers_count_the_blank_lines_the_reader_skips(raw_dir: Path) -> None:
    path = corrupt(raw_dir, "orders", 7, "order_estimated_delivery_date", "next tuesday")
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:3] + ["\n", "\n"] + lines[3:]))  # two blank lines before data row 2
    with pytest.raises(RawTableError) as error:
        read_raw(raw_dir)
    assert "line 11: 'next tuesday'" in str(error.value) and error.value.lines == (11,)


def test_a_timestamp_with_a_timezone_is_a_clear_error(raw_dir: Path) -> None:
    corrupt(raw_dir, "orders", 3, "order_purchase_timestamp", "2017-10-02 10:56:33+02:00")
    with pytest.raises(RawTableError, match=r"order_purchase_timestamp.*1 timestamp\(s\) with a timezone.*line 5"):
        read_raw(raw_dir)
