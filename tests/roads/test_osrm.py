"""The OSRM binaries, graph preparation and the server lifecycle, against the real programs."""

from __future__ import annotations

import socket
import sys
from pathlib import Path

import pytest
import requests

from olistvrp.roads import osrm

pytestmark = [pytest.mark.osrm, pytest.mark.realdata]


def test_install_is_a_noop_when_present(osrm_bins: Path) -> None:
    before = {p.name: p.stat().st_mtime_ns for p in osrm_bins.iterdir()}
    assert osrm.install(quiet=True) == osrm_bins
    assert {p.name: p.stat().st_mtime_ns for p in osrm_bins.iterdir()} == before
    assert osrm.binary_version() == f"v{osrm.OSRM_VERSION}"
    for name in ("osrm-extract", "osrm-partition", "osrm-customize", "osrm-contract", "osrm-routed"):
        assert (osrm_bins / name).exists()
    assert osrm.profile_path("car").exists()


def test_pip_command_is_the_pinned_one_and_uses_this_python(tmp_path: Path) -> None:
    cmd = osrm._pip_command(tmp_path)
    assert cmd[:3] == [sys.executable, "-m", "pip"]
    assert cmd[3:] == [
        "install",
        "--no-deps",
        "--only-binary=:all:",
        "--python-version",
        "3.12",
        "--platform",
        "manylinux_2_28_x86_64",
        "--target",
        str(tmp_path),
        "osrm-bindings==26.10.0",
    ]


def test_missing_binaries_name_the_install_command(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="olistvrp osrm install"):
        osrm.binary("osrm-routed", root=tmp_path)


def test_prepare_is_cached_by_content(prepared: osrm.Prepared, centro_pbf: Path, tmp_path: Path) -> None:
    cache = prepared.base.parents[3]
    stamp = (prepared.base.parent / "prepared.json").stat().st_mtime_ns
    graph = {p.name: p.stat().st_mtime_ns for p in prepared.base.parent.iterdir()}
    # Same content under another name and place: the same graph, nothing rerun.
    copy = tmp_path / "renamed.osm.pbf"
    copy.write_bytes(centro_pbf.read_bytes())
    again = osrm.prepare(copy, cache=cache)
    assert again.base == prepared.base and again.pbf_sha256 == prepared.pbf_sha256
    assert (prepared.base.parent / "prepared.json").stat().st_mtime_ns == stamp
    assert {p.name: p.stat().st_mtime_ns for p in prepared.base.parent.iterdir()} == graph
    assert (prepared.base.parent / "graph.osrm.partition").exists()  # MLD steps ran
    assert not list(prepared.base.parent.glob("*.pbf"))  # the input is not kept in the cache


@pytest.mark.slow
def test_prepare_ch_contracts(centro_pbf: Path, tmp_path: Path, osrm_bins: Path) -> None:
    ch = osrm.prepare(centro_pbf, algorithm="ch", cache=tmp_path)
    assert ch.algorithm == "ch" and Path(str(ch.base) + ".hsgr").exists()
    with osrm.OsrmServer(ch) as server:
        answer = requests.get(f"{server.url}/route/v1/driving/-46.63,-23.55;-46.64,-23.56", timeout=10).json()
        assert answer["code"] == "Ok" and answer["routes"][0]["duration"] > 0


