from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from olistvrp.cli.stages import pools as stage
from olistvrp.etl.cities import PRESETS, City
from olistvrp.etl.pools.orders import (
    SPLITS,
    ZipIndex,
    assign_splits,
    build_pools,
    date_window,
    first_at_each_location,
    order_demands,
    read_depots,
    read_pool,
    split_cuts,
)
from olistvrp.etl.raw import RawTableError
from tests.olist_tables import FAR, UNLOCATED, corrupt, make_tables, write_raw

SP = PRESETS["sao-paulo"]
FILES = ("pool-train.parquet", "pool-val.parquet", "pool-test.parquet", "depots.parquet")


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def raw_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_raw(tmp_path_factory.mktemp("raw"))


@pytest.fixture(scope="module")
def built(raw_dir: Path, tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("out")
    return build_pools(raw_dir, out, SP, seed=3, progress=False)


# ------------------------------------------------------------ demands


def _demand_inputs():
    orders = pd.DataFrame({"order_id": ["a", "b", "c", "d", "e", "f"]})
    products = pd.DataFrame(
        {
            "product_id": ["small", "big", "nodims", "flat", "frac"],
            "product_length_cm": [10.0, 100.0, np.nan, 0.0, 10.5],
            "product_height_cm": [10.0, 100.0, np.nan, 5.0, 1.0],
            "product_width_cm": [10.0, 20.0, np.nan, 5.0, 1.0],
        }
    )
    items = pd.DataFrame(
        {
            "order_id": ["a", "a", "b", "c", "d", "e"],  # f has no items
            "product_id": ["small", "small", "big", "nodims", "flat", "frac"],
        }
    )
    return orders, items, products


def test_demand_policies() -> None:
    orders, items, products = _demand_inputs()
    frame, stats = order_demands(orders, items, products)
    demand = dict(zip(frame["order_id"], frame["demand"], strict=False))
    assert demand["a"] == 2000  # two items of 10x10x10 cm3 = 2 L = 2000 mL
    assert demand["b"] == 100_000  # 200 L, clipped to 100 L
    known_items = np.array([1000, 1000, 200_000, 0, 10.5])
    assert demand["c"] == int(np.ceil(np.median(known_items)))  # the item median
    assert demand["d"] == 1  # zero volume raised to 1 mL: every customer demands something
    assert demand["e"] == 11  # 10.5 mL rounded up
    order_sums = np.array([2000, 200_000, np.median(known_items), 0, 10.5])
    assert demand["f"] == int(np.ceil(np.median(order_sums)))  # no items: the order median
    assert stats.items_without_dimensions == 1 and stats.orders_without_items == 1
    assert stats.clipped_high == 1 and stats.raised_to_one == 1
    assert frame["demand"].dtype == np.int64
    assert list(frame["order_id"]) == list(orders["order_id"])


def test_demand_drop_policy_and_bad_policy() -> None:
    orders, items, products = _demand_inputs()
    frame, _ = order_demands(orders, items, products, without_items="drop")
    assert list(frame["order_id"]) == ["a", "b", "c", "d", "e"]
    with pytest.raises(ValueError, match="policy must be one of"):
        order_demands(orders, items, products, without_items="zero")


# ------------------------------------------------------------ locations


def _geo(rng: np.random.Generator) -> pd.DataFrame:
    prefixes = np.repeat(["01000", "02000", "03000"], [1, 5, 50])
    return pd.DataFrame(
        {
            "geolocation_zip_code_prefix": prefixes,
            "geolocation_lat": rng.normal(-23.5, 0.1, prefixes.size),
            "geolocation_lng": rng.normal(-46.6, 0.1, prefixes.size),
        }
    )


def test_draw_stays_in_prefix_and_is_seeded() -> None:
    geo = _geo(np.random.default_rng(0))
    index = ZipIndex.from_geolocation(geo)
    query = pd.Series(["03000"] * 400 + ["02000"] * 50 + ["09999", "01000"])
    lat, lng, found = index.draw(query, np.random.default_rng(1))
    assert found.tolist() == [True] * 450 + [False, True]
    assert np.isnan(lat[450]) and np.isnan(lng[450])
    for prefix in ("01000", "02000", "03000"):
        rows = geo[geo["geolocation_zip_code_prefix"] == prefix]
        allowed = set(zip(rows["geolocation_lat"], rows["geolocation_lng"], strict=False))
        picked = set(zip(lat[query == prefix], lng[query == prefix], strict=False))
        assert picked <= allowed
    # With replacement and uniform: 400 draws from 50 rows reach most of them.
    assert len(set(lat[:400])) > 35
    again = index.draw(query, np.random.default_rng(1))
    np.testing.assert_array_equal(lat, again[0])
    other = index.draw(query, np.random.default_rng(2))
    assert not np.array_equal(lat[:450], other[0][:450])


def test_draw_ignores_geolocation_row_order() -> None:
    geo = _geo(np.random.default_rng(0))
    shuffled = geo.sample(frac=1.0, random_state=5).reset_index(drop=True)
    query = pd.Series(["03000", "02000"] * 30)
    a = ZipIndex.from_geolocation(geo).draw(query, np.random.default_rng(9))
    b = ZipIndex.from_geolocation(shuffled).draw(query, np.random.default_rng(9))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


@settings(max_examples=40, deadline=None)
@given(
    counts=st.lists(st.integers(1, 6), min_size=1, max_size=8),
    queries=st.lists(st.integers(0, 9), min_size=0, max_size=30),
    seed=st.integers(0, 2**32 - 1),
)
def test_draw_property(counts: list[int], queries: list[int], seed: int) -> None:
    # Prefixes 0..len(counts)-1 exist (with `counts` rows each); larger ones do not.
    prefixes = np.repeat([f"{k:05d}" for k in range(len(counts))], counts)
    rng = np.random.default_rng(seed)
    geo = pd.DataFrame(
        {
            "geolocation_zip_code_prefix": prefixes,
            "geolocation_lat": rng.random(prefixes.size),
            "geolocation_lng": rng.random(prefixes.size),
        }
    )
    query = np.array([f"{q:05d}" for q in queries], dtype=object)
    lat, lng, found = ZipIndex.from_geolocation(geo).draw(query, np.random.default_rng(seed))
    assert found.tolist() == [q < len(counts) for q in queries]
    for q, a, b, ok in zip(queries, lat, lng, found, strict=False):
        if ok:
            rows = geo[geo["geolocation_zip_code_prefix"] == f"{q:05d}"]
            assert ((rows["geolocation_lat"] == a) & (rows["geolocation_lng"] == b)).any()
        else:
            assert np.isnan(a) and np.isnan(b)


@settings(max_examples=40, deadline=None)
@given(
    dims=st.lists(st.tuples(*[st.one_of(st.none(), st.floats(0, 500))] * 3), min_size=1, max_size=6),
    n_orders=st.integers(1, 8),
    seed=st.integers(0, 1000),
)
def test_demand_property(dims, n_orders: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    products = pd.DataFrame(
        [(f"p{k}", *[np.nan if v is None else v for v in d]) for k, d in enumerate(dims)],
        columns=["product_id", "product_length_cm", "product_height_cm", "product_width_cm"],
    )
    orders = pd.DataFrame({"order_id": [f"o{k}" for k in range(n_orders)]})
    n_items = int(rng.integers(1, 12))
    items = pd.DataFrame(
        {"order_id": rng.choice(orders["order_id"], n_items), "product_id": rng.choice(products["product_id"], n_items)}
    )
    known = products[["product_length_cm", "product_height_cm", "product_width_cm"]].notna().all(axis=1)
    if not products.loc[known, "product_id"].isin(items["product_id"]).any():
        with pytest.raises(ValueError, match="no item has product dimensions"):
            order_demands(orders, items, products)
        return
    frame, _ = order_demands(orders, items, products)
    assert frame["demand"].dtype == np.int64 and len(frame) == n_orders
    assert frame["demand"].between(1, 100_000).all()


# ------------------------------------------------------------ window, splits, dedupe


def test_date_window_is_half_open() -> None:
    dates = pd.to_datetime(["2017-02-14", "2017-02-15", "2018-08-08", "2018-08-09"]).to_numpy()
    # 2017-02-15 + 540 days = 2018-08-09
    assert date_window(dates, pd.Timestamp("2017-02-15"), 540).tolist() == [False, True, True, False]


def test_split_cuts_keep_dates_together() -> None:
    dates = pd.to_datetime(["2018-01-01"] * 5 + ["2018-01-02"] * 3 + ["2018-01-03"] * 2).to_numpy()
    d1, d2 = split_cuts(dates, (0.6, 0.2, 0.2))
    part = assign_splits(dates, d1, d2)
    for day in np.unique(dates):
        assert len(set(part[dates == day])) == 1
    assert (d1, d2) == (pd.Timestamp("2018-01-02"), pd.Timestamp("2018-01-03"))
    assert np.bincount(part).tolist() == [5, 3, 2]
    with pytest.raises(ValueError, match="summing to 1"):
        split_cuts(dates, (0.5, 0.2, 0.2))
    with pytest.raises(ValueError, match="three positive"):
        split_cuts(dates, (1.0, 0.0, 0.0))


def test_first_at_each_location() -> None:
    lat = np.array([1.0, 2.0, 1.0, 1.0, 2.0])
    lng = np.array([5.0, 5.0, 5.0, 6.0, 5.0])
    assert first_at_each_location(lat, lng).tolist() == [True, True, False, True, False]


# ------------------------------------------------------------ the stage


def test_outputs_follow_the_contract(built) -> None:
    out = built.out_dir
    total = 0
    for split in SPLITS:
        pool = read_pool(out, split)
        assert list(pool.columns) == ["order_id", "zip_prefix", "lat", "lng", "x", "y", "demand", "date"]
        assert pool["demand"].dtype == np.int64 and pool["date"].dtype == "datetime64[ns]"
        assert pool["lat"].dtype == np.float64 and pool["x"].dtype == np.float64
        assert pool["zip_prefix"].astype(str).str.fullmatch(r"\d{5}").all()
        assert (pool["demand"] >= 1).all() and (pool["demand"] <= 100_000).all()
        assert SP.in_area(pool["lat"].to_numpy(), pool["lng"].to_numpy()).all()
        x, y = SP.to_local(pool["lat"].to_numpy(), pool["lng"].to_numpy())
        np.testing.assert_allclose(pool["x"], x)
        np.testing.assert_allclose(pool["y"], y)
        keys = list(zip(pool["date"], pool["order_id"], strict=False))
        assert keys == sorted(keys)
        assert not set(pool["zip_prefix"]) & {UNLOCATED, FAR}
        total += len(pool)
    funnel = dict(built.funnel)
    assert total == funnel["deduplicated"]
    counts = [n for _, n in built.funnel[:6]]
    assert counts == sorted(counts, reverse=True)
    assert funnel["located"] == funnel["read"] - 4  # the 4 customers of the prefix without geolocation
    assert funnel["in area"] <= funnel["located"] - 4  # the 4 in Manaus
    train, val, test = (read_pool(out, s) for s in SPLITS)
    assert train["date"].max() < val["date"].min() and val["date"].max() < test["date"].min()
    depots = read_depots(out)
    assert list(depots.columns) == ["seller_id", "zip_prefix", "lat", "lng", "x", "y"]
    assert list(depots["seller_id"]) == sorted(depots["seller_id"])
    assert len(depots) == 9  # the Manaus seller is outside


def test_manifest(built, raw_dir: Path) -> None:
    manifest = json.loads((built.out_dir / "manifest.json").read_text())
    section = manifest["pools"]
    assert manifest["package_version"] == section["package_version"]
    assert section["inputs"] == {p.name: _sha(p) for p in sorted(raw_dir.iterdir())}
    assert section["funnel"] == [list(row) for row in built.funnel]
    assert [row[0] for row in section["funnel"]] == [
        "read",
        "with items or median",
        "located",
        "in area",
        "in window",
        "deduplicated",
        "train",
        "val",
        "test",
    ]
    assert section["parameters"]["seed"] == 3 and section["parameters"]["days"] == 540
    assert section["parameters"]["city"]["box_km"] == 100.0
    for name in FILES:
        assert section["outputs"][name]["sha256"] == _sha(built.out_dir / name)
    assert section["ranges"]["val"][0] == built.cuts[0]


def test_same_seed_same_bytes_other_seed_other_locations(
    raw_dir: Path, built, tmp_path: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    # Beside `built`: the manifest stores the raw folder relative to the dataset folder.
    again = build_pools(raw_dir, tmp_path_factory.mktemp("again"), SP, seed=3, progress=False)
    for name in [*FILES, "manifest.json"]:
        assert (built.out_dir / name).read_bytes() == (again.out_dir / name).read_bytes(), name
    other = build_pools(raw_dir, tmp_path / "other", SP, seed=4, progress=False)
    a = pd.concat([read_pool(built.out_dir, s) for s in SPLITS])
    b = pd.concat([read_pool(other.out_dir, s) for s in SPLITS])
    common = a.merge(b, on="order_id", suffixes=("_a", "_b"))
    assert len(common) > 20
    moved = (common["lat_a"] != common["lat_b"]) | (common["lng_a"] != common["lng_b"])
    assert moved.mean() > 0.5
    np.testing.assert_array_equal(common["demand_a"], common["demand_b"])  # demands do not depend on the seed


def test_input_row_order_does_not_matter(built, tmp_path: Path) -> None:
    tables = make_tables()
    shuffled = {name: frame.sample(frac=1.0, random_state=7).reset_index(drop=True) for name, frame in tables.items()}
    folder = write_raw(tmp_path / "shuffled", shuffled, kind="gz")
    result = build_pools(folder, tmp_path / "out", SP, seed=3, progress=False)
    for name in FILES:
        assert (built.out_dir / name).read_bytes() == (result.out_dir / name).read_bytes(), name


def test_bad_input_writes_nothing(tmp_path: Path) -> None:
    folder = write_raw(tmp_path / "raw")
    corrupt(folder, "items", 2, "product_id", "p99")
    out = tmp_path / "out"
    with pytest.raises(RawTableError, match=r"olist_order_items_dataset\.csv: column 'product_id'.*'p99'"):
        build_pools(folder, out, SP, seed=0, progress=False)
    assert not out.exists()


def test_empty_split_is_an_error_and_writes_nothing(raw_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=r"split\(s\) .*empty"):
        build_pools(raw_dir, out, SP, seed=0, split_dates=("2017-02-16", "2017-02-17"), progress=False)
    assert not out.exists()
    with pytest.raises(ValueError, match=r"no orders left for nowhere after the filters \(read 120, .*in area 0"):
        build_pools(raw_dir, out, City("nowhere", 10.0, 10.0), seed=0, progress=False)
    assert not out.exists()


def test_no_depot_in_area_is_an_error(tmp_path: Path) -> None:
    tables = make_tables()
    tables["sellers"]["seller_zip_code_prefix"] = FAR
    folder = write_raw(tmp_path / "raw", tables)
    with pytest.raises(ValueError, match="no seller lies in the area of sao-paulo"):
        build_pools(folder, tmp_path / "out", SP, seed=0, progress=False)
    assert not (tmp_path / "out").exists()


def test_bad_window_parameters(raw_dir: Path, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="--start: not a date"):
        build_pools(raw_dir, tmp_path, SP, seed=0, start="someday", progress=False)
    with pytest.raises(ValueError, match="--days must be positive"):
        build_pools(raw_dir, tmp_path, SP, seed=0, days=0, progress=False)
    assert not list(tmp_path.iterdir())


def test_explicit_split_dates(raw_dir: Path, tmp_path: Path) -> None:
    result = build_pools(raw_dir, tmp_path, SP, seed=0, split_dates=("2017-12-01", "2018-04-01"), progress=False)
    assert result.cuts == ("2017-12-01", "2018-04-01")
    assert read_pool(tmp_path, "train")["date"].max() < pd.Timestamp("2017-12-01")
    assert read_pool(tmp_path, "test")["date"].min() >= pd.Timestamp("2018-04-01")
    with pytest.raises(ValueError, match="D1 < D2"):
        build_pools(raw_dir, tmp_path, SP, seed=0, split_dates=("2018-04-01", "2017-12-01"), progress=False)
    with pytest.raises(ValueError, match="not dates"):
        build_pools(raw_dir, tmp_path, SP, seed=0, split_dates=("soon", "later"), progress=False)


def test_drop_policy_changes_the_funnel(raw_dir: Path, tmp_path: Path) -> None:
    result = build_pools(raw_dir, tmp_path, SP, seed=0, without_items="drop", progress=False)
    funnel = dict(result.funnel)
    assert funnel["with items"] == funnel["read"] - 10


def test_stage_prints_the_funnel(raw_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from olistvrp.cli import main

    assert (
        main(
            [
                "build",
                "--stage",
                "pools",
                "--city",
                "sao-paulo",
                "--raw-dir",
                str(raw_dir),
                "--out",
                str(tmp_path),
                "--split-fractions",
                "0.5,0.25,0.25",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    for step in (
        "read",
        "with items or median",
        "located",
        "in area",
        "in window",
        "deduplicated",
        "train",
        "val",
        "test",
        "depots in area",
    ):
        assert step in out
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["pools"]["parameters"]["split_fractions"] == [0.5, 0.25, 0.25]
    figure = (tmp_path / "pools.png").read_bytes()
    assert figure[:8] == b"\x89PNG\r\n\x1a\n" and len(figure) > 10_000


def test_stage_rejects_bad_fractions(raw_dir: Path) -> None:
    parser = argparse.ArgumentParser()
    stage.add_arguments(parser)
    with pytest.raises(SystemExit):
        parser.parse_args(["--split-fractions", "a,b,c"])


# ------------------------------------------------------------ the real sample


@pytest.mark.realdata
@pytest.mark.parametrize(
    ("city", "window", "depots"), [("sao-paulo", (1700, 2100), (300, 900)), ("rio", (700, 900), (40, 200))]
)
def test_real_sample_counts(olist_dir: Path, tmp_path: Path, city: str, window, depots) -> None:
    result = build_pools(olist_dir, tmp_path, PRESETS[city], seed=0, progress=False)
    funnel = dict(result.funnel)
    assert funnel["read"] == 8135
    assert window[0] <= funnel["in window"] <= window[1]
    assert 0.7 * funnel["in window"] <= funnel["deduplicated"] < funnel["in window"]
    assert depots[0] <= dict(result.depot_funnel)["depots in area"] <= depots[1]
    pools = pd.concat([read_pool(tmp_path, s) for s in SPLITS])
    assert pools["demand"].dtype == np.int64
    assert pools["demand"].between(1, 100_000).all()
    # The mean clipped order is ~16 L in the reference; the sample is close.
    assert 10_000 < pools["demand"].mean() < 25_000
    shares = np.array([funnel[s] for s in SPLITS]) / funnel["deduplicated"]
    np.testing.assert_allclose(shares, [0.6, 0.2, 0.2], atol=0.05)


@pytest.mark.realdata
def test_build_command_end_to_end(olist_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    # `olistvrp build` loads every stage's options; skip until the other stages exist.
    pytest.importorskip("olistvrp.cli.stages.matrices", reason="stage matrices not written yet")
    pytest.importorskip("olistvrp.cli.stages.instances", reason="stage instances not written yet")
    from olistvrp.cli import main

    argv = ["build", "--city", "sao-paulo", "--stage", "pools", "--raw-dir", str(olist_dir), "--out", str(tmp_path)]
    assert main(argv) == 0
    assert "in window" in capsys.readouterr().out
    assert all((tmp_path / name).exists() for name in FILES)
    # A user error comes back as exit status 2 with a message, not a traceback.
    assert main([*argv[:-4], "--raw-dir", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x")]) == 2
    assert "does not exist" in capsys.readouterr().err
