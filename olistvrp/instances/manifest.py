"""`manifest.json`: one per dataset folder, one section per pipeline stage.

Each stage records its parameters, the sha256 of its inputs and its funnel
(row counts after every step), so that a dataset says how it was made. The
`dataset` section lists every file of the folder with its sha256 and size
(`olistvrp verify` checks them). No absolute path is stored: a path is written
relative to where it came from (`$OLISTVRP_DATA/...`, `$OLISTVRP_CACHE/...`,
`<sample>/...` for the embedded sample, or the dataset folder), so that a
manifest reads the same on every machine.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from olistvrp.core.errors import InputError, reading
from olistvrp.core.io import write_json_atomic
from olistvrp.core.version import __version__

MANIFEST = "manifest.json"


def read_manifest(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / MANIFEST
    if not path.exists():
        return {}
    with reading(path, "manifest"):
        try:
            manifest = json.loads(path.read_text())
        except json.JSONDecodeError as error:
            raise InputError(f"{path}: not valid JSON ({error})") from None
        if not isinstance(manifest, dict):
            raise InputError(f"{path}: the top level is a JSON {type(manifest).__name__}, expected an object")
        return manifest


def non_finite(value: Any, where: str = "") -> str | None:
    """Where in `value` (keys joined by dots) a NaN or an infinity lies, or None: JSON holds neither."""
    if isinstance(value, float) and not math.isfinite(value):
        return f"{where or 'the value'} = {value}"
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, (list, tuple)) else ()
    for key, item in items:
        found = non_finite(item, f"{where}.{key}" if where else str(key))
        if found:
            return found
    return None


def update_manifest(folder: str | Path, section: str, payload: dict[str, Any]) -> dict[str, Any]:
    """Replace one stage's section, keep the others, write atomically (a NaN or infinity is refused)."""
    found = non_finite(payload)
    if found:
        raise InputError(f"{Path(folder) / MANIFEST}: section {section!r}: {found} is not a finite number; not written")
    manifest = read_manifest(folder)
    manifest["package_version"] = __version__
    manifest[section] = payload
    manifest = portable(manifest, Path(folder))  # also mends sections written before paths were made portable
    write_json_atomic(Path(folder) / MANIFEST, manifest)
    return manifest


def format_funnel(rows: list[tuple[str, int]], title: str = "funnel") -> str:
    """A two-column table of (step, rows remaining), as the build commands print it."""
    width = max([len(step) for step, _ in rows] + [len(title)])
    lines = [f"{title:<{width}}  {'rows':>9}", "-" * (width + 11)]
    lines += [f"{step:<{width}}  {count:>9,}" for step, count in rows]
    return "\n".join(lines)


def portable_path(text: str, folder: Path) -> str:
    """An absolute path as a path relative to a named root; other text unchanged."""
    from olistvrp.core.paths import SAMPLE_DIR, cache_dir, data_root

    if not os.path.isabs(text):
        return text
    path = Path(os.path.abspath(text))
    roots = [("<sample>", SAMPLE_DIR), ("$OLISTVRP_CACHE", cache_dir())]
    if data_root() is not None:
        roots.insert(0, ("$OLISTVRP_DATA", data_root()))
    for name, root in roots:
        root = Path(os.path.abspath(root))
        if path == root or root in path.parents:
            return "/".join([name, *path.relative_to(root).parts])
    # Elsewhere: relative to the dataset folder (e.g. ../raw/olist), never the machine's absolute path.
    return os.path.relpath(path, os.path.abspath(folder))


def portable(value: Any, folder: Path) -> Any:
    """`value` with every absolute path string made portable (see portable_path)."""
    if isinstance(value, str):
        return portable_path(value, folder)
    if isinstance(value, dict):
        return {k: portable(v, folder) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [portable(v, folder) for v in value]
    return value


def file_table(folder: str | Path, skip: tuple[str, ...] = (MANIFEST,)) -> dict[str, dict[str, Any]]:
    """sha256 and size of every file under `folder` (relative POSIX paths, sorted), except `skip`."""
    from olistvrp.core.io import sha256_file

    folder = Path(folder)
    table = {}
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        name = path.relative_to(folder).as_posix()
        if name in skip or name.endswith(".tmp"):
            continue
        table[name] = {"sha256": sha256_file(path), "bytes": path.stat().st_size}
    return table
