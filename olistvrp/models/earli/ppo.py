"""PPO for the routing policy: rewards with capacity or vehicle regularisation,
returns-to-go (gamma 1), and the clipped-objective update.

Costs enter the reward in per-instance normalised units (cost / mean
off-diagonal cost, see `TensorBatch.from_sampled`) times `reward_scale`, so the same
lambda means the same thing on unit-square and road-second instances:
- `capacity`: at the end of each route, lambda * (Q - load) / Q, i.e. an empty
  vehicle costs lambda mean-arc-costs (paper section 4.5);
- `vehicle`: lambda per route, charged when a vehicle leaves the depot.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch

from olistvrp.models.earli.data import TensorBatch, select
from olistvrp.models.earli.decode_torch import Rollout, evaluate, rollout
from olistvrp.models.earli.policy import AttentionPolicy

REGULARISERS = ("capacity", "vehicle")


@dataclass(frozen=True)
class PPOConfig:
    lr: float = 3e-4
    clip_eps: float = 0.2
    epochs: int = 2  # passes over each rollout batch
    minibatches: int = 2
    value_coef: float = 0.5
    entropy_coef: float = 0.01
    max_grad_norm: float = 1.0
    reg: str = "capacity"
    lam: float = 0.0
    reward_scale: float = 0.1

    def __post_init__(self) -> None:
        if self.reg not in REGULARISERS:
            raise ValueError(f"unknown regulariser {self.reg!r}; choose from {', '.join(REGULARISERS)}")
        if self.lam < 0:
            raise ValueError(f"lambda must be >= 0, got {self.lam}")

    def to_dict(self) -> dict:
        return asdict(self)


def step_rewards(ro: Rollout, rows: TensorBatch, reg: str, lam: float, reward_scale: float) -> torch.Tensor:
    """(R,T) reward of every step: -normalised cost - regularisation penalty."""
    reward = -ro.step_cost.double() / rows.scale[:, None]
    if lam > 0:
        if reg == "capacity":
            waste = (rows.capacity[:, None] - ro.closed_load).double() / rows.capacity[:, None].double()
            reward = reward - lam * torch.where(ro.closed, waste, torch.zeros_like(waste))
        elif reg == "vehicle":
            reward = reward - lam * ro.opened.double()
        else:
            raise ValueError(f"unknown regulariser {reg!r}")
    reward = torch.where(ro.active, reward, torch.zeros_like(reward))
    return (reward * reward_scale).float()


def returns_to_go(rewards: torch.Tensor) -> torch.Tensor:
    """G_t = sum of rewards from t to the end (gamma = 1)."""
    return rewards.flip(1).cumsum(1).flip(1)


def ppo_update(
    policy: AttentionPolicy,
    optimizer: torch.optim.Optimizer,
    batch: TensorBatch,
    cfg: PPOConfig,
    generator: torch.Generator,
) -> dict[str, float]:
    """One PPO iteration: sample a rollout per instance, then `cfg.epochs`
    passes of clipped updates over `cfg.minibatches` minibatches."""
    ro = rollout(policy, batch, generator=generator, with_value=True, record=True)
    rewards = step_rewards(ro, batch, cfg.reg, cfg.lam, cfg.reward_scale)
    returns = returns_to_go(rewards)
    active = ro.active
    adv = returns - ro.values
    mean, std = adv[active].mean(), adv[active].std().clamp_min(1e-8)
    adv = torch.where(active, (adv - mean) / std, torch.zeros_like(adv))
    r = batch.batch_size
    n_mb = max(1, min(cfg.minibatches, r))
    stats = {"policy_loss": 0.0, "value_loss": 0.0, "entropy": 0.0, "clip_frac": 0.0, "approx_kl": 0.0}
    updates = 0
    for _ in range(cfg.epochs):
        order = torch.randperm(r, generator=generator, device=generator.device)
        for mb in order.chunk(n_mb):
            sub = ro.select(mb)
            act = sub.active
            n_act = act.sum().clamp_min(1)
            logp, entropy, values = evaluate(policy, select(batch, mb), sub)
            ratio = torch.exp(logp - sub.logp)
            a = adv[mb]
            surrogate = torch.min(ratio * a, ratio.clamp(1 - cfg.clip_eps, 1 + cfg.clip_eps) * a)
            policy_loss = -(surrogate * act).sum() / n_act
            value_loss = (((values - returns[mb]) ** 2) * act).sum() / n_act
            ent = (entropy * act).sum() / n_act
            loss = policy_loss + cfg.value_coef * value_loss - cfg.entropy_coef * ent
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), cfg.max_grad_norm)
            optimizer.step()
            with torch.no_grad():
                stats["policy_loss"] += float(policy_loss)
                stats["value_loss"] += float(value_loss)
                stats["entropy"] += float(ent)
                stats["clip_frac"] += float((((ratio - 1).abs() > cfg.clip_eps) & act).sum() / n_act)
                stats["approx_kl"] += float(((sub.logp - logp) * act).sum() / n_act)
            updates += 1
    stats = {k: v / updates for k, v in stats.items()}
    stats["cost"] = float((ro.total_cost.double() / batch.scale).mean())
    stats["routes"] = float(ro.n_routes.double().mean())
    return stats
