"""SIGKILL of a matrices build: the rerun stops the orphaned osrm-routed, sweeps the temporaries,
and resumes to the files of an uninterrupted build."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from olistvrp.roads import osrm
from olistvrp.roads.matrices import SPLITS, build_matrices

from .conftest import write_pools

pytestmark = [pytest.mark.osrm, pytest.mark.realdata, pytest.mark.slow]

SIZES = {"train": (30, 5), "val": (12, 3), "test": (12, 2)}
ROOT = Path(__file__).resolve().parents[2]

CHILD = """
import sys, time
from pathlib import Path
from olistvrp.roads.matrices import build_matrices
marker = Path(sys.argv[3])
def slow(done, total):
    if done == 3:
        marker.write_text("3")
        time.sleep(120)  # killed here
build_matrices(sys.argv[1], "osrm", pbf=sys.argv[2], cache=Path(sys.argv[4]), tile_size=5, progress=False, on_tile=slow)
"""


def routed_on(base: Path) -> list[int]:
    pids = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                argv = (proc / "cmdline").read_bytes().split(b"\0")
                state = (proc / "stat").read_text().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if argv and argv[0].endswith(b"osrm-routed") and str(base).encode() in argv and state != "Z":
                pids.append(int(proc.name))
    return pids


def test_sigkill_mid_build_leaves_nothing_behind_after_the_rerun(tmp_path, geo_points, prepared, centro_pbf):
    reference = write_pools(tmp_path / "ref", geo_points, SIZES)
    with osrm.OsrmServer(prepared) as server:
        build_matrices(reference, "osrm", server=server, tile_size=5, progress=False)
    folder = write_pools(tmp_path / "ds", geo_points, SIZES)
    (folder / ".cost-train.npy.pid999999.abcd.tmp").write_bytes(b"half")  # as a killed writer leaves it
    marker = tmp_path / "marker"
    others = set(routed_on(prepared.base))  # servers of live owners (this session's fixture): left alone
    cache = prepared.base.parents[3]  # <cache>/osrm/graphs/<key>/<name>.osrm
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(folder), str(centro_pbf), str(marker), str(cache)],
        cwd=ROOT,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 90
        while not marker.exists():
            assert child.poll() is None, child.stderr.read().decode()
            assert time.monotonic() < deadline
            time.sleep(0.05)
        os.kill(child.pid, signal.SIGKILL)
        child.wait(10)
    finally:
        if child.poll() is None:
            child.kill()
    orphans = set(routed_on(prepared.base)) - others
    assert orphans, "the killed build's osrm-routed should still run (its own session)"
    with osrm.OsrmServer(prepared) as fresh:  # starting stops the orphan first
        assert not orphans & set(routed_on(prepared.base)) and others <= set(routed_on(prepared.base))
        result = build_matrices(folder, "osrm", server=fresh, tile_size=5, progress=False)
    assert result.splits[0].tiles_reused >= 3
    for split in SPLITS:
        assert (folder / f"cost-{split}.npy").read_bytes() == (reference / f"cost-{split}.npy").read_bytes()
    assert json.loads((folder / "manifest.json").read_text())["matrices"]["complete"] is True
    assert not list(folder.rglob("*.tmp")) and set(routed_on(prepared.base)) == others
    assert len(list(prepared.base.parent.glob(f".{prepared.base.name}.routed-*.json"))) == len(others)
