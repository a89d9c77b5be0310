"""Where data lives: raw Kaggle tables, OSM extracts, the user cache, built datasets.

Raw data resolves in a fixed order, and every command that uses it says which
one it got: `$OLISTVRP_DATA` when it is set and holds the tables, else the
tables fetched into the cache (`olistvrp fetch`), else the small real sample
embedded in the package (olistvrp/sample_data: central Sao Paulo orders and
roads, under their own licences).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

SAMPLE_DIR = Path(__file__).resolve().parents[1] / "sample_data"
CENTRO_PBF = "sao-paulo-centro.osm.pbf"
# One file is enough to tell the Olist tables are there (raw.py checks them all).
_ORDERS_STEM = "olist_orders_dataset"


def cache_dir() -> Path:
    """`$OLISTVRP_CACHE`, else `$XDG_CACHE_HOME/olistvrp`, else `~/.cache/olistvrp`."""
    if os.environ.get("OLISTVRP_CACHE"):
        return Path(os.environ["OLISTVRP_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "olistvrp"


def data_root() -> Path | None:
    """`$OLISTVRP_DATA` (a folder with olist/, osm/, cvrplib/), if set."""
    value = os.environ.get("OLISTVRP_DATA")
    return Path(value) if value else None


def has_olist_tables(folder: Path) -> bool:
    """Whether `folder` holds the Olist tables (.csv, .csv.gz, or a zip of them)."""
    if not folder.is_dir():
        return False
    return any((folder / f"{_ORDERS_STEM}{suffix}").is_file() for suffix in (".csv", ".csv.gz")) or any(
        folder.glob("*.zip")
    )


@dataclass(frozen=True)
class DataSource:
    """The raw data a command will use, and why that one."""

    kind: str  # "OLISTVRP_DATA", "fetched" or "embedded sample"
    olist_dir: Path
    osm_dir: Path | None  # a folder holding named extracts' files, when this source has one
    note: str = ""  # why an earlier source in the order was passed over

    @property
    def is_sample(self) -> bool:
        return self.kind == "embedded sample"

    def centro_pbf(self) -> Path:
        """The central Sao Paulo extract of this source, else the embedded copy (the same file)."""
        if self.osm_dir is not None and (self.osm_dir / CENTRO_PBF).is_file():
            return self.osm_dir / CENTRO_PBF
        return SAMPLE_DIR / "osm" / CENTRO_PBF

    def describe(self) -> str:
        text = f"data: {self.kind} ({self.olist_dir})"
        if self.is_sample:
            text += (
                "; a small real subset: Olist orders of central Sao Paulo (CC BY-NC-SA 4.0) and the "
                "OpenStreetMap centro extract (ODbL), see olistvrp/sample_data/README.md"
            )
        return text + (f"; {self.note}" if self.note else "")


def resolve_data() -> DataSource:
    """`$OLISTVRP_DATA` if set and valid, else fetched tables in the cache, else the embedded sample."""
    notes = []
    root = data_root()
    if root is not None:
        if has_olist_tables(root / "olist"):
            osm = root / "osm"
            return DataSource("OLISTVRP_DATA", root / "olist", osm if osm.is_dir() else None)
        notes.append(f"OLISTVRP_DATA={root} holds no Olist tables in olist/")
    fetched = cache_dir() / "olist"
    if has_olist_tables(fetched):
        return DataSource("fetched", fetched, None, "; ".join(notes))
    notes.append(f"nothing fetched into {fetched}")
    return DataSource("embedded sample", SAMPLE_DIR / "olist", SAMPLE_DIR / "osm", "; ".join(notes))


def default_raw_dir() -> Path:
    """The Olist tables of `resolve_data()`."""
    return resolve_data().olist_dir


def default_dataset_dir(city: str) -> Path:
    return Path("datasets") / city
