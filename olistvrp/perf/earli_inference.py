"""EARLI inference: 8 solutions + local search at N=100/200/500, network vs local-search time, beside nearest
neighbour; the network time of the CPU's numpy decoder beside the torch one (same instances, same call order);
and fleet compliance at the tightest budget (the fleet lower bound): plain and fleet-aware decoding, and plain
decoding followed by the fleet repair."""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sizes", default="100,200,500", help="instance sizes N (default 100,200,500)")
    parser.add_argument("--instances", type=int, default=3, help="synthetic instances per size (default 3)")
    parser.add_argument(
        "--repeat", type=int, default=2, help="timed calls per instance; the fastest counts (default 2)"
    )
    parser.add_argument("--n-solutions", type=int, default=8)
    parser.add_argument("--checkpoint", type=Path, default=None, help="default: the shipped one nearest in size")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--device", default="cpu", help="torch device for the network (default cpu)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("reports"), help="folder for bench-earli.json / .png")


def _time_call(fn, repeat: int):
    """The fastest of `repeat` calls and that call's result (its own time split)."""
    best, result = float("inf"), None
    for _ in range(max(1, repeat)):
        t = time.perf_counter()
        out = fn()
        elapsed = time.perf_counter() - t
        if elapsed < best:
            best, result = elapsed, out
    return best, result


def _median(rows: list[dict], key: str) -> float:
    return statistics.median(row[key] for row in rows)


