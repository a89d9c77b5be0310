"""`olistvrp synth`: the paper's synthetic CVRP set (optionally distorted) as native files."""

from __future__ import annotations

import argparse
from pathlib import Path

from olistvrp.cli._lists import comma_list
from olistvrp.distortions import KINDS

_sizes = comma_list(int, "integers")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("synth", help="generate synthetic instances (uniform unit square, Euclidean; paper settings)")
    p.add_argument("--size", type=_sizes, required=True, metavar="N[,N2,...]",
                   help="nodes per instance including the depot (the paper's N=100 has 99 customers)")
    p.add_argument("--n", type=int, required=True, help="instances per size")
    p.add_argument("--seed", type=int, required=True, help="seed of the set (same seed: byte-identical files)")
    p.add_argument("--out", type=Path, required=True, help="output folder (instances-<split>-n<size>.npz + .parquet)")
    p.add_argument("--split", default="test", help="split label of the set (default test)")
    p.add_argument("--distortion", choices=KINDS, default=None, help="warp the customer coordinates (paper section 2.2)")
    p.add_argument("--alpha", type=float, default=None, help="distortion strength (needs --distortion)")
    p.add_argument("--capacity", type=int, default=None,
                   help="fixed capacity instead of the paper's rule (50 up to 150 nodes, else uniform 40..80)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from olistvrp import synthetic
    from olistvrp.formats.native import write_native
    from olistvrp.io import sha256_file
    from olistvrp.manifest import read_manifest, update_manifest

    if args.n < 1:
        raise ValueError(f"--n must be at least 1, got {args.n}")
    if (args.alpha is None) != (args.distortion is None):
        raise ValueError("--distortion and --alpha go together")
    alpha = float(args.alpha or 0.0)
    files = dict(read_manifest(args.out).get("instances", {}).get("files", {}))
    for size in args.size:
        params = {"generator": "olistvrp.synthetic", "size": size, "n": args.n, "seed": args.seed,
                  "split": args.split, "distortion": args.distortion, "alpha": alpha, "capacity": args.capacity,
                  "capacity_rule": synthetic.capacity_rule(size) if args.capacity is None else f"fixed {args.capacity}",
                  "cost_scale": synthetic.COST_SCALE, "cost_unit": synthetic.COST_UNIT}
        insts = synthetic.generate(size, args.n, args.seed, split=args.split, distortion=args.distortion,
                                   alpha=alpha, capacity=args.capacity)
        path = write_native(args.out, insts, meta={"stage": "synth", "parameters": params})
        tight = sum(i.fleet == i.fleet_lower_bound for i in insts)
        files[path.name] = {**params, "sha256": sha256_file(path), "index": path.with_suffix(".parquet").name,
                            "fleet_at_lower_bound": tight}
        print(f"{path}: {len(insts)} instances of {size} nodes, capacity {params['capacity_rule']}, "
              f"fleet = lower bound in {tight}/{len(insts)}"
              + (f", {args.distortion} alpha {alpha:g}" if args.distortion else ""))
    update_manifest(args.out, "instances", {"generator": "synthetic", "files": files})
    return 0
