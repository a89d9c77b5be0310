"""The paper's synthetic CVRP set (EARLI section 4.2; Kool et al. 2019 for N=100).

- depot and customers i.i.d. uniform in the unit square, Euclidean costs;
- demands uniform in {1..9};
- capacity: 50 for N <= 150 nodes (the paper's N=100 setting, kept for the
  smaller curriculum sizes), uniform in {40..80} per instance for N > 150
  (the paper's N=200 and N=500 setting);
- costs are integers: round(1e4 * euclidean distance), cost_unit "1e-4 unit"
  (so a unit-square tour length L costs about 1e4 L; the rounding error per
  edge is at most 5e-5, far below solver gaps).

`generate` builds Instances (with fleet budgets) for files; `sample_batch`
gives stacked arrays for training. Optionally the customers (not the depot)
are warped by a barrel / pincushion distortion (olistvrp.instances.distortions).
"""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

from olistvrp.core.instance import Instance
from olistvrp.instances.distortions import distort
from olistvrp.instances.sampling import SampledBatch

COST_SCALE = 10_000
COST_UNIT = "1e-4 unit"
FIXED_CAPACITY_MAX_SIZE = 150
FIXED_CAPACITY = 50
CAPACITY_RANGE = (40, 80)  # inclusive
DEMAND_RANGE = (1, 9)  # inclusive


def capacity_rule(size: int) -> str:
    return (
        f"{FIXED_CAPACITY}" if size <= FIXED_CAPACITY_MAX_SIZE else f"uniform {CAPACITY_RANGE[0]}..{CAPACITY_RANGE[1]}"
    )


def euclidean_cost(xy: np.ndarray, scale: int = COST_SCALE) -> np.ndarray:
    """round(scale * |p_i - p_j|) for (B, N, 2) or (N, 2) points, int64 (B, N, N) / (N, N)."""
    xy = np.asarray(xy, dtype=np.float64)
    single = xy.ndim == 2
    batch = xy[None] if single else xy
    b, n, _ = batch.shape
    out = np.empty((b, n, n), dtype=np.int64)
    for i in range(b):
        # One instance at a time, in place: the (N, N) temporaries stay in cache (~8x faster than batched).
        x, y = batch[i, :, 0], batch[i, :, 1]
        dx = x[:, None] - x[None, :]
        dy = y[:, None] - y[None, :]
        dx *= dx
        dy *= dy
        dx += dy
        np.sqrt(dx, out=dx)
        dx *= scale
        out[i] = np.rint(dx, out=dx)
    return out[0] if single else out


def sample_batch(
    size: int,
    n: int,
    rng: np.random.Generator,
    *,
    distortion: str | None = None,
    alpha: float = 0.0,
    capacity: int | None = None,
    split: str = "train",
) -> SampledBatch:
    """n synthetic instances of `size` nodes (depot at 0) as stacked arrays."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy Generator (np.random.default_rng(seed)); no global state")
    if size < 2:
        raise ValueError(f"size must be at least 2 (a depot and a customer), got {size}")
    if n < 0:
        raise ValueError(f"number of instances must be >= 0, got {n}")
    # Draw order is fixed (coordinates, demands, capacities) so that a seed
    # gives the same instances whatever the distortion.
    xy = rng.random((n, size, 2))
    demand = rng.integers(DEMAND_RANGE[0], DEMAND_RANGE[1] + 1, size=(n, size), dtype=np.int64)
    demand[:, 0] = 0
    if capacity is not None:
        if capacity < DEMAND_RANGE[1]:
            raise ValueError(f"capacity {capacity} is below the largest demand {DEMAND_RANGE[1]}")
        caps = np.full(n, int(capacity), dtype=np.int64)
    elif size <= FIXED_CAPACITY_MAX_SIZE:
        caps = np.full(n, FIXED_CAPACITY, dtype=np.int64)
    else:
        caps = rng.integers(CAPACITY_RANGE[0], CAPACITY_RANGE[1] + 1, size=n, dtype=np.int64)
    if distortion is not None:
        xy[:, 1:] = distort(xy[:, 1:], distortion, alpha)
    meta: dict[str, Any] = {
        "generator": "uniform unit square, euclidean",
        "cost_scale": COST_SCALE,
        "capacity_rule": capacity_rule(size) if capacity is None else f"fixed {capacity}",
        "distortion": distortion,
        "alpha": float(alpha) if distortion else 0.0,
    }
    return SampledBatch(
        nodes=np.broadcast_to(np.arange(size, dtype=np.int64), (n, size)).copy(),
        cost=euclidean_cost(xy),
        demand=demand,
        xy=xy,
        capacity=caps,
        city="synthetic",
        split=split,
        cost_unit=COST_UNIT,
        dataset=set_name(distortion, alpha),
        meta=meta,
    )


def set_name(distortion: str | None = None, alpha: float = 0.0) -> str:
    return "synthetic" if not distortion else f"synthetic-{distortion}{float(alpha):g}"


def set_rng(seed: int, size: int, split: str) -> np.random.Generator:
    """The stream of one set: sizes and splits drawn with the same seed are independent
    (no shared prefix), while a distortion reuses the undistorted draws."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(size), zlib.crc32(split.encode())]))


def generate(
    size: int,
    n: int,
    seed: int,
    *,
    split: str = "test",
    distortion: str | None = None,
    alpha: float = 0.0,
    capacity: int | None = None,
    exact_fleet: bool | str = "bnb",
) -> list[Instance]:
    """n synthetic Instances named `synthetic-<split>-n<size>-<i>` with fleet budgets.

    Drawn from `set_rng(seed, size, split)`; the same seed with a distortion
    gives the same instances with warped customers (Figure 6's alpha sweep).
    """
    batch = sample_batch(
        size, n, set_rng(seed, size, split), distortion=distortion, alpha=alpha, capacity=capacity, split=split
    )
    base = set_name(distortion, alpha)
    names = [f"{base}-{split}-n{size}-{i:04d}" for i in range(n)]
    extra = [{"index": i, "seed": int(seed)} for i in range(n)]
    # Synthetic nodes have no pool rows: drop that field from the provenance.
    instances = batch.instances(names=names, seed=seed, exact_fleet=exact_fleet, extra_provenance=extra)
    return [
        inst.replace(provenance={k: v for k, v in inst.provenance.items() if k != "pool_rows"}) for inst in instances
    ]
