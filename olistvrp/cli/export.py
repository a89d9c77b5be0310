"""`olistvrp export`: write a dataset as VRPLIB files, the published pickle format, or native files."""

from __future__ import annotations

import argparse
from pathlib import Path

from olistvrp.cli import _compat

EXAMPLES = (
    "olistvrp export --format vrplib --dataset datasets/sao-paulo/instances-test-n100.npz --out vrplib/",
    "olistvrp export --format pickle --dataset datasets/sao-paulo --out pickles/",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="convert a dataset to vrplib (.vrp per instance), pickle, or native files")
    p.add_argument(
        "--format",
        choices=("vrplib", "pickle", "native"),
        required=True,
        help="vrplib: one <name>.vrp per instance (EXPLICIT FULL_MATRIX); pickle: the published "
        "EARLI dict (one file per split and size); native: instances-<split>-n<size>.npz",
    )
    dataset = p.add_argument(
        "--dataset", type=Path, required=True, help="anything `olistvrp.load` reads: native file or folder, .vrp, .pkl"
    )
    out = p.add_argument(
        "--out", type=Path, required=True, help="output folder (for pickle with a single size also a .pkl file)"
    )
    _compat.positional(p, dataset)
    _compat.positional(p, out)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from olistvrp.api import export

    for made in export(args.dataset, args.format, args.out):
        print(f"{made.path}: {made.n} {made.note}")
    return 0
