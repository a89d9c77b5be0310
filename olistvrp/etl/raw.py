"""Read and validate the six Kaggle Olist tables.

The tables are found in a folder under their original Kaggle names, each as
`.csv`, `.csv.gz`, or inside a zip (the Kaggle download `brazilian-ecommerce.zip`
or any zip holding those names). Every table is checked before anything
downstream runs: required columns, parseable timestamps and numbers, zip
prefixes normalised to 5-digit strings (the CSVs drop leading zeros), key
uniqueness and the references between tables. A bad file raises
`RawTableError`, naming the file, the column and the first offending lines.
"""

from __future__ import annotations

import contextlib
import csv
import gzip
import io
import zipfile
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, cast

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

# How many offending lines an error message quotes.
SHOW_ROWS = 5


@dataclass(frozen=True)
class TableSpec:
    """What one Kaggle table must hold."""

    stem: str  # Kaggle file name without extension
    required: tuple[str, ...]
    optional: tuple[str, ...] = ()
    key: tuple[str, ...] = ()  # unique together
    not_null: tuple[str, ...] = ()
    timestamps: tuple[str, ...] = ()
    numbers: tuple[str, ...] = ()  # float64; empty cells allowed unless in not_null
    non_negative: tuple[str, ...] = ()
    zips: tuple[str, ...] = ()  # zip prefixes, normalised to 5 digits


_ORDER_TIMES = (
    "order_purchase_timestamp",
    "order_approved_at",
    "order_delivered_carrier_date",
    "order_delivered_customer_date",
    "order_estimated_delivery_date",
)
_DIMENSIONS = ("product_length_cm", "product_height_cm", "product_width_cm")

SPECS: dict[str, TableSpec] = {
    "orders": TableSpec(
        "olist_orders_dataset",
        required=(
            "order_id",
            "customer_id",
            "order_status",
            "order_purchase_timestamp",
            "order_estimated_delivery_date",
        ),
        optional=_ORDER_TIMES[1:4],
        key=("order_id",),
        not_null=("order_id", "customer_id", "order_estimated_delivery_date"),
        timestamps=_ORDER_TIMES,
    ),
    "customers": TableSpec(
        "olist_customers_dataset",
        required=("customer_id", "customer_zip_code_prefix"),
        optional=("customer_unique_id", "customer_city", "customer_state"),
        key=("customer_id",),
        not_null=("customer_id", "customer_zip_code_prefix"),
        zips=("customer_zip_code_prefix",),
    ),
    "items": TableSpec(
        "olist_order_items_dataset",
        required=("order_id", "order_item_id", "product_id", "seller_id"),
        optional=("shipping_limit_date", "price", "freight_value"),
        key=("order_id", "order_item_id"),
        not_null=("order_id", "order_item_id", "product_id", "seller_id"),
        timestamps=("shipping_limit_date",),
        numbers=("price", "freight_value"),
    ),
    "products": TableSpec(
        "olist_products_dataset",
        required=("product_id", *_DIMENSIONS),
        optional=("product_category_name", "product_weight_g"),
        key=("product_id",),
        not_null=("product_id",),
        numbers=(*_DIMENSIONS, "product_weight_g"),
        non_negative=(*_DIMENSIONS, "product_weight_g"),
    ),
    "sellers": TableSpec(
        "olist_sellers_dataset",
        required=("seller_id", "seller_zip_code_prefix"),
        optional=("seller_city", "seller_state"),
        key=("seller_id",),
        not_null=("seller_id", "seller_zip_code_prefix"),
        zips=("seller_zip_code_prefix",),
    ),
    "geolocation": TableSpec(
        "olist_geolocation_dataset",
        required=("geolocation_zip_code_prefix", "geolocation_lat", "geolocation_lng"),
        not_null=("geolocation_zip_code_prefix", "geolocation_lat", "geolocation_lng"),
        numbers=("geolocation_lat", "geolocation_lng"),
        zips=("geolocation_zip_code_prefix",),
    ),
}

TABLE_FILES = {name: f"{spec.stem}.csv" for name, spec in SPECS.items()}


class RawTableError(ValueError):
    """A raw table that cannot be used: names the file, the column and the first bad lines."""

    def __init__(self, file: str, message: str, column: str | None = None, lines: tuple[int, ...] = ()):
        self.file = file
        self.column = column
        self.lines = lines
        where = f"{file}: column {column!r}: " if column else f"{file}: "
        super().__init__(where + message)


