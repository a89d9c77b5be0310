"""`olistvrp info`: what a dataset holds, per split and size (the numbers: `olistvrp.info`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from olistvrp.cli import _compat

EXAMPLES = (
    "olistvrp info --dataset datasets/sao-paulo",
    "olistvrp info --dataset datasets/sao-paulo/instances-test-n100.npz --json",
    "olistvrp info --dataset bench.pkl --plot info.png",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="sizes, capacity, demands, fleet bound tightness, costs and asymmetry of a dataset")
    dataset = p.add_argument(
        "--dataset", type=Path, required=True, help="anything `olistvrp.load` reads: native file or folder, .vrp, .pkl"
    )
    _compat.positional(p, dataset)
    p.add_argument("--json", action="store_true", help="print the statistics as JSON")
    p.add_argument(
        "--plot",
        type=Path,
        default=None,
        metavar="PNG",
        help="also save a figure: demand histogram and the first instance of each group",
    )
    p.set_defaults(func=run)


def _print(stats: Any) -> None:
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


def run(args: argparse.Namespace) -> int:
    from olistvrp.api import info

    made = info(args.dataset, plot=args.plot)
    if args.json:
        print(json.dumps(made.stats, indent=2, sort_keys=True))
    else:
        _print(made.stats)
    if made.figure is not None:
        print(f"figure: {made.figure}")
    return 0