def run(args: argparse.Namespace) -> int:
    import torch

    from olistvrp.core.io import write_json_atomic
    from olistvrp.initializers.nearest import nn_initializer
    from olistvrp.instances import synthetic
    from olistvrp.models.earli.checkpoint import checkpoint_identity
    from olistvrp.models.earli.infer import choose_checkpoint, earli_initializer

    try:
        sizes = [int(s) for s in str(args.sizes).split(",") if s.strip()]
    except ValueError:
        raise ValueError(f"--sizes: expected comma-separated integers, got {args.sizes!r}") from None
    if not sizes or min(sizes) < 3:
        raise ValueError(f"--sizes: every size must be >= 3 (a depot and 2 customers), got {args.sizes!r}")
    if args.instances < 1 or args.n_solutions < 1:
        raise ValueError("--instances and --n-solutions must be at least 1")
    torch.set_num_threads(args.threads)
    rows = []
    for size in sizes:
        instances = synthetic.generate(
            size, args.instances, seed=args.seed + 1000 + size, split="test", exact_fleet=False
        )
        checkpoint = args.checkpoint or choose_checkpoint(instances[0])[0]
        if checkpoint is None:
            raise FileNotFoundError("no shipped EARLI checkpoint and no --checkpoint given: nothing to benchmark")
        identity = checkpoint_identity(checkpoint)
        earli = partial(
            earli_initializer, n_solutions=args.n_solutions, seed=args.seed, checkpoint=checkpoint, device=args.device
        )
        earli(instances[0])  # warm-up: loads the checkpoint, first-call allocations
        for inst in instances:
            e_s, res = _time_call(partial(earli, inst), args.repeat)
            n_s, nn_res = _time_call(partial(nn_initializer, inst, args.n_solutions, args.seed), args.repeat)
            x = res.extra
            _, torch_res = _time_call(
                partial(earli, inst, local_search=False, repair=False, decoder="torch"), args.repeat
            )
            # Fleet compliance where it is hardest: the budget at the lower bound ceil(sum d / Q).
            tight = inst.replace(fleet=inst.fleet_lower_bound)
            within = {
                aware: sum(earli(tight, local_search=False, fleet_aware=aware, repair=False).meets_fleet)
                for aware in (False, True)
            }
            within["repaired"] = sum(earli(tight, local_search=False).meets_fleet)
            rows.append(
                {
                    "size": size,
                    "instance": inst.name,
                    "earli_s": e_s,
                    "network_s": x["network_s"],
                    "decoder": x["decoder"],
                    "network_decoder_s": x["network_s"],
                    "network_torch_s": torch_res.extra["network_s"],
                    "local_search_s": x.get("local_search_s", 0.0),
                    "nn_s": n_s,
                    "fallback": res.fallback,
                    "kept": len(res.solutions),
                    "best_cost": min((s.cost(inst) for s in res.solutions), default=None),
                    "nn_best_cost": min((s.cost(inst) for s in nn_res.solutions), default=None),
                    "checkpoint": identity["name"],
                    "checkpoint_sha256": identity["sha256"],
                    "tight_fleet": tight.fleet,
                    "tight_within": within[False],
                    "tight_within_fleet_aware": within[True],
                    "tight_within_repaired": within["repaired"],
                }
            )
            print(
                f"  N={size} {inst.name}: earli {e_s:.3f} s (network {x['network_s']:.3f}, local search "
                f"{x.get('local_search_s', 0):.3f}), nn {n_s:.3f} s; network alone {x['decoder']} "
                f"{x['network_s']:.3f} s, torch {torch_res.extra['network_s']:.3f} s",
                file=sys.stderr,
            )
    summary = []
    print(
        f"{'N':>5} {'earli s':>8} {'network':>8} {'search':>8} {'nn s':>7} {'earli/nn':>9} {'best vs nn':>11} "
        f"{'at LB':>6} {'aware':>6} {'repaired':>9} {'net torch':>10} {'speed-up':>9}"
    )
    for size in sizes:
        r = [row for row in rows if row["size"] == size]
        med = partial(_median, r)
        ratios = [row["best_cost"] / row["nn_best_cost"] - 1 for row in r if row["best_cost"] and row["nn_best_cost"]]
        s = {
            "size": size,
            "earli_s": med("earli_s"),
            "network_s": med("network_s"),
            "local_search_s": med("local_search_s"),
            "nn_s": med("nn_s"),
            "network_decoder_s": med("network_decoder_s"),
            "network_torch_s": med("network_torch_s"),
            "cost_vs_nn_pct": 100 * float(np.mean(ratios)) if ratios else None,
            "tight_within_share": sum(row["tight_within"] for row in r) / (len(r) * args.n_solutions),
            "tight_within_share_fleet_aware": sum(row["tight_within_fleet_aware"] for row in r)
            / (len(r) * args.n_solutions),
            "tight_within_share_repaired": sum(row["tight_within_repaired"] for row in r) / (len(r) * args.n_solutions),
        }
        summary.append(s)
        vs = f"{s['cost_vs_nn_pct']:+.1f}%" if s["cost_vs_nn_pct"] is not None else "n/a"
        print(
            f"{size:>5} {s['earli_s']:>8.3f} {s['network_s']:>8.3f} {s['local_search_s']:>8.3f} {s['nn_s']:>7.3f} "
            f"{s['earli_s'] / s['nn_s']:>9.1f} {vs:>11} {100 * s['tight_within_share']:>5.0f}% "
            f"{100 * s['tight_within_share_fleet_aware']:>5.0f}% {100 * s['tight_within_share_repaired']:>8.0f}% "
            f"{s['network_torch_s']:>10.3f} "
            f"{s['network_torch_s'] / s['network_decoder_s']:>8.1f}x"
        )
    from olistvrp.perf._format import load_average

    payload = {
        "benchmark": "earli",
        "threads": args.threads,
        "n_solutions": args.n_solutions,
        "device": args.device,
        "load_average": load_average(),
        "repeat": args.repeat,
        "summary": summary,
        "rows": rows,
        "note": "medians over instances of the fastest of --repeat calls; shared CPU, timings are noisy; "
        "'at LB' / 'aware' / 'repaired': share of solutions (no local search) within a fleet budget set "
        "to the lower bound: decoded plainly / decoded fleet-aware / decoded plainly, then the fleet repair; "
        "network_decoder_s / network_torch_s: the network "
        "time with the default decoder (the timed call's) / the torch decoder",
    }
    write_json_atomic(args.out / "bench-earli.json", payload)
    _plot(summary, args.out / "bench-earli.png", args.threads)
    print(f"wrote {args.out / 'bench-earli.json'} and bench-earli.png", file=sys.stderr)
    return 0


def _plot(summary: list[dict], path: Path, threads: int) -> None:
    from olistvrp.core.plotting import pyplot, save_figure

    plt = pyplot()
    x = np.arange(len(summary))
    net = [s["network_s"] for s in summary]
    ls = [s["local_search_s"] for s in summary]
    other = [max(0.0, s["earli_s"] - s["network_s"] - s["local_search_s"]) for s in summary]
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.bar(x - 0.2, net, 0.4, label="EARLI network (8 solutions, one pass)")
    ax.bar(x - 0.2, ls, 0.4, bottom=net, label="PyVRP local search")
    ax.bar(x - 0.2, other, 0.4, bottom=np.add(net, ls), label="other (gating, conversion)")
    ax.bar(x + 0.2, [s["nn_s"] for s in summary], 0.4, label="nearest neighbour (8 solutions)")
    ax.axhline(1.0, color="grey", ls="--", lw=0.8)
    ax.set_xticks(x, [f"N={s['size']}" for s in summary])
    ax.set_ylabel(f"wall time per instance (s, {threads} thread(s))")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)