@dataclass(frozen=True)
class RawTables:
    """The six validated tables. Zip prefixes are 5-digit strings, timestamps
    datetime64[ns], numbers float64; `files` maps each table to the file it came
    from (the zip for zipped tables), `labels` to the name used in messages."""

    orders: pd.DataFrame
    customers: pd.DataFrame
    items: pd.DataFrame
    products: pd.DataFrame
    sellers: pd.DataFrame
    geolocation: pd.DataFrame
    files: Mapping[str, Path] = field(default_factory=dict)
    labels: Mapping[str, str] = field(default_factory=dict)

    def input_files(self) -> list[Path]:
        """The distinct files read, sorted (a zip appears once)."""
        return sorted(set(self.files.values()))


@dataclass(frozen=True)
class TableSource:
    label: str  # for messages: "olist_orders_dataset.csv" or "x.zip:olist_orders_dataset.csv"
    path: Path  # the file on disk (hashed for the manifest)
    member: str | None = None  # name inside the zip

    @contextlib.contextmanager
    def open(self) -> Iterator[IO[bytes]]:
        if self.member is None:
            with open(self.path, "rb") as handle:
                yield handle
        else:
            with zipfile.ZipFile(self.path) as archive, archive.open(self.member) as handle:
                yield handle

    @contextlib.contextmanager
    def decompressed(self) -> Iterator[IO[bytes]]:
        """The table's bytes, a `.csv.gz` decompressed."""
        with self.open() as handle:
            if self.compression != "gzip":
                yield handle
            else:
                with gzip.open(handle) as stream:
                    yield cast(IO[bytes], stream)  # a GzipFile reads bytes; typeshed does not call it an IO

    @property
    def compression(self) -> str | None:
        return "gzip" if self.label.endswith(".gz") else None


def find_sources(raw_dir: str | Path) -> dict[str, TableSource]:
    """Where each table lies: `<stem>.csv`, else `<stem>.csv.gz`, else a zip in the folder."""
    raw_dir = Path(raw_dir)
    hint = "run `olistvrp fetch`, or pass --raw-dir DIR (a folder with the Kaggle CSVs, .csv.gz or the zip)"
    if not raw_dir.exists():
        raise FileNotFoundError(f"raw data folder {raw_dir} does not exist: {hint}")
    sources: dict[str, TableSource] = {}
    for table, spec in SPECS.items():
        for suffix in (".csv", ".csv.gz"):
            path = raw_dir / f"{spec.stem}{suffix}"
            if raw_dir.is_dir() and path.is_file():
                sources[table] = TableSource(path.name, path)
                break
    # Zips are opened only for tables not found loose: a stray zip the build does not need cannot stop it.
    zips = [raw_dir] if raw_dir.is_file() else sorted(raw_dir.glob("*.zip")) if len(sources) < len(SPECS) else []
    members: dict[str, TableSource] = {}
    unreadable: list[tuple[str, str]] = []
    for zpath in zips:
        try:
            with zipfile.ZipFile(zpath) as archive:
                names = archive.namelist()
        except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, ValueError) as error:
            unreadable.append((zpath.name, str(error)))
            continue
        for name in names:
            base = name.rsplit("/", 1)[-1]
            members.setdefault(base, TableSource(f"{zpath.name}:{base}", zpath, name))
    missing = []
    for table, spec in SPECS.items():
        if table not in sources:
            source = members.get(f"{spec.stem}.csv") or members.get(f"{spec.stem}.csv.gz")
            if source is None:
                missing.append(f"{spec.stem}.csv")
            else:
                sources[table] = source
    if missing and unreadable:
        name, reason = unreadable[0]
        raise RawTableError(name, f"not a readable zip file ({reason}); needed for {', '.join(missing)}")
    if missing:
        raise FileNotFoundError(
            f"{', '.join(missing)} not found in {raw_dir} (looked for .csv, .csv.gz and inside *.zip): {hint}"
        )
    return {table: sources[table] for table in SPECS}


class LineNumbers:
    """File line numbers of data rows: the CSV reader skips blank lines and a quoted value may span
    lines, so row i is line i + 2 only without either. Counted from the file on the first error (the
    line where the row starts); without a source, rows count from line 2."""

    def __init__(self, source: TableSource | None = None) -> None:
        self.source = source
        self._lines: np.ndarray | None = None

    def __call__(self, rows: np.ndarray) -> list[int]:
        if self.source is None:
            return [int(i) + 2 for i in rows]
        if self._lines is None:
            starts, previous = [], 0
            with self.source.decompressed() as stream:
                reader = csv.reader(io.TextIOWrapper(stream, encoding="utf-8", errors="replace", newline=""))
                for record in reader:
                    if record:  # a blank line reads as []
                        starts.append(previous + 1)
                    previous = reader.line_num
            self._lines = np.asarray(starts[1:], dtype=np.int64)  # the first row is the header
        return [int(self._lines[i]) if i < len(self._lines) else int(i) + 2 for i in rows]


