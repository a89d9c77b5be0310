"""`olistvrp info`: what a dataset holds, per split and size."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from olistvrp.core.instance import Instance
from olistvrp.core.plotting import save_figure


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="sizes, capacity, demands, fleet bound tightness, costs and asymmetry of a dataset")
    p.add_argument("dataset", type=Path, help="anything `olistvrp.load` reads: native file or folder, .vrp, .pkl")
    p.add_argument("--json", action="store_true", help="print the statistics as JSON")
    p.add_argument(
        "--plot",
        type=Path,
        default=None,
        metavar="PNG",
        help="also save a figure: demand histogram and the first instance of each group",
    )
    p.set_defaults(func=run)


def group_stats(instances: Sequence[Instance]) -> dict[str, Any]:
    """Statistics of one (split, size) group (pure; no I/O)."""
    caps = np.array([i.capacity for i in instances])
    demands = np.concatenate([i.demand[1:] for i in instances])
    fill = np.array([i.demand.sum() / (i.capacity * i.fleet) for i in instances])
    fleet = np.array([i.fleet for i in instances])
    bound = np.array([i.fleet_lower_bound for i in instances])
    # Exact sum / max / min per instance; the median from an evenly strided sample of at
    # most ~1e6 entries, so a 1000 x 500 x 500 train set never needs a 2 GB float copy.
    per = max(1, 1_000_000 // len(instances))
    total = count = 0
    top, low = -np.inf, np.inf
    sample = []
    for i in instances:
        off = i.cost[~np.eye(i.size, dtype=bool)]
        total += int(off.sum())
        count += off.size
        top, low = max(top, int(off.max())), min(low, int(off.min()))
        sample.append(off[:: max(1, off.size // per)])
    median = float(np.median(np.concatenate(sample)))
    exact_median = all(len(x) == i.size * (i.size - 1) for x, i in zip(sample, instances, strict=False))
    asym = [float(np.abs(i.cost - i.cost.T).mean() / max(i.cost.mean(), 1e-12)) for i in instances]
    methods: dict[str, int] = {}
    for i in instances:
        key = str(i.provenance.get("fleet_method", "unknown"))
        methods[key] = methods.get(key, 0) + 1
    return {
        "instances": len(instances),
        "size": instances[0].size,
        "city": sorted({i.city for i in instances}),
        "cost_unit": sorted({i.cost_unit for i in instances}),
        "capacity": {"min": int(caps.min()), "mean": float(caps.mean()), "max": int(caps.max())},
        "demand": {
            "min": int(demands.min()),
            "mean": float(demands.mean()),
            "median": float(np.median(demands)),
            "max": int(demands.max()),
            "max_over_capacity": float(max(i.demand.max() / i.capacity for i in instances)),
        },
        "fleet": {
            "mean": float(fleet.mean()),
            "lower_bound_mean": float(bound.mean()),
            "at_lower_bound": int((fleet == bound).sum()),
            "tightness": float((fleet == bound).mean()),
            "mean_fill": float(fill.mean()),
            "methods": methods,
        },
        "cost": {
            "mean": total / count,
            "median": median,
            "median_exact": exact_median,
            "max": float(top),
            "min_off_diagonal": float(low),
        },
        "asymmetry": {"mean_abs_c_minus_ct_over_mean_c": float(np.mean(asym))},
    }


def dataset_stats(instances: Sequence[Instance]) -> dict[str, dict[str, Any]]:
    from olistvrp.formats.native import group_by_split_size

    groups = group_by_split_size(instances)
    return {f"{split}/n{size}": group_stats(g) for (split, size), g in sorted(groups.items())}


def _print(stats: dict[str, dict[str, Any]]) -> None:
    for key, s in stats.items():
        c, d, f, k = s["capacity"], s["demand"], s["fleet"], s["cost"]
        print(
            f"{key}: {s['instances']} instances of {s['size']} nodes ({', '.join(s['city'])}; cost unit "
            f"{', '.join(s['cost_unit'])})"
        )
        print(f"  capacity      {c['min']:,} .. {c['max']:,} (mean {c['mean']:,.1f})")
        print(
            f"  demand        {d['min']:,} .. {d['max']:,}, mean {d['mean']:,.1f}, median {d['median']:,.1f}, "
            f"largest {100 * d['max_over_capacity']:.0f}% of capacity"
        )
        print(
            f"  fleet         mean {f['mean']:.2f} (lower bound mean {f['lower_bound_mean']:.2f}); "
            f"fleet = lower bound in {f['at_lower_bound']}/{s['instances']} ({100 * f['tightness']:.1f}%); "
            f"mean fill {100 * f['mean_fill']:.1f}%"
        )
        print("  fleet methods " + "; ".join(f"{m}: {n}" for m, n in sorted(f["methods"].items())))
        median = f"median {k['median']:,.1f}" + ("" if k["median_exact"] else " (of a strided sample)")
        print(
            f"  cost          mean {k['mean']:,.1f}, {median}, max {k['max']:,.0f}, "
            f"min off-diagonal {k['min_off_diagonal']:,.0f}"
        )
        print(f"  asymmetry     mean |C - C^T| / mean C = {s['asymmetry']['mean_abs_c_minus_ct_over_mean_c']:.3f}")


def plot(instances: Sequence[Instance], path: Path) -> Path:
    from olistvrp.core.plotting import pyplot

    plt = pyplot()

    from olistvrp.formats.native import group_by_split_size

    groups = sorted(group_by_split_size(instances).items())
    fig, axes = plt.subplots(len(groups), 2, figsize=(9, 3.6 * len(groups)), squeeze=False)
    for row, ((split, size), group) in enumerate(groups):
        demand = np.concatenate([i.demand[1:] / i.capacity for i in group])
        axes[row, 0].hist(demand, bins=40, color="tab:blue")
        axes[row, 0].set(title=f"{split} n{size}: demand / capacity", xlabel="share of capacity", ylabel="customers")
        first = group[0]
        axes[row, 1].scatter(first.x[1:], first.y[1:], s=6 + 60 * first.demand[1:] / first.capacity, alpha=0.6)
        axes[row, 1].scatter(first.x[:1], first.y[:1], marker="s", color="red", label="depot")
        axes[row, 1].set(title=first.name, aspect="equal")
        axes[row, 1].legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return path


def run(args: argparse.Namespace) -> int:
    from olistvrp.api import load

    instances = load(args.dataset)
    if not instances:
        raise ValueError(f"{args.dataset}: no instances")
    stats = dataset_stats(instances)
    if args.json:
        print(json.dumps(stats, indent=2, sort_keys=True))
    else:
        _print(stats)
    if args.plot is not None:
        print(f"figure: {plot(instances, args.plot)}")
    return 0
