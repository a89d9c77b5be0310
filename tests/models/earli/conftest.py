"""Small models and instances for the RL tests (seconds, not minutes)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from olistvrp.instances.sampling import SampledBatch
from olistvrp.models.earli.data import TensorBatch
from olistvrp.models.earli.policy import AttentionPolicy, PolicyConfig, init_weights

TINY = PolicyConfig(width=32, heads=4, layers=1, ff=64)


def tiny_policy(seed: int = 0) -> AttentionPolicy:
    return init_weights(AttentionPolicy(TINY), torch.Generator().manual_seed(seed))


def random_batch(size: int, n: int, seed: int, capacity: int = 20, asymmetric: bool = True) -> TensorBatch:
    rng = np.random.default_rng(seed)
    xy = rng.random((n, size, 2))
    dist = np.sqrt(((xy[:, :, None] - xy[:, None]) ** 2).sum(-1)) * 1000
    if asymmetric:
        dist = dist * (1 + 0.3 * rng.random((n, size, size)))
    cost = np.rint(dist).astype(np.int64)
    for c in cost:
        np.fill_diagonal(c, 0)
    demand = rng.integers(1, 10, (n, size))
    demand[:, 0] = 0
    return tensors(cost, demand, xy, np.full(n, capacity))


def tensors(cost: np.ndarray, demand: np.ndarray, xy: np.ndarray, capacity: np.ndarray) -> TensorBatch:
    """The policy's view of hand-made (B,N,N), (B,N), (B,N,2), (B,) arrays."""
    b, n = demand.shape
    nodes = np.tile(np.arange(n), (b, 1))
    return TensorBatch.from_sampled(SampledBatch(nodes=nodes, cost=cost, demand=demand, xy=xy, capacity=capacity))


@pytest.fixture
def policy() -> AttentionPolicy:
    return tiny_policy()
