"""The Makefile's data default: $OLISTVRP_DATA from the environment, and no folder a user does not have."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

MAKEFILE = Path(__file__).resolve().parents[1] / "Makefile"

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed")


def _recipe_sees(folder: Path, **env: str) -> str:
    """What a recipe of the Makefile sees as $OLISTVRP_DATA (a copy of it, with one extra target)."""
    (folder / "Makefile").write_text(MAKEFILE.read_text() + '\nshow-data:\n\t@echo "data=$$OLISTVRP_DATA"\n')
    base = {k: v for k, v in os.environ.items() if k != "OLISTVRP_DATA"}
    done = subprocess.run(
        ["make", "--no-print-directory", "show-data"], cwd=folder, env={**base, **env}, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip().removeprefix("data=")


def test_the_environment_names_the_data_folder(tmp_path: Path) -> None:
    clone = tmp_path / "clone"
    clone.mkdir()
    assert _recipe_sees(clone, OLISTVRP_DATA="/elsewhere") == "/elsewhere"


def test_a_shared_folder_beside_the_clone_is_not_guessed(tmp_path: Path) -> None:
    clone = tmp_path / "clone"
    clone.mkdir()
    (tmp_path / "shared" / "data" / "olist").mkdir(parents=True)
    assert _recipe_sees(clone) == ""
