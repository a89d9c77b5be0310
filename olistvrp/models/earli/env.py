"""A batched CVRP environment in torch over explicit (asymmetric) cost matrices.

State per row: the current node, the remaining capacity of the open route,
the unvisited set. A move to a customer serves it; a move to the depot closes
the route. Masks forbid visited customers, customers that do not fit in the
remaining capacity, and depot-to-depot moves (no empty routes). A row is
finished when every customer is served and the vehicle is back at the depot;
finished rows keep "moving" to the depot at zero cost so the batch steps in
lock-step.

The decoder calls `mask`, `context` and `step` once per node visited, so
they are written with few tensor operations (the inference hot loop).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from olistvrp.models.earli.data import TensorBatch


@dataclass(frozen=True)
class StepInfo:
    cost: torch.Tensor  # (B,) int64, exact matrix cost of the move
    closed: torch.Tensor  # (B,) bool, the move returned to the depot and closed a route
    opened: torch.Tensor  # (B,) bool, the move left the depot (a new vehicle)
    closed_load: torch.Tensor  # (B,) int64, load of the route just closed (0 otherwise)
    active: torch.Tensor  # (B,) bool, the row was not finished before this move


class CVRPEnv:
    """`rows` decoding rows per instance of `batch` (instance-major): the
    matrices are read through each row's instance, never copied per row.

    With `fleet` (B,) given, the depot is also masked while closing the route
    would leave more demand than the vehicles not yet used can carry
    (remaining demand > (fleet - routes opened) * Q), unless no customer fits:
    a decoder that knows the fleet budget keeps within it more often."""

    def __init__(self, batch: TensorBatch, rows: int = 1, fleet: torch.Tensor | None = None) -> None:
        self.batch = batch
        b, n = batch.demand.shape
        dev = batch.cost.device
        r = b * rows
        self.instance_of_row = torch.arange(r, device=dev) // rows
        self.rows = torch.arange(r, device=dev)
        self.n_customers = n - 1
        self.demand = batch.demand if rows == 1 else batch.demand.repeat_interleave(rows, dim=0)
        self.capacity = batch.capacity if rows == 1 else batch.capacity.repeat_interleave(rows, dim=0)
        self.current = torch.zeros(r, dtype=torch.long, device=dev)
        self.remaining_cap = self.capacity.clone()
        self.unvisited = torch.ones(r, n, dtype=torch.bool, device=dev)
        self.unvisited[:, 0] = False  # the depot is never a customer to serve
        self.n_left = torch.full((r,), n - 1, dtype=torch.long, device=dev)
        self.demand_left = self.demand.sum(dim=1)
        self._inv_q = 1.0 / self.capacity.double()
        self._inv_total = 1.0 / self.demand_left.double().clamp_min(1)
        self._zero = torch.zeros(r, dtype=torch.long, device=dev)
        # Exact step costs from the flat matrix: one `take` per step at (instance, current, action).
        self._cost_flat = batch.cost.reshape(-1)
        self._cost_offset = self.instance_of_row * (n * n)
        self._n = n
        # context() = [remaining cap, customers left, demand left] * these
        self._context_scale = torch.stack(
            [self._inv_q, torch.full_like(self._inv_q, 1.0 / max(n - 1, 1)), self._inv_total], dim=1
        )
        self.fleet = None
        if fleet is not None:
            fleet = torch.as_tensor(fleet, dtype=torch.long, device=dev)
            self.fleet = fleet if rows == 1 else fleet.repeat_interleave(rows, dim=0)
            self.opened = torch.zeros(r, dtype=torch.long, device=dev)

    @property
    def finished(self) -> torch.Tensor:
        return (self.n_left == 0) & (self.current == 0)

    @property
    def visited(self) -> torch.Tensor:
        visited = ~self.unvisited
        visited[:, 0] = True
        return visited

    def all_finished(self) -> bool:
        return bool(self.finished.all())

    def remaining(self) -> torch.Tensor:
        return self.remaining_cap

    def mask(self) -> torch.Tensor:
        """(B,N) bool: the moves allowed now."""
        allowed = self.unvisited & (self.demand <= self.remaining_cap[:, None])
        # The depot closes a route; from the depot it is only the finished rows' padding move.
        may_close = self.current != 0
        if self.fleet is not None:
            spare = (self.fleet - self.opened) * self.capacity  # what the vehicles not yet used can carry
            may_close = may_close & ((self.demand_left <= spare) | ~allowed[:, 1:].any(dim=1))
        allowed[:, 0] = may_close | (self.n_left == 0)
        return allowed

    def context(self) -> torch.Tensor:
        """(B,3) floats for the decoder: remaining capacity / Q, fraction of
        customers left, fraction of demand left."""
        return (torch.stack([self.remaining_cap, self.n_left, self.demand_left], dim=1) * self._context_scale).float()

    def step(self, action: torch.Tensor, loads: bool = True) -> StepInfo:
        """Take one move per row. Without `loads`, `closed_load` is left 0 (inference does not read it)."""
        at_depot = self.current == 0
        active = (self.n_left != 0) | ~at_depot
        cost = self._cost_flat.take(self._cost_offset + self.current * self._n + action)
        to_depot = action == 0
        closed = to_depot & ~at_depot
        opened = at_depot & ~to_depot
        closed_load = torch.where(closed, self.capacity - self.remaining_cap, self._zero) if loads else self._zero
        d = self.demand.gather(1, action[:, None]).squeeze(1)  # 0 for the depot
        self.unvisited.scatter_(1, action[:, None], False)  # column 0 is never read as a customer
        self.remaining_cap = torch.where(to_depot, self.capacity, self.remaining_cap - d)
        self.n_left = self.n_left - (action != 0).long()
        self.demand_left = self.demand_left - d
        if self.fleet is not None:
            self.opened = self.opened + opened.long()
        self.current = action
        return StepInfo(cost=cost, closed=closed, opened=opened, closed_load=closed_load, active=active)
