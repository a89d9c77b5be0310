"""Named OSM extracts (osrm/extracts.json): find, download, verify, clip.

A name resolves to a local copy under $OLISTVRP_DATA when the table has one
and it is there, else to a download into `<cache>/osm/`. Downloads stream
into `<file>.part`, resume from it with an HTTP Range request, and are moved
into place only after the sha256 (when pinned) matches. Big regional extracts
are clipped to the city box with pyosmium before OSRM sees them.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlparse

import requests
from tqdm import tqdm

from olistvrp.io import atomic_path, sha256_file
from olistvrp.paths import cache_dir, data_root
from olistvrp.roads import RoadsError

TABLE = Path(__file__).resolve().parents[2] / "osrm" / "extracts.json"


class DownloadError(RoadsError):
    pass


@dataclass(frozen=True)
class Extract:
    name: str
    bbox: tuple[float, float, float, float]  # min_lng, min_lat, max_lng, max_lat
    local: str | None = None
    url: str | None = None
    sha256: str | None = None
    clip: bool = False
    notes: str = ""


def load_table(path: Path = TABLE) -> dict[str, Extract]:
    try:
        raw = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"extracts table {path} not found") from None
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not valid JSON ({error})") from None
    table = {}
    for name, entry in raw.items():
        if name.startswith("_"):
            continue
        try:
            bbox = tuple(float(v) for v in entry["bbox"])
            if len(bbox) != 4 or not (bbox[0] < bbox[2] and bbox[1] < bbox[3]):
                raise ValueError("bbox must be [min_lng, min_lat, max_lng, max_lat]")
            if not entry.get("local") and not entry.get("url"):
                raise ValueError("needs 'local' or 'url'")
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f"{path}: entry {name!r}: {error}") from None
        table[name] = Extract(name, bbox, entry.get("local"), entry.get("url"), entry.get("sha256"),
                              bool(entry.get("clip", False)), entry.get("notes", ""))
    return table


def get_extract(name: str, path: Path = TABLE) -> Extract:
    table = load_table(path)
    if name not in table:
        raise ValueError(f"unknown OSM extract {name!r}: {path} has {sorted(table)}; or pass --osm FILE.osm.pbf")
    return table[name]


# --- download -----------------------------------------------------------------


def download(url: str, dest: str | os.PathLike, sha256: str | None = None, timeout: tuple[float, float] = (5.0, 60.0),
             chunk: int = 1 << 16, progress: bool = True, session: requests.Session | None = None) -> Path:
    """Stream `url` to `dest`, resuming a previous `dest.part`; verify `sha256` when given.

    No retry on a failed connection: offline, it fails at once, naming the host.
    """
    dest = Path(dest)
    if dest.exists():
        if sha256 is None or sha256_file(dest) == sha256:
            return dest
        raise DownloadError(f"{dest} exists but its sha256 is not {sha256}: delete it to download again")
    dest.parent.mkdir(parents=True, exist_ok=True)
    part = dest.with_name(dest.name + ".part")
    offset = part.stat().st_size if part.exists() else 0
    headers = {"Range": f"bytes={offset}-"} if offset else {}
    http = session or requests.Session()
    host = urlparse(url).netloc or url
    try:
        response = http.get(url, stream=True, timeout=timeout, headers=headers)
    except requests.ConnectionError as error:
        raise DownloadError(f"cannot reach {host} to download {url} (offline? {type(error).__name__}); "
                            f"put the file at {dest} by hand or pass --osm FILE") from None
    except requests.Timeout:
        raise DownloadError(f"{host} did not answer within {timeout[0]} s for {url} (offline?)") from None
    with response:
        if response.status_code == 416 and offset:  # nothing left to fetch: the part is complete
            pass
        elif response.status_code == 206 and offset:
            _stream(response, part, "ab", offset, chunk, progress, url)
        elif response.status_code == 200:
            _stream(response, part, "wb", 0, chunk, progress, url)  # server ignored Range: start over
        else:
            raise DownloadError(f"{url}: HTTP {response.status_code} {response.reason}")
    if sha256 is not None:
        actual = sha256_file(part)
        if actual != sha256:
            part.unlink()
            raise DownloadError(f"{url}: sha256 {actual} does not match the expected {sha256}; the partial file was deleted")
    os.replace(part, dest)
    return dest


def _stream(response: requests.Response, part: Path, mode: str, offset: int, chunk: int, progress: bool, url: str) -> None:
    length = response.headers.get("Content-Length")
    total = offset + int(length) if length and length.isdigit() else None
    bar = tqdm(total=total, initial=offset, unit="B", unit_scale=True, desc=part.name, file=sys.stderr, disable=not progress)
    try:
        with open(part, mode) as handle:
            for block in response.iter_content(chunk_size=chunk):
                handle.write(block)
                bar.update(len(block))
            handle.flush()
            os.fsync(handle.fileno())
    except (requests.RequestException, OSError) as error:
        raise DownloadError(f"download of {url} broke off after {part.stat().st_size:,} bytes ({type(error).__name__}); "
                            f"{part} is kept and a rerun resumes from it") from None
    finally:
        bar.close()
    if total is not None and part.stat().st_size < total:
        raise DownloadError(f"download of {url} ended early at {part.stat().st_size:,} of {total:,} bytes; "
                            f"{part} is kept and a rerun resumes from it")


# --- clipping -----------------------------------------------------------------


def clip_pbf(src: str | os.PathLike, bbox: tuple[float, float, float, float], dest: str | os.PathLike) -> Path:
    """Ways with at least one node in `bbox`, all their nodes, and relations among them.

    Whole ways are kept (not cut at the box edge) so that roads leaving the
    box stay routable to their end; written atomically.
    """
    import osmium  # optional dependency (extra `osm`)

    src, dest = Path(src), Path(dest)
    min_lng, min_lat, max_lng, max_lat = bbox
    # Plain Python sets and lists: IdTracker.add_references / contains_any_references
    # are ~20x slower per object in pyosmium 4.3.
    inside: set[int] = set()
    for node in osmium.FileProcessor(str(src), osmium.osm.NODE):
        loc = node.location
        if loc.valid() and min_lng <= loc.lon <= max_lng and min_lat <= loc.lat <= max_lat:
            inside.add(node.id)
    keep = osmium.IdTracker()
    kept_ways: set[int] = set()
    for way in osmium.FileProcessor(str(src), osmium.osm.WAY):
        refs = [ref.ref for ref in way.nodes]
        if any(ref in inside for ref in refs):
            kept_ways.add(way.id)
            keep.add_way(way.id)
            for ref in refs:
                keep.add_node(ref)
    for relation in osmium.FileProcessor(str(src), osmium.osm.RELATION):
        if any(m.type == "w" and m.ref in kept_ways for m in relation.members):
            keep.add_relation(relation.id)
    with atomic_path(dest) as tmp:
        # The temporary name ends in .tmp: name the format explicitly.
        writer = osmium.SimpleWriter(osmium.io.File(str(tmp), "pbf"), overwrite=True)
        try:
            for obj in osmium.FileProcessor(str(src)).with_filter(keep.id_filter()):
                writer.add(obj)
        finally:
            writer.close()
    return dest


# --- resolution ---------------------------------------------------------------


def resolve(name: str, cache: Path | None = None, data: Path | None = None, progress: bool = True,
            table_path: Path = TABLE) -> Path:
    """The pbf to prepare for a named extract: local copy, else download; clipped when the table says so."""
    extract = get_extract(name, table_path)
    data = data if data is not None else data_root()
    cache = cache or cache_dir()
    source: Path | None = None
    if extract.local and data is not None and (data / extract.local).exists():
        source = data / extract.local
        if extract.sha256 and sha256_file(source) != extract.sha256:
            raise ValueError(f"{source}: sha256 differs from the one in {table_path} for {name!r} (another version of the extract?)")
    elif extract.url:
        filename = Path(urlparse(extract.url).path).name or f"{name}.osm.pbf"
        source = download(extract.url, cache / "osm" / filename, extract.sha256, progress=progress)
    else:
        where = f"$OLISTVRP_DATA/{extract.local}" if data is None else str(data / extract.local)
        raise FileNotFoundError(f"OSM extract {name!r} is only available locally, at {where}, which is missing")
    if not extract.clip:
        return source
    box = "_".join(f"{v:.4f}" for v in extract.bbox)
    clipped = cache / "osm" / f"{name}-clip-{sha256_file(source)[:12]}-{box}.osm.pbf"
    if not clipped.exists():
        print(f"clipping {source.name} to {extract.bbox} -> {clipped.name}", file=sys.stderr)
        clip_pbf(source, extract.bbox, clipped)
    return clipped
