import numpy as np
import pytest
import torch

from olistvrp.models.earli.decode_torch import Rollout, rollout
from olistvrp.models.earli.ppo import PPOConfig, ppo_update, returns_to_go, step_rewards

from .conftest import random_batch, tiny_policy


def _handmade_rollout() -> Rollout:
    # One row: 0 -> 1 -> 0 -> 2 -> 0 (loads 3 and 4 of capacity 10), then one padding step.
    t = lambda v, dt=torch.long: torch.tensor([v], dtype=dt)  # noqa: E731
    return Rollout(
        actions=t([1, 0, 2, 0, 0]),
        logp=torch.zeros(1, 5),
        values=None,
        step_cost=t([10, 10, 20, 20, 0]),
        closed_load=t([0, 3, 0, 4, 0]),
        closed=t([False, True, False, True, False], torch.bool),
        opened=t([True, False, True, False, False], torch.bool),
        active=t([True, True, True, True, False], torch.bool),
    )


class _Rows:
    scale = torch.tensor([10.0], dtype=torch.float64)
    capacity = torch.tensor([10])


def test_capacity_regularisation_charges_unused_capacity_at_each_route_end():
    ro = _handmade_rollout()
    plain = step_rewards(ro, _Rows, "capacity", 0.0, 1.0)
    assert torch.allclose(plain, torch.tensor([[-1.0, -1.0, -2.0, -2.0, 0.0]]))
    reg = step_rewards(ro, _Rows, "capacity", 2.0, 1.0)
    # route 1 leaves 7/10 unused, route 2 leaves 6/10: penalties 2*0.7 and 2*0.6 where the routes close
    assert torch.allclose(reg - plain, torch.tensor([[0.0, -1.4, 0.0, -1.2, 0.0]]))


def test_vehicle_regularisation_charges_each_vehicle_once():
    ro = _handmade_rollout()
    diff = step_rewards(ro, _Rows, "vehicle", 0.5, 1.0) - step_rewards(ro, _Rows, "vehicle", 0.0, 1.0)
    assert torch.allclose(diff, torch.tensor([[-0.5, 0.0, -0.5, 0.0, 0.0]]))


def test_returns_to_go_sum_the_future_rewards():
    r = torch.tensor([[-1.0, -2.0, -3.0, 0.0]])
    assert torch.equal(returns_to_go(r), torch.tensor([[-6.0, -5.0, -3.0, 0.0]]))


def test_unknown_regulariser_and_negative_lambda_are_refused():
    with pytest.raises(ValueError, match="regulariser"):
        PPOConfig(reg="fleet")
    with pytest.raises(ValueError, match="lambda"):
        PPOConfig(lam=-1.0)


def test_a_few_ppo_updates_lower_the_greedy_cost_on_a_tiny_problem():
    torch.set_num_threads(1)
    policy = tiny_policy(seed=0)
    # Switch off the built-in nearest-node prior so the start is a poor (near random) policy.
    with torch.no_grad():
        policy.logit_cost.fill_(-10.0)
    train = random_batch(10, 64, seed=11, asymmetric=False)
    before = rollout(policy, train, greedy=True).total_cost.double().mean()
    opt = torch.optim.Adam(policy.parameters(), lr=3e-3)
    gen = torch.Generator().manual_seed(0)
    cfg = PPOConfig(lr=3e-3, epochs=3, minibatches=2, entropy_coef=0.0)
    for _ in range(6):
        stats = ppo_update(policy, opt, train, cfg, gen)
    after = rollout(policy, train, greedy=True).total_cost.double().mean()
    assert np.isfinite(stats["value_loss"]) and stats["entropy"] > 0
    assert after < 0.9 * before, f"greedy cost {before:.0f} -> {after:.0f}: PPO did not learn"