def table_error(
    label: str,
    column: str,
    what: str,
    values: pa.ChunkedArray | pa.Array,
    mask: np.ndarray,
    lines: LineNumbers | None = None,
) -> RawTableError:
    rows = np.flatnonzero(mask)
    shown = values.take(pa.array(rows[:SHOW_ROWS])).to_pylist()
    numbers = (lines or LineNumbers())(rows[:SHOW_ROWS])
    quoted = ", ".join(f"line {n}: {v!r}" for n, v in zip(numbers, shown, strict=False))
    more = f" (and {rows.size - SHOW_ROWS} more)" if rows.size > SHOW_ROWS else ""
    return RawTableError(label, f"{rows.size} {what}: {quoted}{more}", column, tuple(numbers))


def _mask(array: pa.ChunkedArray | pa.Array) -> np.ndarray:
    return np.asarray(pc.fill_null(array, False).to_numpy(zero_copy_only=False), dtype=bool)


_CSV_ERRORS = (
    OSError,
    EOFError,
    UnicodeDecodeError,
    pa.ArrowInvalid,
    pd.errors.ParserError,
    pd.errors.EmptyDataError,
    zipfile.BadZipFile,
    gzip.BadGzipFile,
    pa.ArrowException,
    zlib.error,  # a corrupt deflate stream inside a zip or gzip
    RuntimeError,  # an encrypted zip member
    NotImplementedError,  # a zip member compressed with a method zipfile does not know
)


def read_csv_text(source: TableSource, spec: TableSpec) -> pa.Table:
    """The table's columns as text ("" = null): each column is then converted
    with a check that can say which lines failed (a CSV reader's casts cannot)."""
    try:
        with source.open() as handle:
            header = pd.read_csv(handle, nrows=0, compression=source.compression)
    except _CSV_ERRORS as error:
        raise RawTableError(source.label, f"cannot be read as CSV ({error})") from None
    columns = [str(c) for c in header.columns]
    missing = [c for c in spec.required if c not in columns]
    if missing:
        raise RawTableError(
            source.label,
            f"missing required column(s) {', '.join(repr(c) for c in missing)}; found {columns}",
            column=missing[0],
        )
    use = [c for c in (*spec.required, *spec.optional) if c in columns]
    options = pacsv.ConvertOptions(
        include_columns=use,
        column_types={c: pa.string() for c in use},
        strings_can_be_null=True,
        null_values=[""],
    )
    try:
        with source.decompressed() as stream:
            table = pacsv.read_csv(
                stream, parse_options=pacsv.ParseOptions(newlines_in_values=True), convert_options=options
            )
    except _CSV_ERRORS as error:
        raise RawTableError(source.label, f"cannot be read as CSV ({type(error).__name__}: {error})") from None
    if table.num_rows == 0:
        raise RawTableError(source.label, "holds no data rows, only a header")
    return table


def _to_float(text: pa.ChunkedArray) -> np.ndarray:
    try:
        return pc.cast(text, pa.float64()).to_numpy(zero_copy_only=False).astype(np.float64)
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
        # Slow path only for a column that holds something odd: find what.
        series = pd.Series(text.to_pylist(), dtype=object)
        return pd.to_numeric(series.str.strip(), errors="coerce").to_numpy(dtype=np.float64)


