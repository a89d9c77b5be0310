"""Manifests store no absolute paths and list files with their sha256."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from olistvrp.core import paths
from olistvrp.instances import manifest


def test_absolute_paths_become_portable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OLISTVRP_DATA", str(tmp_path / "data"))
    monkeypatch.setenv("OLISTVRP_CACHE", str(tmp_path / "cache"))
    folder = tmp_path / "datasets" / "d"
    folder.mkdir(parents=True)
    payload = {
        "parameters": {"raw_dir": str(tmp_path / "data" / "olist"), "rule": "N-1 customers / 1 depot"},
        "inputs": [
            str(tmp_path / "cache" / "olist" / "x.csv"),
            str(paths.SAMPLE_DIR / "olist"),
            str(tmp_path / "datasets" / "raw"),
            "relative/stays",
        ],
        "n": 3,
    }
    written = manifest.update_manifest(folder, "pools", payload)
    assert written["pools"] == {
        "parameters": {"raw_dir": "$OLISTVRP_DATA/olist", "rule": "N-1 customers / 1 depot"},
        "inputs": ["$OLISTVRP_CACHE/olist/x.csv", "<sample>/olist", "../raw", "relative/stays"],
        "n": 3,
    }
    assert str(tmp_path) not in (folder / manifest.MANIFEST).read_text()


def test_sections_written_before_are_mended(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("OLISTVRP_DATA", raising=False)
    (tmp_path / manifest.MANIFEST).write_text(json.dumps({"pools": {"raw_dir": str(paths.SAMPLE_DIR / "olist")}}))
    manifest.update_manifest(tmp_path, "matrices", {"metric": "haversine"})
    assert manifest.read_manifest(tmp_path)["pools"]["raw_dir"] == "<sample>/olist"


def test_file_table_hashes_every_file_but_the_manifest(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "a.bin").write_bytes(b"abc")
    (tmp_path / "sub" / "b.txt").write_bytes(b"")
    (tmp_path / manifest.MANIFEST).write_text("{}")
    (tmp_path / ".a.bin.x.tmp").write_bytes(b"half")
    table = manifest.file_table(tmp_path)
    assert list(table) == ["a.bin", "sub/b.txt"]
    assert table["a.bin"] == {"sha256": hashlib.sha256(b"abc").hexdigest(), "bytes": 3}
