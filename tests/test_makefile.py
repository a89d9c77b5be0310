"""The Makefile's data default: ../shared/data only when it exists, else nothing (the sample is used)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

MAKEFILE = Path(__file__).resolve().parents[1] / "Makefile"

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed")


def _data_variable(folder: Path, **env: str) -> str | None:
    base = {k: v for k, v in os.environ.items() if k != "OLISTVRP_DATA"}
    printed = subprocess.run(
        ["make", "-p", "-n", "-f", str(folder / "Makefile"), "demo"],
        cwd=folder,
        env={**base, **env},
        capture_output=True,
        text=True,
    ).stdout
    lines = [line for line in printed.splitlines() if line.startswith("OLISTVRP_DATA ")]
    return lines[0].split("=", 1)[1].strip() if lines else None


def test_no_shared_folder_sets_nothing(tmp_path: Path) -> None:
    clone = tmp_path / "clone"
    clone.mkdir()
    shutil.copy(MAKEFILE, clone / "Makefile")
    assert _data_variable(clone) is None


def test_shared_folder_next_to_the_clone_is_used(tmp_path: Path) -> None:
    clone = tmp_path / "clone"
    clone.mkdir()
    shutil.copy(MAKEFILE, clone / "Makefile")
    (tmp_path / "shared" / "data" / "olist").mkdir(parents=True)
    assert _data_variable(clone) == str(tmp_path / "shared" / "data")
    assert _data_variable(clone, OLISTVRP_DATA="/elsewhere") == "/elsewhere"