def validate_table(table: pa.Table, spec: TableSpec, label: str, lines: LineNumbers | None = None) -> pd.DataFrame:
    out = {}
    for column in table.column_names:
        text = table[column]
        null = _mask(text.is_null())
        if column in spec.not_null and null.any():
            raise table_error(label, column, "empty value(s) where one is required", text, null, lines)
        if column in spec.timestamps:
            # A timezone would make the column tz-aware (or mixed): the tables are local time without one.
            zoned = _mask(pc.match_substring_regex(text, r"(Z|[+-]\d\d:?\d\d)\s*$")) & ~null
            if zoned.any():
                raise table_error(
                    label,
                    column,
                    "timestamp(s) with a timezone (the tables hold local time without one)",
                    text,
                    zoned,
                    lines,
                )
            parsed = pd.to_datetime(pd.Series(text.to_numpy(zero_copy_only=False)), format="ISO8601", errors="coerce")
            bad = parsed.isna().to_numpy() & ~null
            if bad.any():
                raise table_error(label, column, "value(s) are not timestamps (YYYY-MM-DD HH:MM:SS)", text, bad, lines)
            outside = ((parsed < pd.Timestamp.min) | (parsed > pd.Timestamp.max)).to_numpy() & ~null
            if outside.any():
                raise table_error(
                    label,
                    column,
                    f"timestamp(s) outside {pd.Timestamp.min:%Y-%m-%d} .. {pd.Timestamp.max:%Y-%m-%d}",
                    text,
                    outside,
                    lines,
                )
            out[column] = parsed.astype("datetime64[ns]")
        elif column in spec.numbers:
            values = _to_float(text)
            bad = ~np.isfinite(values) & ~null
            if bad.any():
                raise table_error(label, column, "value(s) are not numbers", text, bad, lines)
            if column in spec.non_negative and (values < 0).any():
                raise table_error(label, column, "negative value(s)", text, values < 0, lines)
            out[column] = values
        elif column in spec.zips:
            stripped = pc.utf8_trim_whitespace(text)
            # ASCII digits only: other scripts' digits pass utf8_is_digit but are no zip prefix.
            ok = _mask(pc.match_substring_regex(stripped, r"^[0-9]{1,5}$"))
            if (~ok).any():
                raise table_error(label, column, "value(s) are not zip code prefixes (1 to 5 digits)", text, ~ok, lines)
            out[column] = pc.utf8_lpad(stripped, 5, "0").to_pandas()
        else:
            out[column] = text.to_pandas()
    result = pd.DataFrame(out)
    for column, limit in (("geolocation_lat", 90), ("geolocation_lng", 180)):
        if column in result:
            bad = np.abs(result[column].to_numpy()) > limit
            if bad.any():
                raise table_error(label, column, f"value(s) outside [-{limit}, {limit}]", table[column], bad, lines)
    if spec.key:
        dup = result.duplicated(list(spec.key), keep=False).to_numpy()
        if dup.any():
            key = spec.key[0] if len(spec.key) == 1 else ", ".join(spec.key)
            shown = pc.binary_join_element_wise(*[pc.fill_null(table[c], "") for c in spec.key], "/")
            raise table_error(label, key, "row(s) repeat a key that must be unique", shown, dup, lines)
    return result


def read_table(source: TableSource, spec: TableSpec) -> pd.DataFrame:
    return validate_table(read_csv_text(source, spec), spec, source.label, LineNumbers(source))


def _check_reference(
    child: pd.DataFrame,
    column: str,
    parent: pd.DataFrame,
    parent_column: str,
    label: str,
    parent_label: str,
    lines: LineNumbers | None = None,
) -> None:
    # pyarrow's is_in: pandas' isin on arrow strings converts every value to a Python object.
    values = pa.array(child[column])
    unknown = ~_mask(pc.is_in(values, value_set=pa.array(parent[parent_column]).unique()))
    if unknown.any():
        raise table_error(label, column, f"value(s) name no row of {parent_label}", values, unknown, lines)


def read_raw(raw_dir: str | Path) -> RawTables:
    """Read and validate the six tables in `raw_dir` (raises RawTableError / FileNotFoundError)."""
    sources = find_sources(raw_dir)
    frames = {name: read_table(sources[name], spec) for name, spec in SPECS.items()}
    lab = {name: source.label for name, source in sources.items()}
    # Broken references would silently drop orders or items later: refuse them here.
    _check_reference(
        frames["orders"],
        "customer_id",
        frames["customers"],
        "customer_id",
        lab["orders"],
        lab["customers"],
        LineNumbers(sources["orders"]),
    )
    _check_reference(
        frames["items"],
        "order_id",
        frames["orders"],
        "order_id",
        lab["items"],
        lab["orders"],
        LineNumbers(sources["items"]),
    )
    _check_reference(
        frames["items"],
        "product_id",
        frames["products"],
        "product_id",
        lab["items"],
        lab["products"],
        LineNumbers(sources["items"]),
    )
    _check_reference(
        frames["items"],
        "seller_id",
        frames["sellers"],
        "seller_id",
        lab["items"],
        lab["sellers"],
        LineNumbers(sources["items"]),
    )
    return RawTables(
        **frames,
        files={name: source.path for name, source in sources.items()},
        labels=lab,
    )