def test_missing_pbf_is_named(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.osm.pbf"
    with pytest.raises(FileNotFoundError, match="nowhere.osm.pbf does not exist"):
        osrm.prepare(missing, cache=tmp_path)


def test_not_a_pbf_is_refused_before_osrm_runs(tmp_path: Path) -> None:
    bad = tmp_path / "bad.osm.pbf"
    bad.write_bytes(b"<?xml version='1.0'?><osm></osm>" * 10)
    with pytest.raises(osrm.PrepareError, match="bad.osm.pbf is not an OSM PBF"):
        osrm.prepare(bad, cache=tmp_path)
    assert not (tmp_path / "osrm" / "graphs").exists() or not list(
        (tmp_path / "osrm" / "graphs").glob("*/prepared.json")
    )


def test_truncated_pbf_reports_the_failing_step(centro_pbf: Path, tmp_path: Path, osrm_bins: Path) -> None:
    cut = tmp_path / "cut.osm.pbf"
    cut.write_bytes(centro_pbf.read_bytes()[:200_000])
    with pytest.raises(osrm.PrepareError, match=r"osrm-extract failed on .*cut.osm.pbf") as info:
        osrm.prepare(cut, cache=tmp_path)
    assert "EOF" in str(info.value)  # OSRM's own reason is passed on
    graphs = tmp_path / "osrm" / "graphs"
    assert not list(graphs.iterdir())  # no half-prepared folder is left to be taken for a cache hit


def test_bad_algorithm(centro_pbf: Path, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="algorithm must be one of"):
        osrm.prepare(centro_pbf, algorithm="dijkstra", cache=tmp_path)


def test_server_listens_on_loopback_only(server: osrm.OsrmServer) -> None:
    cmdline = Path(f"/proc/{server.process.pid}/cmdline").read_bytes().split(b"\0")
    assert cmdline[cmdline.index(b"--ip") + 1] == b"127.0.0.1"
    assert server.url.startswith("http://127.0.0.1:")
    assert b"--max-table-size" in cmdline and int(cmdline[cmdline.index(b"--max-table-size") + 1]) > 100
    # Another address of this machine does not reach it.
    try:
        other = socket.gethostbyname(socket.gethostname())
    except OSError:
        other = None
    if other and not other.startswith("127."):
        with socket.socket() as sock:
            sock.settimeout(2)
            assert sock.connect_ex((other, server.port)) != 0


def test_port_in_use_is_a_clear_error(prepared: osrm.Prepared) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        in_use = f"port {port} on 127.0.0.1 is already in use"
        with pytest.raises(osrm.PortInUseError, match=in_use), osrm.OsrmServer(prepared, port=port):
            pass


def test_given_free_port_is_used(prepared: osrm.Prepared) -> None:
    port = osrm.free_port()
    with osrm.OsrmServer(prepared, port=port) as server:
        assert server.port == port
        assert (
            requests.get(f"http://127.0.0.1:{port}/nearest/v1/driving/-46.63,-23.55", timeout=10).json()["code"] == "Ok"
        )
    assert osrm.port_free(port)


def test_server_is_stopped_on_errors(prepared: osrm.Prepared) -> None:
    server = osrm.OsrmServer(prepared)
    with pytest.raises(RuntimeError, match="boom"), server:
        process = server.process
        port = server.port
        raise RuntimeError("boom")
    assert process.poll() is not None  # the process it started is gone, reaped
    assert osrm.port_free(port)
    assert not server.running


def test_server_is_stopped_on_ctrl_c(prepared: osrm.Prepared) -> None:
    server = osrm.OsrmServer(prepared)
    with pytest.raises(KeyboardInterrupt), server:
        process = server.process
        raise KeyboardInterrupt
    assert process.poll() is not None


def test_server_without_graph_is_refused(tmp_path: Path, osrm_bins: Path) -> None:
    fake = osrm.Prepared(tmp_path / "graph.osrm", "mld", "car", "0" * 64, "none.osm.pbf")
    with pytest.raises(FileNotFoundError, match="no prepared OSRM graph"):
        osrm.OsrmServer(fake).start()


def test_a_crashing_server_is_reported(prepared: osrm.Prepared, tmp_path: Path) -> None:
    # A graph with one file missing: osrm-routed exits during start-up, and says why.
    broken = tmp_path / "graph"
    broken.mkdir()
    for f in prepared.base.parent.glob("graph.osrm*"):
        if not f.name.endswith(".mldgr"):
            (broken / f.name).symlink_to(f)
    fake = osrm.Prepared(broken / "graph.osrm", "mld", "car", prepared.pbf_sha256, prepared.pbf_name)
    with pytest.raises(osrm.ServerError, match="osrm-routed exited with status"):
        osrm.OsrmServer(fake, startup_timeout_s=30).start()
