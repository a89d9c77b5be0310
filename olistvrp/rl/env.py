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

from olistvrp.rl.data import TensorBatch


@dataclass(frozen=True)
class StepInfo:
    cost: torch.Tensor  # (B,) int64, exact matrix cost of the move
    closed: torch.Tensor  # (B,) bool, the move returned to the depot and closed a route
    opened: torch.Tensor  # (B,) bool, the move left the depot (a new vehicle)
    closed_load: torch.Tensor  # (B,) int64, load of the route just closed (0 otherwise)
    active: torch.Tensor  # (B,) bool, the row was not finished before this move


class CVRPEnv:
    def __init__(self, batch: TensorBatch) -> None:
        self.batch = batch
        b, n = batch.demand.shape
        self.rows = torch.arange(b)
        self.n_customers = n - 1
        self.capacity = batch.capacity
        self.current = torch.zeros(b, dtype=torch.long)
        self.remaining_cap = batch.capacity.clone()
        self.unvisited = torch.ones(b, n, dtype=torch.bool)
        self.unvisited[:, 0] = False  # the depot is never a customer to serve
        self.n_left = torch.full((b,), n - 1, dtype=torch.long)
        self.demand_left = batch.demand.sum(dim=1)
        self._inv_q = 1.0 / batch.capacity.double()
        self._inv_total = 1.0 / self.demand_left.double().clamp_min(1)
        self._zero = torch.zeros(b, dtype=torch.long)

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
        allowed = self.unvisited & (self.batch.demand <= self.remaining_cap[:, None])
        # The depot closes a route; from the depot it is only the finished rows' padding move.
        allowed[:, 0] = (self.current != 0) | (self.n_left == 0)
        return allowed

    def context(self) -> torch.Tensor:
        """(B,3) floats for the decoder: remaining capacity / Q, fraction of
        customers left, fraction of demand left."""
        return torch.stack(
            [self.remaining_cap * self._inv_q, self.n_left / max(self.n_customers, 1), self.demand_left * self._inv_total],
            dim=1,
        ).float()

    def step(self, action: torch.Tensor) -> StepInfo:
        at_depot = self.current == 0
        active = (self.n_left != 0) | ~at_depot
        cost = self.batch.cost[self.rows, self.current, action]
        to_depot = action == 0
        closed = to_depot & ~at_depot
        opened = at_depot & ~to_depot
        closed_load = torch.where(closed, self.capacity - self.remaining_cap, self._zero)
        d = self.batch.demand.gather(1, action[:, None]).squeeze(1)  # 0 for the depot
        self.unvisited.scatter_(1, action[:, None], False)  # column 0 is never read as a customer
        self.remaining_cap = torch.where(to_depot, self.capacity, self.remaining_cap - d)
        self.n_left = self.n_left - (~to_depot).long()
        self.demand_left = self.demand_left - d
        self.current = action
        return StepInfo(cost=cost, closed=closed, opened=opened, closed_load=closed_load, active=active)


def tours_from_actions(actions: torch.Tensor) -> list[list[int]]:
    """Giant tours (starting and ending at 0) from (B,T) action sequences."""
    tours = []
    for row in actions.tolist():
        tour = [0]
        for a in row:
            if a == 0 and tour[-1] == 0:
                continue
            tour.append(int(a))
        if tour[-1] != 0:
            tour.append(0)
        tours.append(tour)
    return tours
