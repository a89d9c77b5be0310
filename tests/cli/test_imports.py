"""Lazy imports: which heavy libraries each process of a command imports, read from `sys.modules` at the exit
of every real process (the command, and the evaluation's spawned workers), never from timings."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from olistvrp.formats.native import write_native
from tests.conftest import make_random_instance

ROOT = Path(__file__).resolve().parents[2]
# Slow to import, or needed only by some jobs: the deep-learning stack, the solvers, plotting, tables, OSRM.
HEAVY = {"torch", "pyvrp", "hybgensea", "ortools", "matplotlib", "pandas", "pyarrow", "scipy", "distributed"}
OSRM_TOOLING = "olistvrp.roads.osrm"

# Loaded by every interpreter started with it on PYTHONPATH: at exit, its modules go to $MODULES_DUMP/<role>-<pid>.
SITECUSTOMIZE = """
import atexit, json, os, sys

def _dump():
    with open("/proc/self/cmdline", "rb") as f:
        command = f.read()
    role = "worker" if b"--multiprocessing-fork" in command else "tracker" if b"resource_tracker" in command else "main"
    with open(os.path.join(os.environ["MODULES_DUMP"], f"{role}-{os.getpid()}.json"), "w") as f:
        json.dump(sorted(sys.modules), f)

atexit.register(_dump)
"""


def _modules(tmp_path: Path, *args: str) -> dict[str, set[str]]:
    """{role-pid: modules} of every Python process the command started (the command itself is `main-*`)."""
    site, dump = tmp_path / "site", tmp_path / "dump"
    site.mkdir(exist_ok=True)
    dump.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(SITECUSTOMIZE)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)]), "MODULES_DUMP": str(dump)}
    run = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    found = {p.stem: set(json.loads(p.read_text())) for p in dump.glob("*.json")}
    assert any(name.startswith("main-") for name in found), found.keys()
    return found


def _heavy(modules: set[str]) -> set[str]:
    return {m.split(".")[0] for m in modules} & HEAVY | ({OSRM_TOOLING} & modules)


def test_import_olistvrp_imports_no_heavy_library_not_even_numpy(tmp_path):
    (modules,) = _modules(tmp_path, "-c", "import olistvrp; olistvrp.__version__").values()
    assert not _heavy(modules) and "numpy" not in modules
    assert {m for m in modules if m.startswith("olistvrp.")} == {"olistvrp.core", "olistvrp.core.version"}


@pytest.mark.parametrize("command", [["--help"], ["evaluate", "--help"], ["bench", "--help"], ["build", "--help"]])
def test_help_imports_no_heavy_library(tmp_path, command):
    for modules in _modules(tmp_path, "-m", "olistvrp", *command).values():
        assert not _heavy(modules), _heavy(modules)
        assert "tqdm" not in modules and not any(m.startswith("olistvrp.perf.") for m in modules)
        if command == ["--help"]:  # the list of commands, read from their sources: no command module runs
            assert "numpy" not in modules
            assert not [m for m in modules if m.startswith("olistvrp.cli.") and not m.split(".")[2].startswith("_")]


@pytest.mark.slow
def test_a_small_nn_pyvrp_evaluate_imports_only_what_its_jobs_need(tmp_path):
    dataset = write_native(tmp_path / "ds", [make_random_instance(12, seed=s).replace(name=f"i{s}") for s in range(2)])
    found = _modules(
        tmp_path, "-m", "olistvrp", "evaluate", "--dataset", str(dataset), "--solvers", "pyvrp", "--initializers", "nn",
        "--budgets", "0.1", "--workers", "2", "--results", str(tmp_path / "r.parquet"), "--no-progress",
    )  # fmt: skip
    driver = next(modules for name, modules in found.items() if name.startswith("main-"))
    workers = [modules for name, modules in found.items() if name.startswith("worker-")]
    assert 1 <= len(workers) <= 2  # a worker slow to exit is killed by the driver before it writes its list
    # The driver keeps the results (pyarrow, pandas) and checks the solver's name; no deep learning, no plots.
    assert _heavy(driver) <= {"pandas", "pyarrow", "pyvrp"}, _heavy(driver)
    for modules in workers:
        assert _heavy(modules) == {"pyvrp"}, _heavy(modules)  # the solver of its jobs, nothing else
        assert "olistvrp.initializers.nearest" in modules and "olistvrp.solvers.pyvrp_adapter" in modules
        assert not {"olistvrp.models.earli.infer", "olistvrp.solvers.ortools_adapter"} & modules
