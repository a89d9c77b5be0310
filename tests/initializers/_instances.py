"""Random instances for the baseline tests: asymmetric, non-metric integer costs,
random demands and capacities, drawn by hypothesis."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from olistvrp.core.instance import Instance


def random_instance(size: int, capacity: int, seed: int, fleet_slack: int = 0, max_cost: int = 1000) -> Instance:
    rng = np.random.default_rng(seed)
    cost = rng.integers(0, max_cost, (size, size))
    np.fill_diagonal(cost, 0)
    demand = rng.integers(1, capacity + 1, size)
    demand[0] = 0
    lb = max(1, -(-int(demand.sum()) // capacity))
    return Instance(
        name=f"hyp-{size}-{capacity}-{seed}",
        cost=cost,
        demand=demand,
        capacity=capacity,
        fleet=lb + fleet_slack,
        x=rng.random(size),
        y=rng.random(size),
        city="synthetic",
        seed=seed,
    )


@st.composite
def instances(draw, min_size: int = 2, max_size: int = 40) -> Instance:
    size = draw(st.integers(min_size, max_size))
    capacity = draw(st.integers(1, 60))
    seed = draw(st.integers(0, 2**32 - 1))
    slack = draw(st.integers(0, 3))
    return random_instance(size, capacity, seed, slack)
