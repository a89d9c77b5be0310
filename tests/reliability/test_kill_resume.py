"""Kill-and-resume of the pools and instances stages and of DeepACO training: SIGKILL mid-write,
rerun, and the files equal an uninterrupted run's, with no temporary file or process left.
(evaluate: tests/evaluation/test_grid.py; matrices with its osrm-routed: tests/roads/test_orphans.py.)"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.cli.test_instances_stage import _write_matrices_stage

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]
ARGS = [
    "--stage",
    "instances",
    "--city",
    "sao-paulo",
    "--seed",
    "3",
    "--sizes",
    "20,30",
    "--n-train",
    "300",
    "--n-val",
    "3",
    "--n-test",
    "4",
]


def _build(folder: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "olistvrp", "build", "--out", str(folder), *ARGS],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )


def _digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.glob("instances-*"))}


def _children_of(pid: int) -> list[int]:
    found = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if int((proc / "stat").read_text().rsplit(")", 1)[1].split()[3]) == pid:
                    found.append(int(proc.name))
            except (OSError, IndexError, ValueError):
                pass
    return found


def test_instances_stage_killed_mid_write_resumes_to_the_same_files(tmp_path):
    reference, victim = tmp_path / "ref", tmp_path / "victim"
    for folder in (reference, victim):
        folder.mkdir()
        _write_matrices_stage(folder, n_customers=(60, 40, 45))
    assert _build(reference).wait(120) == 0
    proc = _build(victim)
    deadline = time.monotonic() + 60
    while not list(victim.glob(".instances-*.tmp")):  # a native file is being written
        assert proc.poll() is None and time.monotonic() < deadline, "the build ended before it could be killed"
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(10)
    assert list(victim.glob(".*.tmp")), "the kill should leave the half-written temporary"
    rerun = _build(victim)
    assert rerun.wait(120) == 0, rerun.stderr.read().decode()
    assert _digests(victim) == _digests(reference)
    assert not list(victim.rglob("*.tmp")) and not _children_of(rerun.pid)


def _pools(raw: Path, folder: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "olistvrp", "build", "--stage", "pools", "--raw-dir", str(raw), "--out", str(folder)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )


def test_pools_stage_killed_mid_write_resumes_to_the_same_files(tmp_path):
    from tests.olist_tables import write_raw

    raw = write_raw(tmp_path / "raw")
    reference, victim = tmp_path / "ref", tmp_path / "victim"
    assert _pools(raw, reference).wait(120) == 0
    proc = _pools(raw, victim)
    deadline = time.monotonic() + 60
    while not (victim.is_dir() and any(victim.iterdir())):  # the first file (or its temporary) is being written
        assert proc.poll() is None and time.monotonic() < deadline, "the stage ended before it could be killed"
        time.sleep(0.002)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(10)
    pools = ["depots.parquet", *(f"pool-{s}.parquet" for s in ("train", "val", "test"))]
    assert not all((victim / name).exists() for name in pools), "the kill came after the stage finished"
    rerun = _pools(raw, victim)
    assert rerun.wait(120) == 0, rerun.stderr.read().decode()
    for name in pools:
        assert (victim / name).read_bytes() == (reference / name).read_bytes(), name
    assert not list(victim.rglob("*.tmp"))


TRAIN = """
import dataclasses, sys
from olistvrp.models.deepaco.train import train
from tests.models.deepaco.test_train import TINY
train("synthetic", 12, sys.argv[1], seed=5, minutes=0, config=dataclasses.replace(TINY, epochs=int(sys.argv[2])),
      progress=False, resume=True)
"""


def _train(folder: Path, epochs: int) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", TRAIN, str(folder), str(epochs)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )


def test_deepaco_training_killed_after_an_epoch_resumes_to_the_same_checkpoint(tmp_path):
    epochs = 6
    reference, victim = tmp_path / "ref", tmp_path / "victim"
    first = _train(reference, epochs)
    assert first.wait(120) == 0, first.stderr.read().decode()
    proc = _train(victim, epochs)
    state = victim / "synthetic-12-deepaco-state.pt"
    deadline = time.monotonic() + 60
    while not state.exists():  # written after every epoch
        assert proc.poll() is None and time.monotonic() < deadline, "training ended before it could be killed"
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(10)
    assert not (victim / "synthetic-12.pt").exists(), "the kill came after training finished"
    rerun = _train(victim, epochs)
    assert rerun.wait(120) == 0, rerun.stderr.read().decode()
    assert "resuming synthetic-12 at epoch" in rerun.stderr.read().decode()
    assert (victim / "synthetic-12.pt").read_bytes() == (reference / "synthetic-12.pt").read_bytes()
    assert not list(victim.rglob("*.tmp"))
