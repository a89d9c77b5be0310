"""`olistvrp bks --dataset DATASET --budget S --solver hgs`: best-known costs and a checked .sol per instance
(the work: `olistvrp.bks`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from olistvrp.cli import _compat, _values

EXAMPLES = (
    "olistvrp bks --dataset datasets/sao-paulo --budget 60 --solver hgs",
    "olistvrp bks --dataset bench.pkl --published published-bks.csv --budget 10",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bks", help="reference results: solve every instance long, keep the best checked solution")
    dataset = p.add_argument(
        "--dataset",
        type=Path,
        required=True,
        help="a built dataset folder, or any file `olistvrp.load` reads (e.g. the published EARLI pickle)",
    )
    _compat.positional(p, dataset)
    p.add_argument("--budget", type=float, default=60.0, help="seconds per instance")
    p.add_argument("--solver", default="hgs", help="registered solver")
    p.add_argument("--seed", type=_values.seed, default=0, help="solver seed")
    p.add_argument("--split", default="test", help="split of a built dataset (`all` for every one)")
    p.add_argument("--limit", type=int, default=None, help="only the first N instances")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="reference folder (default DATASET/best-known/, or <file stem>-best-known/ beside a file)",
    )
    p.add_argument(
        "--published",
        type=Path,
        default=None,
        metavar="CSV",
        help="published best-known costs for these instances (the EARLI release's CSV: a name or "
        "index column and a cost column; rows in order otherwise), merged before solving",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from olistvrp.api import bks

    made = bks(
        args.dataset,
        budget_s=args.budget,
        solver=args.solver,
        seed=args.seed,
        split=args.split,
        limit=args.limit,
        out=args.out,
        published=args.published,
        progress=not args.no_progress,
        say=print,
    )
    print(
        f"bks: {made.solved}/{made.instances} instances with a checked .sol, {made.known} with a best-known cost: "
        f"{made.table}"
    )
    # 1 while an instance lacks a solution found here, unless published costs cover the set.
    return 0 if made.solved == made.instances or args.published else 1
