"""EARLI training throughput: PPO instances/s per size, model width/depth and torch thread count."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from olistvrp.perf._format import load_average, load_note, ratio, yardstick_note, yardstick_s


def _ints(text: str, name: str) -> list[int]:
    try:
        values = [int(v) for v in str(text).split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--{name}: expected comma-separated integers, got {text!r}") from None
    if not values or min(values) < 1:
        raise ValueError(f"--{name}: expected positive integers, got {text!r}")
    return values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sizes", default="50,100,200", help="instance sizes N (default 50,100,200)")
    parser.add_argument("--models", default="128x3,64x2", help="WIDTHxLAYERS list (8 heads, ff = 4 x width)")
    parser.add_argument("--threads", default="1,2", help="torch thread counts to compare (default 1,2)")
    parser.add_argument("--iters", type=int, default=2, help="timed PPO iterations per case, after one warm-up")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("reports"), help="folder for bench-earli-train.json")


def _models(text: str) -> list[tuple[int, int]]:
    out = []
    for part in str(text).split(","):
        try:
            width, layers = (int(v) for v in part.lower().split("x"))
        except ValueError:
            raise ValueError(f"--models: expected WIDTHxLAYERS items like 128x3, got {part!r}") from None
        out.append((width, layers))
    return out


def run(args: argparse.Namespace) -> int:
    import numpy as np
    import torch

    from olistvrp.core.io import write_json_atomic
    from olistvrp.instances import synthetic
    from olistvrp.models.earli.data import TensorBatch
    from olistvrp.models.earli.policy import (
        AttentionPolicy,
        PolicyConfig,
        count_parameters,
        init_weights,
    )
    from olistvrp.models.earli.ppo import PPOConfig, ppo_update

    sizes, threads, models = _ints(args.sizes, "sizes"), _ints(args.threads, "threads"), _models(args.models)
    if args.iters < 1:
        raise ValueError("--iters must be at least 1")
    before = torch.get_num_threads()
    load_before, yardstick = load_average(), yardstick_s()
    rows = []
    first: dict[tuple[int, int], float] = {}  # (threads, N) -> the first model's rate: the reference
    print(f"{'model':>8} {'params':>8} {'threads':>7} " + " ".join(f"{'N=' + str(n):>8}" for n in sizes))
    try:
        for width, layers in models:
            for nt in threads:
                torch.set_num_threads(nt)
                rates = []
                for size in sizes:
                    batch_n = 64 if size <= 150 else 32
                    cfg = PolicyConfig(width=width, heads=8, layers=layers, ff=4 * width)
                    policy = init_weights(AttentionPolicy(cfg), torch.Generator().manual_seed(args.seed))
                    opt = torch.optim.Adam(policy.parameters(), lr=3e-4)
                    rng = np.random.default_rng(args.seed)
                    gen = torch.Generator().manual_seed(args.seed)

                    def draw(size: int = size, batch_n: int = batch_n, rng: np.random.Generator = rng) -> TensorBatch:
                        return TensorBatch.from_sampled(synthetic.sample_batch(size, batch_n, rng))

                    ppo_update(policy, opt, draw(), PPOConfig(), gen)  # warm-up
                    start = time.perf_counter()
                    for _ in range(args.iters):
                        ppo_update(policy, opt, draw(), PPOConfig(), gen)
                    rate = args.iters * batch_n / (time.perf_counter() - start)
                    rates.append(rate)
                    first.setdefault((nt, size), rate)
                    rows.append(
                        {
                            "width": width,
                            "layers": layers,
                            "params": count_parameters(policy),
                            "threads": nt,
                            "size": size,
                            "batch": batch_n,
                            "instances_per_s": rate,
                        }
                    )
                    print(f"  {width}x{layers} threads={nt} N={size}: {rate:.1f} instances/s", file=sys.stderr)
                print(
                    f"{f'{width}x{layers}':>8} {count_parameters(policy):>8} {nt:>7} "
                    + " ".join(f"{r:>8.1f}" for r in rates)
                    + "   vs first model: "
                    + " ".join(ratio(r, first[(nt, n)], "5.2f") for r, n in zip(rates, sizes, strict=True))
                )
    finally:
        torch.set_num_threads(before)
    load_after = load_average()
    print(
        f"instances/s per PPO iteration; 'vs first model': over the first model's rate at the same N and threads, "
        f"this run; {load_note(load_before, load_after)}; {yardstick_note(yardstick)}"
    )
    write_json_atomic(
        args.out / "bench-earli-train.json",
        {
            "benchmark": "earli_train",
            "iters": args.iters,
            "rows": rows,
            "load_average": {"before": load_before, "after": load_after},
            "yardstick_s": yardstick,
            "note": "PPO iterations (rollout + 2 epochs x 2 minibatches), untrained models; shared CPU, noisy",
        },
    )
    print(f"wrote {args.out / 'bench-earli-train.json'}", file=sys.stderr)
    return 0
