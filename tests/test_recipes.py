"""The committed GPU recipe runs as written: a CPU dry run at a tiny size, through the same script."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RECIPE = ROOT / "recipes" / "gpu-earli-500.sh"


def _run(tmp_path: Path, **env: str) -> subprocess.CompletedProcess:
    settings = {"PYTHON": sys.executable, "SIZES": "20", "MINUTES": "0.05", "BATCH": "4", "VAL_N": "2"}
    settings |= {"VAL_SECONDS": "0.1", "RUN": str(tmp_path / "run"), **env}
    return subprocess.run(
        ["bash", str(RECIPE)], env={**os.environ, **settings}, capture_output=True, text=True, timeout=300
    )


@pytest.mark.slow
def test_the_gpu_recipe_trains_on_the_cpu_at_a_tiny_size(tmp_path):
    done = _run(tmp_path, DEVICE="cpu", INIT="")
    assert done.returncode == 0, done.stderr[-2000:]
    written = {p.suffix for p in (tmp_path / "run").rglob("*") if p.is_file()}
    assert ".pt" in written, sorted(written)
    again = _run(tmp_path, DEVICE="cpu", INIT="")  # the run folder exists: it resumes
    assert again.returncode == 0, again.stderr[-2000:]


def test_the_gpu_recipe_refuses_a_missing_gpu_naming_it(tmp_path):
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has a CUDA device")
    done = _run(tmp_path, DEVICE="cuda")
    assert done.returncode != 0 and "sees no CUDA device" in done.stderr
    assert not (tmp_path / "run").exists()
