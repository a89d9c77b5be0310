"""Sampling instances from a stored (memory-mapped) pool matrix: instances/s, fleet-budget time, vs a naive baseline."""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from olistvrp.instances.sampling import PoolSampler
from olistvrp.perf._format import load_average, load_note


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--pool", type=int, default=2000, help="nodes in the stored pool matrix (default 2000)")
    parser.add_argument("--depots", type=int, default=100, help="of which depots (default 100)")
    parser.add_argument("--size", type=int, default=500, help="instance size N (default 500)")
    parser.add_argument("--n", type=int, default=256, help="instances per batch (default 256)")
    parser.add_argument("--repeat", type=int, default=3, help="timed repetitions; the fastest is reported (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the generated pool and of the draws")
    parser.add_argument("--out", type=Path, default=None, help="also write the figures as JSON here")


def make_pool(folder: Path, m: int, n_depots: int, seed: int) -> Path:
    """A road-like int32 (m, m) matrix on disk: Euclidean metres x a random detour factor (asymmetric)."""
    rng = np.random.default_rng(seed)
    xy = rng.random((m, 2)) * 20_000
    cost = np.lib.format.open_memmap(folder / "cost.npy", mode="w+", dtype=np.int32, shape=(m, m))
    for start in range(0, m, 256):  # in row blocks: never a float (m, m) temporary
        block = np.hypot(*(xy[start : start + 256, None, :] - xy[None, :, :]).transpose(2, 0, 1))
        cost[start : start + 256] = np.rint(block * (1.2 + 0.3 * rng.random(block.shape)) / 10)
    cost.flush()
    np.save(folder / "xy.npy", xy)
    del cost
    return folder / "cost.npy"


def _naive_batch(cost: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    # Baseline: one 2-D np.ix_ gather per instance straight from the memmap.
    return np.stack([np.asarray(cost[np.ix_(row, row)], dtype=np.int64) for row in nodes])


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def run(args: argparse.Namespace) -> int:
    from olistvrp.core.io import write_json_atomic
    from olistvrp.instances.fleet import fleet_budgets

    if args.size - 1 > args.pool - args.depots:
        raise ValueError(f"--size {args.size} needs {args.size - 1} customers; the pool has {args.pool - args.depots}")
    load_before = load_average()
    with tempfile.TemporaryDirectory(prefix="olistvrp-bench-sampling-") as tmp:
        path = make_pool(Path(tmp), args.pool, args.depots, args.seed)
        cost = np.load(path, mmap_mode="r")
        xy = np.load(Path(tmp) / "xy.npy")
        rng0 = np.random.default_rng(args.seed)
        is_depot = np.zeros(args.pool, dtype=bool)
        is_depot[rng0.choice(args.pool, args.depots, replace=False)] = True
        demand = np.where(
            is_depot, 0, np.minimum(np.ceil(rng0.lognormal(np.log(8000), 1.1, args.pool)), 100_000)
        ).astype(np.int64)
        sampler = PoolSampler(cost, demand, xy, is_depot, 160_000, split="bench", source=str(path))

        t_sample, batch = _best(
            lambda: sampler.sample(args.n, args.size, np.random.default_rng(args.seed)), args.repeat
        )
        t_draw, nodes = _best(
            lambda: sampler.draw_nodes(args.n, args.size, np.random.default_rng(args.seed)), args.repeat
        )
        t_naive, naive = _best(lambda: _naive_batch(cost, nodes), args.repeat)
        assert np.array_equal(naive, batch.cost), "baseline and sampler disagree"
        t_fleet, budgets = _best(lambda: fleet_budgets(batch.demand, batch.capacity), 1)
        t_inst, _ = _best(lambda: batch.instances(fleet=[b.fleet for b in budgets]), 1)
    from olistvrp.instances import synthetic

    t_syn, _ = _best(lambda: synthetic.sample_batch(args.size, args.n, np.random.default_rng(args.seed)), args.repeat)
    t_cut = t_sample - t_draw
    methods: dict[str, int] = {}
    for b in budgets:
        methods[b.method] = methods.get(b.method, 0) + 1
    figures = {
        "pool": args.pool,
        "size": args.size,
        "n": args.n,
        "repeat": args.repeat,
        "sample_s": t_sample,
        "instances_per_s": args.n / t_sample,
        "draw_nodes_s": t_draw,
        "cut_costs_s": t_cut,
        "naive_cut_s": t_naive,
        "naive_over_ours_cut": t_naive / max(t_cut, 1e-12),
        "fleet_budget_s": t_fleet,
        "fleet_methods": methods,
        "to_instances_s": t_inst,
        "synthetic_sample_batch_s": t_syn,
        "synthetic_instances_per_s": args.n / t_syn,
        "sample_over_synthetic": t_sample / t_syn,
        "load_average": {"before": load_before, "after": load_average()},
    }
    print(
        f"pool {args.pool} nodes (int32, memory-mapped), {args.n} instances of size {args.size}, best of {args.repeat}:"
    )
    print(f"  sample (draw + cut costs)  {t_sample:8.3f} s   {args.n / t_sample:10,.0f} instances/s")
    print(f"    draw nodes               {t_draw:8.3f} s")
    print(
        f"    cut costs                {t_cut:8.3f} s   naive np.ix_ baseline {t_naive:.3f} s "
        f"({t_naive / max(t_cut, 1e-12):.2f}x ours)"
    )
    print(
        f"  fleet budgets              {t_fleet:8.3f} s   " + ", ".join(f"{k}: {v}" for k, v in sorted(methods.items()))
    )
    print(f"  Instance objects           {t_inst:8.3f} s")
    print(
        f"  synthetic.sample_batch     {t_syn:8.3f} s   {args.n / t_syn:10,.0f} instances/s (same size and count; "
        f"pool sample / this = {t_sample / t_syn:.2f}x)"
    )
    print(f"  {load_note(load_before, figures['load_average']['after'])}; ratios are within this run")
    if args.out is not None:
        write_json_atomic(args.out, figures)
        print(f"figures: {args.out}")
    return 0
