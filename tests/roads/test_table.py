"""The Table client against a real osrm-routed: agreement with Route, tiling, snapping, retries."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from olistvrp.roads import osrm
from olistvrp.roads.table import OsrmRequestError, OsrmUnavailable, TableClient, full_matrix, round_half_up, to_int32

pytestmark = [pytest.mark.osrm, pytest.mark.realdata]


@pytest.fixture(scope="module")
def client(server: osrm.OsrmServer):
    with TableClient(server.url) as c:
        yield c


@pytest.fixture(scope="module")
def points(geo_points) -> np.ndarray:
    return geo_points["inside"][:60]


@pytest.fixture(scope="module")
def single(client: TableClient, points: np.ndarray):
    return full_matrix(client, points, tile=1000, progress=False)


def test_entries_agree_with_route_queries(client: TableClient, points: np.ndarray, single) -> None:
    rng = np.random.default_rng(3)
    pairs = [tuple(rng.choice(len(points), 2, replace=False)) for _ in range(25)]
    for i, j in pairs:
        duration, distance = client.route_duration(tuple(points[i]), tuple(points[j]))
        assert round_half_up(single.durations[i, j]) == round_half_up(duration), (i, j)
        assert round_half_up(single.distances[i, j]) == round_half_up(distance), (i, j)
    assert np.all(np.diag(single.durations) == 0)


def test_durations_are_asymmetric(single) -> None:
    d = single.durations
    assert not np.isnan(d).any()
    spread = np.abs(d - d.T).mean() / d.mean()
    assert spread > 0.02  # one-way streets: anchors.md measured 0.14 on random points
    assert (np.abs(d - d.T) > 10).sum() > len(d)


def test_tiled_equals_single_request(client: TableClient, points: np.ndarray, single, tmp_path: Path) -> None:
    tiled = full_matrix(client, points, tile=7, tile_dir=tmp_path, progress=False)
    assert tiled.tiles_total == 9 * 9 and tiled.tiles_computed == 81
    np.testing.assert_array_equal(tiled.durations, single.durations)
    np.testing.assert_array_equal(tiled.distances, single.distances)
    np.testing.assert_array_equal(tiled.snap_m, single.snap_m)


def test_stored_tiles_are_reused(client: TableClient, points: np.ndarray, single, tmp_path: Path) -> None:
    first = full_matrix(client, points[:30], tile=10, tile_dir=tmp_path, progress=False)
    assert (first.tiles_computed, first.tiles_reused) == (9, 0)
    again = full_matrix(client, points[:30], tile=10, tile_dir=tmp_path, progress=False)
    assert (again.tiles_computed, again.tiles_reused) == (0, 9)
    np.testing.assert_array_equal(again.durations, first.durations)
    # Other points never pick up those tiles.
    other = full_matrix(client, points[1:31], tile=10, tile_dir=tmp_path, progress=False)
    assert other.tiles_reused == 0
    np.testing.assert_array_equal(other.durations, single.durations[1:31, 1:31])


def test_snapping_distances_separate_far_points(client: TableClient, geo_points) -> None:
    near = client.snap_distances(geo_points["inside"][:40])
    far = client.snap_distances(geo_points["outside"][:10], chunk=4)
    assert np.median(near) < 50 and far.min() > 1000
    # The k x 1 snap requests give the same numbers as the full Table request.
    table = full_matrix(client, geo_points["inside"][:40], tile=1000, progress=False)
    np.testing.assert_allclose(near, table.snap_m)


def test_rounding_is_half_up() -> None:
    assert round_half_up(np.array([12.5, 12.4, 12.6, 0.0, 0.5, 259.7])).tolist() == [13, 12, 13, 0, 1, 260]
    assert to_int32(np.array([[0.0, 1.5], [2.4, 0.0]]), "x").dtype == np.int32


def test_unroutable_values_are_never_written_as_numbers() -> None:
    with pytest.raises(ValueError, match=r"unroutable pairs \[\[0, 1\]\]"):
        to_int32(np.array([[0.0, np.nan], [3.0, 0.0]]), "durations")


def test_dead_server_is_reported_after_retries() -> None:
    port = osrm.free_port()  # nothing listens there
    client = TableClient(f"http://127.0.0.1:{port}", retries=2, backoff_s=0.01)
    with pytest.raises(OsrmUnavailable, match=rf"127.0.0.1:{port} did not answer after 3 tries \(ConnectionError"):
        client.table(np.array([[-46.63, -23.55], [-46.64, -23.56]]))


def test_server_error_codes_are_passed_on(client: TableClient) -> None:
    with pytest.raises(OsrmRequestError, match="InvalidQuery|InvalidValue|InvalidUrl|InvalidOptions"):
        client._get("/table/v1/driving/-46.63,-23.55", {"sources": "5"})


def test_too_big_tiles_are_explained(prepared: osrm.Prepared, points: np.ndarray) -> None:
    with osrm.OsrmServer(prepared, max_table_size=10) as small, TableClient(small.url) as client:
        with pytest.raises(OsrmRequestError, match=r"TooBig.*lower --tile-size"):
            full_matrix(client, points[:30], tile=20, progress=False)
        tiled = full_matrix(client, points[:30], tile=10, progress=False)  # fits: 10 x 10 per request
    assert not np.isnan(tiled.durations).any()


def test_a_damaged_tile_is_said_and_recomputed(client: TableClient, points: np.ndarray, tmp_path: Path, capsys) -> None:
    first = full_matrix(client, points[:20], tile=10, tile_dir=tmp_path, progress=False)
    (tile,) = [p for p in tmp_path.rglob("tile-0-1.npy")]
    tile.write_bytes(tile.read_bytes()[:60])  # truncated, as a full disk leaves it
    (snap,) = [p for p in tmp_path.rglob("snap-1.npy")]
    snap.write_bytes(b"\x93NUMPY garbage")
    again = full_matrix(client, points[:20], tile=10, tile_dir=tmp_path, progress=False)
    err = capsys.readouterr().err
    assert "tile-0-1.npy or snap-0.npy is damaged" in err and "snap-1.npy is damaged" in err
    assert (again.tiles_computed, again.tiles_reused) == (2, 2)  # tile-1-0 rewrites snap-1 for tile-1-1
    np.testing.assert_array_equal(again.durations, first.durations)
    np.testing.assert_array_equal(again.snap_m, first.snap_m)


def test_snap_distances_do_not_depend_on_the_chunk(client: TableClient, geo_points) -> None:
    # Far points (outside the extract) are where OSRM's snap depends on the destinations asked with them.
    pts = np.concatenate([geo_points["inside"][:10], geo_points["outside"][:30]])
    whole = client.snap_distances(pts, chunk=len(pts))
    for chunk in (1, 3, 7):
        np.testing.assert_array_equal(client.snap_distances(pts, chunk=chunk), whole)


# FlatBuffers answers (the client's default) against JSON ones, on the same server and points.


@pytest.fixture(scope="module")
def json_client(server: osrm.OsrmServer):
    with TableClient(server.url, output="json") as c:
        yield c


def _same_blocks(a, b) -> None:
    for field in ("durations", "distances", "source_snap_m", "destination_snap_m"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def test_flatbuffers_blocks_are_the_json_blocks_bit_for_bit(client, json_client, geo_points) -> None:
    # Inside points and far ones (snapped kilometres away), square and rectangular blocks. A block
    # is checked with JSON exactly when JSON has a 0 s, 0 m pair off the diagonal or a null.
    pts = np.concatenate([geo_points["inside"][:40], geo_points["outside"][:15]])
    blocks = ((pts, None), (pts[:20], pts[20:]), (pts[30:], pts[:7]), (pts[:1], None), (pts[:40], None))
    for sources, destinations in blocks:
        before = client.null_checks
        fb = client.table(sources, destinations)
        js = json_client.table(sources, destinations)
        _same_blocks(fb, js)
        unsure = np.isnan(js.durations) | ((js.durations == 0) & (js.distances == 0))
        if destinations is None and len(sources) > 1:
            np.fill_diagonal(unsure, False)
        assert client.null_checks - before == int(unsure.any())
    assert client.output == "flatbuffers" and client.json_fallbacks == 0 and json_client.null_checks == 0


def test_a_zero_that_may_be_unroutable_is_checked_with_json(client, json_client, geo_points) -> None:
    # The same point twice: 0 s and 0 m between them, which FlatBuffers also sends for "no route".
    pts = np.concatenate([geo_points["inside"][:5], geo_points["inside"][:1]])
    before = client.null_checks, client.json_fallbacks
    fb = client.table(pts)
    assert (client.null_checks, client.json_fallbacks) == (before[0] + 1, before[1])
    _same_blocks(fb, json_client.table(pts))
    assert fb.durations[0, 5] == 0 and not np.isnan(fb.durations).any()


def test_concurrent_tiles_give_the_same_matrix_and_files(client, points, single, tmp_path: Path) -> None:
    one = full_matrix(client, points[:45], tile=10, tile_dir=tmp_path / "one", progress=False)
    many = full_matrix(client, points[:45], tile=10, tile_dir=tmp_path / "many", progress=False, workers=3)
    for field in ("durations", "distances", "snap_m"):
        np.testing.assert_array_equal(getattr(many, field), getattr(one, field))
    np.testing.assert_array_equal(one.durations, single.durations[:45, :45])
    files = sorted(p.relative_to(tmp_path / "one") for p in (tmp_path / "one").rglob("*.npy"))
    assert len(files) == 25 + 5
    for name in files:
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "many" / name).read_bytes(), name
    with pytest.raises(ValueError, match="workers must be >= 1"):
        full_matrix(client, points[:5], workers=0)


def test_a_foreign_flatbuffers_answer_is_refused() -> None:
    from olistvrp.roads.fbresult import FlatBuffersError, parse_table

    with pytest.raises(FlatBuffersError):
        parse_table(b"\x00\x01not a flatbuffer")
    with pytest.raises(ValueError, match="output must be one of"):
        TableClient("http://127.0.0.1:1", output="xml")
