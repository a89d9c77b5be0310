"""One pools result type for the three sources of the pools stage."""

import inspect
from pathlib import Path

import pytest

from olistvrp.etl.pools.geolocation import build_geolocation_pools
from olistvrp.etl.pools.orders import build_pools
from olistvrp.etl.pools.result import SOURCES, PoolsResult
from olistvrp.etl.pools.user import build_user_pools


def test_every_source_returns_the_one_type():
    for builder in (build_pools, build_geolocation_pools, build_user_pools):
        assert inspect.signature(builder).return_annotation in ("PoolsResult", PoolsResult), builder.__name__


def test_an_unknown_source_is_refused():
    with pytest.raises(ValueError, match="source must be one of orders, geolocation, user"):
        PoolsResult(Path("d"), "kaggle", {}, Path("d/depots.parquet"), (), (), "by date")
    assert SOURCES == ("orders", "geolocation", "user")


def test_your_orders_fill_the_same_fields(tmp_path):
    (tmp_path / "o.csv").write_text(
        "order_id,lat,lng,demand\n" + "".join(f"o{i},-23.5{i},-46.6{i},{1000 + i}\n" for i in range(9))
    )
    (tmp_path / "d.csv").write_text("depot_id,lat,lng\nd1,-23.55,-46.65\n")
    made = build_user_pools(
        tmp_path / "o.csv", tmp_path / "d.csv", tmp_path / "out", 0, split_fractions=(0.4, 0.3, 0.3)
    )
    assert isinstance(made, PoolsResult) and made.source == "user"
    assert made.depots == tmp_path / "out" / "depots.parquet" and made.depots.is_file()
    assert all(path.is_file() for path in made.pools.values()) and made.city is not None
    assert made.demand is None and made.cuts is None and "seeded permutation" in made.split_rule
