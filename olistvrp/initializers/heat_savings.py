"""Registry entry `heat-savings`: Clarke-Wright savings guided by a learned edge heatmap.

A GNN over the sparse k-nearest-neighbour graph (`olistvrp.models.heatmap`)
predicts h_ij, how likely a good solution drives i -> j; it is trained on the
edges of HGS solutions of training instances. The merges then go by

    s'_ij = s_ij + beta * c_bar * log h_ij

(s_ij the plain saving, c_bar the mean off-diagonal cost, so beta is
unit-free; edges outside the graph get the checkpoint's floor heat, so they
are merged last). beta comes from the checkpoint (fitted on the validation
split); beta = 0 is plain savings. The candidates are those of `savings`
(the plain rule first, then randomised lambda and noise) on s', each
repaired when over the fleet budget.

Time: the network's pass and every construction are charged; loading the
checkpoint (and importing torch) is a process's one-time set-up, paid by
`warm_up` before the clock in the evaluation's workers and reported as
`extra["setup_s"]` when a call pays it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from olistvrp.core.instance import Instance, Solution
from olistvrp.initializers.result import InitResult, check_arguments, make_result

NAME = "heat-savings"


@dataclass(frozen=True)
class GuidedSavings:
    """s'(lambda) = `fixed` - lambda * `inner` over the customers: `fixed` = c_i0 + c_0j + beta * c_bar * log h_ij
    (diagonal -inf), `inner` = c_ij, both (m, m) float64, computed once per instance for every candidate."""

    fixed: np.ndarray
    inner: np.ndarray

    def matrix(self, lam: float = 1.0) -> np.ndarray:
        return self.fixed - lam * self.inner


def guided_savings(cost: np.ndarray, heat: np.ndarray, beta: float) -> GuidedSavings:
    """The parts of s' for one instance (with beta = 0, `matrix(lam)` is `savings_matrix(cost, lam)` exactly)."""
    from olistvrp.models.deepaco.gnn import cost_scale

    c = cost.astype(np.float64)
    fixed = c[1:, :1] + c[:1, 1:]
    if beta:
        fixed += beta * cost_scale(cost) * np.log(heat[1:, 1:])
    np.fill_diagonal(fixed, -np.inf)
    return GuidedSavings(fixed, np.ascontiguousarray(c[1:, 1:]))  # contiguous: the kernel reads it as it is


def construct(
    instance: Instance,
    savings: GuidedSavings,
    lam: float = 1.0,
    noise: float = 0.0,
    rng: np.random.Generator | None = None,
) -> Solution:
    """One parallel savings construction on s'(lam), times (1 + noise * u) (capacity-feasible; the fleet is
    not looked at)."""
    from olistvrp.initializers import savings_kernel
    from olistvrp.initializers.savings import linked_routes

    if noise and rng is None:
        raise ValueError("heat-savings: noise needs an explicit rng")
    u = rng.uniform(-1.0, 1.0, savings.inner.shape) if noise else None  # the draw `matrix(lam) * (1 + noise u)` takes
    succ, pred = savings_kernel.guided_construct(
        savings.fixed, savings.inner, lam, noise, u, instance.demand, instance.capacity
    )
    return linked_routes(succ.tolist(), pred.tolist())


def population(
    instance: Instance,
    heat: np.ndarray,
    beta: float,
    n_solutions: int,
    seed: int,
    time_cap_s: float | None,
    start: float,
) -> tuple[list[Solution], dict]:
    """`savings`' candidates on s': the plain rule first, then randomised lambda and noise, fleet-repaired."""
    from olistvrp.initializers.fleet_repair import fleet_aware_candidates
    from olistvrp.initializers.savings import LAMBDA_RANGE, NOISE

    rng = np.random.default_rng(seed)
    savings = guided_savings(instance.cost, heat, beta)

    def build(k: int):
        if k == 0:
            return construct(instance, savings), {"lambda": 1.0, "noise": 0.0}
        lam = float(rng.uniform(*LAMBDA_RANGE))
        return construct(instance, savings, lam, NOISE, rng), {"lambda": round(lam, 6), "noise": NOISE}

    return fleet_aware_candidates(instance, n_solutions, build, time_cap_s, start)


def _checkpoint(checkpoint: str | Path | None, instance: Instance | None = None) -> Path:
    """The given checkpoint, else the shipped model of the instance's kind (synthetic or road)."""
    from olistvrp.models.earli.checkpoint import instance_kind
    from olistvrp.models.heatmap.model import SHIPPED, SHIPPED_BY_KIND

    if checkpoint is not None:
        return Path(checkpoint)
    return SHIPPED if instance is None else SHIPPED_BY_KIND[instance_kind(instance)]


def heat_savings_initializer(
    instance: Instance,
    n_solutions: int = 8,
    seed: int = 0,
    time_cap_s: float | None = None,
    checkpoint: str | Path | None = None,
    beta: float | None = None,
) -> InitResult:
    """`n_solutions` guided-savings starts (see the module doc); `checkpoint` defaults to the shipped model of
    the instance's kind (synthetic or road), `beta` overrides the checkpoint's."""
    check_arguments(NAME, n_solutions, time_cap_s)
    from olistvrp.initializers import savings_kernel
    from olistvrp.models.earli.checkpoint import checkpoint_identity

    setup = time.perf_counter()
    from olistvrp.models.heatmap import model as heatmap_model
    from olistvrp.models.threads import one_thread

    path = _checkpoint(checkpoint, instance)
    loaded = heatmap_model.load(path)
    identity = checkpoint_identity(path)
    savings_kernel.warm_up()
    setup_s = time.perf_counter() - setup  # 0.0x s once warm: a cache look-up and a stat
    start = time.perf_counter()
    used_beta = loaded.beta if beta is None else float(beta)
    with one_thread():
        heat = heatmap_model.dense_heat(instance.cost, instance.demand, instance.capacity, loaded)
    network_s = time.perf_counter() - start
    solutions, info = population(instance, heat, used_beta, int(n_solutions), seed, time_cap_s, start)
    wall = time.perf_counter() - start
    extra = {
        "variant": "parallel savings on s' = s + beta * c_bar * log h",
        "beta": used_beta,
        "k": loaded.k,
        "network_s": round(network_s, 6),
        "setup_s": round(setup_s, 6),
        "checkpoint_name": identity["name"],
        "checkpoint_sha256": identity["sha256"],
        **info,
    }
    return make_result(NAME, instance, solutions, wall, extra=extra)


def warm_up(instances: Sequence[Instance] = (), checkpoint: str | Path | None = None, **_options: str) -> None:
    """A process's one-time set-up, paid before the clock: torch imported, the checkpoint loaded and hashed,
    the savings kernel compiled, one pass of the network per instance size."""
    from olistvrp.initializers import savings_kernel
    from olistvrp.models.earli.checkpoint import checkpoint_identity
    from olistvrp.models.heatmap import model as heatmap_model

    savings_kernel.warm_up()
    for instance in instances:
        path = _checkpoint(checkpoint, instance)
        if not path.exists():
            continue  # the call itself says so, naming the file
        loaded = heatmap_model.load(path)
        checkpoint_identity(path)
        heatmap_model.dense_heat(instance.cost, instance.demand, instance.capacity, loaded)
