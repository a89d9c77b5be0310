"""Atomic writes leave no temporary file behind a killed writer once the next run sweeps."""

from __future__ import annotations

import os
import subprocess
import sys

from olistvrp.core.io import atomic_path, per_file_version, sweep_temporaries

KILLED_WRITER = """
import os, sys
from olistvrp.core.io import atomic_path
with atomic_path(sys.argv[1]) as tmp:
    tmp.write_bytes(b"half")
    os.kill(os.getpid(), 9)
"""


def test_a_killed_writers_temporary_is_swept_and_a_live_ones_kept(tmp_path):
    target = tmp_path / "cost.npy"
    run = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(target)])
    assert run.returncode == -9 and not target.exists()
    (left,) = tmp_path.glob(".*.tmp")
    with atomic_path(tmp_path / "other.npy") as live:  # this process's own, still being written
        live.write_bytes(b"x")
        assert sweep_temporaries(tmp_path) == [left]
        assert live.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.npy"]
    assert os.stat(tmp_path / "other.npy").st_mode & 0o777 == 0o644


def test_per_file_version_reads_a_file_once_until_it_changes(tmp_path):
    reads = []

    @per_file_version(maxsize=4)
    def read(path):
        reads.append(path)
        return path.read_text()

    path = tmp_path / "model.txt"
    path.write_text("one")
    assert read(path) == read(str(path)) == "one" and len(reads) == 1  # str or Path, one read
    stat = path.stat()
    path.write_text("two!")  # rewritten in place: a new size (and modification time)
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))  # even with the old modification time
    assert read(path) == "two!" and len(reads) == 2
    read.cache_clear()
    assert read(path) == "two!" and len(reads) == 3
