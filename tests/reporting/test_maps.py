"""Road geometry for Figure 8 from a real osrm-routed (central Sao Paulo extract), cached to a file."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from olistvrp.evaluation.store import COLUMNS
from olistvrp.reporting import figures
from olistvrp.reporting.maps import RoadGeometry
from tests.roads.conftest import osrm_bins, prepared, server  # noqa: F401 (fixtures)

pytestmark = pytest.mark.slow

# Stops on dense car roads of the extract (lng, lat).
STOPS = [(-46.6388, -23.5489), (-46.6300, -23.5560), (-46.6450, -23.5620), (-46.6250, -23.5450), (-46.6500, -23.5500)]


def test_route_geometry_from_the_server_then_from_the_cache(server, tmp_path):  # noqa: F811
    cache = tmp_path / "route-geometry.json"
    road = RoadGeometry(cache, server.url)
    line = road.route([STOPS[0], STOPS[1], STOPS[0]])
    assert len(line) > 3 and road.fetched  # a polyline along streets, not the three stops
    assert np.hypot(line[0][0] - STOPS[0][0], line[0][1] - STOPS[0][1]) < 0.005  # starts near the depot (snapped)
    road.save()
    offline = RoadGeometry(cache)  # no server: the cache answers, a new route has no geometry
    assert offline.route([STOPS[0], STOPS[1], STOPS[0]]) == line
    assert offline.route([STOPS[0], STOPS[2], STOPS[0]]) is None


def test_figure_8_along_osrm_roads(server, tmp_path):  # noqa: F811
    rows = []
    for init, cost in (("random", 1300), ("nn", 1000)):
        row = {c: None for c in COLUMNS}
        row.update(
            dataset="d",
            instance="sp",
            solver="pyvrp",
            initializer=init,
            budget_s=1.0,
            seed=1,
            tags="{}",
            city="sao-paulo",
            size=5,
            cost=cost,
            feasible=True,
            cost_unit="s",
            trace="[]",
            provenance="{}",
            routes=json.dumps([[1, 2], [3, 4]] if init == "nn" else [[1, 3], [2, 4]]),
            errors="[]",
            notes="[]",
        )
        rows.append(row)
    meta = {"instances": {"d::sp": {"lng": [p[0] for p in STOPS], "lat": [p[1] for p in STOPS]}}}
    road = RoadGeometry(tmp_path / "route-geometry.json", server.url)
    fig, caption = figures.figure_maps(figures.prepare(pd.DataFrame(rows)), meta, road)
    assert "along OSRM road geometry" in caption
    assert max(len(line.get_xdata()) for line in fig.axes[0].get_lines()) > 6
    figures.plt.close(fig)
