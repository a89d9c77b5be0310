from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from olistvrp.etl.cities import PRESETS
from olistvrp.etl.pools.geolocation import build_geolocation_pools, city_volumes, distinct_points
from olistvrp.etl.pools.orders import ZipIndex, read_depots, read_pool, seeded_splits
from olistvrp.etl.raw import RawTableError, read_raw
from olistvrp.etl.splits import SPLITS
from tests.olist_tables import make_tables, write_raw

SP = PRESETS["sao-paulo"]
FILES = ["pool-train.parquet", "pool-val.parquet", "pool-test.parquet", "depots.parquet"]


@pytest.fixture(scope="module")
def raw_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_raw(tmp_path_factory.mktemp("raw"))


@pytest.fixture(scope="module")
def extra(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An extra geolocation file: 30 new points near the centre, 5 repeats of the raw table's, as .csv.gz."""
    rng = np.random.default_rng(11)
    geo = make_tables()["geolocation"]
    new = pd.DataFrame(
        {
            "geolocation_zip_code_prefix": "1500",  # leading zero lost, as in Kaggle's CSVs
            "geolocation_lat": -23.53 + rng.normal(0, 0.02, 30),
            "geolocation_lng": -46.62 + rng.normal(0, 0.02, 30),
        }
    )
    frame = pd.concat([new, geo.iloc[:5, :3]], ignore_index=True)
    path = tmp_path_factory.mktemp("extra") / "more_geolocation.csv.gz"
    frame.to_csv(path, index=False, compression="gzip")
    return path


@pytest.fixture(scope="module")
def built(raw_dir: Path, extra: Path, tmp_path_factory: pytest.TempPathFactory):
    return build_geolocation_pools(
        raw_dir,
        tmp_path_factory.mktemp("out"),
        SP,
        seed=5,
        geolocation_files=[extra],
        split_fractions=(0.4, 0.3, 0.3),
        progress=False,
    )


def test_points_are_distinct_in_area_and_not_at_a_depot(built, raw_dir: Path, extra: Path) -> None:
    pool = pd.concat([read_pool(built.out_dir, s) for s in SPLITS], ignore_index=True)
    depots = read_depots(built.out_dir)
    assert not pool.duplicated(["lat", "lng"]).any()
    assert pool["order_id"].is_unique
    assert SP.in_area(pool["lat"].to_numpy(), pool["lng"].to_numpy()).all()
    assert not pool.merge(depots, on=["lat", "lng"]).shape[0]
    funnel = dict(built.funnel)
    raw_geo = make_tables()["geolocation"]
    assert funnel["geolocation rows read"] == len(raw_geo) + 35
    # The 5 repeated rows and the 3 Manaus rows do not count; the 30 new points do.
    inside = SP.in_area(raw_geo["geolocation_lat"].to_numpy(), raw_geo["geolocation_lng"].to_numpy())
    assert (
        funnel["distinct points"] == len(raw_geo[inside].drop_duplicates(["geolocation_lat", "geolocation_lng"])) + 30
    )
    assert funnel["not at a depot"] == len(pool) <= funnel["distinct points"]
    assert (pool["zip_prefix"] == "01500").sum() == 30
    assert pool["date"].isna().all()


def test_splits_follow_the_fractions_exactly(built) -> None:
    counts = np.array([dict(built.funnel)[s] for s in SPLITS])
    n = counts.sum()
    np.testing.assert_array_equal(counts, [round(0.4 * n), round(0.7 * n) - round(0.4 * n), n - round(0.7 * n)])


def test_demands_are_drawn_from_the_city_order_volumes(built, raw_dir: Path) -> None:
    raw = read_raw(raw_dir)
    rng = np.random.default_rng(np.random.SeedSequence(5).spawn(4)[0])
    volumes, _ = city_volumes(raw, ZipIndex.from_geolocation(raw.geolocation), SP, rng)
    pool = pd.concat([read_pool(built.out_dir, s) for s in SPLITS])
    assert set(pool["demand"]) <= set(volumes)
    assert pool["demand"].nunique() > 5  # a draw, not one value
    assert built.volumes == volumes.size


def test_manifest_says_geolocation_points_and_the_demand_rule(built, extra: Path) -> None:
    section = json.loads((built.out_dir / "manifest.json").read_text())["pools"]
    assert section["locations"] == "geolocation"
    assert "not orders" in section["locations_note"]
    assert "real orders with items" in section["parameters"]["demand_draw"]
    assert extra.name in section["inputs"]
    assert section["funnel"][-3:] == [[s, dict(built.funnel)[s]] for s in SPLITS]


def test_same_seed_same_bytes_other_seed_other_demands(
    raw_dir: Path, extra: Path, built, tmp_path_factory: pytest.TempPathFactory
) -> None:
    again = build_geolocation_pools(
        raw_dir,
        tmp_path_factory.mktemp("again"),
        SP,
        seed=5,
        geolocation_files=[extra],
        split_fractions=(0.4, 0.3, 0.3),
        progress=False,
    )
    for name in [*FILES, "manifest.json"]:
        assert (built.out_dir / name).read_bytes() == (again.out_dir / name).read_bytes(), name
    other = build_geolocation_pools(
        raw_dir,
        tmp_path_factory.mktemp("other"),
        SP,
        seed=6,
        geolocation_files=[extra],
        split_fractions=(0.4, 0.3, 0.3),
        progress=False,
    )
    a = pd.concat([read_pool(built.out_dir, s).assign(split=s) for s in SPLITS])
    b = pd.concat([read_pool(other.out_dir, s).assign(split=s) for s in SPLITS])
    common = a.merge(b, on="order_id")
    assert len(common) > 0.8 * len(a)  # mostly the same points (depots move with the seed)
    assert (common["split_x"] != common["split_y"]).mean() > 0.3
    assert (common["demand_x"] != common["demand_y"]).mean() > 0.3


def test_ids_do_not_depend_on_row_order() -> None:
    geo = make_tables()["geolocation"].rename(columns=str)
    geo["geolocation_zip_code_prefix"] = geo["geolocation_zip_code_prefix"].str.zfill(5)
    a, _ = distinct_points([geo], SP)
    b, _ = distinct_points([geo.sample(frac=1.0, random_state=3)], SP)
    pd.testing.assert_frame_equal(a, b)


def test_bad_extra_file_names_it_and_writes_nothing(raw_dir: Path, tmp_path: Path) -> None:
    bad = tmp_path / "geo.csv"
    pd.DataFrame({"geolocation_zip_code_prefix": ["01000"], "geolocation_lat": [-23.5]}).to_csv(bad, index=False)
    out = tmp_path / "out"
    with pytest.raises(RawTableError, match=r"geo\.csv: column 'geolocation_lng'"):
        build_geolocation_pools(raw_dir, out, SP, seed=0, geolocation_files=[bad], progress=False)
    bad.write_text(
        "geolocation_zip_code_prefix,geolocation_lat,geolocation_lng\n01000,-23.5,-46.6\n01000,north,-46.6\n"
    )
    with pytest.raises(RawTableError, match=r"geo\.csv: column 'geolocation_lat'.*line 3: 'north'"):
        build_geolocation_pools(raw_dir, out, SP, seed=0, geolocation_files=[bad], progress=False)
    with pytest.raises(FileNotFoundError, match="nowhere.csv"):
        build_geolocation_pools(raw_dir, out, SP, seed=0, geolocation_files=[tmp_path / "nowhere.csv"], progress=False)
    assert not out.exists()


def test_seeded_splits() -> None:
    part = seeded_splits(10, (0.5, 0.3, 0.2), np.random.default_rng(0))
    np.testing.assert_array_equal(np.bincount(part), [5, 3, 2])
    assert not np.array_equal(part, seeded_splits(10, (0.5, 0.3, 0.2), np.random.default_rng(1)))
    with pytest.raises(ValueError, match="split fractions"):
        seeded_splits(10, (0.5, 0.5), np.random.default_rng(0))


@pytest.mark.realdata
def test_real_sample_funnel(olist_dir: Path, data_root: Path, tmp_path: Path) -> None:
    extra = data_root / "olist-full-partial" / "olist_geolocation_first_per_zip_prefix.csv.gz"
    result = build_geolocation_pools(
        olist_dir, tmp_path, SP, seed=0, geolocation_files=[extra], split_fractions=(0.4, 0.3, 0.3), progress=False
    )
    funnel = dict(result.funnel)
    assert funnel["distinct points"] > 10_000  # the 100 km box; the centro extract keeps a few hundred
    assert result.volumes > 1000
    pool = pd.concat([read_pool(tmp_path, s) for s in SPLITS])
    # Real volumes: the mean clipped order is ~16 L in the reference.
    assert 8_000 < pool["demand"].mean() < 30_000
