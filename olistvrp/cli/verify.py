"""`olistvrp verify --dataset DATASET`: every file of a built dataset against its manifest's sha256;
`olistvrp verify --dataset SUITE`: a released suite's files, instances and best-known solutions."""

from __future__ import annotations

import argparse
from pathlib import Path

from olistvrp.cli import _compat

EXAMPLES = ("olistvrp verify --dataset datasets/sao-paulo",)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("verify", help="check every file of a built dataset against its manifest (sha256)")
    dataset = p.add_argument(
        "--dataset",
        type=Path,
        required=True,
        help="a dataset folder built by `olistvrp build`, or a released suite (name or folder)",
    )
    _compat.positional(p, dataset)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from olistvrp.instances.suites import is_suite_reference
    from olistvrp.instances.verify import verify_dataset

    if is_suite_reference(args.dataset):
        return run_suite(args)
    verdict = verify_dataset(args.dataset)
    for line in verdict.problems:
        print(f"  {line}")
    if verdict.ok:
        print(f"{args.dataset}: {verdict.key}: all {verdict.checked} files match the manifest")
        return 0
    print(f"{args.dataset}: {verdict.key}: {len(verdict.problems)} problem(s) among {verdict.checked} listed files")
    return 1


def run_suite(args: argparse.Namespace) -> int:
    from olistvrp.instances.suites import verify_suite

    verdict = verify_suite(args.dataset)
    for line in verdict.problems:
        print(f"  {line}")
    facts = (
        f"{verdict.files} files, {verdict.instances} instances, {verdict.solutions} best-known solutions "
        "checked by check_solution"
    )
    if verdict.ok:
        print(f"{verdict.suite.key}: all good ({facts})")
        return 0
    print(f"{verdict.suite.key}: {len(verdict.problems)} problem(s) ({facts})")
    return 1
