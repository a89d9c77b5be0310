"""`olistvrp synth`: the paper's synthetic CVRP set (optionally distorted) as native files."""

from __future__ import annotations

import argparse
from pathlib import Path

from olistvrp.cli import _compat, _values
from olistvrp.cli._lists import comma_list
from olistvrp.instances.distortions import KINDS

_sizes = comma_list(int, "integers")

EXAMPLES = (
    "olistvrp synth --sizes 100 --count 128 --seed 1 --out datasets/synthetic-n100",
    "olistvrp synth --sizes 100,200 --count 64 --seed 2 --out datasets/barrel --distortion barrel --alpha 0.3",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("synth", help="generate synthetic instances (uniform unit square, Euclidean; paper settings)")
    sizes = p.add_argument(
        "--sizes",
        type=_sizes,
        required=True,
        metavar="N1,N2,...",
        help="nodes per instance including the depot (the paper's N=100 has 99 customers)",
    )
    _compat.renamed(p, "--size", sizes)
    count = p.add_argument("--count", type=int, required=True, help="instances per size")
    _compat.renamed(p, "--n", count)
    p.add_argument("--seed", type=_values.seed, required=True, help="seed of the set (same seed: byte-identical files)")
    p.add_argument("--out", type=Path, required=True, help="output folder (instances-<split>-n<size>.npz + .parquet)")
    p.add_argument("--split", default="test", help="split label of the set")
    p.add_argument(
        "--distortion", choices=KINDS, default=None, help="warp the customer coordinates (paper section 2.2)"
    )
    p.add_argument("--alpha", type=_values.real(), default=None, help="distortion strength (needs --distortion)")
    p.add_argument(
        "--capacity",
        type=_values.CAPACITY,
        default=None,
        help="fixed capacity instead of the paper's rule (50 up to 150 nodes, else uniform 40..80)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from olistvrp.api import synth

    for made in synth(
        args.out,
        args.sizes,
        args.count,
        args.seed,
        split=args.split,
        distortion=args.distortion,
        alpha=args.alpha,
        capacity=args.capacity,
    ):
        print(
            f"{made.path}: {made.n} instances of {made.size} nodes, capacity {made.capacity_rule}, "
            f"fleet = lower bound in {made.fleet_at_lower_bound}/{made.n}"
            + (f", {args.distortion} alpha {args.alpha:g}" if args.distortion else "")
        )
    return 0
