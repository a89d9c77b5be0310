"""Vectorised ant construction and the pheromone update of ACO.

All ants of all instances of a batch move in lock-step in torch: at each step
every ant picks its next node with probability proportional to

    pheromone * (heatmap + eps)^alpha * (1 / cost)^beta

over its feasible moves (unvisited customers that fit the remaining capacity;
the depot unless the ant stands on it). The log-probability of each tour is
kept differentiable with respect to the heatmap, which is what REINFORCE
trains; at inference the same code runs under `torch.no_grad()`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from olistvrp.core.instance import Instance, Solution

# Off-graph edges keep a small weight so an ant whose neighbours are all
# visited can still reach the rest (the reference's heatmap epsilon).
HEATMAP_EPS = 1e-10


@dataclass(frozen=True)
class AntParams:
    alpha: float = 1.0  # heatmap exponent
    beta: float = 1.0  # inverse-cost exponent


@dataclass(frozen=True)
class AntTours:
    """Tours of A ants on each of B instances."""

    tours: np.ndarray  # (B, A, T) int64: visited nodes in order, 0 = depot, trailing 0s pad
    log_prob: torch.Tensor  # (B, A): sum of the log-probabilities of the moves

    def solutions(self, b: int) -> list[Solution]:
        return [Solution.from_giant_tour(row) for row in self.tours[b]]


def log_weights(
    heatmap: torch.Tensor, cost: torch.Tensor, params: AntParams, pheromone: torch.Tensor | None = None
) -> torch.Tensor:
    """(B, n, n) log of the unnormalised move weights; differentiable in `heatmap`."""
    scale = cost.sum(dim=(1, 2), keepdim=True) / (cost.shape[1] * (cost.shape[1] - 1))
    relative = (cost / scale.clamp_min(1e-12)).clamp_min(1e-6)
    out = params.alpha * torch.log(heatmap + HEATMAP_EPS) - params.beta * torch.log(relative)
    if pheromone is not None:
        out = out + torch.log(pheromone)
    return out


def construct(
    weights: torch.Tensor,
    demand: torch.Tensor,
    capacity: torch.Tensor,
    n_ants: int,
    generator: torch.Generator,
) -> AntTours:
    """Sample `n_ants` tours per instance from log move weights (B, n, n).

    demand (B, n) and capacity (B,) are integer tensors. Every tour visits each
    customer once and never exceeds the capacity (each demand must fit alone).
    """
    b, n, _ = weights.shape
    if n_ants < 1:
        raise ValueError(f"n_ants must be positive, got {n_ants}")
    if torch.any(demand.max(dim=1).values > capacity):
        raise ValueError("a customer's demand exceeds the capacity: no feasible tour exists")
    demand = demand.to(torch.int64)
    cur = torch.zeros((b, n_ants), dtype=torch.int64)
    remaining = capacity.to(torch.int64)[:, None].expand(b, n_ants).clone()
    visited = torch.zeros((b, n_ants, n), dtype=torch.bool)
    visited[:, :, 0] = True
    left = torch.full((b, n_ants), n - 1, dtype=torch.int64)  # customers not yet visited
    dem = demand[:, None, :].expand(b, n_ants, n)
    log_prob = torch.zeros((b, n_ants), dtype=weights.dtype)
    steps: list[torch.Tensor] = []
    neg_inf = torch.tensor(float("-inf"), dtype=weights.dtype)
    rows = torch.arange(b)[:, None]
    # Each step visits one customer or returns to the depot, and no two returns
    # are consecutive, so 2n steps always suffice.
    for _ in range(2 * n):
        fits = (~visited) & (dem <= remaining[:, :, None])
        any_fit = fits.any(dim=2)
        finished = (left == 0) & (cur == 0)
        if bool(finished.all()):
            break
        allowed = fits.clone()
        # The depot: allowed when away from it; forced when nothing fits or all is done.
        allowed[:, :, 0] = (cur != 0) | ~any_fit
        logits = torch.where(allowed, weights[rows, cur], neg_inf)
        logp = torch.log_softmax(logits, dim=2)
        nxt = _sample(logp.detach(), allowed, generator)
        # Ants that are done stand still at the depot and add nothing.
        nxt = torch.where(finished, torch.zeros_like(nxt), nxt)
        picked = logp.gather(2, nxt[:, :, None]).squeeze(2)
        log_prob = log_prob + torch.where(finished, torch.zeros_like(picked), picked)
        visited.scatter_(2, nxt[:, :, None], True)
        left = left - (nxt != 0).to(torch.int64)
        at_depot = nxt == 0
        remaining = torch.where(at_depot, capacity[:, None].expand(b, n_ants), remaining - demand.gather(1, nxt))
        cur = nxt
        steps.append(nxt)
    else:
        raise RuntimeError("ant construction did not finish in 2n steps (a bug)")
    tours = torch.stack(steps, dim=2).numpy() if steps else np.zeros((b, n_ants, 0), np.int64)
    return AntTours(tours=tours.astype(np.int64), log_prob=log_prob)


def _sample(logp: torch.Tensor, allowed: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """One draw per ant by inverse CDF (torch.multinomial is ~15x slower here)."""
    cdf = logp.exp().cumsum(dim=2)
    u = torch.rand(cdf.shape[:2] + (1,), generator=generator, dtype=cdf.dtype) * cdf[:, :, -1:]
    nxt = torch.searchsorted(cdf, u, right=True).squeeze(2).clamp_max(cdf.shape[2] - 1)
    # Rounding at the top of the CDF can land on a zero-probability tail node: take the likeliest move.
    ok = allowed.gather(2, nxt[:, :, None]).squeeze(2)
    if bool(ok.all()):
        return nxt
    return torch.where(ok, nxt, logp.argmax(dim=2))


def tour_costs(cost: np.ndarray, tours: np.ndarray) -> np.ndarray:
    """(B, A) cost of each tour on cost (B, n, n), the depot closing every tour."""
    b, a, t = tours.shape
    path = np.concatenate([np.zeros((b, a, 1), np.int64), tours, np.zeros((b, a, 1), np.int64)], axis=2)
    bi = np.arange(b)[:, None, None]
    return cost[bi, path[:, :, :-1], path[:, :, 1:]].sum(axis=2)


def solution_edges(solution: Solution) -> tuple[np.ndarray, np.ndarray]:
    tour = np.asarray(solution.giant_tour(), dtype=np.int64)
    return tour[:-1], tour[1:]


def update_pheromone(
    pheromone: np.ndarray,
    solutions: list[Solution],
    costs: list[float],
    *,
    rho: float,
    reference_cost: float,
    bounds: tuple[float, float] = (0.05, 20.0),
) -> np.ndarray:
    """Evaporate by `rho`, then each solution deposits reference_cost / cost on its edges.

    Depositing relative to a reference cost keeps pheromone unit-free (costs
    can be seconds or metres); the bounds stop any edge from being ruled out
    or from taking over (max-min ant system).
    """
    if not 0.0 < rho <= 1.0:
        raise ValueError(f"rho must lie in (0, 1], got {rho}")
    updated = pheromone * (1.0 - rho)
    for solution, c in zip(solutions, costs, strict=False):
        src, dst = solution_edges(solution)
        np.add.at(updated, (src, dst), reference_cost / max(float(c), 1e-12))
    return np.clip(updated, *bounds)


def instance_tensors(instances: list[Instance]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """cost (B,n,n) float32, demand (B,n) int64, capacity (B,) int64 of same-size instances."""
    sizes = {inst.size for inst in instances}
    if len(sizes) != 1:
        raise ValueError(f"a batch needs instances of one size, got sizes {sorted(sizes)}")
    cost = torch.from_numpy(np.stack([inst.cost for inst in instances]).astype(np.float32))
    demand = torch.from_numpy(np.stack([inst.demand for inst in instances]))
    capacity = torch.tensor([inst.capacity for inst in instances], dtype=torch.int64)
    return cost, demand, capacity
