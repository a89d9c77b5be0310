"""The installed layout: one top-level package, every run-time file as package data, a wheel that works
from any folder (pyproject.toml)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from fnmatch import fnmatch
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
# What the package folders hold that is not installed: byte code, and nothing else.
SKIP = ("__pycache__", "*.pyc")


def _package_folders() -> dict[Path, str]:
    """Every folder of the package tree -> its package."""
    found = {}
    for folder, dirs, _ in os.walk(ROOT / "olistvrp"):
        dirs[:] = [d for d in dirs if not any(fnmatch(d, s) for s in SKIP)]
        found[Path(folder)] = ".".join(Path(folder).relative_to(ROOT).parts)
    return found


def test_one_top_level_package_and_no_links_in_it():
    assert CONFIG["packages"]["find"]["include"] == ["olistvrp*"]
    links = [p for p in (ROOT / "olistvrp").rglob("*") if p.is_symlink()]
    assert links == [], f"links in the package tree: {links}"


def test_package_data_names_only_files_that_exist_and_every_data_file_is_named():
    data = CONFIG["package-data"]
    folders = {package: folder for folder, package in _package_folders().items()}
    for package, patterns in data.items():
        assert package in folders, f"package data for {package}, which is no folder of the tree"
        for pattern in patterns:
            assert list(folders[package].glob(pattern)), f"{package}: {pattern!r} matches no file"
    for folder, package in _package_folders().items():
        for path in folder.iterdir():
            if path.is_file() and path.suffix != ".py" and not any(fnmatch(path.name, s) for s in SKIP):
                assert any(fnmatch(path.name, p) for p in data.get(package, ())), (
                    f"{path.relative_to(ROOT)} is read at run time but is not package data of {package}"
                )


def _copy_source(target: Path) -> Path:
    """The files a wheel is built from, copied, so the build leaves the working tree alone."""
    top = {".git", ".venv", "build", "dist", "datasets", "reports", "runs", "tests", ".pytest_cache", ".hypothesis"}

    def ignore(folder: str, names: list[str]) -> list[str]:
        at_top = Path(folder) == ROOT
        return [n for n in names if (at_top and n in top) or n == "__pycache__" or n.endswith(".egg-info")]

    shutil.copytree(ROOT, target, ignore=ignore, symlinks=True)
    return target


@pytest.mark.slow
@pytest.mark.osrm
def test_the_wheel_installs_only_olistvrp_and_builds_sao_paulo_from_another_folder(tmp_path):
    source = _copy_source(tmp_path / "src")
    wheels, site, elsewhere = tmp_path / "wheels", tmp_path / "site", tmp_path / "elsewhere"
    elsewhere.mkdir()
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    built = subprocess.run(
        [*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(wheels), str(source)],
        capture_output=True,
        text=True,
    )
    assert built.returncode == 0, built.stderr[-3000:]
    (wheel,) = wheels.glob("olistvrp-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert {n.split("/")[0] for n in names} == {"olistvrp", f"{wheel.name.split('-py')[0]}.dist-info"}
    for expected in (
        "olistvrp/roads/extracts.json",
        "olistvrp/models/deepaco/solver.py",
        "olistvrp/models/deepaco/checkpoints/synthetic-100.pt",
        "olistvrp/checkpoints/README.md",
        "olistvrp/sample_data/osm/sao-paulo-centro.osm.pbf",
    ):
        assert expected in names
    sources = {f"olistvrp/{p.relative_to(ROOT / 'olistvrp').as_posix()}" for p in (ROOT / "olistvrp").rglob("*.py")}
    assert sources - set(names) == set(), "modules of the tree missing from the wheel"

    installed = subprocess.run(
        [*pip, "install", "--no-deps", "--target", str(site), str(wheel)], capture_output=True, text=True
    )
    assert installed.returncode == 0, installed.stderr[-3000:]
    assert sorted(p.name for p in site.iterdir()) == ["bin", "olistvrp", wheel.name.split("-py")[0] + ".dist-info"]

    # From another folder, the installed copy and nothing of the repository.
    env = {k: v for k, v in os.environ.items() if k not in ("OLISTVRP_DATA", "PYTHONPATH")}
    env["PYTHONPATH"] = str(site)
    check = (
        "import importlib.util, olistvrp; from olistvrp import build, evaluate, report, solve, load; "
        "import olistvrp.models.deepaco.solver; from olistvrp.roads.extracts import TABLE; "
        "print(olistvrp.__file__); print(TABLE); print(importlib.util.find_spec('baselines'))"
    )
    out = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True, cwd=elsewhere, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    module, table, other = out.stdout.split("\n")[:3]
    assert Path(module).is_relative_to(site) and Path(table).is_relative_to(site) and other == "None"

    # The command of the wheel, without $OLISTVRP_DATA: the embedded sample and the named centro extract.
    command = [
        str(site / "bin" / "olistvrp"),
        "build",
        "--city",
        "sao-paulo",
        "--osm",
        "sao-paulo-centro",
        "--split-fractions",
        "0.34,0.33,0.33",
        "--sizes",
        "20",
        "--n-train",
        "2",
        "--n-val",
        "1",
        "--n-test",
        "2",
        "--seed",
        "0",
        "--out",
        "sp",
    ]
    run = subprocess.run(command, capture_output=True, text=True, cwd=elsewhere, env=env, timeout=600)
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    assert "extracts table" not in run.stderr
    instances = subprocess.run(
        [
            sys.executable,
            "-c",
            "import olistvrp; i = olistvrp.load('sp/instances-test-n20.npz'); print(len(i), i[0].cost_unit, i[0].city)",
        ],
        capture_output=True,
        text=True,
        cwd=elsewhere,
        env=env,
    )
    assert instances.stdout.split() == ["2", "s", "sao-paulo"], instances.stderr[-2000:]
