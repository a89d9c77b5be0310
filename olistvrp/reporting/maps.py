"""Road geometry for the solution maps: OSRM Route polylines, cached in a JSON file.

A route (depot, stops, depot, as (lng, lat)) is looked up in the cache first,
then asked of an OSRM server when one is given; without either it has no
geometry and the map draws straight lines (and says so).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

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
        self._client = None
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
