"""A small real pool suite for tests: a random pool, instances sampled from it, best-known runs of PyVRP."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from olistvrp.instances import best_known as bk
from olistvrp.instances.sampling import PoolSampler
from olistvrp.instances.suites import load_suite, pack_pool_suite, seal

N_INSTANCES = 6
SIZE = 8


def pool(seed: int = 0, m: int = 24) -> tuple[np.ndarray, pd.DataFrame, list]:
    """(pool matrix, node table, instances sampled from it with their pool rows)."""
    rng = np.random.default_rng(seed)
    xy = rng.random((m, 2)) * 1000
    cost = np.rint(np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))).astype(np.int32)
    cost[np.arange(m), np.arange(m)] = 0
    is_depot = np.zeros(m, dtype=bool)
    is_depot[:3] = True
    demand = np.where(is_depot, 0, rng.integers(1, 10, m))
    ids = np.array([f"d{i}" if is_depot[i] else f"c{i}" for i in range(m)], dtype=object)
    sampler = PoolSampler(
        cost,
        demand,
        xy,
        is_depot,
        capacity=20,
        lat=xy[:, 0] / 1e5 - 23.5,
        lng=xy[:, 1] / 1e5 - 46.6,
        ids=ids,
        city="testcity",
        split="test",
        cost_unit="s",
        dataset="testcity",
    )
    batch = sampler.sample(N_INSTANCES, SIZE, np.random.default_rng(seed + 1))
    names = [f"testcity-test-n{SIZE}-{i:04d}" for i in range(N_INSTANCES)]
    instances = batch.instances(names=names, seed=seed)
    nodes = pd.DataFrame(
        {
            "kind": np.where(is_depot, "depot", "customer"),
            "id": ids.astype(str),
            "lat": xy[:, 0] / 1e5 - 23.5,
            "lng": xy[:, 1] / 1e5 - 46.6,
            "x": xy[:, 0],
            "y": xy[:, 1],
            "demand": demand,
        }
    )
    return cost, nodes, instances


def make_suite(root: Path, name: str = "test-roads-8", version: str = "1.0", seed: int = 0) -> Path:
    """A sealed pool suite under `root/name` with PyVRP best-known solutions."""
    cost, nodes, instances = pool(seed)
    folder = root / name
    meta = {
        "name": name,
        "version": version,
        "title": "Test pool",
        "licences": ["olist", "osm"],
        "build": ["(test fixture)"],
        "pool_customers": int((nodes["kind"] == "customer").sum()),
    }
    pack_pool_suite(folder, instances, cost, nodes, meta)
    bk.improve(load_suite(folder), folder / bk.FOLDER, "pyvrp", 0.05, 0, say=lambda _: None, progress=False)
    seal(folder)
    return folder
