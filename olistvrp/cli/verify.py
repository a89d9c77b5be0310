"""`olistvrp verify --dataset DATASET`: every file of a built dataset against its manifest's sha256."""

from __future__ import annotations

import argparse
from pathlib import Path

from olistvrp.cli import _compat

EXAMPLES = ("olistvrp verify --dataset datasets/sao-paulo",)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("verify", help="check every file of a built dataset against its manifest (sha256)")
    dataset = p.add_argument("--dataset", type=Path, required=True, help="a dataset folder built by `olistvrp build`")
    _compat.positional(p, dataset)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from olistvrp.instances.verify import verify_dataset

    verdict = verify_dataset(args.dataset)
    for line in verdict.problems:
        print(f"  {line}")
    if verdict.ok:
        print(f"{args.dataset}: {verdict.key}: all {verdict.checked} files match the manifest")
        return 0
    print(f"{args.dataset}: {verdict.key}: {len(verdict.problems)} problem(s) among {verdict.checked} listed files")
    return 1
