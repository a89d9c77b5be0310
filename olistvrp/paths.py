"""Where data lives: raw Kaggle tables, the user cache, built datasets."""

from __future__ import annotations

import os
from pathlib import Path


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


def default_raw_dir() -> Path:
    """`$OLISTVRP_DATA/olist` when that exists, else the cache's `olist/` (filled by `olistvrp fetch`)."""
    root = data_root()
    if root is not None and (root / "olist").is_dir():
        return root / "olist"
    return cache_dir() / "olist"


def default_dataset_dir(city: str) -> Path:
    return Path("datasets") / city
