"""Extract table, download (against a real local HTTP server), clipping with pyosmium."""

from __future__ import annotations

import hashlib
import http.server
import json
import threading
from pathlib import Path

import numpy as np
import pytest

from olistvrp.roads import extracts
from olistvrp.roads.osrm import free_port


class _RangeHandler(http.server.BaseHTTPRequestHandler):
    """Serves files from `root`, honouring `Range: bytes=N-`; logs the Range headers it saw."""

    root: Path
    seen: list[str | None]
    cut_after: int | None = None  # send only this many bytes of a full answer, then hang up

    def do_GET(self) -> None:  # noqa: N802
        path = self.root / self.path.lstrip("/")
        self.seen.append(self.headers.get("Range"))
        if not path.is_file():
            self.send_error(404, "no such file")
            return
        data = path.read_bytes()
        start = 0
        if self.headers.get("Range"):
            start = int(self.headers["Range"].split("=")[1].rstrip("-"))
            if start >= len(data):
                self.send_response(416)
                self.end_headers()
                return
            self.send_response(206)
            self.send_header("Content-Range", f"bytes {start}-{len(data) - 1}/{len(data)}")
        else:
            self.send_response(200)
        body = data[start:]
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if self.cut_after is not None and not self.headers.get("Range"):
            body = body[: self.cut_after]
        self.wfile.write(body)

    def log_message(self, *args) -> None:
        pass


@pytest.fixture
def http_root(tmp_path: Path):
    root = tmp_path / "www"
    root.mkdir()
    handler = type("Handler", (_RangeHandler,), {"root": root, "seen": []})
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield root, f"http://127.0.0.1:{httpd.server_address[1]}", handler
    httpd.shutdown()
    httpd.server_close()


def _payload(size: int = 300_000) -> bytes:
    return np.random.default_rng(0).integers(0, 256, size, dtype=np.uint8).tobytes()


def test_download_checks_the_sha256(http_root, tmp_path: Path) -> None:
    root, url, handler = http_root
    data = _payload()
    (root / "x.osm.pbf").write_bytes(data)
    dest = extracts.download(f"{url}/x.osm.pbf", tmp_path / "dl" / "x.osm.pbf", hashlib.sha256(data).hexdigest(), progress=False)
    assert dest.read_bytes() == data
    assert handler.seen == [None]
    # Present and matching: nothing is fetched again.
    extracts.download(f"{url}/x.osm.pbf", dest, hashlib.sha256(data).hexdigest(), progress=False)
    assert handler.seen == [None]


def test_wrong_checksum_keeps_nothing(http_root, tmp_path: Path) -> None:
    root, url, _ = http_root
    (root / "x.osm.pbf").write_bytes(_payload())
    dest = tmp_path / "x.osm.pbf"
    with pytest.raises(extracts.DownloadError, match="does not match the expected " + "0" * 64):
        extracts.download(f"{url}/x.osm.pbf", dest, "0" * 64, progress=False)
    assert not dest.exists() and not (tmp_path / "x.osm.pbf.part").exists()


def test_a_broken_download_resumes_with_a_range_request(http_root, tmp_path: Path) -> None:
    root, url, handler = http_root
    data = _payload()
    (root / "x.osm.pbf").write_bytes(data)
    handler.cut_after = 100_000
    dest = tmp_path / "x.osm.pbf"
    with pytest.raises(extracts.DownloadError, match="rerun resumes"):
        extracts.download(f"{url}/x.osm.pbf", dest, hashlib.sha256(data).hexdigest(), progress=False)
    part = tmp_path / "x.osm.pbf.part"
    assert part.exists() and 0 < part.stat().st_size < len(data) and not dest.exists()
    kept = part.stat().st_size
    handler.cut_after = None
    extracts.download(f"{url}/x.osm.pbf", dest, hashlib.sha256(data).hexdigest(), progress=False)
    assert dest.read_bytes() == data
    assert handler.seen[-1] == f"bytes={kept}-"


