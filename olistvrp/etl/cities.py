"""City presets: centre, square area and the road extract that covers it.

The area is an L-infinity box around the centre, as in the reference
processing code: `box_km = 100` keeps points within 50 km of the centre in
each direction. (The paper's text says "100 km2"; the code's box is what gives
its published order counts.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Local metric projection of the reference code (equirectangular about the centre).
METRES_PER_DEG_LAT = 110574.0
METRES_PER_DEG_LNG_EQUATOR = 111320.0


@dataclass(frozen=True)
class City:
    name: str
    lat: float
    lng: float
    box_km: float = 100.0
    extract: str | None = None  # name of the OSM extract in olistvrp/roads/extracts.json

    def to_local(self, lat: np.ndarray, lng: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Metres east (x) and north (y) of the centre."""
        lat = np.asarray(lat, dtype=np.float64)
        lng = np.asarray(lng, dtype=np.float64)
        y = METRES_PER_DEG_LAT * (lat - self.lat)
        x = METRES_PER_DEG_LNG_EQUATOR * (lng - self.lng) * np.cos(np.radians(self.lat))
        return x, y

    def in_area(self, lat: np.ndarray, lng: np.ndarray) -> np.ndarray:
        x, y = self.to_local(lat, lng)
        half = self.box_km * 500.0
        return (np.abs(x) <= half) & (np.abs(y) <= half)

    def bbox(self) -> tuple[float, float, float, float]:
        """(min_lng, min_lat, max_lng, max_lat) of the area."""
        half = self.box_km * 500.0
        dlat = half / METRES_PER_DEG_LAT
        dlng = half / (METRES_PER_DEG_LNG_EQUATOR * np.cos(np.radians(self.lat)))
        return (self.lng - dlng, self.lat - dlat, self.lng + dlng, self.lat + dlat)


PRESETS: dict[str, City] = {
    "sao-paulo": City("sao-paulo", -23.533773, -46.625290, extract="sao-paulo-centro"),
    "rio": City("rio", -22.908333, -43.196388, extract="rio-de-janeiro"),
    "porto-alegre": City("porto-alegre", -30.0346, -51.2177, extract="porto-alegre"),
}


def resolve_city(name: str, center: str | None = None, box_km: float | None = None) -> City:
    """A preset by name, or a custom city from `--center LAT,LNG`."""
    if center is not None:
        try:
            lat_s, lng_s = center.split(",")
            lat, lng = float(lat_s), float(lng_s)
        except ValueError:
            raise ValueError(f"--center must be LAT,LNG (e.g. -23.53,-46.62), got {center!r}") from None
        base = PRESETS.get(name)
        city = City(name, lat, lng, extract=base.extract if base else None)
    elif name in PRESETS:
        city = PRESETS[name]
    else:
        raise ValueError(f"unknown city {name!r}: choose one of {sorted(PRESETS)} or pass --center LAT,LNG")
    if box_km is not None:
        if box_km <= 0:
            raise ValueError(f"--box-km must be positive, got {box_km}")
        city = City(city.name, city.lat, city.lng, float(box_km), city.extract)
    return city
