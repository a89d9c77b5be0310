import numpy as np
import torch

from olistvrp.core.instance import Instance, Solution, check_solution
from olistvrp.models.earli.decode_torch import rollout
from olistvrp.models.earli.env import CVRPEnv

from .conftest import random_batch, tensors


def _instance(batch, i: int) -> Instance:
    n = batch.size
    return Instance(
        name=f"t{i}",
        cost=batch.cost[i].numpy(),
        demand=batch.demand[i].numpy(),
        capacity=int(batch.capacity[i]),
        fleet=n - 1,
        x=np.zeros(n),
        y=np.zeros(n),
    )


def test_random_moves_within_the_mask_give_feasible_tours_and_exact_costs():
    batch = random_batch(15, 6, seed=1)
    env = CVRPEnv(batch)
    gen = torch.Generator().manual_seed(0)
    actions, costs, closed = [], [], []
    while not env.all_finished():
        mask = env.mask()
        assert mask.any(dim=1).all(), "every row must have a legal move"
        # Uniform random legal move: the environment alone must keep tours feasible.
        probs = mask.float() / mask.float().sum(1, keepdim=True)
        a = torch.multinomial(probs, 1, generator=gen).squeeze(1)
        info = env.step(a)
        actions.append(a)
        costs.append(info.cost)
        closed.append(info.closed)
    actions = torch.stack(actions, 1)
    total = torch.stack(costs, 1).sum(1)
    n_closed = torch.stack(closed, 1).sum(1)
    # Decoded the way the library decodes (rl.infer): action rows read as giant tours.
    for i, row in enumerate(actions.tolist()):
        inst = _instance(batch, i)
        sol = Solution.from_giant_tour(row)
        assert check_solution(inst, sol) == []
        assert sol.cost(inst) == int(total[i])
        # no empty routes: every route the environment closed holds a customer
        assert sol.n_routes == int(n_closed[i])


def test_masks_forbid_visited_and_non_fitting_customers_and_depot_loops():
    batch = random_batch(6, 1, seed=2, capacity=10)
    env = CVRPEnv(batch)
    mask = env.mask()
    assert not mask[0, 0], "at the depot with customers left, the depot is forbidden"
    first = int(torch.nonzero(mask[0, 1:])[0]) + 1
    env.step(torch.tensor([first]))
    mask = env.mask()
    assert not mask[0, first], "a visited customer is forbidden"
    assert mask[0, 0], "away from the depot, returning is allowed"
    remaining = 10 - int(batch.demand[0, first])
    too_big = batch.demand[0] > remaining
    assert not (mask[0] & too_big).any(), "customers that do not fit are forbidden"


def test_costs_are_read_in_the_driving_direction():
    cost = np.array([[0, 1, 100], [50, 0, 2], [3, 70, 0]])
    batch = tensors(cost[None], np.array([[0, 1, 1]]), np.zeros((1, 3, 2)), np.array([5]))
    env = CVRPEnv(batch)
    total = sum(int(env.step(torch.tensor([a])).cost) for a in (1, 2, 0))
    assert total == 1 + 2 + 3  # 0->1->2->0, not the reverse direction (100 + 70 + 50)
    assert env.all_finished()


def test_policy_rollout_solutions_are_feasible_with_matrix_costs(policy):
    batch = random_batch(20, 4, seed=3)
    ro = rollout(policy, batch, n_per_instance=3, generator=torch.Generator().manual_seed(1))
    rows = batch.repeat(3)
    for r, row in enumerate(ro.actions.tolist()):
        inst = _instance(rows, r)
        sol = Solution.from_giant_tour(row)
        assert check_solution(inst, sol) == []
        assert sol.cost(inst) == int(ro.total_cost[r])
        assert sol.n_routes == int(ro.n_routes[r])
