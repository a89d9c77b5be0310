"""Shared fixtures. Real-data tests skip (saying why) when OLISTVRP_DATA is unset;
CI sets it through .ci/run."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from olistvrp.instance import Instance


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
def centro_pbf(data_root: Path) -> Path:
    return data_root / "osm" / "sao-paulo-centro.osm.pbf"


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
        name=f"rand-{size}-{seed}", cost=np.rint(dist).astype(np.int64), demand=demand, capacity=capacity,
        fleet=lb + 2, x=xy[:, 0], y=xy[:, 1], city="synthetic", split="test", cost_unit="1e-3 unit", seed=seed,
    )


@pytest.fixture
def small_instance() -> Instance:
    return make_random_instance()
