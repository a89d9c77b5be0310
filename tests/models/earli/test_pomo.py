import pytest
import torch

from olistvrp.models.earli.decode_torch import evaluate, rollout
from olistvrp.models.earli.pomo import _log_probs, pomo_update, shared_baseline_advantages
from olistvrp.models.earli.ppo import PPOConfig

from .conftest import random_batch, tiny_policy

PPO_KEYS = {"policy_loss", "value_loss", "entropy", "clip_frac", "approx_kl", "cost", "routes"}


def test_advantages_of_one_instances_rows_sum_to_zero():
    returns = torch.tensor([-3.0, -1.0, -2.0, -6.0, -10.0, -4.0, -8.0, -2.0])
    adv = shared_baseline_advantages(returns, 4)
    assert torch.allclose(adv, torch.tensor([0.0, 2.0, 1.0, -3.0, -4.0, 2.0, -2.0, 4.0]))
    assert torch.allclose(adv.view(2, 4).sum(dim=1), torch.zeros(2))
    with pytest.raises(ValueError, match="k >= 2"):
        shared_baseline_advantages(returns, 1)
    with pytest.raises(ValueError, match=r"\(B\*3,\)"):
        shared_baseline_advantages(returns, 3)


def test_shared_encoding_gives_the_log_probs_of_the_repeated_rows():
    policy, batch, k = tiny_policy(), random_batch(9, 3, seed=1), 4
    ro = rollout(policy, batch, n_per_instance=k, generator=torch.Generator().manual_seed(0), record=True)
    logp, entropy = _log_probs(policy, batch, ro, k)
    ref_logp, ref_entropy, _ = evaluate(policy, batch.repeat(k), ro)
    assert torch.allclose(logp, ref_logp, atol=1e-5) and torch.allclose(entropy, ref_entropy, atol=1e-5)
    assert torch.allclose(logp, ro.logp, atol=1e-5)  # the behaviour policy is the current one


def test_pomo_update_changes_the_weights_and_reports_ppos_statistics():
    torch.set_num_threads(1)
    policy = tiny_policy()
    before = {k: v.clone() for k, v in policy.state_dict().items()}
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-3)
    stats = pomo_update(
        policy, optimizer, random_batch(10, 3, seed=2), PPOConfig(lam=1.0), torch.Generator().manual_seed(0), k=4
    )
    assert set(stats) == PPO_KEYS
    assert stats["value_loss"] == 0.0 and stats["clip_frac"] == 0.0 and abs(stats["approx_kl"]) < 1e-4
    assert stats["cost"] > 0 and stats["routes"] >= 1
    changed = [k for k, v in policy.state_dict().items() if not torch.equal(v, before[k])]
    assert "embed.weight" in changed and not any(k.startswith("value.") for k in changed)  # no value head trained
    with pytest.raises(ValueError, match="k >= 2"):
        pomo_update(policy, optimizer, random_batch(10, 3, seed=2), PPOConfig(), torch.Generator(), k=1)
