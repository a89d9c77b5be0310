"""Named OSM extracts (olistvrp/roads/extracts.json): find, download, verify, clip.

A name resolves to a local copy under $OLISTVRP_DATA when the table has one
and it is there, else to a download into `<cache>/osm/` (olistvrp.etl.download:
streamed into `<file>.part`, resumed with an HTTP Range request, moved into
place only after the sha256, when pinned, matches). Big regional extracts
are clipped to the city box with pyosmium before OSRM sees them.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlparse

from olistvrp.core.io import atomic_path, sha256_file
from olistvrp.core.paths import SAMPLE_DIR, cache_dir, data_root
from olistvrp.roads import RoadsError

# The table of named extracts is package data, beside this module.
TABLE = Path(__file__).resolve().parent / "extracts.json"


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
        table[name] = Extract(
            name,
            bbox,
            entry.get("local"),
            entry.get("url"),
            entry.get("sha256"),
            bool(entry.get("clip", False)),
            entry.get("notes", ""),
        )
    return table


def get_extract(name: str, path: Path = TABLE) -> Extract:
    table = load_table(path)
    if name not in table:
        raise ValueError(f"unknown OSM extract {name!r}: {path} has {sorted(table)}; or pass --osm FILE.osm.pbf")
    return table[name]


# --- download -----------------------------------------------------------------


def fetch(url: str, dest: Path, sha256: str | None, progress: bool = True) -> Path:
    """olistvrp.etl.download.download (streamed, resumable, checksummed), with the road tooling's error type.

    Offline it fails at once (5 s connect timeout, no retry) and says what to do instead.
    """
    from olistvrp.etl import download as dl

    try:
        return dl.download(url, dest, sha256, progress=progress)
    except dl.DownloadError as error:
        hint = (
            f"; offline? put the file at {dest} by hand or pass --osm FILE.osm.pbf"
            if str(error).startswith("cannot reach")
            else ""
        )
        raise DownloadError(f"OSM extract download failed: {error}{hint}") from None


# --- clipping -----------------------------------------------------------------


ROUTING_KEYS = ("highway", "route")  # what OSRM's car profile reads from ways (route=ferry)


def clip_pbf(src: str | os.PathLike, bbox: tuple[float, float, float, float], dest: str | os.PathLike) -> Path:
    """Ways tagged highway / route with at least one node in `bbox`, all their nodes
    (tags kept: barriers, signals), and the relations (turn restrictions) among them.

    Whole ways are kept, not cut at the box edge, so that roads leaving the box
    stay routable to their end. Node locations and tag filtering run inside
    libosmium; Python sees only the routing ways. Written atomically.
    """
    import osmium  # optional dependency (extra `osm`)

    src, dest = Path(src), Path(dest)
    min_lng, min_lat, max_lng, max_lat = bbox

    def inside(node) -> bool:
        loc = node.location
        return loc.valid() and min_lng <= loc.lon <= max_lng and min_lat <= loc.lat <= max_lat

    ways = (
        osmium.FileProcessor(str(src), osmium.osm.NODE | osmium.osm.WAY)
        .with_locations()
        .with_filter(osmium.filter.EntityFilter(osmium.osm.WAY))
        .with_filter(osmium.filter.KeyFilter(*ROUTING_KEYS))
    )
    with atomic_path(dest) as tmp:
        # The temporary name ends in .tmp: name the format explicitly.
        writer = osmium.BackReferenceWriter(
            osmium.io.File(str(tmp), "pbf"), ref_src=str(src), overwrite=True, remove_tags=False
        )
        try:
            kept: set[int] = set()
            for way in ways:
                if any(inside(node) for node in way.nodes):
                    kept.add(way.id)
                    writer.add_way(way)
            for relation in osmium.FileProcessor(str(src), osmium.osm.RELATION):
                if any(m.type == "w" and m.ref in kept for m in relation.members):
                    writer.add_relation(relation)
        finally:
            writer.close()  # adds the referenced nodes, in order
    return dest


# --- resolution ---------------------------------------------------------------


def resolve(
    name: str, cache: Path | None = None, data: Path | None = None, progress: bool = True, table_path: Path = TABLE
) -> Path:
    """The pbf to prepare for a named extract: local copy, else download; clipped when the table says so."""
    extract = get_extract(name, table_path)
    data = data if data is not None else data_root()
    cache = cache or cache_dir()
    source: Path | None = None
    if extract.local and data is None and (SAMPLE_DIR / extract.local).exists():
        # No data folder at all: the embedded sample's copy (olistvrp/sample_data), said so.
        data = SAMPLE_DIR
        print(
            f"OSM extract {name!r}: $OLISTVRP_DATA is not set, using the embedded sample's copy "
            f"{SAMPLE_DIR / extract.local}",
            file=sys.stderr,
        )
    if extract.local and data is not None and (data / extract.local).exists():
        source = data / extract.local
        if extract.sha256 and sha256_file(source) != extract.sha256:
            raise ValueError(
                f"{source}: sha256 differs from the one in {table_path} for {name!r} (another version of the extract?)"
            )
    elif extract.url:
        filename = Path(urlparse(extract.url).path).name or f"{name}.osm.pbf"
        source = fetch(extract.url, cache / "osm" / filename, extract.sha256, progress=progress)
    else:
        where = f"$OLISTVRP_DATA/{extract.local}" if data is None else str(data / extract.local)
        raise FileNotFoundError(f"OSM extract {name!r} is only available locally, at {where}, which is missing")
    if not extract.clip:
        return source
    box = "_".join(f"{v:.4f}" for v in extract.bbox)
    # A pinned sha256 has been verified by now (above, or by the download): no second pass over the file.
    digest = extract.sha256 or sha256_file(source)
    clipped = cache / "osm" / f"{name}-clip-{digest[:12]}-{box}.osm.pbf"
    if not clipped.exists():
        print(f"clipping {source.name} to {extract.bbox} -> {clipped.name}", file=sys.stderr)
        clip_pbf(source, extract.bbox, clipped)
    return clipped
