"""Shared fixtures. Real-data tests skip (saying why) when OLISTVRP_DATA is unset;
CI sets it through .ci/run."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from olistvrp.core.instance import Instance
from olistvrp.core.paths import CENTRO_PBF, SAMPLE_DIR


def _data_root() -> Path | None:
    value = os.environ.get("OLISTVRP_DATA")
    if value and Path(value).is_dir():
        return Path(value)
    default = Path(__file__).resolve().parents[1].parent / "shared" / "data"
    return default if default.is_dir() else None


@pytest.fixture(scope="session")
def data_root() -> Path:
    root = _data_root()
    if root is None:
        pytest.skip("real data not found: set OLISTVRP_DATA to the shared data folder (CI does)")
    return root


@pytest.fixture(scope="session")
def olist_dir(data_root: Path) -> Path:
    return data_root / "olist"


@pytest.fixture(scope="session")
def cvrplib_dir(data_root: Path) -> Path:
    return data_root / "cvrplib"


@pytest.fixture(scope="session")
def centro_pbf() -> Path:
    """The shared data's centro extract, else the embedded copy (the same file, same sha256)."""
    root = _data_root()
    if root is not None and (root / "osm" / CENTRO_PBF).is_file():
        return root / "osm" / CENTRO_PBF
    return SAMPLE_DIR / "osm" / CENTRO_PBF


@pytest.fixture(scope="session")
def sample_olist_dir() -> Path:
    """The Olist subset embedded in the package (always there)."""
    return SAMPLE_DIR / "olist"


@pytest.fixture(scope="session")
def sample_dataset(tmp_path_factory: pytest.TempPathFactory, sample_olist_dir: Path) -> Path:
    """A small dataset built from the embedded sample (haversine costs: no OSRM), card included.
    Read-only for tests: copy it before changing files."""
    from olistvrp.cli import main

    out = tmp_path_factory.mktemp("sample-dataset") / "sample"
    code = main(
        [
            "build",
            "--city",
            "sao-paulo",
            "--raw-dir",
            str(sample_olist_dir),
            "--metric",
            "haversine",
            "--sizes",
            "12",
            "--n-train",
            "2",
            "--n-val",
            "2",
            "--n-test",
            "4",
            "--out",
            str(out),
            "--split-fractions",
            "0.4,0.3,0.3",
        ]
    )
    assert code == 0
    return out


def make_random_instance(size: int = 20, seed: int = 0, capacity: int = 50, asymmetric: bool = True) -> Instance:
    """A small Euclidean instance (optionally made asymmetric) for unit tests."""
    rng = np.random.default_rng(seed)
    xy = rng.random((size, 2))
    dist = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1)) * 1000
    if asymmetric:
        dist = dist * (1 + 0.2 * rng.random((size, size)))
        np.fill_diagonal(dist, 0)
    demand = rng.integers(1, 10, size)
    demand[0] = 0
    lb = -(-int(demand.sum()) // capacity)
    return Instance(
        name=f"rand-{size}-{seed}",
        cost=np.rint(dist).astype(np.int64),
        demand=demand,
        capacity=capacity,
        fleet=lb + 2,
        x=xy[:, 0],
        y=xy[:, 1],
        city="synthetic",
        split="test",
        cost_unit="1e-3 unit",
        seed=seed,
    )


@pytest.fixture
def small_instance() -> Instance:
    return make_random_instance()
