import numpy as np
import pytest
import torch

from olistvrp.models.earli.data import N_NODE_FEATURES
from olistvrp.models.earli.decode_torch import rollout
from olistvrp.models.earli.env import CVRPEnv
from olistvrp.models.earli.policy import AttentionPolicy, PolicyConfig

from .conftest import random_batch, tensors


def test_greedy_decoding_is_deterministic(policy):
    batch = random_batch(25, 3, seed=4)
    a = rollout(policy, batch, greedy=True).actions
    b = rollout(policy, batch, greedy=True).actions
    assert torch.equal(a, b)


def test_sampling_is_reproducible_from_the_generator_and_varies_with_seed(policy):
    batch = random_batch(25, 2, seed=5)
    draw = lambda s: rollout(policy, batch, n_per_instance=4, generator=torch.Generator().manual_seed(s)).actions  # noqa: E731
    assert torch.equal(draw(7), draw(7))
    assert not torch.equal(draw(7), draw(8))


def test_mixed_greedy_rows_match_a_pure_greedy_decode(policy):
    batch = random_batch(20, 1, seed=6)
    greedy = torch.tensor([True, False, False, False])
    mixed = rollout(
        policy, batch, n_per_instance=4, greedy=greedy, temperature=0.3, generator=torch.Generator().manual_seed(0)
    )
    pure = rollout(policy, batch, greedy=True)
    t = pure.actions.shape[1]
    assert torch.equal(mixed.actions[0, :t], pure.actions[0])
    assert int(mixed.total_cost[0]) == int(pure.total_cost[0])


def test_single_step_and_parallel_steps_agree(policy):
    batch = random_batch(12, 3, seed=7)
    ro = rollout(policy, batch, greedy=True, record=True, with_value=True)
    cache = policy.encode(batch)
    logits, values = policy.steps(cache, ro.current, ro.context, ro.mask, with_value=True)
    t = 3
    one, v1 = policy.step(cache, ro.current[:, t], ro.context[:, t], ro.mask[:, t], with_value=True)
    finite = torch.isfinite(one)
    assert torch.equal(finite, torch.isfinite(logits[:, t]))
    assert torch.allclose(one[finite], logits[:, t][finite], atol=1e-5)
    assert torch.allclose(v1, values[:, t], atol=1e-5)
    assert torch.allclose(values, ro.values, atol=1e-5)


def test_road_costs_change_the_policy_even_with_identical_coordinates(policy):
    # Same points, two different cost matrices: a model that read only coordinates could not tell them apart.
    rng = np.random.default_rng(0)
    n = 10
    xy = rng.random((1, n, 2))
    demand = rng.integers(1, 5, (1, n))
    demand[:, 0] = 0
    c1 = rng.integers(1, 1000, (1, n, n))
    c2 = rng.integers(1, 1000, (1, n, n))
    b1 = tensors(c1, demand, xy, np.array([20]))
    b2 = tensors(c2, demand, xy, np.array([20]))
    assert b1.node_features().shape == (1, n, N_NODE_FEATURES)
    e1, e2 = policy.encode(b1).nodes, policy.encode(b2).nodes
    assert not torch.allclose(e1, e2)


def test_logits_are_tanh_clipped_and_masked():
    policy = AttentionPolicy(PolicyConfig(width=16, heads=2, layers=1, ff=32, clip=10.0))
    batch = random_batch(10, 2, seed=8)
    env = CVRPEnv(batch)
    logits, _ = policy.step(policy.encode(batch), env.current, env.context(), env.mask())
    allowed = env.mask()
    assert torch.isinf(logits[~allowed]).all() and (logits[~allowed] < 0).all()
    assert (logits[allowed].abs() <= 10.0).all()


def test_width_must_split_into_heads():
    with pytest.raises(ValueError, match="divisible"):
        AttentionPolicy(PolicyConfig(width=30, heads=4))


def test_inverse_cdf_sampling_never_draws_forbidden_moves_and_follows_the_probabilities():
    from olistvrp.models.earli.decode_torch import _sample

    probs = torch.tensor([[0.0, 0.25, 0.0, 0.75, 0.0]]).repeat(20000, 1)
    draws = _sample(probs, torch.Generator().manual_seed(0))
    assert set(draws.tolist()) == {1, 3}
    assert abs(float((draws == 3).double().mean()) - 0.75) < 0.02
