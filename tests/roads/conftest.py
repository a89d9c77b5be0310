"""A real osrm-routed on the central Sao Paulo extract, prepared into a tmp cache,
started once per session and always stopped; pool files of real Olist points."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from olistvrp.etl.cities import PRESETS
from olistvrp.roads import osrm
from olistvrp.roads.table import TableClient

# Where the centro extract has dense car roads (shared/README.md).
DENSE = (-46.671, -23.587, -46.597, -23.517)  # min_lng, min_lat, max_lng, max_lat
# The extract's header box: points beyond it snap kilometres away.
EXTRACT = (-46.7081, -23.5954, -46.5818, -23.4643)


@pytest.fixture(scope="session")
def osrm_bins() -> Path:
    """The real binaries (`make setup` installs them; a no-op then)."""
    return osrm.install(quiet=True)


@pytest.fixture(scope="session")
def prepared(osrm_bins: Path, centro_pbf: Path, tmp_path_factory: pytest.TempPathFactory) -> osrm.Prepared:
    return osrm.prepare(centro_pbf, algorithm="mld", cache=tmp_path_factory.mktemp("osrm-cache"))


@pytest.fixture(scope="session")
def server(prepared: osrm.Prepared):
    with osrm.OsrmServer(prepared) as running:
        yield running
    assert not running.running


@pytest.fixture(scope="session")
def geo_points(olist_dir: Path, server: osrm.OsrmServer) -> dict[str, np.ndarray]:
    """Real Olist geolocation points, (k, 2) lng/lat: `inside` the dense area and within 50 m of
    a road (a fifth of the dense area's points snap farther: parks, rail yards, holes in the
    extract), `outside` the extract (but inside the city's 100 km box). Deterministic."""
    geo = pd.read_csv(olist_dir / "olist_geolocation_dataset.csv", dtype={"geolocation_zip_code_prefix": str})
    geo = geo.sort_values(["geolocation_zip_code_prefix", "geolocation_lat", "geolocation_lng"])
    lng, lat = geo["geolocation_lng"].to_numpy(), geo["geolocation_lat"].to_numpy()
    inside = (lng > DENSE[0]) & (lng < DENSE[2]) & (lat > DENSE[1]) & (lat < DENSE[3])
    city = PRESETS["sao-paulo"].in_area(lat, lng)
    beyond = city & (
        (lng < EXTRACT[0] - 0.05) | (lng > EXTRACT[2] + 0.05) | (lat < EXTRACT[1] - 0.05) | (lat > EXTRACT[3] + 0.05)
    )
    pts = np.column_stack([lng, lat])
    inside_pts = np.unique(pts[inside], axis=0)
    rng = np.random.default_rng(7)
    inside_pts = inside_pts[rng.permutation(len(inside_pts))]
    with TableClient(server.url) as client:
        inside_pts = inside_pts[client.snap_distances(inside_pts) <= 50]
    return {"inside": inside_pts, "outside": np.unique(pts[beyond], axis=0)[::7]}


def write_pools(
    folder: Path, geo: dict[str, np.ndarray], sizes: dict[str, tuple[int, int]], depots: tuple[int, int] = (4, 2)
) -> Path:
    """pool-<split>.parquet and depots.parquet with the pools stage's columns (docs/contracts.md)."""
    city = PRESETS["sao-paulo"]
    folder.mkdir(parents=True, exist_ok=True)
    inside, outside = geo["inside"], geo["outside"]
    used_in = used_out = 0

    def take(n_in: int, n_out: int) -> np.ndarray:
        nonlocal used_in, used_out
        part = np.vstack([inside[used_in : used_in + n_in], outside[used_out : used_out + n_out]])
        used_in, used_out = used_in + n_in, used_out + n_out
        return part

    for split, (n_in, n_out) in sizes.items():
        pts = take(n_in, n_out)
        x, y = city.to_local(pts[:, 1], pts[:, 0])
        n = len(pts)
        pd.DataFrame(
            {
                "order_id": [f"{split}-{i:04d}" for i in range(n)],
                "zip_prefix": "01000",
                "lat": pts[:, 1],
                "lng": pts[:, 0],
                "x": x,
                "y": y,
                "demand": np.arange(1, n + 1, dtype=np.int64) * 1000,
                "date": pd.date_range("2017-03-01", periods=n, freq="D"),
            }
        ).to_parquet(folder / f"pool-{split}.parquet", index=False)
    pts = take(*depots)
    x, y = city.to_local(pts[:, 1], pts[:, 0])
    pd.DataFrame(
        {
            "seller_id": [f"seller-{i:03d}" for i in range(len(pts))],
            "zip_prefix": "01000",
            "lat": pts[:, 1],
            "lng": pts[:, 0],
            "x": x,
            "y": y,
        }
    ).to_parquet(folder / "depots.parquet", index=False)
    return folder
