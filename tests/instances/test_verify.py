"""`olistvrp verify`: passes on a built dataset, fails on a changed, missing or unlisted file."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from olistvrp.cli import main
from olistvrp.instances.verify import verify_dataset


@pytest.fixture
def copy(sample_dataset: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(sample_dataset, tmp_path / "copy"))


def test_built_dataset_verifies(copy: Path, capsys: pytest.CaptureFixture) -> None:
    verdict = verify_dataset(copy)
    assert verdict.ok and verdict.checked >= 20 and verdict.key.startswith("olist-sao-paulo-haversine-v1@")
    assert main(["verify", str(copy)]) == 0
    assert "files match the manifest" in capsys.readouterr().out


def test_a_changed_byte_fails(copy: Path, capsys: pytest.CaptureFixture) -> None:
    target = copy / "cost-test.npy"
    data = bytearray(target.read_bytes())
    data[-1] ^= 1  # same size, different content
    target.write_bytes(bytes(data))
    verdict = verify_dataset(copy)
    assert verdict.problems == (
        f"cost-test.npy: sha256 differs from the manifest's {verdict_sha(copy, 'cost-test.npy')[:12]}...",
    )
    assert main(["verify", str(copy)]) == 1
    assert "cost-test.npy: sha256 differs" in capsys.readouterr().out


def verdict_sha(folder: Path, name: str) -> str:
    from olistvrp.instances.manifest import read_manifest

    return read_manifest(folder)["dataset"]["files"][name]["sha256"]


def test_missing_truncated_and_unlisted_files_fail(copy: Path) -> None:
    (copy / "pool-val.parquet").unlink()
    with open(copy / "nodes-test.parquet", "ab") as handle:
        handle.write(b"x")
    shutil.copy(copy / "instances-test-n12.npz", copy / "instances-test-n99.npz")
    problems = verify_dataset(copy).problems
    assert "pool-val.parquet: missing" in problems
    assert any(p.startswith("nodes-test.parquet: ") and "bytes" in p for p in problems)
    assert "instances-test-n99.npz: not in the manifest" in problems


def test_not_a_dataset(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="manifest.json: missing"):
        verify_dataset(tmp_path)
    (tmp_path / "manifest.json").write_text('{"pools": {}}')
    with pytest.raises(ValueError, match="no 'dataset' section"):
        verify_dataset(tmp_path)
