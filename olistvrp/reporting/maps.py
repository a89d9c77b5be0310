"""What the solution maps draw besides the routes: road geometry and the road network.

A route (depot, stops, depot, as (lng, lat)) is looked up in a JSON cache first,
then asked of an OSRM server when one is given; without either it has no
geometry and the map draws straight lines (and says so). The road network
under the routes comes from the local OSM extract that covers the instance.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from olistvrp.core.io import write_json_atomic

MAX_WAYPOINTS = 100  # per Route request; longer routes are asked in pieces


def _key(points: Sequence[tuple[float, float]]) -> str:
    return ";".join(f"{lng:.6f},{lat:.6f}" for lng, lat in points)


class RoadGeometry:
    """Polylines by route, from `cache` (a JSON file) and, for misses, `url` (osrm-routed)."""

    def __init__(self, cache: str | Path, url: str | None = None, profile: str = "driving") -> None:
        self.cache = Path(cache)
        self.url = url
        self.profile = profile
        self._client: Any = None  # a TableClient, made on the first miss (importing it costs requests)
        self._found: dict[str, list[list[float]]] = {}
        if self.cache.exists():
            try:
                self._found = dict(json.loads(self.cache.read_text()))
            except (ValueError, TypeError) as error:
                raise ValueError(f"{self.cache}: not a route-geometry cache ({error}); delete it to rebuild") from None
        self._dirty = False

    def route(self, points: Sequence[tuple[float, float]]) -> list[list[float]] | None:
        """[(lng, lat), ...] along the roads through `points` in order, or None when unknown."""
        key = _key(points)
        if key not in self._found:
            if self.url is None:
                return None
            self._found[key] = self._ask(points)
            self._dirty = True
        return self._found[key]

    def _ask(self, points: Sequence[tuple[float, float]]) -> list[list[float]]:
        from olistvrp.roads.table import TableClient

        if self._client is None:
            self._client = TableClient(self.url, profile=self.profile)
        line: list[list[float]] = []
        for start in range(0, len(points) - 1, MAX_WAYPOINTS - 1):
            piece = points[start : start + MAX_WAYPOINTS]
            payload = self._client._get(
                f"/route/v1/{self.profile}/{_key(piece)}",
                {"overview": "full", "geometries": "geojson", "steps": "false"},
            )
            coords = payload["routes"][0]["geometry"]["coordinates"]
            line.extend(coords if not line else coords[1:])
        return [[round(float(x), 6), round(float(y), 6)] for x, y in line]

    @property
    def fetched(self) -> bool:
        """Whether routes were asked of the server since the cache was read."""
        return self._dirty

    def save(self, path: str | Path | None = None) -> None:
        """Write the cache to `path` (default: where it was read) when something new was fetched."""
        if self._dirty:
            write_json_atomic(Path(path) if path is not None else self.cache, self._found)
            self._dirty = False
        if self._client is not None:
            self._client.close()
            self._client = None


# -- the road network under the solution maps ---------------------------------------------------

# Car roads (OSM `highway` values) drawn under the routes; paths, steps and the like are left out.
CAR_ROADS = frozenset(
    {
        "motorway",
        "trunk",
        "primary",
        "secondary",
        "tertiary",
        "unclassified",
        "residential",
        "living_street",
        "service",
        "motorway_link",
        "trunk_link",
        "primary_link",
        "secondary_link",
        "tertiary_link",
    }
)
EARTH_RADIUS_M = 6_371_000.0


def local_extract(lng: Sequence[float] | np.ndarray, lat: Sequence[float] | np.ndarray) -> Path | None:
    """The smallest named OSM extract (olistvrp/roads/extracts.json) on this machine whose box holds
    every point, or None. Only local copies count: a report never downloads."""
    from olistvrp.core.paths import SAMPLE_DIR, data_root
    from olistvrp.roads.extracts import load_table

    lo_x, hi_x, lo_y, hi_y = min(lng), max(lng), min(lat), max(lat)
    found = []
    for extract in load_table().values():
        x0, y0, x1, y1 = extract.bbox
        if not extract.local or not (x0 <= lo_x and hi_x <= x1 and y0 <= lo_y and hi_y <= y1):
            continue
        for folder in (data_root(), SAMPLE_DIR):
            if folder is not None and (folder / extract.local).is_file():
                found.append(((x1 - x0) * (y1 - y0), extract.name, folder / extract.local))
                break
    return min(found)[2] if found else None


def road_network(pbf: str | Path, bbox: tuple[float, float, float, float]) -> list[np.ndarray]:
    """The car roads of `pbf` that touch `bbox` (min_lng, min_lat, max_lng, max_lat), as (lng, lat) polylines.

    Read with pyosmium (the `osm` extra); ways with nodes missing from the extract are cut at the gap.
    """
    import osmium

    x0, y0, x1, y1 = bbox
    lines: list[np.ndarray] = []
    reader = osmium.FileProcessor(str(pbf)).with_locations().with_filter(osmium.filter.KeyFilter("highway"))
    for way in reader:
        if not way.is_way() or way.tags.get("highway") not in CAR_ROADS:
            continue
        piece: list[tuple[float, float]] = []
        for node in way.nodes:
            if node.location.valid():
                piece.append((node.location.lon, node.location.lat))
            elif len(piece) > 1:
                lines.append(np.asarray(piece))
                piece = []
            else:
                piece = []
        if len(piece) > 1:
            lines.append(np.asarray(piece))
    return [line for line in lines if _touches(line, x0, y0, x1, y1)]


def _touches(line: np.ndarray, x0: float, y0: float, x1: float, y1: float) -> bool:
    return bool(((line[:, 0] >= x0) & (line[:, 0] <= x1) & (line[:, 1] >= y0) & (line[:, 1] <= y1)).any())


def to_km(lng, lat, origin: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(lng, lat) in degrees to km east and north of `origin` (equirectangular: exact enough for a city)."""
    lng, lat = np.asarray(lng, dtype=float), np.asarray(lat, dtype=float)
    scale = np.pi / 180 * EARTH_RADIUS_M / 1000
    return (lng - origin[0]) * scale * np.cos(np.deg2rad(origin[1])), (lat - origin[1]) * scale


def osrm_for(pbf: Path, say) -> Any:
    """A started osrm-routed over `pbf` (an OsrmServer, to be stopped by the caller), or None with the reason said.

    Preparing the graph is cached by content, so only the first report of an extract pays for it.
    """
    from olistvrp.roads import RoadsError, osrm

    try:
        server = osrm.OsrmServer(osrm.prepare(pbf, progress=False))
        server.start()
    except (RoadsError, OSError) as error:
        say(f"report: Figure 8: no OSRM server from {pbf.name} ({str(error).splitlines()[0]}); straight lines")
        return None
    return server
