"""Writers that share a folder with a killed run remove its half-written temporaries when they start:
DeepACO training, the report and the best-known table (the pools, matrices, instances and evaluate stages:
tests/reliability/test_kill_resume.py, tests/roads/test_orphans.py, tests/evaluation/test_grid.py)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.core.test_io import KILLED_WRITER


def _killed_writers_temporary(target: Path) -> Path:
    """The temporary a writer of `target` leaves when SIGKILLed mid-write (a real one, by atomic_path)."""
    run = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(target)])
    assert run.returncode == -9
    (left,) = target.parent.glob(f".{target.name}.pid*.tmp")
    return left


def _reaped_pid() -> int:
    """The pid of a process that has ended (a killed writer's, as far as any folder name can tell)."""
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


@pytest.mark.slow
def test_deepaco_training_sweeps_a_killed_runs_temporaries(tmp_path):
    from olistvrp.models.deepaco.train import train
    from tests.models.deepaco.test_train import TINY

    left = _killed_writers_temporary(tmp_path / "synthetic-12-deepaco-state.pt")
    train("synthetic", 12, tmp_path, seed=5, minutes=0, config=dataclasses.replace(TINY, epochs=1), progress=False)
    assert not left.exists() and not list(tmp_path.rglob("*.tmp"))
    assert (tmp_path / "synthetic-12.pt").exists()


def _small_results(path: Path) -> Path:
    from olistvrp.evaluation.store import ResultStore
    from tests.reporting.test_index import make_rows

    rows, meta = make_rows(np.random.default_rng(1))
    store = ResultStore(path)
    store.append([r for r in rows if r["dataset"] == "sp" and r["tags"] == "{}"], "x")
    store.save_meta({"instances": meta["instances"]})
    store.compact()
    return store.path


def test_a_report_sweeps_a_killed_writers_temporaries_instead_of_carrying_them_over(tmp_path):
    from olistvrp.reporting.index import write_report

    out = tmp_path / "out"
    results = _small_results(out / "results.parquet")  # a results file kept beside its report
    left = _killed_writers_temporary(out / "index.md")
    write_report(results, out, say=lambda m: None)
    assert not left.exists() and not list(out.rglob("*.tmp")) and (out / "index.md").exists()


def test_a_report_killed_between_its_renames_gets_its_old_folder_back(tmp_path):
    from olistvrp.reporting.index import write_report

    out = tmp_path / "out"
    results = _small_results(out / "results.parquet")
    write_report(results, out, say=lambda m: None)
    # Killed after moving the old report aside, before moving the new one in: no `out`, results aside.
    aside = tmp_path / f".out.old-{_reaped_pid()}"
    out.rename(aside)
    write_report(results, out, say=lambda m: None)
    assert (out / "results.parquet").exists() and (out / "index.md").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_the_best_known_writers_sweep_a_killed_writers_temporaries(tmp_path):
    from olistvrp.instances import best_known as bk

    for write in (
        lambda: bk.merge_published(tmp_path, {}),
        lambda: bk.improve([], tmp_path, "pyvrp", 1.0, say=lambda m: None, progress=False),
    ):
        left = _killed_writers_temporary(tmp_path / bk.TABLE)
        write()
        assert not left.exists() and not list(tmp_path.glob("*.tmp"))
