"""`olistvrp osrm ...` and the `matrices` build stage, as a user runs them."""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import requests

from olistvrp.api import MatrixOptions, build
from olistvrp.cli import CommandError, main
from olistvrp.cli import osrm as osrm_cli
from olistvrp.roads import RoadsError, osrm

from .conftest import write_pools

pytestmark = [pytest.mark.osrm, pytest.mark.realdata]


@pytest.fixture
def tmp_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, osrm_bins: Path) -> Path:
    """A fresh user cache for graphs, sharing the installed binaries."""
    cache = tmp_path / "cache"
    (cache / "osrm").mkdir(parents=True)
    (cache / "osrm" / osrm.OSRM_VERSION).symlink_to(osrm.install_dir())
    monkeypatch.setenv("OLISTVRP_CACHE", str(cache))
    return cache


def _build_matrices(out: Path, *argv: str) -> int:
    """`olistvrp build --stage matrices` on pools already in `out`."""
    return main(["build", "--stage", "matrices", "--city", "sao-paulo", "--out", str(out), *argv])


def test_stage_with_an_osm_file_prints_the_funnel(
    tmp_cache: Path, tmp_path: Path, geo_points, centro_pbf: Path, capsys
) -> None:
    out = write_pools(tmp_path / "ds", geo_points, {"train": (8, 2), "val": (5, 1), "test": (5, 1)})
    assert _build_matrices(out, "--osm", str(centro_pbf), "--tile-size", "7") == 0
    text = capsys.readouterr().out
    assert "OSRM mld on sao-paulo-centro.osm.pbf, cost unit s" in text
    assert "customers within 200 m of a road" in text and "nodes (test)" in text
    assert (out / "cost-train.npy").exists()
    assert list((tmp_cache / "osrm" / "graphs").glob("*/prepared.json"))  # prepared into the user cache


def test_stage_uses_the_city_preset_extract(
    tmp_cache: Path, tmp_path: Path, geo_points, data_root: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    monkeypatch.setenv("OLISTVRP_DATA", str(data_root))
    out = write_pools(tmp_path / "ds", geo_points, {"train": (6, 1), "val": (4, 1), "test": (4, 1)})
    assert _build_matrices(out) == 0  # sao-paulo's extract: sao-paulo-centro
    assert "sao-paulo-centro.osm.pbf" in capsys.readouterr().out


def test_stage_errors_are_user_errors(tmp_cache: Path, tmp_path: Path, geo_points, capsys) -> None:
    out = write_pools(tmp_path / "ds", geo_points, {"train": (3, 0), "val": (3, 0), "test": (3, 0)})

    def matrices(**options):
        return build(out, stage="matrices", matrices=MatrixOptions(**options), progress=False)

    with pytest.raises(FileNotFoundError, match="missing.osm.pbf does not exist"):
        matrices(osm=tmp_path / "missing.osm.pbf")
    bad = tmp_path / "bad.osm.pbf"
    bad.write_bytes(b"not a pbf at all" * 8)
    with pytest.raises(RoadsError, match="is not an OSM PBF"):
        matrices(osm=bad)
    capsys.readouterr()
    assert _build_matrices(out, "--osm", str(bad)) == 2  # the command: one line, no traceback
    err = capsys.readouterr().err
    assert "is not an OSM PBF" in err and "Traceback" not in err
    with pytest.raises(ValueError, match="unknown OSM extract 'atlantis'"):
        matrices(osm="atlantis")
    with pytest.raises(ValueError, match="has no named OSM extract"):
        build(out, city="nowhere", center="0,0", stage="matrices", progress=False)


def test_stage_haversine_needs_no_server(tmp_path: Path, geo_points, capsys) -> None:
    out = write_pools(tmp_path / "ds", geo_points, {"train": (3, 1), "val": (3, 1), "test": (3, 1)})
    assert _build_matrices(out, "--metric", "haversine", "--osm", str(tmp_path / "ignored.osm.pbf")) == 0
    captured = capsys.readouterr()
    assert "haversine (straight line), cost unit m" in captured.out
    assert "chosen explicitly" in captured.err


def test_osrm_prepare_command(tmp_cache: Path, centro_pbf: Path, tmp_path: Path, capsys) -> None:
    args = argparse.Namespace(osm=str(centro_pbf), osrm_algorithm="mld", profile="car")
    assert osrm_cli.run_prepare(args) == 0
    assert "prepared sao-paulo-centro.osm.pbf (mld, car)" in capsys.readouterr().out
    bad = tmp_path / "bad.osm.pbf"
    bad.write_bytes(b"x" * 100)
    with pytest.raises(CommandError, match="not an OSM PBF"):
        osrm_cli.run_prepare(argparse.Namespace(osm=str(bad), osrm_algorithm="mld", profile="car"))
    with pytest.raises(FileNotFoundError, match="profile 'tank' not found"):
        osrm_cli.run_prepare(argparse.Namespace(osm=str(centro_pbf), osrm_algorithm="mld", profile="tank"))


def test_osrm_install_command(capsys) -> None:
    assert osrm_cli.run_install(argparse.Namespace()) == 0
    assert f"OSRM v{osrm.OSRM_VERSION} binaries in" in capsys.readouterr().out


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_serve_runs_until_ctrl_c_and_stops_its_server(tmp_cache: Path, centro_pbf: Path, stop: signal.Signals) -> None:
    port = osrm.free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "olistvrp", "osrm", "serve", "--osm", str(centro_pbf), "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ.copy(),
    )
    try:
        line = proc.stdout.readline()
        assert f"at http://127.0.0.1:{port}" in line, line + proc.stderr.read()
        answer = requests.get(f"http://127.0.0.1:{port}/nearest/v1/driving/-46.63,-23.55", timeout=10).json()
        assert answer["code"] == "Ok"
        proc.send_signal(stop)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    deadline = time.monotonic() + 5
    while not osrm.port_free(port) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert osrm.port_free(port)  # osrm-routed went with it


def test_serve_on_a_taken_port(tmp_cache: Path, centro_pbf: Path) -> None:
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        args = argparse.Namespace(
            osm=str(centro_pbf), osrm_algorithm="mld", profile="car", port=port, max_table_size=1000
        )
        with pytest.raises(CommandError, match=f"port {port} on 127.0.0.1 is already in use"):
            osrm_cli.run_serve(args)
