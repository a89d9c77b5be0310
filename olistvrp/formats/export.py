"""Write loaded instances as VRPLIB files, the published EARLI pickle format, or native files.

Every target is computed and checked against the files that were read before
anything is written, so an export never overwrites its own input."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from olistvrp.core.instance import Instance

FORMATS = ("vrplib", "pickle", "native")
PICKLE_SUFFIXES = {".pkl", ".pickle"}


@dataclass(frozen=True)
class ExportedFile:
    """One file (or, for vrplib, one folder of .vrp files) an export wrote."""

    path: Path
    n: int
    note: str = ""


def export_targets(instances: Sequence[Instance], fmt: str, out: Path) -> list[Path]:
    """Every file an export of `instances` as `fmt` into `out` writes."""
    from olistvrp.core.io import safe_file_name
    from olistvrp.formats.native import group_by_split_size, native_stem

    groups = group_by_split_size(list(instances))
    if fmt == "vrplib":
        return [out / f"{safe_file_name(inst.name, 'instance name')}.vrp" for inst in instances]
    if fmt == "pickle":
        if out.suffix in PICKLE_SUFFIXES:
            if len(groups) != 1:
                raise ValueError(f"{len(groups)} (split, size) groups: give a folder, not a single file {out}")
            return [out]
        return [out / f"{safe_file_name(split, 'split')}-n{size}.pkl" for split, size in groups]
    stems = [native_stem(split, size) for split, size in groups]
    return [out / f"{stem}{suffix}" for stem in stems for suffix in (".npz", ".parquet")]


def export_instances(
    instances: Sequence[Instance], fmt: str, out: Path, *, read_from: Sequence[Path] = (), source: str = ""
) -> tuple[ExportedFile, ...]:
    """Write `instances` as `fmt` ("vrplib", "pickle" or "native") into `out`.

    Parameters
    ----------
    instances
        The instances to write (at least one).
    fmt
        One of `FORMATS`.
    out
        Output folder (for pickle with a single (split, size) group also a .pkl file).
    read_from
        The files the instances were read from: a target among them is refused before anything is written.
    source
        Recorded in the native files' metadata.

    Returns
    -------
    tuple[ExportedFile, ...]
        What was written.
    """
    from olistvrp.core.io import overwritten_input
    from olistvrp.formats.native import group_by_split_size, write_native

    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}; got {fmt!r}")
    if not instances:
        raise ValueError(f"{source or out}: no instances")
    targets = export_targets(instances, fmt, out)
    clash = overwritten_input(targets, list(read_from))
    if clash is not None:
        raise ValueError(f"{clash}: is a file of the dataset being exported ({source}); give another --out")
    groups = group_by_split_size(list(instances))
    if fmt == "vrplib":
        from olistvrp.formats.vrplib import write_vrplib_folder

        paths = write_vrplib_folder(out, list(instances))
        return (ExportedFile(out, len(paths), ".vrp files"),)
    if fmt == "pickle":
        from olistvrp.formats.earli_pickle import write_pickle

        made = []
        for (key, group), path in zip(groups.items(), targets, strict=True):
            write_pickle(path, group)
            made.append(
                ExportedFile(
                    path,
                    len(group),
                    f"instances of {key[1]} nodes (fleet budgets and names are not part of this format; "
                    "they are rebuilt on read)",
                )
            )
        return tuple(made)
    return tuple(
        ExportedFile(write_native(out, group, meta={"stage": "export", "source": source}), len(group), "instances")
        for group in groups.values()
    )
