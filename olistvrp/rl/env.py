"""A batched CVRP environment in torch over explicit (asymmetric) cost matrices.

State per row: the current node, the load of the open route, the visited set.
A move to a customer serves it; a move to the depot closes the route. Masks
forbid visited customers, customers that do not fit in the remaining
capacity, and depot-to-depot moves (no empty routes). A row is finished when
every customer is served and the vehicle is back at the depot; finished rows
keep "moving" to the depot at zero cost so the batch steps in lock-step.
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
        self.current = torch.zeros(b, dtype=torch.long)
        self.load = torch.zeros(b, dtype=torch.long)
        self.visited = torch.zeros(b, n, dtype=torch.bool)
        self.visited[:, 0] = True  # the depot is never a customer to serve
        self.n_left = torch.full((b,), n - 1, dtype=torch.long)
        self.demand_left = batch.demand.sum(dim=1)
        self.total_demand = self.demand_left.clone()
        self.n_customers = n - 1

    @property
    def finished(self) -> torch.Tensor:
        return (self.n_left == 0) & (self.current == 0)

    def all_finished(self) -> bool:
        return bool(self.finished.all())

    def remaining(self) -> torch.Tensor:
        return self.batch.capacity - self.load

    def mask(self) -> torch.Tensor:
        """(B,N) bool: the moves allowed now."""
        fits = self.batch.demand <= self.remaining()[:, None]
        allowed = ~self.visited & fits
        # The depot closes a route; from the depot it is only the finished rows' padding move.
        allowed[:, 0] = (self.current != 0) | (self.n_left == 0)
        return allowed

    def context(self) -> torch.Tensor:
        """(B,3) floats for the decoder: remaining capacity / Q, fraction of
        customers left, fraction of demand left."""
        q = self.batch.capacity.float()
        return torch.stack(
            [
                self.remaining().float() / q,
                self.n_left.float() / max(self.n_customers, 1),
                self.demand_left.float() / self.total_demand.float().clamp_min(1),
            ],
            dim=1,
        )

    def step(self, action: torch.Tensor) -> StepInfo:
        active = ~self.finished
        cost = self.batch.cost[self.rows, self.current, action]
        to_depot = action == 0
        closed = to_depot & (self.current != 0)
        opened = (self.current == 0) & ~to_depot
        closed_load = torch.where(closed, self.load, torch.zeros_like(self.load))
        served = ~to_depot
        d = self.batch.demand[self.rows, action]
        self.visited[self.rows[served], action[served]] = True
        self.load = torch.where(to_depot, torch.zeros_like(self.load), self.load + d)
        self.n_left = self.n_left - served.long()
        self.demand_left = self.demand_left - torch.where(served, d, torch.zeros_like(d))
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
