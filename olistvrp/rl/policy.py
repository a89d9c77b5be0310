"""Attention-model policy (Kool et al. style) with road costs in the model.

Road costs reach the network three ways: node features (costs to/from the
depot and the k nearest nodes, see `data.node_features`), a learned per-head
attention bias -w_h * cost[i, j] in every encoder layer (so attention sees the
full asymmetric matrix, not only coordinates), and a learned bias
-a * cost[current, j] on the decoder's logits. The decoder's keys, values and
logit keys are computed once per instance (`encode`) and reused every step.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F
from torch import nn

from olistvrp.rl.data import N_NODE_FEATURES, TensorBatch


@dataclass(frozen=True)
class PolicyConfig:
    width: int = 128
    heads: int = 8
    layers: int = 3
    ff: int = 512
    clip: float = 10.0  # tanh clipping of the logits

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Cache:
    """What `encode` computes once per instance and the decoder reuses."""

    nodes: torch.Tensor  # (B,N,d) node embeddings
    fixed: torch.Tensor  # (B,d) projected graph embedding (the fixed part of the query)
    node_query: torch.Tensor  # (B,N,d) fixed part + projection of each node as the current node
    graph: torch.Tensor  # (B,d) mean node embedding
    k_glimpse: torch.Tensor  # (B,d,N) glimpse keys, transposed once here for the per-step products
    v_glimpse: torch.Tensor  # (B,H,N,dh)
    k_logit: torch.Tensor  # (B,d,N) logit keys, transposed (a (1,d)x(d,N) product per row is the fast layout)
    cost_norm: torch.Tensor  # (B,N,N)

    def repeat(self, k: int) -> "Cache":
        if k == 1:
            return self
        return Cache(**{f: getattr(self, f).repeat_interleave(k, dim=0) for f in self.__dataclass_fields__})


class EncoderLayer(nn.Module):
    def __init__(self, cfg: PolicyConfig) -> None:
        super().__init__()
        d, h = cfg.width, cfg.heads
        self.heads = h
        self.qkv = nn.Linear(d, 3 * d, bias=False)
        self.out = nn.Linear(d, d)
        # Heads start at different cost ranges (0 = ignore costs, 3 = very local).
        self.cost_weight = nn.Parameter(torch.linspace(0.0, 3.0, h))
        self.norm1 = nn.LayerNorm(d)
        self.ff = nn.Sequential(nn.Linear(d, cfg.ff), nn.ReLU(), nn.Linear(cfg.ff, d))
        self.norm2 = nn.LayerNorm(d)

    def forward(self, x: torch.Tensor, cost_norm: torch.Tensor) -> torch.Tensor:
        b, n, d = x.shape
        q, k, v = self.qkv(x).view(b, n, 3, self.heads, d // self.heads).permute(2, 0, 3, 1, 4)
        bias = -self.cost_weight.view(1, -1, 1, 1) * cost_norm.unsqueeze(1)
        att = F.scaled_dot_product_attention(q, k, v, attn_mask=bias)
        x = self.norm1(x + self.out(att.transpose(1, 2).reshape(b, n, d)))
        return self.norm2(x + self.ff(x))


class AttentionPolicy(nn.Module):
    def __init__(self, cfg: PolicyConfig = PolicyConfig()) -> None:
        super().__init__()
        if cfg.width % cfg.heads:
            raise ValueError(f"width {cfg.width} is not divisible by heads {cfg.heads}")
        self.cfg = cfg
        d = cfg.width
        self.embed = nn.Linear(N_NODE_FEATURES, d)
        self.layers = nn.ModuleList(EncoderLayer(cfg) for _ in range(cfg.layers))
        self.project_graph = nn.Linear(d, d, bias=False)
        self.project_step = nn.Linear(d + 3, d, bias=False)
        self.project_nodes = nn.Linear(d, 3 * d, bias=False)
        self.project_out = nn.Linear(d, d, bias=False)
        self.logit_cost = nn.Parameter(torch.tensor(1.0))  # softplus -> weight of -cost[current, j]
        # Value head (shared encoder): expected return from the current state.
        self.value = nn.Sequential(nn.Linear(2 * d + 3, d), nn.ReLU(), nn.Linear(d, 1))

    def encode(self, batch: TensorBatch) -> Cache:
        x = self.embed(batch.node_features())
        for layer in self.layers:
            x = layer(x, batch.cost_norm)
        b, n, d = x.shape
        h = self.cfg.heads
        graph = x.mean(dim=1)
        kg, vg, kl = self.project_nodes(x).chunk(3, dim=-1)
        fixed = self.project_graph(graph)
        # project_step is linear in [h_current, context]: its node part is computed once per node here.
        node_query = fixed[:, None, :] + x @ self.project_step.weight[:, :d].t()
        return Cache(
            nodes=x, fixed=fixed, node_query=node_query, graph=graph, k_glimpse=kg.transpose(1, 2).contiguous(),
            v_glimpse=vg.view(b, n, h, d // h).transpose(1, 2).contiguous(), k_logit=kl.transpose(1, 2).contiguous(), cost_norm=batch.cost_norm,
        )

    def step(
        self, cache: Cache, current: torch.Tensor, context: torch.Tensor, mask: torch.Tensor, with_value: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """One decoding step: clipped logits (B,N) with forbidden moves at -inf, and optionally V(s) (B,).

        Same maths as `steps` with T=1, arranged for speed (the decoder runs
        ~N times per solution: this is the inference hot loop): per-head
        products as (B*H) row-vector x matrix products over the cached,
        pre-transposed keys, and one additive 0/-inf bias for both masks."""
        b, n, d = cache.nodes.shape
        h = self.cfg.heads
        dh = d // h
        rows = torch.arange(b)
        query = cache.node_query[rows, current] + context @ self.project_step.weight[:, d:].t()  # (B,d)
        forbid = torch.zeros(mask.shape).masked_fill_(~mask, float("-inf"))
        compat = torch.bmm(query.view(b * h, 1, dh), cache.k_glimpse.view(b * h, dh, n)).view(b, h, n)
        attn = torch.softmax(compat / math.sqrt(dh) + forbid[:, None, :], dim=2)
        heads = torch.bmm(attn.view(b * h, 1, n), cache.v_glimpse.view(b * h, n, dh))  # (B*H,1,dh)
        glimpse = self.project_out(heads.view(b, d))
        u = torch.bmm(glimpse[:, None, :], cache.k_logit).squeeze(1) / math.sqrt(d)
        u = u - F.softplus(self.logit_cost) * cache.cost_norm[rows, current]
        logits = self.cfg.clip * torch.tanh(u) + forbid
        value = None
        if with_value:
            value = self.value(torch.cat([glimpse, cache.graph, context], dim=1)).squeeze(1)
        return logits, value


    def steps(
        self, cache: Cache, current: torch.Tensor, context: torch.Tensor, mask: torch.Tensor, with_value: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """T decoding steps at once, given their states: current (B,T), context
        (B,T,3), mask (B,T,N) -> logits (B,T,N), values (B,T). The states of a
        recorded rollout are known, so PPO re-evaluates every step in one pass."""
        b, n, d = cache.nodes.shape
        t = current.shape[1]
        h = self.cfg.heads
        here = cache.nodes.gather(1, current[:, :, None].expand(b, t, d))
        query = cache.fixed[:, None, :] + self.project_step(torch.cat([here, context], dim=2))  # (B,T,d)
        q = query.view(b, t, h, d // h).transpose(1, 2)  # (B,H,T,dh)
        keys = cache.k_glimpse.view(b, h, d // h, n)
        compat = (q @ keys) / math.sqrt(d // h)  # (B,H,T,N)
        compat = compat.masked_fill(~mask.unsqueeze(1), float("-inf"))
        glimpse = (torch.softmax(compat, dim=-1) @ cache.v_glimpse).transpose(1, 2).reshape(b, t, d)
        glimpse = self.project_out(glimpse)
        u = (glimpse @ cache.k_logit) / math.sqrt(d)  # (B,T,N)
        row_cost = cache.cost_norm.gather(1, current[:, :, None].expand(b, t, n))
        u = u - F.softplus(self.logit_cost) * row_cost
        logits = (self.cfg.clip * torch.tanh(u)).masked_fill(~mask, float("-inf"))
        value = None
        if with_value:
            feats = torch.cat([glimpse, cache.graph[:, None, :].expand(b, t, d), context], dim=2)
            value = self.value(feats).squeeze(2)
        return logits, value


def init_weights(policy: AttentionPolicy, generator: torch.Generator) -> AttentionPolicy:
    """Re-draw every linear layer's weights and biases from `generator`
    (uniform +-1/sqrt(fan_in), torch's default range), so a seed fixes the
    initial model without touching torch's global RNG."""
    with torch.no_grad():
        for module in policy.modules():
            if isinstance(module, nn.Linear):
                bound = 1.0 / math.sqrt(module.in_features)
                module.weight.copy_(torch.empty_like(module.weight).uniform_(-bound, bound, generator=generator))
                if module.bias is not None:
                    module.bias.copy_(torch.empty_like(module.bias).uniform_(-bound, bound, generator=generator))
    return policy


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
