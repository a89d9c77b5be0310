"""Decoding in torch (any device; training and batched inference): run the policy through the environment
(greedy or sampled), and re-evaluate a recorded rollout in one parallel pass (PPO's update).

Inference encodes each instance once and decodes K rows from that cache
(one greedy + K-1 sampled). Training records each step's state (current
node, context, mask) so that the update re-computes all T steps' logits at
once instead of stepping the environment again.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from olistvrp.models.earli.data import TensorBatch
from olistvrp.models.earli.env import CVRPEnv
from olistvrp.models.earli.policy import AttentionPolicy


@dataclass
class Rollout:
    actions: torch.Tensor  # (R,T) long; R = B*K rows, instance-major
    logp: torch.Tensor  # (R,T) log-probability of each action (0 where inactive)
    values: torch.Tensor | None  # (R,T) V(s_t), when asked for
    step_cost: torch.Tensor  # (R,T) int64 exact costs
    closed_load: torch.Tensor  # (R,T) int64 load of the route closed at t (0 otherwise)
    closed: torch.Tensor  # (R,T) bool
    opened: torch.Tensor  # (R,T) bool
    active: torch.Tensor  # (R,T) bool, steps taken before the row finished
    current: torch.Tensor | None = None  # (R,T) recorded states, for `evaluate`
    context: torch.Tensor | None = None  # (R,T,3)
    mask: torch.Tensor | None = None  # (R,T,N)

    @property
    def total_cost(self) -> torch.Tensor:
        return self.step_cost.sum(dim=1)

    @property
    def n_routes(self) -> torch.Tensor:
        return self.closed.sum(dim=1)

    def select(self, rows: torch.Tensor) -> Rollout:
        return Rollout(
            **{f: None if getattr(self, f) is None else getattr(self, f)[rows] for f in self.__dataclass_fields__}
        )


def rollout(
    policy: AttentionPolicy,
    batch: TensorBatch,
    *,
    n_per_instance: int = 1,
    greedy: torch.Tensor | bool = False,
    temperature: float = 1.0,
    generator: torch.Generator | None = None,
    with_value: bool = False,
    record: bool = False,
    fleet: torch.Tensor | None = None,
) -> Rollout:
    """`greedy` is a bool or a (B*K,) mask of the rows decoded greedily; the
    others sample from softmax(logits / temperature) with `generator`.
    `fleet` (B,) makes the decoder keep the fleet budget where it can (see CVRPEnv).
    Without `record`, decoding runs under inference mode (no autograd bookkeeping)."""
    if temperature <= 0:
        raise ValueError(f"temperature must be positive, got {temperature}")
    # Recorded states feed PPO's update, which autograd must be able to read: no_grad only there.
    with torch.no_grad() if record else torch.inference_mode():
        return _rollout(policy, batch, n_per_instance, greedy, temperature, generator, with_value, record, fleet)


def _rollout(policy, batch, n_per_instance, greedy, temperature, generator, with_value, record, fleet) -> Rollout:
    cache = policy.decoder_cache(batch, n_per_instance)
    env = CVRPEnv(batch, n_per_instance, fleet=fleet)
    r = env.rows.shape[0]
    dev = batch.cost.device
    greedy_rows = torch.full((r,), bool(greedy), device=dev) if isinstance(greedy, bool) else greedy.bool().to(dev)
    sample_any = not bool(greedy_rows.all())
    keys = ("a", "lp", "v", "c", "cl", "cd", "op", "ac", "cur", "ctx", "m")
    out: dict[str, list[torch.Tensor]] = {k: [] for k in keys}
    limit = 2 * batch.size + 1  # N-1 customers and at most N-1 depot returns
    for t in range(limit):
        # Checking is a sync of a few ops; every 8 steps suffices (finished rows pad at zero cost).
        if t % 8 == 0 and env.all_finished():
            break
        mask = env.mask()
        context = env.context()
        current = env.current
        logits, value = policy.step(cache, current, context, mask, with_value=with_value)
        action = logits.argmax(dim=1)
        if record:  # training needs the log-probabilities of the behaviour policy
            logp_all = torch.log_softmax(logits / temperature, dim=-1)
            probs = logp_all.exp()
        elif sample_any:
            probs = torch.softmax(logits / temperature, dim=-1)
        if sample_any:
            action = torch.where(greedy_rows, action, _sample(probs, generator))
        info = env.step(action, loads=record)
        out["a"].append(action)
        out["c"].append(info.cost)
        out["cd"].append(info.closed)
        out["ac"].append(info.active)
        if value is not None:
            out["v"].append(value)
        if record:
            lp = logp_all.gather(1, action[:, None]).squeeze(1)
            out["lp"].append(torch.where(info.active, lp, torch.zeros_like(lp)))
            out["cl"].append(info.closed_load)
            out["op"].append(info.opened)
            out["cur"].append(current)
            out["ctx"].append(context)
            out["m"].append(mask)
    if not env.all_finished():  # pragma: no cover - the masks make this unreachable
        raise RuntimeError("decoding did not finish within 2N steps")
    stack = lambda k: torch.stack(out[k], dim=1) if out[k] else None  # noqa: E731
    actions = stack("a")
    zeros = torch.zeros(actions.shape, device=dev)
    # Inference skips recording what only training reads (log-probs, loads, states).
    return Rollout(
        actions=actions,
        logp=stack("lp") if record else zeros,
        values=stack("v"),
        step_cost=stack("c"),
        closed_load=stack("cl") if record else zeros.long(),
        closed=stack("cd"),
        opened=stack("op") if record else zeros.bool(),
        active=stack("ac"),
        current=stack("cur"),
        context=stack("ctx"),
        mask=stack("m"),
    )


def _sample(probs: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
    """One index per row drawn from `probs` (B,N) by inverse CDF: one uniform per
    row (cheaper than multinomial's exponentials in this hot loop). Entries
    of probability 0 are never drawn: the first index whose cumulative sum
    reaches u > 0 always has positive mass."""
    cdf = probs.cumsum(dim=1)
    u = torch.rand(probs.shape[0], 1, generator=generator, device=probs.device).clamp_min(1e-7) * cdf[:, -1:]
    return torch.searchsorted(cdf, u).squeeze(1).clamp_max(probs.shape[1] - 1)


def evaluate(
    policy: AttentionPolicy, rows: TensorBatch, ro: Rollout, temperature: float = 1.0
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Log-probabilities, entropies and values (each (R,T)) of a recorded
    rollout's actions under the current weights, with gradients. `rows` holds
    one instance per rollout row (already repeated)."""
    if ro.current is None:
        raise ValueError("the rollout was not recorded (rollout(..., record=True))")
    cache = policy.encode(rows)
    logits, values = policy.steps(cache, ro.current, ro.context, ro.mask, with_value=True)
    logp_all = torch.log_softmax(logits / temperature, dim=-1)
    logp = logp_all.gather(2, ro.actions[:, :, None]).squeeze(2)
    entropy = -(logp_all.exp() * logp_all.masked_fill(~ro.mask, 0.0)).sum(dim=2)
    zero = torch.zeros_like(logp)
    return torch.where(ro.active, logp, zero), torch.where(ro.active, entropy, zero), values
