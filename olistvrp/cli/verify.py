"""`olistvrp verify DATASET`: every file of a built dataset against its manifest's sha256."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("verify", help="check every file of a built dataset against its manifest (sha256)")
    p.add_argument("dataset", type=Path, help="a dataset folder built by `olistvrp build`")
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
