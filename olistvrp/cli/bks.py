"""`olistvrp bks DATASET --budget S --solver hgs`: best-known costs and a checked .sol per instance."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bks", help="reference results: solve every instance long, keep the best checked solution")
    p.add_argument(
        "dataset",
        type=Path,
        help="a built dataset folder, or any file `olistvrp.load` reads (e.g. the published EARLI pickle)",
    )
    p.add_argument("--budget", type=float, default=60.0, help="seconds per instance (default 60)")
    p.add_argument("--solver", default="hgs", help="registered solver (default hgs)")
    p.add_argument("--seed", type=int, default=0, help="solver seed (default 0)")
    p.add_argument("--split", default="test", help="split of a built dataset (default test; `all` for every one)")
    p.add_argument("--limit", type=int, default=None, help="only the first N instances")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder (default DATASET/best-known/, or <file stem>-best-known/ beside a file)",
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
    from olistvrp.evaluation.grid import load_instances
    from olistvrp.instances import best_known as bk
    from olistvrp.instances.manifest import file_table, read_manifest, update_manifest

    if args.budget <= 0:
        raise ValueError(f"--budget must be positive, got {args.budget:g}")
    instances = load_instances(args.dataset, args.limit, args.split)
    folder = args.out or bk.reference_dir(args.dataset)
    if args.published is not None:
        published = bk.read_published(args.published, [i.name for i in instances])
        bk.merge_published(folder, published)
        print(f"bks: {len(published)} published costs from {args.published} merged into {folder / bk.TABLE}")
    table = bk.improve(instances, folder, args.solver, args.budget, args.seed, progress=not args.no_progress)
    names = {i.name for i in instances}
    solved = [e for e in table.values() if e.name in names and e.source == "solved"]
    print(
        f"bks: {len(solved)}/{len(instances)} instances with a checked .sol, "
        f"{sum(e.name in names for e in table.values())} with a best-known cost: {folder / bk.TABLE}"
    )
    dataset = Path(args.dataset)
    if dataset.is_dir() and read_manifest(dataset).get("dataset") and folder.parent.resolve() == dataset.resolve():
        # Listed in the manifest so that `olistvrp verify` vouches for the reference results too.
        files = {f"{folder.name}/{name}": entry for name, entry in file_table(folder).items()}
        update_manifest(dataset, "best_known", {"folder": folder.name, "files": files})
    missing = len(instances) - len(solved)
    return 0 if missing == 0 or args.published else 1
