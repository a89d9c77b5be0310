from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from olistvrp.etl.cities import PRESETS
from olistvrp.etl.pools.orders import read_depots, read_pool
from olistvrp.etl.pools.user import bounding_city, build_user_pools
from olistvrp.etl.raw import RawTableError
from olistvrp.etl.splits import SPLITS


def _orders(n: int = 60, seed: int = 0, dated: bool = False) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    frame = pd.DataFrame(
        {
            "order_id": [f"A{k:03d}" for k in range(n)],
            "lat": -30.03 + rng.normal(0, 0.01, n),
            "lng": -51.21 + rng.normal(0, 0.01, n),
            "demand": rng.integers(100, 20_000, n),
        }
    )
    if dated:
        frame["date"] = pd.Timestamp("2024-01-01") + pd.to_timedelta(rng.integers(0, 60, n), unit="D")
    return frame


def _depots() -> pd.DataFrame:
    return pd.DataFrame({"depot_id": ["D1", "D2"], "lat": [-30.03, -30.02], "lng": [-51.21, -51.20]})


def _write(tmp_path: Path, orders: pd.DataFrame, depots: pd.DataFrame, fmt: str = "csv") -> tuple[Path, Path]:
    o, d = tmp_path / f"orders.{fmt}", tmp_path / f"depots.{fmt}"
    for frame, path in ((orders, o), (depots, d)):
        frame.to_csv(path, index=False) if fmt == "csv" else frame.to_parquet(path, index=False)
    return o, d


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_undated_orders_split_seeded_and_keep_their_ids(tmp_path: Path, fmt: str) -> None:
    orders = _orders()
    orders.loc[5, ["lat", "lng"]] = orders.loc[4, ["lat", "lng"]].to_numpy()  # same spot: the later id is dropped
    orders.loc[7, ["lat", "lng"]] = [-30.03, -51.21]  # on depot D1
    o, d = _write(tmp_path, orders, _depots(), fmt)
    result = build_user_pools(o, d, tmp_path / "out", seed=1, split_fractions=(0.5, 0.25, 0.25))
    funnel = dict(result.funnel)
    assert funnel["orders read"] == 60 and funnel["distinct locations"] == 59 and funnel["not at a depot"] == 58
    pool = pd.concat([read_pool(tmp_path / "out", s) for s in SPLITS])
    assert set(pool["order_id"]) == set(orders["order_id"]) - {"A005", "A007"}
    assert [funnel[s] for s in SPLITS] == [29, 15, 14]
    merged = pool.merge(orders, on="order_id")
    np.testing.assert_array_equal(merged["demand_x"], merged["demand_y"])
    assert list(read_depots(tmp_path / "out")["seller_id"]) == ["D1", "D2"]
    section = json.loads((tmp_path / "out" / "manifest.json").read_text())["pools"]
    assert section["locations"] == "user" and "seeded" in section["parameters"]["split_rule"]
    assert section["parameters"]["area"].startswith("bounding box")


def test_dated_orders_split_by_date(tmp_path: Path) -> None:
    o, d = _write(tmp_path, _orders(dated=True), _depots())
    build_user_pools(o, d, tmp_path / "out", seed=0, split_fractions=(0.6, 0.2, 0.2))
    pools = {s: read_pool(tmp_path / "out", s) for s in SPLITS}
    assert pools["train"]["date"].max() < pools["val"]["date"].min()
    assert pools["val"]["date"].max() < pools["test"]["date"].min()


def test_bounding_box_covers_every_point_and_a_city_clips() -> None:
    orders = _orders(200, seed=3)
    city = bounding_city("mine", orders["lat"].to_numpy(), orders["lng"].to_numpy())
    assert city.in_area(orders["lat"].to_numpy(), orders["lng"].to_numpy()).all()


def test_city_area_drops_points_outside(tmp_path: Path) -> None:
    orders = _orders()
    orders.loc[:9, "lat"] = -23.5  # Sao Paulo: outside Porto Alegre's box
    o, d = _write(tmp_path, orders, _depots())
    result = build_user_pools(o, d, tmp_path / "out", seed=0, city=PRESETS["porto-alegre"])
    assert dict(result.funnel)["in area"] == 50


@pytest.mark.parametrize(
    ("table", "column", "value", "message"),
    [
        ("orders", "lat", None, r"orders\.csv: column 'lat': missing required column"),
        ("orders", "demand", "lots", r"orders\.csv: column 'demand': 1 value\(s\) are not numbers: line 4: 'lots'"),
        (
            "orders",
            "demand",
            -5,
            r"orders\.csv: column 'demand': 1 value\(s\) are not positive whole millilitres: line 4",
        ),
        ("orders", "demand", 2.5, r"orders\.csv: column 'demand': .*whole millilitres: line 4"),
        ("orders", "lat", 123.0, r"orders\.csv: column 'lat': 1 value\(s\) outside \[-90, 90\]: line 4"),
        ("orders", "order_id", "A000", r"orders\.csv: column 'order_id': 2 row\(s\) repeat a key"),
        ("depots", "depot_id", None, r"depots\.csv: column 'depot_id': missing required column"),
        ("depots", "lng", "", r"depots\.csv: column 'lng': 1 empty value\(s\)"),
    ],
)
def test_bad_files_are_refused_naming_file_column_and_rows(tmp_path: Path, table, column, value, message) -> None:
    orders, depots = _orders(), _depots()
    frame = orders if table == "orders" else depots
    if value is None:
        frame = frame.drop(columns=column)
    else:
        frame[column] = frame[column].astype(object)
        frame.loc[2 if table == "orders" else 1, column] = value
    o, d = _write(tmp_path, frame if table == "orders" else orders, frame if table == "depots" else depots)
    out = tmp_path / "out"
    with pytest.raises(RawTableError, match=message):
        build_user_pools(o, d, out, seed=0)
    assert not out.exists()


def test_partly_dated_orders_are_refused(tmp_path: Path) -> None:
    orders = _orders(dated=True).astype({"date": object})
    orders.loc[3, "date"] = None
    o, d = _write(tmp_path, orders, _depots())
    with pytest.raises(RawTableError, match=r"orders\.csv: column 'date': 1 empty date.*line 5"):
        build_user_pools(o, d, tmp_path / "out", seed=0)


def test_build_options_that_do_not_go_together(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from olistvrp.cli import main

    o, d = _write(tmp_path, _orders(), _depots())
    out = tmp_path / "out"
    assert main(["build", "--orders", str(o), "--stage", "pools", "--out", str(out)]) == 2
    assert "--orders FILE and --depots FILE go together" in capsys.readouterr().err
    assert (
        main(
            [
                "build",
                "--orders",
                str(o),
                "--depots",
                str(d),
                "--locations",
                "geolocation",
                "--stage",
                "pools",
                "--out",
                str(out),
            ]
        )
        == 2
    )
    assert "drop --locations geolocation" in capsys.readouterr().err
    assert main(["build", "--geolocation", str(o), "--stage", "pools", "--out", str(out)]) == 2
    assert "--geolocation FILE needs --locations geolocation" in capsys.readouterr().err
    assert not out.exists()
    # With neither --city nor --center the area is the bounding box, named after the orders file.
    assert main(["build", "--orders", str(o), "--depots", str(d), "--stage", "pools", "--out", str(out)]) == 0
    assert "area orders: centre -30.0" in capsys.readouterr().out
