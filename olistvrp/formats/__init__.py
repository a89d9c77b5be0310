"""File formats. Every reader returns `Instance`s and every writer takes them.

- native.py:  the dataset files written by `olistvrp build` / `olistvrp synth`
- vrplib.py:  VRPLIB with EXPLICIT FULL_MATRIX weights
- pickle.py:  the published EARLI pickle format
- cvrplib.py: CVRPLIB .vrp/.sol (X instances)
"""

from __future__ import annotations

from pathlib import Path

from olistvrp.core.instance import Instance


def load_any(path: str | Path) -> list[Instance]:
    """Read whatever `path` is: native dataset file or folder, .vrp file(s), a pickle, or a released
    suite (its folder, or its name such as `sp-roads-200`; olistvrp.instances.suites)."""
    from olistvrp.instances.suites import is_suite_reference, load_suite

    if is_suite_reference(path):
        return load_suite(path)
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such dataset file or folder")
    if path.is_dir():
        # One kind per folder, in this order: native files, .vrp files, pickles.
        from olistvrp.formats.native import load_native, native_files

        if native_files(path):
            return load_native(path)
        vrp_files = sorted(path.glob("*.vrp"))
        if vrp_files:
            return [_read_vrp(p) for p in vrp_files]
        pickles = sorted([*path.glob("*.pkl"), *path.glob("*.pickle")])
        if pickles:
            from olistvrp.formats.earli_pickle import read_pickle

            return [inst for p in pickles for inst in read_pickle(p)]
        raise FileNotFoundError(f"{path}: no dataset files here (instances-*.npz, *.vrp or *.pkl)")
    suffix = path.suffix.lower()
    if suffix == ".vrp":
        return [_read_vrp(path)]
    if suffix in {".pkl", ".pickle"}:
        from olistvrp.formats.earli_pickle import read_pickle

        return read_pickle(path)
    from olistvrp.formats.native import load_native

    return load_native(path)


def _read_vrp(path: Path) -> Instance:
    """An olistvrp VRPLIB export (EXPLICIT weights with our metadata) or a CVRPLIB file."""
    from olistvrp.formats.cvrplib import read_cvrplib
    from olistvrp.formats.vrplib import is_olistvrp_export, read_vrplib

    return read_vrplib(path) if is_olistvrp_export(path) else read_cvrplib(path)
