"""Inference decoding of one instance in numpy, for the CPU.

`decode_torch.rollout` steps the torch policy and environment in lock-step over a
batch. On a CPU thread, with the few rows inference decodes (K solutions of
one instance), each of its ~40 small tensor operations per step costs more in
dispatch than in arithmetic: about 0.8 ms a step at N=500, and a solution
takes ~N steps. The same maths on numpy arrays of one instance runs the step
several times faster. The encoder still runs in torch, once; training and
GPU decoding keep the torch path. `tests/models/earli/test_decode_numpy.py` checks that
both give the same step logits and the same greedy tours.

The environment rules are `CVRPEnv`'s: visited customers, customers that do
not fit and depot-to-depot moves are masked; with a fleet budget the depot is
also masked while closing the route would leave more demand than the unused
vehicles can carry, unless no customer fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import torch

from olistvrp.models.earli.data import TensorBatch
from olistvrp.models.earli.policy import AttentionPolicy

# Every so many steps the columns of nodes that every row has visited are dropped
# from the tables, once they are at least 1/COMPACT_SHARE of the columns: a step's
# work is proportional to the columns kept, and each drop copies the tables.
COMPACT_EVERY = 4
COMPACT_SHARE = 8


@dataclass(frozen=True)
class DecoderTables:
    """What the decoder reads each step, for one instance, as float32 arrays.
    The key and value columns may cover a subset of the nodes (`columns`);
    the tables indexed by the current node keep all N nodes."""

    node_query: np.ndarray  # (N,d) fixed query part + each node as the current node, / sqrt(dh)
    w_context: np.ndarray  # (3,d) context part of the query, / sqrt(dh)
    k_glimpse: np.ndarray  # (H,dh,M) glimpse keys of the M kept nodes
    v_glimpse: np.ndarray  # (H,M,dh)
    w_out: np.ndarray  # (d,d) the glimpse projection, transposed (heads @ w_out)
    k_logit: np.ndarray  # (d,M) logit keys, / sqrt(d)
    cost_bias: np.ndarray  # (N,N) softplus(logit_cost) * cost / scale
    clip: float

    @property
    def heads(self) -> int:
        return int(self.k_glimpse.shape[0])

    def columns(self, keep: np.ndarray) -> DecoderTables:
        """The same tables over the columns `keep` (indices into the current columns)."""
        take = lambda a, axis: np.ascontiguousarray(np.take(a, keep, axis=axis))  # noqa: E731
        return replace(
            self, k_glimpse=take(self.k_glimpse, 2), v_glimpse=take(self.v_glimpse, 1), k_logit=take(self.k_logit, 1)
        )


def decoder_tables(policy: AttentionPolicy, batch: TensorBatch) -> DecoderTables:
    """Encode the batch's single instance (torch, once) and lay out the decoder's tables."""
    if batch.batch_size != 1:
        raise ValueError(f"the numpy decoder takes one instance, got a batch of {batch.batch_size}")
    with torch.inference_mode():
        cache = policy.decoder_cache(batch)
        n, d = cache.nodes.shape[1:]
        h = policy.cfg.heads
        np32 = lambda t: np.ascontiguousarray(t.detach().cpu().numpy(), dtype=np.float32)  # noqa: E731
        return DecoderTables(
            node_query=np32(cache.node_query[0]),
            w_context=np32(cache.w_context),
            k_glimpse=np32(cache.k_glimpse[0].view(h, d // h, n)),
            v_glimpse=np32(cache.v_glimpse[0]),
            w_out=np32(policy.project_out.weight.t()),
            k_logit=np32(cache.k_logit[0] / math.sqrt(d)),
            cost_bias=np32(cache.cost_bias),
            clip=float(policy.cfg.clip),
        )


def step_logits(
    tables: DecoderTables, current: np.ndarray, context: np.ndarray, allowed: np.ndarray, cols: np.ndarray | None = None
) -> np.ndarray:
    """Clipped logits (R,M) over the tables' columns (node ids `cols`, default all N), forbidden
    moves at -inf, for R rows at the nodes `current` with `context` (R,3); `allowed` is (R,M)."""
    r = current.shape[0]
    h = tables.heads
    d = tables.w_out.shape[0]
    forbid = np.where(allowed, np.float32(0.0), np.float32(-np.inf))
    query = tables.node_query[current] + context @ tables.w_context  # (R,d)
    compat = query.reshape(r, h, d // h).transpose(1, 0, 2) @ tables.k_glimpse  # (H,R,N)
    compat += forbid
    compat -= compat.max(axis=2, keepdims=True)
    np.exp(compat, out=compat)
    # Normalised after the value product: (H,R,dh) divisions instead of (H,R,M).
    heads = compat @ tables.v_glimpse
    heads /= compat.sum(axis=2, keepdims=True)
    glimpse = heads.transpose(1, 0, 2).reshape(r, d) @ tables.w_out  # (R,d)
    u = glimpse @ tables.k_logit
    bias = tables.cost_bias[current]
    u -= bias if cols is None or len(cols) == bias.shape[1] else np.take(bias, cols, axis=1)
    np.tanh(u, out=u)
    u *= np.float32(tables.clip)
    u += forbid
    return u


def decode(
    tables: DecoderTables,
    demand: np.ndarray,
    capacity: int,
    rows: int,
    *,
    n_greedy: int = 1,
    temperature: float = 1.0,
    rng: np.random.Generator | None = None,
    fleet: int | None = None,
) -> list[list[int]]:
    """Giant tours (depot 0 between routes) of `rows` rollouts: the first
    `n_greedy` greedy, the others sampled from softmax(logits / temperature)
    with `rng` (inverse CDF, one uniform per row and step)."""
    if temperature <= 0:
        raise ValueError(f"temperature must be positive, got {temperature}")
    n_sampled = rows - n_greedy
    if n_sampled > 0 and rng is None:
        raise ValueError("sampled rows need an explicit rng")
    demand = np.asarray(demand, dtype=np.int64)
    n = demand.shape[0]
    total = int(demand[1:].sum())
    cols = np.arange(n)  # node id of each kept column; column 0 is always the depot
    col_demand = demand
    current = np.zeros(rows, dtype=np.int64)  # node ids
    remaining = np.full(rows, int(capacity), dtype=np.int64)
    unvisited = np.ones((rows, n), dtype=bool)  # over the kept columns
    unvisited[:, 0] = False
    n_left = np.full(rows, n - 1, dtype=np.int64)
    demand_left = np.full(rows, total, dtype=np.int64)
    opened = np.zeros(rows, dtype=np.int64)
    scale = np.array([1.0 / capacity, 1.0 / max(n - 1, 1), 1.0 / max(total, 1)], dtype=np.float32)
    context = np.empty((rows, 3), dtype=np.float32)
    row_index = np.arange(rows)
    actions = np.zeros((2 * n + 1, rows), dtype=np.int64)
    if n_sampled > 0:
        # All the uniforms at once: the same values as one draw per step, without a call per step.
        uniforms = np.maximum(rng.random((2 * n + 1, n_sampled)), 1e-7)
        row_offset = np.arange(n_sampled, dtype=np.float64)[:, None]
    for t in range(2 * n + 1):
        if not (n_left.any() or current.any()):
            actions = actions[:t]
            break
        if t and t % COMPACT_EVERY == 0:
            seen = np.asarray(unvisited.any(axis=0))
            seen[0] = True
            if seen.size - np.count_nonzero(seen) >= max(1, seen.size // COMPACT_SHARE):
                keep = np.flatnonzero(seen)
                tables, cols, col_demand, unvisited = (
                    tables.columns(keep),
                    cols[keep],
                    col_demand[keep],
                    unvisited[:, keep],
                )
        allowed = unvisited & (col_demand <= remaining[:, None])
        may_close = current != 0
        if fleet is not None:
            spare = (fleet - opened) * capacity
            may_close &= (demand_left <= spare) | ~allowed[:, 1:].any(axis=1)
        allowed[:, 0] = may_close | (n_left == 0)
        context[:, 0], context[:, 1], context[:, 2] = remaining, n_left, demand_left
        context *= scale
        logits = step_logits(tables, current, context, allowed, cols)
        column = logits.argmax(axis=1)
        if n_sampled > 0:
            z = logits[n_greedy:] * np.float32(1.0 / temperature)
            z -= z.max(axis=1, keepdims=True)
            cdf = np.exp(z, out=z).cumsum(axis=1)
            m = cdf.shape[1]
            # The first column whose cumulative mass reaches u (never one of probability 0), for every row
            # in one binary search: row i's cumulative masses (at most m) are shifted by i * (m + 1), exactly
            # in float64, so the rows laid end to end stay sorted.
            shift = row_offset * (m + 1)
            u = uniforms[t] * cdf[:, -1] + shift[:, 0]
            found = np.searchsorted((cdf + shift).ravel(), u) - np.arange(n_sampled) * m
            column[n_greedy:] = np.minimum(found, m - 1)
        action = cols[column]
        served = demand[action]
        unvisited[row_index, column] = False
        to_depot = action == 0
        opened += (current == 0) & ~to_depot
        remaining = np.where(to_depot, capacity, remaining - served)
        n_left -= ~to_depot
        demand_left -= served
        current = action
        actions[t] = action
    else:  # pragma: no cover - the masks make this unreachable
        raise RuntimeError("decoding did not finish within 2N steps")
    return actions.T.tolist()
