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
    from olistvrp.api import load
    from olistvrp.core.io import safe_file_name
    from olistvrp.formats.native import group_by_split_size, write_native

    instances = load(args.dataset)
    if not instances:
        raise ValueError(f"{args.dataset}: no instances")
    groups = group_by_split_size(instances)
    _refuse_writing_over_the_input(args, instances, groups)
    if args.format == "vrplib":
        from olistvrp.formats.vrplib import write_vrplib_folder

        paths = write_vrplib_folder(args.out, instances)
        print(f"{args.out}: {len(paths)} .vrp files")
    elif args.format == "pickle":
        from olistvrp.formats.earli_pickle import write_pickle

        if args.out.suffix in {".pkl", ".pickle"}:
            if len(groups) != 1:
                raise ValueError(f"{len(groups)} (split, size) groups: give a folder, not a single file {args.out}")
            targets = {next(iter(groups)): args.out}
        else:
            targets = {key: args.out / f"{safe_file_name(key[0], 'split')}-n{key[1]}.pkl" for key in groups}
        for key, path in targets.items():
            write_pickle(path, groups[key])
            print(
                f"{path}: {len(groups[key])} instances of {key[1]} nodes (fleet budgets and names are not "
                "part of this format; they are rebuilt on read)"
            )
    else:
        for group in groups.values():
            path = write_native(args.out, group, meta={"stage": "export", "source": str(args.dataset)})
            print(f"{path}: {len(group)} instances")
    return 0


def _refuse_writing_over_the_input(args: argparse.Namespace, instances: list, groups: dict) -> None:
    """Every file this export would write, checked against the files it read, before anything is written."""
    from olistvrp.core.io import files_of, overwritten_input, safe_file_name
    from olistvrp.formats.native import native_stem

    out = args.out
    if args.format == "vrplib":
        targets = [out / f"{safe_file_name(inst.name, 'instance name')}.vrp" for inst in instances]
    elif args.format == "pickle":
        targets = (
            [out]
            if out.suffix in {".pkl", ".pickle"}
            else [out / f"{safe_file_name(s, 'split')}-n{n}.pkl" for s, n in groups]
        )
    else:
        stems = [native_stem(split, size) for split, size in groups]
        targets = [out / f"{stem}{suffix}" for stem in stems for suffix in (".npz", ".parquet")]
    clash = overwritten_input(targets, files_of(args.dataset))
    if clash is not None:
        raise ValueError(f"{clash}: is a file of the dataset being exported ({args.dataset}); give another --out")
