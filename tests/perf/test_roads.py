"""`olistvrp perf roads` replays a dataset's matrices requests on a real osrm-routed (tests do not time)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from olistvrp.perf import roads as bench_roads

pytestmark = [pytest.mark.osrm, pytest.mark.realdata]


def test_bench_replays_the_build_requests_with_the_load_and_ratios(data_root, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("OLISTVRP_DATA", str(data_root))
    manifest = tmp_path / "tiny" / "manifest.json"
    manifest.parent.mkdir()
    funnel = [["customers in pool", 30], ["depots", 5], ["nodes in the matrix", 12]]
    split = {"nodes": 12, "funnel": funnel}
    section = {"metric": "osrm", "server": {"pbf": "porto-alegre.osm.pbf"}, "splits": {"train": split}}
    manifest.write_text(json.dumps({"matrices": section}))
    parser = argparse.ArgumentParser()
    bench_roads.add_arguments(parser)
    args = parser.parse_args(["--manifest", str(manifest), "--osrm-algorithms", "mld", "--big", "40", "--tile", "20"])
    assert bench_roads.run(args) == 0
    out = capsys.readouterr().out
    assert "load average" in out and "train: 35 snapped, 12 nodes" in out
    (row,) = [line for line in out.splitlines() if line.startswith("tiny")]
    assert row.split()[1] == "mld" and "1.00x" in row  # its own reference


def test_a_manifest_without_road_times_is_refused(tmp_path):
    manifest = tmp_path / "manifest.json"
    manifest.write_text(json.dumps({"matrices": {"metric": "haversine"}}))
    with pytest.raises(ValueError, match="not OSRM road times"):
        bench_roads.workload(Path(manifest))
