"""The `matrices` stage on pool files of real Olist points, against a real osrm-routed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from olistvrp.roads import osrm
from olistvrp.roads.matrices import NODE_COLUMNS, SPLITS, build_matrices, unroutable_drops
from olistvrp.roads.table import OsrmUnavailable, TableClient, full_matrix, round_half_up

from .conftest import write_pools

pytestmark = [pytest.mark.osrm, pytest.mark.realdata]

SIZES = {"train": (30, 5), "val": (12, 3), "test": (12, 2)}


@pytest.fixture(scope="module")
def built(tmp_path_factory, geo_points, server: osrm.OsrmServer):
    folder = write_pools(tmp_path_factory.mktemp("ds"), geo_points, SIZES)
    result = build_matrices(folder, "osrm", server=server, tile_size=16, progress=False)
    return folder, result


def test_files_follow_the_contract(built, server: osrm.OsrmServer) -> None:
    folder, result = built
    for split in SPLITS:
        nodes = pd.read_parquet(folder / f"nodes-{split}.parquet")
        cost = np.load(folder / f"cost-{split}.npy", mmap_mode="r")
        metres = np.load(folder / f"metres-{split}.npy", mmap_mode="r")
        assert list(nodes.columns) == list(NODE_COLUMNS)
        assert isinstance(cost, np.memmap) and cost.dtype == np.int32 and metres.dtype == np.int32
        assert cost.shape == metres.shape == (len(nodes), len(nodes))
        kinds = nodes["kind"].tolist()
        assert kinds == sorted(kinds, key=lambda k: k != "customer")  # customers first, then depots
        assert (nodes.loc[nodes.kind == "depot", "demand"] == 0).all() and (
            nodes.loc[nodes.kind == "customer", "demand"] > 0
        ).all()
        assert (nodes["snap_m"] <= 200).all() and (nodes["snap_m"] >= 0).all()
        assert np.all(np.diag(cost) == 0) and (cost >= 0).all()
        pool = pd.read_parquet(folder / f"pool-{split}.parquet")
        kept = nodes.loc[nodes.kind == "customer", "id"].tolist()
        assert kept == [i for i in pool["order_id"] if i in set(kept)]  # pool order kept


def test_far_points_are_dropped_and_counted(built) -> None:
    folder, result = built
    manifest = json.loads((folder / "manifest.json").read_text())["matrices"]
    assert manifest["complete"] is True and manifest["metric"] == "osrm" and manifest["cost_unit"] == "s"
    assert manifest["server"]["pbf_sha256"] == "5cb72c6df5428ca0b90d0646f9e9ebc32b6ac6b189b53f8afc7a239abfe4d2ef"
    assert manifest["server"]["algorithm"] == "mld" and "half up" in manifest["rounding"]
    for split, (n_in, n_out) in SIZES.items():
        funnel = dict(map(tuple, manifest["splits"][split]["funnel"]))
        nodes = pd.read_parquet(folder / f"nodes-{split}.parquet")
        dropped = pd.read_parquet(folder / f"dropped-{split}.parquet")
        assert funnel["customers in pool"] == n_in + n_out
        off = dropped[dropped.reason.str.startswith("off-network")]
        assert (off["snap_m"] > 200).all()
        # Every point outside the extract is dropped; nothing is lost: kept + dropped = all.
        assert set(f"{split}-{i:04d}" for i in range(n_in, n_in + n_out)) <= set(off["id"])
        assert len(nodes) + len(dropped) == n_in + n_out + 6
        assert funnel["customers within 200 m of a road"] == n_in + n_out - (off.kind == "customer").sum()
        assert funnel["nodes in the matrix"] == len(nodes)
        assert funnel["depots within 200 m of a road"] == 4  # two of the six depots are outside
        counts = manifest["splits"][split]["dropped"]
        assert counts["off-network"] == {"customer": int((off.kind == "customer").sum()), "depot": 2}
        assert counts["unroutable"] == {"customer": 0, "depot": 0}


def test_costs_are_the_servers_rounded_durations(built, server: osrm.OsrmServer) -> None:
    folder, _ = built
    nodes = pd.read_parquet(folder / "nodes-val.parquet")
    cost = np.load(folder / "cost-val.npy")
    metres = np.load(folder / "metres-val.npy")
    with TableClient(server.url) as client:
        direct = full_matrix(client, nodes[["lng", "lat"]].to_numpy(), tile=1000, progress=False)
        np.testing.assert_array_equal(cost, round_half_up(direct.durations).astype(np.int32))
        np.testing.assert_array_equal(metres, round_half_up(direct.distances).astype(np.int32))
        duration, _ = client.route_duration(tuple(nodes.iloc[0][["lng", "lat"]]), tuple(nodes.iloc[-1][["lng", "lat"]]))
    assert cost[0, -1] == round_half_up(duration)
    assert not np.array_equal(cost, cost.T)


def test_same_inputs_give_identical_files(built, server: osrm.OsrmServer, tmp_path: Path, geo_points) -> None:
    folder, _ = built
    other = write_pools(tmp_path / "again", geo_points, SIZES)
    build_matrices(other, "osrm", server=server, tile_size=1000, progress=False)  # other tiling, same result
    for split in SPLITS:
        for name in (f"nodes-{split}.parquet", f"cost-{split}.npy", f"metres-{split}.npy", f"dropped-{split}.parquet"):
            assert (other / name).read_bytes() == (folder / name).read_bytes(), name
    assert (other / "matrices.png").read_bytes() == (folder / "matrices.png").read_bytes()
    assert (folder / "matrices.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (other / ".matrix-tiles").exists()  # cleaned up once every split is stored


def test_a_killed_server_is_reported_and_the_rerun_resumes(
    prepared: osrm.Prepared, tmp_path: Path, geo_points, built
) -> None:
    folder = write_pools(tmp_path / "ds", geo_points, SIZES)
    victim = osrm.OsrmServer(prepared)
    victim.start()
    try:

        def kill_after_five(done: int, total: int) -> None:
            if done == 5:
                victim.process.kill()  # a real crash mid-build: SIGKILL, no goodbye

        with pytest.raises(OsrmUnavailable) as info:
            # One request at a time, so that exactly the 5 tiles finished before the kill are kept.
            build_matrices(
                folder, "osrm", server=victim, tile_size=5, progress=False, on_tile=kill_after_five, workers=1
            )
    finally:
        victim.stop()
    message = str(info.value)
    assert "split train" in message and "did not answer" in message and "exited with status" in message
    assert "5 finished tiles are kept" in message and "rerun the same command to resume" in message
    assert not (folder / "cost-train.npy").exists()
    # No split file was replaced yet, so the manifest was not touched (nor does it vouch for matrices).
    manifest = folder / "manifest.json"
    assert not manifest.exists() or json.loads(manifest.read_text()).get("matrices", {}).get("complete") is not True

    with osrm.OsrmServer(prepared) as fresh:
        result = build_matrices(folder, "osrm", server=fresh, tile_size=5, progress=False)
    train = result.splits[0]
    blocks = -(-len(pd.read_parquet(folder / "nodes-train.parquet")) // 5)  # no point was unroutable here
    assert (train.tiles_reused, train.tiles_computed) == (5, blocks * blocks - 5)
    reference, _ = built
    for split in SPLITS:
        assert (folder / f"cost-{split}.npy").read_bytes() == (reference / f"cost-{split}.npy").read_bytes()


def test_haversine_is_an_explicit_metric(tmp_path: Path, geo_points) -> None:
    folder = write_pools(tmp_path / "ds", geo_points, SIZES)
    (folder / "metres-train.npy").write_bytes(b"stale")
    result = build_matrices(folder, "haversine", progress=False)
    section = json.loads((folder / "manifest.json").read_text())["matrices"]
    assert section["metric"] == "haversine" and section["cost_unit"] == "m" and section["server"] is None
    assert result.section == section
    for split, (n_in, n_out) in SIZES.items():
        nodes = pd.read_parquet(folder / f"nodes-{split}.parquet")
        cost = np.load(folder / f"cost-{split}.npy")
        assert len(nodes) == n_in + n_out + 6 and (nodes.snap_m == 0).all()  # nothing dropped
        assert cost.dtype == np.int32 and np.array_equal(cost, cost.T)
        assert not (folder / f"metres-{split}.npy").exists()


def test_missing_inputs_and_options(tmp_path: Path, geo_points) -> None:
    with pytest.raises(FileNotFoundError, match=r"depots.parquet not found: run `olistvrp build --stage pools`"):
        build_matrices(tmp_path, "osrm")
    folder = write_pools(tmp_path / "ds", geo_points, SIZES)
    with pytest.raises(ValueError, match="needs an OSM extract"):
        build_matrices(folder, "osrm")
    with pytest.raises(ValueError, match="--metric must be one of"):
        build_matrices(folder, "manhattan")
    pool = pd.read_parquet(folder / "pool-val.parquet")
    pool.drop(columns=["lat"]).to_parquet(folder / "pool-val.parquet")
    with pytest.raises(ValueError, match=r"pool-val.parquet: missing columns \['lat'\]"):
        build_matrices(folder, "haversine")
    pool.assign(lat=np.where(np.arange(len(pool)) == 3, 95.0, pool["lat"])).to_parquet(folder / "pool-val.parquet")
    with pytest.raises(
        ValueError, match=r"pool-val.parquet: column 'lat' has invalid values at rows \[3\] \(first: 95.0\)"
    ):
        build_matrices(folder, "haversine")
    pool.assign(demand=np.where(np.arange(len(pool)) == 2, 0.5, pool["demand"])).to_parquet(folder / "pool-val.parquet")
    with pytest.raises(ValueError, match=r"column 'demand' must be non-negative integers .* rows \[2\]"):
        build_matrices(folder, "haversine")


def test_unroutable_policy_drops_the_worst_point_first() -> None:
    d = np.zeros((5, 5))
    d[3, :] = np.nan  # node 3 cannot leave
    d[:, 3] = np.nan
    d[1, 4] = np.nan  # one bad pair: drop one of its ends (the lower index on a tie)
    np.fill_diagonal(d, 0)
    assert unroutable_drops(d).tolist() == [1, 3]
    assert unroutable_drops(np.zeros((3, 3))).tolist() == []


def _two_islands(path: Path) -> Path:
    """A real PBF with two residential streets 4 km apart and no road between them."""
    import osmium
    from osmium.osm import mutable

    writer = osmium.SimpleWriter(str(path), overwrite=True)
    node_id, ways = 1, []
    for lon in (-46.640, -46.600):
        ids = []
        for i in range(6):
            writer.add_node(mutable.Node(id=node_id, location=(lon + i * 0.001, -23.55), version=1, tags={}))
            ids.append(node_id)
            node_id += 1
        ways.append(ids)
    for i, ids in enumerate(ways):
        writer.add_way(mutable.Way(id=i + 1, nodes=ids, version=1, tags={"highway": "residential"}))
    writer.close()
    return path


def test_unroutable_points_are_dropped_not_zeroed(tmp_path: Path, osrm_bins: Path) -> None:
    from olistvrp.etl.cities import PRESETS

    pbf = _two_islands(tmp_path / "islands.osm.pbf")
    city = PRESETS["sao-paulo"]
    west = [(-46.6395, -23.5501), (-46.6385, -23.5499), (-46.6370, -23.5501)]
    east = [(-46.5995, -23.5501), (-46.5980, -23.5499)]
    folder = tmp_path / "ds"
    folder.mkdir()
    for split in SPLITS:
        pts = np.array(west + east)
        x, y = city.to_local(pts[:, 1], pts[:, 0])
        pd.DataFrame(
            {
                "order_id": [f"{split}-{i}" for i in range(5)],
                "zip_prefix": "01000",
                "lat": pts[:, 1],
                "lng": pts[:, 0],
                "x": x,
                "y": y,
                "demand": np.full(5, 1000, dtype=np.int64),
                "date": pd.date_range("2017-03-01", periods=5),
            }
        ).to_parquet(folder / f"pool-{split}.parquet")
    x, y = city.to_local(np.array([-23.5500]), np.array([-46.6380]))
    pd.DataFrame(
        {"seller_id": ["s0"], "zip_prefix": "01000", "lat": [-23.5500], "lng": [-46.6380], "x": x, "y": y}
    ).to_parquet(folder / "depots.parquet")

    result = build_matrices(folder, "osrm", pbf=pbf, cache=tmp_path / "cache", progress=False)
    for split in SPLITS:
        nodes = pd.read_parquet(folder / f"nodes-{split}.parquet")
        cost = np.load(folder / f"cost-{split}.npy")
        assert nodes["id"].tolist() == [f"{split}-0", f"{split}-1", f"{split}-2", "s0"]  # the east street is gone
        assert (cost[~np.eye(4, dtype=bool)] > 0).all()  # no unroutable pair became 0
        dropped = pd.read_parquet(folder / f"dropped-{split}.parquet")
        assert dropped["id"].tolist() == [f"{split}-3", f"{split}-4"]
        assert dropped["reason"].str.startswith("unroutable").all()
        assert result.section["splits"][split]["dropped"]["unroutable"] == {"customer": 2, "depot": 0}
        funnel = dict(map(tuple, result.section["splits"][split]["funnel"]))
        assert funnel["customers routable to and from all others"] == 3
    assert result.section["server"]["pbf"] == "islands.osm.pbf"


def test_a_failed_extract_check_leaves_good_matrices_trusted(tmp_path: Path, geo_points) -> None:
    from olistvrp.instances.sampling import PoolSampler
    from olistvrp.roads import RoadsError

    folder = write_pools(tmp_path / "ds", geo_points, SIZES)
    build_matrices(folder, "haversine", progress=False)
    before = {p.name: p.read_bytes() for p in folder.glob("cost-*.npy")}
    corrupt = tmp_path / "corrupt.osm.pbf"
    corrupt.write_bytes(b"\x00\x00\x00\x0dnot a pbf at all")
    for pbf in (tmp_path / "missing.osm.pbf", corrupt):
        with pytest.raises((FileNotFoundError, RoadsError)):
            build_matrices(folder, "osrm", pbf=pbf, progress=False)
        assert json.loads((folder / "manifest.json").read_text())["matrices"]["complete"] is True
        assert {p.name: p.read_bytes() for p in folder.glob("cost-*.npy")} == before
        PoolSampler.from_dataset(folder, "test")  # the instances stage still accepts the dataset
