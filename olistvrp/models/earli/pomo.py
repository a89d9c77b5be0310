"""POMO-style REINFORCE with a shared baseline, the alternative to PPO (`olistvrp train --trainer pomo`).

Per iteration, each of the B instances of the batch is decoded K times
(sampled, temperature 1, one encoder pass per instance); each row's return is
the sum of the same per-step rewards PPO uses (`step_rewards`: normalised
cost, capacity or vehicle regularisation times lambda, `reward_scale`). The
baseline of a row is the mean return of the K rows of its instance, so no
value network is trained:

    advantage_r = G_r - mean(G of r's instance)
    loss = -mean_r(advantage_r * sum_t log pi(a_rt)) - entropy_coef * mean entropy

and one clipped-gradient Adam step follows. The trainer gives B =
max(1, batch // K) instances, i.e. B*K = batch rollout rows when K divides
the batch, the rows PPO decodes per iteration (see `rl.train`).
"""

from __future__ import annotations

import torch

from olistvrp.models.earli.data import TensorBatch
from olistvrp.models.earli.decode_torch import Rollout, rollout
from olistvrp.models.earli.policy import AttentionPolicy, Cache
from olistvrp.models.earli.ppo import PPOConfig, step_rewards

_PER_INSTANCE = ("nodes", "fixed", "node_query", "graph", "k_glimpse", "v_glimpse", "k_logit", "cost_norm")


def shared_baseline_advantages(returns: torch.Tensor, k: int) -> torch.Tensor:
    """(B*K,) returns, instance-major -> each minus the mean of its instance's K rows."""
    if k < 2:
        raise ValueError(f"a shared baseline needs k >= 2 rows per instance, got {k}")
    if returns.ndim != 1 or returns.shape[0] % k:
        raise ValueError(f"returns must be (B*{k},), got {tuple(returns.shape)}")
    grouped = returns.view(-1, k)
    return (grouped - grouped.mean(dim=1, keepdim=True)).reshape(-1)


def _repeat_cache(cache: Cache, k: int) -> Cache:
    """One encoder pass per instance serving its K rows in `policy.steps` (gradients flow back to it)."""
    fields = {f: getattr(cache, f).repeat_interleave(k, dim=0) for f in _PER_INSTANCE}
    return Cache(**fields, w_context=cache.w_context)


def _log_probs(policy: AttentionPolicy, batch: TensorBatch, ro: Rollout, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(R,T) log-probabilities and entropies of the recorded actions under the current weights
    (0 where inactive), with gradients; the K rows of an instance share its encoding."""
    cache = _repeat_cache(policy.encode(batch), k)
    logits, _ = policy.steps(cache, ro.current, ro.context, ro.mask)
    logp_all = torch.log_softmax(logits, dim=-1)
    logp = logp_all.gather(2, ro.actions[:, :, None]).squeeze(2)
    entropy = -(logp_all.exp() * logp_all.masked_fill(~ro.mask, 0.0)).sum(dim=2)
    zero = torch.zeros_like(logp)
    return torch.where(ro.active, logp, zero), torch.where(ro.active, entropy, zero)


def pomo_update(
    policy: AttentionPolicy,
    optimizer: torch.optim.Optimizer,
    batch: TensorBatch,
    cfg: PPOConfig,
    generator: torch.Generator,
    k: int,
) -> dict[str, float]:
    """One shared-baseline REINFORCE step on `batch` (B instances, K sampled rows each).

    Uses `cfg`'s reward settings (reg, lam, reward_scale), entropy_coef and
    max_grad_norm; its clipping, epochs and minibatches are PPO's only. Returns
    ppo_update's keys (value_loss and clip_frac are 0; approx_kl compares the
    behaviour log-probabilities with the re-evaluated ones, ~0)."""
    if k < 2:
        raise ValueError(f"POMO needs k >= 2 rollouts per instance, got {k}")
    ro = rollout(policy, batch, n_per_instance=k, generator=generator, record=True)
    rows = batch.repeat(k)
    returns = step_rewards(ro, rows, cfg.reg, cfg.lam, cfg.reward_scale).sum(dim=1)
    adv = shared_baseline_advantages(returns, k)
    logp, entropy = _log_probs(policy, batch, ro, k)
    act = ro.active
    n_act = act.sum().clamp_min(1)
    policy_loss = -(adv.detach() * logp.sum(dim=1)).mean()
    ent = entropy.sum() / n_act
    loss = policy_loss - cfg.entropy_coef * ent
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(policy.parameters(), cfg.max_grad_norm)
    optimizer.step()
    with torch.no_grad():
        approx_kl = float(((ro.logp - logp) * act).sum() / n_act)
    return {
        "policy_loss": float(policy_loss.detach()),
        "value_loss": 0.0,
        "entropy": float(ent.detach()),
        "clip_frac": 0.0,
        "approx_kl": approx_kl,
        "cost": float((ro.total_cost.double() / rows.scale).mean()),
        "routes": float(ro.n_routes.double().mean()),
    }
