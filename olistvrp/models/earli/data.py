"""The policy's tensor view of a `SampledBatch`, plus the features the policy reads.

All costs enter the network divided by a per-instance scale (the mean
off-diagonal cost), so unit-square Euclidean instances and road-second
matrices look alike to it; the integer matrix is kept for exact costs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from olistvrp.instances.sampling import SampledBatch

N_NEIGHBOURS = 8  # k nearest nodes (by road cost) whose costs become node features
N_NODE_FEATURES = 1 + 1 + 2 + 2 + 2 * N_NEIGHBOURS
_FIELDS = ("cost", "cost_norm", "demand", "capacity", "xy", "scale")


@dataclass(frozen=True)
class TensorBatch:
    """B instances of the same size N, ready for the environment and policy."""

    cost: torch.Tensor  # (B,N,N) int64, the exact matrix
    cost_norm: torch.Tensor  # (B,N,N) float32, cost / scale
    demand: torch.Tensor  # (B,N) int64
    capacity: torch.Tensor  # (B,) int64
    xy: torch.Tensor  # (B,N,2) float32, normalised to [0,1] per instance
    scale: torch.Tensor  # (B,) float64, the per-instance cost scale

    @property
    def size(self) -> int:
        return int(self.cost.shape[1])

    @property
    def batch_size(self) -> int:
        return int(self.cost.shape[0])

    @classmethod
    def from_sampled(cls, batch: SampledBatch, device: torch.device | str = "cpu") -> TensorBatch:
        """The policy's view of a `SampledBatch`: exact int64 costs, costs over the
        per-instance scale, and coordinates normalised to [0,1] per instance."""
        cost = np.asarray(batch.cost)
        if cost.ndim != 3 or cost.shape[1] != cost.shape[2]:
            raise ValueError(f"cost must be (B,N,N), got {cost.shape}")
        b, n, _ = cost.shape
        if n < 2:
            raise ValueError("instances need a depot and at least one customer")
        cost_t = torch.as_tensor(np.ascontiguousarray(cost, dtype=np.int64))
        off = ~torch.eye(n, dtype=torch.bool)
        scale = cost_t[:, off].double().mean(dim=1).clamp_min(1e-9)
        cost_norm = (cost_t.double() / scale[:, None, None]).float()
        xy = np.asarray(batch.xy, dtype=np.float64)
        lo = xy.min(axis=1, keepdims=True)
        span = (xy.max(axis=1, keepdims=True) - lo).max(axis=2, keepdims=True)
        xy_n = (xy - lo) / np.maximum(span, 1e-12)
        return cls(
            cost=cost_t,
            cost_norm=cost_norm,
            demand=torch.as_tensor(np.asarray(batch.demand, dtype=np.int64)),
            capacity=torch.as_tensor(np.asarray(batch.capacity, dtype=np.int64).reshape(b)),
            xy=torch.as_tensor(xy_n, dtype=torch.float32),
            scale=scale,
        ).to(device)

    def to(self, device: torch.device | str) -> TensorBatch:
        """The same batch on `device` (itself when already there)."""
        if self.cost.device == torch.device(device):
            return self
        return TensorBatch(*(getattr(self, f).to(device) for f in _FIELDS))

    def repeat(self, k: int) -> TensorBatch:
        """Each instance k times in a row (instance-major), for K rollouts each."""
        if k == 1:
            return self
        rep = lambda t: t.repeat_interleave(k, dim=0)  # noqa: E731
        return TensorBatch(*(rep(getattr(self, f)) for f in _FIELDS))

    def node_features(self) -> torch.Tensor:
        """(B,N,F): demand/Q, is-depot, xy, cost to/from the depot, and the costs
        to and from the k nearest nodes (sorted), all per-instance normalised."""
        b, n = self.demand.shape
        dem = (self.demand.float() / self.capacity.float()[:, None]).unsqueeze(-1)
        is_depot = torch.zeros(b, n, 1, device=self.cost.device)
        is_depot[:, 0] = 1.0
        c = self.cost_norm
        depot = torch.stack([c[:, :, 0], c[:, 0, :]], dim=-1)
        k = min(N_NEIGHBOURS, n - 1)
        big = torch.eye(n, device=self.cost.device).unsqueeze(0) * 1e9  # exclude the node itself
        out_k = torch.topk(c + big, k, dim=2, largest=False).values
        in_k = torch.topk(c.transpose(1, 2) + big, k, dim=2, largest=False).values
        if k < N_NEIGHBOURS:  # tiny instances: pad with the largest value seen
            pad = N_NEIGHBOURS - k
            out_k = torch.cat([out_k, out_k[:, :, -1:].expand(b, n, pad)], dim=2)
            in_k = torch.cat([in_k, in_k[:, :, -1:].expand(b, n, pad)], dim=2)
        return torch.cat([dem, is_depot, self.xy, depot, out_k, in_k], dim=-1)


def select(batch: TensorBatch, rows: torch.Tensor) -> TensorBatch:
    """The sub-batch of the given rows."""
    return TensorBatch(*(getattr(batch, f)[rows] for f in _FIELDS))
