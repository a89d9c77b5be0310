"""`manifest.json`: one per dataset folder, one section per pipeline stage.

Each stage records its parameters, the sha256 of its inputs and its funnel
(row counts after every step), so that a dataset says how it was made.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from olistvrp import __version__
from olistvrp.io import write_json_atomic

MANIFEST = "manifest.json"


def read_manifest(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / MANIFEST
    if not path.exists():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not valid JSON ({error})") from None


def update_manifest(folder: str | Path, section: str, payload: dict[str, Any]) -> dict[str, Any]:
    """Replace one stage's section, keep the others, write atomically."""
    manifest = read_manifest(folder)
    manifest["package_version"] = __version__
    manifest[section] = payload
    write_json_atomic(Path(folder) / MANIFEST, manifest)
    return manifest


def format_funnel(rows: list[tuple[str, int]], title: str = "funnel") -> str:
    """A two-column table of (step, rows remaining), as the build commands print it."""
    width = max([len(step) for step, _ in rows] + [len(title)])
    lines = [f"{title:<{width}}  {'rows':>9}", "-" * (width + 11)]
    lines += [f"{step:<{width}}  {count:>9,}" for step, count in rows]
    return "\n".join(lines)
