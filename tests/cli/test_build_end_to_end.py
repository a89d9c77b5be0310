"""`olistvrp build` from the real Olist sample to instance files, one command (pools -> matrices -> instances)."""

import numpy as np
import pandas as pd
import pytest

import olistvrp
from olistvrp.cli import main


def _check(out, sizes, counts, cost_unit):
    for split, n in counts.items():
        pool_ids = set(pd.read_parquet(out / f"pool-{split}.parquet")["order_id"])
        depot_ids = set(pd.read_parquet(out / "depots.parquet")["seller_id"])
        for size in sizes:
            insts = olistvrp.load(out / f"instances-{split}-n{size}.npz")
            assert len(insts) == n
            for inst in insts:
                ids = inst.provenance["customer_ids"]
                assert len(set(ids)) == size - 1 and set(ids) <= pool_ids
                assert inst.provenance["depot_id"] in depot_ids
                assert inst.cost_unit == cost_unit and inst.split == split and inst.city == "sao-paulo"
                assert inst.demand.max() <= inst.capacity and inst.fleet >= inst.fleet_lower_bound
                assert np.all(np.diag(inst.cost) == 0)


@pytest.mark.realdata
@pytest.mark.osrm
@pytest.mark.slow
def test_centro_extract_builds_size_20_with_osrm(olist_dir, centro_pbf, tmp_path):
    from olistvrp.roads import osrm

    osrm.install(quiet=True)  # a no-op after `make setup`; the build prepares the graph in the user cache
    out = tmp_path / "sp"
    # About 90 orders of the sample snap onto the centro extract: even splits leave ~30 per split.
    code = main(
        [
            "build",
            "--city",
            "sao-paulo",
            "--raw-dir",
            str(olist_dir),
            "--osm",
            str(centro_pbf),
            "--split-fractions",
            "0.34,0.33,0.33",
            "--sizes",
            "20",
            "--n-train",
            "3",
            "--n-val",
            "2",
            "--n-test",
            "3",
            "--seed",
            "0",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    _check(out, [20], {"train": 3, "val": 2, "test": 3}, "s")


@pytest.mark.realdata
@pytest.mark.slow
def test_haversine_box_builds_sizes_100_and_200(olist_dir, tmp_path):
    out = tmp_path / "sp"
    code = main(
        [
            "build",
            "--city",
            "sao-paulo",
            "--raw-dir",
            str(olist_dir),
            "--metric",
            "haversine",
            "--sizes",
            "100,200",
            "--n-train",
            "2",
            "--n-val",
            "2",
            "--n-test",
            "2",
            "--seed",
            "0",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    _check(out, [100, 200], {"train": 2, "val": 2, "test": 2}, "m")


def _no_location_twice(insts) -> None:
    for inst in insts:
        assert len(set(zip(inst.lat.tolist(), inst.lng.tolist(), strict=False))) == inst.size, inst.name


def _costs_match_route_queries(insts, pbf, pairs_per_instance: int = 15) -> int:
    """Sampled instance costs against direct OSRM Route queries on a fresh osrm-routed; returns pairs checked."""
    from olistvrp.roads import osrm
    from olistvrp.roads.flying import round_half_up
    from olistvrp.roads.table import TableClient

    rng = np.random.default_rng(0)
    checked = 0
    with osrm.OsrmServer(osrm.prepare(pbf, progress=False)) as server, TableClient(server.url) as client:
        for inst in insts:
            for a, b in rng.integers(0, inst.size, size=(pairs_per_instance, 2)):
                if a == b:
                    continue
                seconds, _ = client.route_duration((inst.lng[a], inst.lat[a]), (inst.lng[b], inst.lat[b]))
                # Table and Route give the same 0.1 s durations; the matrix rounds them half up.
                assert abs(int(round_half_up(np.array([seconds]))[0]) - int(inst.cost[a, b])) <= 1, (inst.name, a, b)
                checked += 1
    return checked


@pytest.mark.realdata
@pytest.mark.osrm
@pytest.mark.slow
def test_centro_geolocation_pool_builds_size_200_matching_route_queries(olist_dir, data_root, centro_pbf, tmp_path):
    from olistvrp.roads import osrm

    osrm.install(quiet=True)
    out = tmp_path / "sp-geo"
    extra = data_root / "olist-full-partial" / "olist_geolocation_first_per_zip_prefix.csv.gz"
    code = main(
        [
            "build",
            "--city",
            "sao-paulo",
            "--locations",
            "geolocation",
            "--raw-dir",
            str(olist_dir),
            "--geolocation",
            str(extra),
            "--osm",
            str(centro_pbf),
            "--split-fractions",
            "0.4,0.3,0.3",
            "--sizes",
            "200",
            "--n-train",
            "2",
            "--n-val",
            "2",
            "--n-test",
            "2",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    _check(out, [200], {"train": 2, "val": 2, "test": 2}, "s")
    insts = [i for s in ("train", "val", "test") for i in olistvrp.load(out / f"instances-{s}-n200.npz")]
    _no_location_twice(insts)
    assert all(i.size == 200 for i in insts)
    assert _costs_match_route_queries(insts, centro_pbf) > 80


def _user_files(olist_dir, folder, n: int = 400):
    """A user's orders: `n` real addresses in the dense part of the centro extract, own ids and demands."""
    geo = pd.read_csv(olist_dir / "olist_geolocation_dataset.csv")
    lat, lng = geo["geolocation_lat"], geo["geolocation_lng"]
    dense = geo[(lng > -46.671) & (lng < -46.597) & (lat > -23.587) & (lat < -23.517)]
    dense = dense.drop_duplicates(["geolocation_lat", "geolocation_lng"]).sort_values(
        ["geolocation_lat", "geolocation_lng"]
    )
    rng = np.random.default_rng(1)
    picked = dense.iloc[rng.permutation(len(dense))[: n + 3]]
    orders = pd.DataFrame(
        {
            "order_id": [f"shop-{k:05d}" for k in range(n)],
            "lat": picked["geolocation_lat"].to_numpy()[:n],
            "lng": picked["geolocation_lng"].to_numpy()[:n],
            "demand": rng.integers(200, 40_000, n),
        }
    )
    depots = pd.DataFrame(
        {
            "depot_id": ["hub-a", "hub-b", "hub-c"],
            "lat": picked["geolocation_lat"].to_numpy()[n:],
            "lng": picked["geolocation_lng"].to_numpy()[n:],
        }
    )
    folder.mkdir()
    orders.to_csv(folder / "orders.csv", index=False)
    depots.to_parquet(folder / "depots.parquet", index=False)
    return orders, folder / "orders.csv", folder / "depots.parquet"


@pytest.mark.realdata
@pytest.mark.osrm
@pytest.mark.slow
def test_user_orders_become_size_50_osrm_instances_in_one_command(olist_dir, centro_pbf, tmp_path, capsys):
    from olistvrp.roads import osrm

    osrm.install(quiet=True)
    orders, orders_csv, depots_pq = _user_files(olist_dir, tmp_path / "mine")
    out = tmp_path / "built"
    code = main(
        [
            "build",
            "--orders",
            str(orders_csv),
            "--depots",
            str(depots_pq),
            "--osm",
            str(centro_pbf),
            "--split-fractions",
            "0.5,0.25,0.25",
            "--sizes",
            "50",
            "--n-train",
            "3",
            "--n-val",
            "2",
            "--n-test",
            "2",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    ids = set(orders["order_id"])
    for split in ("train", "val", "test"):
        insts = olistvrp.load(out / f"instances-{split}-n50.npz")
        _no_location_twice(insts)
        for inst in insts:
            assert inst.size == 50 and inst.cost_unit == "s"
            assert set(inst.provenance["customer_ids"]) <= ids and inst.provenance["depot_id"].startswith("hub-")
            demand = orders.set_index("order_id").loc[inst.provenance["customer_ids"], "demand"].to_numpy()
            np.testing.assert_array_equal(inst.demand[1:], demand)
    capsys.readouterr()

    # The same file without `lat`: refused, naming file and column; nothing is written.
    orders.drop(columns="lat").to_csv(tmp_path / "mine" / "no_lat.csv", index=False)
    refused = tmp_path / "refused"
    assert (
        main(
            [
                "build",
                "--orders",
                str(tmp_path / "mine" / "no_lat.csv"),
                "--depots",
                str(depots_pq),
                "--osm",
                str(centro_pbf),
                "--sizes",
                "50",
                "--out",
                str(refused),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "no_lat.csv: column 'lat': missing required column" in err
    assert not refused.exists()
