"""Extract table, download of a named extract (against a real local HTTP server), clipping with pyosmium."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from olistvrp.core.paths import SAMPLE_DIR
from olistvrp.roads import extracts
from tests.local_http import Behaviour, closed_port, serve


def _table(
    tmp_path: Path,
    url: str,
    sha: str | None,
    clip: bool = False,
    bbox: tuple[float, ...] = (-46.65, -23.57, -46.62, -23.54),
) -> Path:
    path = tmp_path / "extracts.json"
    path.write_text(json.dumps({"town": {"url": url, "sha256": sha, "clip": clip, "bbox": list(bbox)}}))
    return path


def _payload(size: int = 300_000) -> bytes:
    return np.random.default_rng(0).integers(0, 256, size, dtype=np.uint8).tobytes()


def test_named_download_checks_the_sha256(tmp_path: Path) -> None:
    data = _payload()
    state = Behaviour(files={"/x.osm.pbf": data})
    with serve(state) as url:
        table = _table(tmp_path, f"{url}/x.osm.pbf", hashlib.sha256(data).hexdigest())
        path = extracts.resolve("town", cache=tmp_path / "c", data=None, progress=False, table_path=table)
        assert path == tmp_path / "c" / "osm" / "x.osm.pbf" and path.read_bytes() == data
        # Present and matching: nothing is fetched again.
        extracts.resolve("town", cache=tmp_path / "c", data=None, progress=False, table_path=table)
    assert state.requests == [("/x.osm.pbf", None)]


def test_wrong_checksum_keeps_nothing(tmp_path: Path) -> None:
    with serve(Behaviour(files={"/x.osm.pbf": _payload()})) as url:
        table = _table(tmp_path, f"{url}/x.osm.pbf", "0" * 64)
        with pytest.raises(extracts.DownloadError, match="sha256 mismatch: expected " + "0" * 64):
            extracts.resolve("town", cache=tmp_path / "c", data=None, progress=False, table_path=table)
    assert not list((tmp_path / "c" / "osm").iterdir())


def test_a_broken_download_resumes_with_a_range_request(tmp_path: Path) -> None:
    data = _payload()
    state = Behaviour(files={"/x.osm.pbf": data}, cut_after=100_000)
    with serve(state) as url:
        table = _table(tmp_path, f"{url}/x.osm.pbf", hashlib.sha256(data).hexdigest())
        with pytest.raises(extracts.DownloadError, match="resume"):
            extracts.resolve("town", cache=tmp_path / "c", data=None, progress=False, table_path=table)
        part = tmp_path / "c" / "osm" / "x.osm.pbf.part"
        kept = part.stat().st_size
        assert 0 < kept < len(data)
        path = extracts.resolve("town", cache=tmp_path / "c", data=None, progress=False, table_path=table)
    assert path.read_bytes() == data
    assert state.requests[-1] == ("/x.osm.pbf", f"bytes={kept}-")


def test_offline_fails_at_once_saying_what_to_do(tmp_path: Path) -> None:
    port = closed_port()  # nothing listens: refused at once, as offline
    table = _table(tmp_path, f"http://127.0.0.1:{port}/sudeste-latest.osm.pbf", None, clip=True)
    with pytest.raises(
        extracts.DownloadError, match=rf"cannot reach http://127.0.0.1:{port}/.*offline\? put the file at"
    ):
        extracts.resolve("town", cache=tmp_path / "c", data=None, progress=False, table_path=table)


def test_http_errors_are_named(tmp_path: Path) -> None:
    with serve(Behaviour()) as url:
        table = _table(tmp_path, f"{url}/missing.osm.pbf", None)
        with pytest.raises(extracts.DownloadError, match="HTTP 404"):
            extracts.resolve("town", cache=tmp_path / "c", data=None, progress=False, table_path=table)


def test_table_entries_are_valid() -> None:
    table = extracts.load_table()
    assert {"sao-paulo-centro", "rio-de-janeiro", "sao-paulo", "porto-alegre"} <= set(table)
    from olistvrp.etl.cities import PRESETS

    for city in PRESETS.values():
        assert city.extract in table, city.name
    for name in ("sao-paulo", "rio-de-janeiro"):
        assert table[name].url.startswith("https://download.geofabrik.de/") and table[name].clip
        # The clip box covers the preset's 100 km box.
        box = PRESETS["sao-paulo" if name == "sao-paulo" else "rio"].bbox()
        got = table[name].bbox
        assert got[0] <= box[0] and got[1] <= box[1] and got[2] >= box[2] and got[3] >= box[3]


def test_bad_table_is_named(tmp_path: Path) -> None:
    path = tmp_path / "extracts.json"
    path.write_text(json.dumps({"x": {"url": "http://a/b.pbf", "bbox": [1, 2, 0, 3]}}))
    with pytest.raises(ValueError, match="entry 'x': bbox must be"):
        extracts.load_table(path)
    path.write_text("{not json")
    with pytest.raises(ValueError, match="extracts.json: not valid JSON"):
        extracts.load_table(path)
    with pytest.raises(ValueError, match="unknown OSM extract 'nope'"):
        extracts.get_extract("nope")


@pytest.mark.realdata
def test_local_extract_resolves_with_its_checksum(data_root: Path, tmp_path: Path) -> None:
    path = extracts.resolve("sao-paulo-centro", cache=tmp_path, data=data_root, progress=False)
    assert path == data_root / "osm" / "sao-paulo-centro.osm.pbf"


def test_local_only_extract_missing(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="only available locally"):
        extracts.resolve("sao-paulo-centro", cache=tmp_path, data=tmp_path, progress=False)


def test_without_a_data_folder_the_embedded_sample_copy_is_used_and_said(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.delenv("OLISTVRP_DATA", raising=False)
    path = extracts.resolve("sao-paulo-centro", cache=tmp_path, progress=False)  # its sha256 is checked too
    assert path == SAMPLE_DIR / "osm" / "sao-paulo-centro.osm.pbf"
    assert "using the embedded sample's copy" in capsys.readouterr().err
    with pytest.raises(FileNotFoundError, match="only available locally"):
        extracts.resolve("porto-alegre", cache=tmp_path, progress=False)  # not in the sample


@pytest.mark.realdata
def test_clip_keeps_whole_routing_ways_touching_the_box(centro_pbf: Path, tmp_path: Path) -> None:
    import osmium

    box = (-46.65, -23.57, -46.62, -23.54)
    out = extracts.clip_pbf(centro_pbf, box, tmp_path / "a.osm.pbf")
    again = extracts.clip_pbf(centro_pbf, box, tmp_path / "b.osm.pbf")
    assert out.read_bytes() == again.read_bytes()  # deterministic

    def read(path: Path):
        nodes, ways, node_tags = {}, {}, {}
        for obj in osmium.FileProcessor(str(path)):
            if obj.type_str() == "n":
                nodes[obj.id] = (obj.location.lon, obj.location.lat)
                node_tags[obj.id] = dict(obj.tags)
            elif obj.type_str() == "w":
                routing = any(key in obj.tags for key in extracts.ROUTING_KEYS)
                ways[obj.id] = ([r.ref for r in obj.nodes], routing)
        return nodes, ways, node_tags

    def touches(refs, nodes) -> bool:
        return any(box[0] <= nodes[r][0] <= box[2] and box[1] <= nodes[r][1] <= box[3] for r in refs)

    all_nodes, all_ways, all_tags = read(centro_pbf)
    nodes, ways, tags = read(out)
    assert 0 < len(nodes) < len(all_nodes) and 0 < len(ways) < len(all_ways)
    for refs, routing in ways.values():
        assert routing and touches(refs, nodes)
        assert all(r in nodes for r in refs)  # reference-complete
    expected = {i for i, (refs, routing) in all_ways.items() if routing and touches(refs, all_nodes)}
    assert set(ways) == expected  # whole ways, none missing
    assert all(tags[i] == all_tags[i] for i in nodes)  # node tags (signals, barriers) kept


@pytest.mark.realdata
@pytest.mark.osrm
def test_named_download_is_clipped_and_prepares(centro_pbf: Path, tmp_path: Path, osrm_bins: Path) -> None:
    data = centro_pbf.read_bytes()
    with serve(Behaviour(files={"/region.osm.pbf": data})) as url:
        table = _table(tmp_path, f"{url}/region.osm.pbf", hashlib.sha256(data).hexdigest(), clip=True)
        cache = tmp_path / "cache"
        clipped = extracts.resolve("town", cache=cache, data=None, progress=False, table_path=table)
    assert (cache / "osm" / "region.osm.pbf").exists()
    assert clipped.parent == cache / "osm" and "clip" in clipped.name
    assert 0 < clipped.stat().st_size < len(data)
    # Cached: no server needed the second time.
    assert extracts.resolve("town", cache=cache, data=None, progress=False, table_path=table) == clipped
    # OSRM takes the clipped file and routes inside the box.
    from olistvrp.roads.osrm import OsrmServer, prepare
    from olistvrp.roads.table import TableClient

    with OsrmServer(prepare(clipped, cache=cache)) as server, TableClient(server.url) as client:
        block = client.table(np.array([[-46.64, -23.56], [-46.63, -23.55]]))
    assert block.durations[0, 1] > 0 and block.source_snap_m.max() < 200
