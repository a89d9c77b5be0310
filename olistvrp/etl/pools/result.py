"""What the pools stage made, one type for its three sources (`BuildResult.pools`).

The sources: Olist orders (olistvrp/etl/pools/orders.py), Olist geolocation
points (geolocation.py) and your own orders and depots (user.py). Each
writes `pool-{train,val,test}.parquet` and `depots.parquet` into the
dataset folder; the fields past `split_rule` are the facts only some
sources have (None for the others).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from olistvrp.etl.cities import City

SOURCES = ("orders", "geolocation", "user")


@dataclass(frozen=True)
class DemandStats:
    """How the Olist sources turned item dimensions into order demands (mL)."""

    items_without_dimensions: int
    item_median_ml: float
    orders_without_items: int
    order_median_ml: float
    clipped_high: int  # orders above the clip, set to it
    raised_to_one: int  # orders of zero volume, set to 1 mL


@dataclass(frozen=True)
class PoolsResult:
    """The pool and depot files written, the funnels that led to them, and how the splits were cut."""

    out_dir: Path
    source: str  # one of SOURCES
    pools: Mapping[str, Path]  # split -> parquet
    depots: Path
    funnel: tuple[tuple[str, int], ...]
    depot_funnel: tuple[tuple[str, int], ...]
    split_rule: str  # in words, e.g. "by date: val from 2018-01-02, test from 2018-04-10"
    demand: DemandStats | None = None  # the Olist sources
    cuts: tuple[str, str] | None = None  # orders: the first val and test dates (ISO)
    volumes: int | None = None  # geolocation: the real orders the demands are drawn from
    city: City | None = None  # your orders: the area chosen (their bounding box unless given)
    timings: tuple[tuple[str, float], ...] = field(default=())  # seconds per step; never stored

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise ValueError(f"source must be one of {', '.join(SOURCES)}, got {self.source!r}")