def test_offline_fails_at_once_naming_the_host(tmp_path: Path) -> None:
    port = free_port()  # nothing listens: the connection is refused, as offline
    with pytest.raises(extracts.DownloadError, match=rf"cannot reach 127.0.0.1:{port} .*offline"):
        extracts.download(f"http://127.0.0.1:{port}/sudeste-latest.osm.pbf", tmp_path / "s.osm.pbf", progress=False)
    assert not list(tmp_path.iterdir())


def test_http_errors_are_named(http_root, tmp_path: Path) -> None:
    _, url, _ = http_root
    with pytest.raises(extracts.DownloadError, match="HTTP 404"):
        extracts.download(f"{url}/missing.osm.pbf", tmp_path / "m.osm.pbf", progress=False)


def test_table_entries_are_valid() -> None:
    table = extracts.load_table()
    assert {"sao-paulo-centro", "rio-de-janeiro", "sao-paulo", "porto-alegre"} <= set(table)
    from olistvrp.cities import PRESETS

    for city in PRESETS.values():
        assert city.extract in table, city.name
    for name in ("sao-paulo", "rio-de-janeiro"):
        assert table[name].url.startswith("https://download.geofabrik.de/") and table[name].clip


def test_bad_table_is_named(tmp_path: Path) -> None:
    path = tmp_path / "extracts.json"
    path.write_text(json.dumps({"x": {"url": "http://a/b.pbf", "bbox": [1, 2, 0, 3]}}))
    with pytest.raises(ValueError, match="entry 'x': bbox must be"):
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


@pytest.mark.realdata
def test_clip_keeps_whole_ways_touching_the_box(centro_pbf: Path, tmp_path: Path) -> None:
    import osmium

    box = (-46.65, -23.57, -46.62, -23.54)
    out = extracts.clip_pbf(centro_pbf, box, tmp_path / "a.osm.pbf")
    again = extracts.clip_pbf(centro_pbf, box, tmp_path / "b.osm.pbf")
    assert out.read_bytes() == again.read_bytes()  # deterministic

    def count(path: Path) -> tuple[int, int, dict[int, tuple[float, float]], list[list[int]]]:
        nodes, ways = {}, []
        for obj in osmium.FileProcessor(str(path)):
            if obj.type_str() == "n":
                nodes[obj.id] = (obj.location.lon, obj.location.lat)
            elif obj.type_str() == "w":
                ways.append([r.ref for r in obj.nodes])
        return len(nodes), len(ways), nodes, ways

    n_all, w_all, _, _ = count(centro_pbf)
    n_cut, w_cut, nodes, ways = count(out)
    assert 0 < n_cut < n_all and 0 < w_cut < w_all
    for refs in ways:
        assert all(r in nodes for r in refs)  # no dangling node references
        assert any(box[0] <= nodes[r][0] <= box[2] and box[1] <= nodes[r][1] <= box[3] for r in refs)


@pytest.mark.realdata
def test_named_download_is_clipped(http_root, centro_pbf: Path, tmp_path: Path) -> None:
    root, url, _ = http_root
    (root / "region.osm.pbf").write_bytes(centro_pbf.read_bytes())
    table = tmp_path / "extracts.json"
    sha = hashlib.sha256(centro_pbf.read_bytes()).hexdigest()
    table.write_text(json.dumps({"town": {"url": f"{url}/region.osm.pbf", "sha256": sha, "clip": True,
                                          "bbox": [-46.65, -23.57, -46.62, -23.54]}}))
    cache = tmp_path / "cache"
    clipped = extracts.resolve("town", cache=cache, data=None, progress=False, table_path=table)
    assert (cache / "osm" / "region.osm.pbf").exists()
    assert clipped.parent == cache / "osm" and "clip" in clipped.name
    assert 0 < clipped.stat().st_size < centro_pbf.stat().st_size
    assert extracts.resolve("town", cache=cache, data=None, progress=False, table_path=table) == clipped
