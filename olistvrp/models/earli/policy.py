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
from dataclasses import asdict, dataclass, replace

import torch
import torch.nn.functional as F
from torch import nn

from olistvrp.models.earli.data import N_NODE_FEATURES, TensorBatch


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
    """What `encode` computes once per instance and the decoder reuses.

    Every tensor is per instance (B first); `rows` decoding rows share each
    instance (instance-major), so K rollouts of one instance read its keys
    once per step, as one (K x dh) x (dh x N) product per head."""

    nodes: torch.Tensor  # (B,N,d) node embeddings
    fixed: torch.Tensor  # (B,d) projected graph embedding (the fixed part of the query)
    node_query: torch.Tensor  # (B,N,d) fixed part + projection of each node as the current node, / sqrt(dh)
    graph: torch.Tensor  # (B,d) mean node embedding
    k_glimpse: torch.Tensor  # (B,d,N) glimpse keys, transposed once here for the per-step products
    v_glimpse: torch.Tensor  # (B,H,N,dh)
    k_logit: torch.Tensor  # (B,d,N) logit keys, transposed (a (K,d)x(d,N) product per instance)
    cost_norm: torch.Tensor  # (B,N,N)
    w_context: torch.Tensor  # (3,d) context part of project_step, transposed, / sqrt(dh)
    rows: int = 1  # decoding rows per instance
    # Set by `decoder_cache`, for step-by-step decoding only:
    cost_bias: torch.Tensor | None = None  # (B*N,N) softplus(logit_cost) * cost_norm, one row per (instance, node)
    row_offset: torch.Tensor | None = None  # (B*rows,) instance * N: row (instance, node) of the flat tables

    def repeat(self, k: int) -> Cache:
        """The same cache serving k decoding rows per instance (nothing is copied)."""
        return replace(
            self,
            rows=self.rows * k,
            row_offset=None if self.row_offset is None else self.row_offset.repeat_interleave(k),
        )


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
        # project_step is linear in [h_current, context]: its node part is computed once per node here;
        # the glimpse's 1/sqrt(dh) is folded into the query's two parts.
        scale = 1.0 / math.sqrt(d // h)
        node_query = (fixed[:, None, :] + x @ self.project_step.weight[:, :d].t()) * scale
        return Cache(
            nodes=x,
            fixed=fixed,
            node_query=node_query,
            graph=graph,
            k_glimpse=kg.transpose(1, 2).contiguous(),
            v_glimpse=vg.view(b, n, h, d // h).transpose(1, 2).contiguous(),
            k_logit=kl.transpose(1, 2).contiguous(),
            cost_norm=batch.cost_norm,
            w_context=self.project_step.weight[:, d:].t() * scale,
        )

    def decoder_cache(self, batch: TensorBatch, rows: int = 1) -> Cache:
        """`encode` plus what only step-by-step decoding reads, for `rows` rollouts per instance."""
        cache = self.encode(batch)
        b, n, _ = cache.nodes.shape
        offset = (torch.arange(b * rows, device=cache.nodes.device) // rows) * n
        return replace(
            cache,
            rows=rows,
            cost_bias=(F.softplus(self.logit_cost) * cache.cost_norm).view(b * n, n),
            row_offset=offset,
        )

    def step(
        self, cache: Cache, current: torch.Tensor, context: torch.Tensor, mask: torch.Tensor, with_value: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """One decoding step for the B*rows decoding rows: clipped logits (R,N)
        with forbidden moves at -inf, and optionally V(s) (R,).

        Same maths as `steps` with T=1, arranged for speed (the decoder runs
        ~N times per solution: this is the inference hot loop): the rows of one
        instance share its cached, pre-transposed keys in one matrix product
        per head, and one additive 0/-inf bias serves both masks."""
        b, n, d = cache.nodes.shape
        k = cache.rows
        h = self.cfg.heads
        dh = d // h
        if cache.row_offset is not None:  # decoding: flat tables, one index_select each
            at = cache.row_offset + current
            here = cache.node_query.view(b * n, d).index_select(0, at)
        else:
            inst = torch.arange(b * k, device=current.device) // k
            here = cache.node_query[inst, current]
        query = torch.addmm(here, context, cache.w_context)  # (R,d), already / sqrt(dh)
        forbid = torch.full(mask.shape, float("-inf"), device=mask.device).masked_fill_(mask, 0.0)  # (R,N) 0 / -inf
        q = query.view(b, k, h, dh).transpose(1, 2)  # (B,H,K,dh)
        compat = torch.matmul(q, cache.k_glimpse.view(b, h, dh, n))  # (B,H,K,N)
        attn = torch.softmax(compat + forbid.view(b, 1, k, n), dim=3)
        heads = torch.matmul(attn, cache.v_glimpse)  # (B,H,K,dh)
        glimpse = self.project_out(heads.transpose(1, 2).reshape(b * k, d))
        u = torch.bmm(glimpse.view(b, k, d), cache.k_logit).view(b * k, n)
        if cache.cost_bias is not None:
            u = torch.sub(u * (1.0 / math.sqrt(d)), cache.cost_bias.index_select(0, at))
        else:
            u = u * (1.0 / math.sqrt(d)) - F.softplus(self.logit_cost) * cache.cost_norm[inst, current]
        logits = torch.tanh(u).mul_(self.cfg.clip).add_(forbid)
        value = None
        if with_value:
            graph = cache.graph if k == 1 else cache.graph.repeat_interleave(k, dim=0)
            value = self.value(torch.cat([glimpse, graph, context], dim=1)).squeeze(1)
        return logits, value

    def steps(
        self, cache: Cache, current: torch.Tensor, context: torch.Tensor, mask: torch.Tensor, with_value: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """T decoding steps at once, given their states: current (B,T), context
        (B,T,3), mask (B,T,N) -> logits (B,T,N), values (B,T). The states of a
        recorded rollout are known, so PPO re-evaluates every step in one pass.
        The cache holds one row per instance (encode the repeated rows)."""
        if cache.rows != 1:
            raise ValueError(f"steps() needs one row per instance, the cache serves {cache.rows}")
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
