"""Check a built dataset folder against its manifest: every listed file present with
the recorded size and sha256, and no unlisted file that a loader would read.

A manifest is input like any other: an entry is a plain relative path inside the folder (no `..`, no
absolute path, no backslash or control character, no link to outside), else it is a problem and its
target is not read, whatever hash it claims."""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from olistvrp.core.errors import InputError
from olistvrp.core.io import sha256_file
from olistvrp.instances.manifest import MANIFEST, read_manifest


@dataclass(frozen=True)
class Verdict:
    folder: Path
    key: str  # the dataset's id@version, as results name it
    checked: int  # files whose hash was compared
    problems: tuple[str, ...] = field(default_factory=tuple)  # one line each: file and what is wrong

    @property
    def ok(self) -> bool:
        return not self.problems


def listed_files(manifest: dict, where: str = MANIFEST) -> dict[str, dict]:
    """Every file the manifest vouches for: the build's files and the reference results'."""
    files: dict[str, dict] = {}
    for section in ("dataset", "best_known"):
        part = manifest.get(section) or {}
        if not isinstance(part, Mapping):
            raise InputError(f"{where}: section {section!r} is a JSON {type(part).__name__}, expected an object")
        entries = part.get("files", {})
        if not isinstance(entries, Mapping):
            raise InputError(
                f"{where}: {section}.files is a JSON {type(entries).__name__}, expected an object of "
                '"name": {"sha256": ..., "bytes": ...}'
            )
        for name, entry in entries.items():
            if not isinstance(entry, Mapping):
                raise InputError(
                    f"{where}: {section}.files[{name!r}] is a JSON {type(entry).__name__}, expected an object "
                    'with "sha256" and "bytes"'
                )
            files[name] = dict(entry)
    return files


_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def outside(name: str, folder: Path) -> str | None:
    """Why the manifest entry `name` does not name a file inside `folder` (None when it does)."""
    if not name or _CONTROL.search(name):
        return "not a plain file name (empty or with a control character)"
    if "\\" in name:
        return "a backslash in the name (entries are POSIX paths)"
    if name.startswith("/") or os.path.isabs(name) or re.match(r"[A-Za-z]:", name):
        return "an absolute path: entries are relative to the dataset folder"
    if any(part in ("", ".", "..") for part in name.split("/")):
        return "leaves the dataset folder or is not a plain path ('..', '.' or an empty part)"
    root = os.path.realpath(folder)
    if os.path.commonpath([root, os.path.realpath(folder / name)]) != root:
        return "a link to outside the dataset folder"
    return None


def verify_dataset(folder: str | Path) -> Verdict:
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such dataset folder")
    if not (folder / MANIFEST).exists():
        raise FileNotFoundError(f"{folder / MANIFEST}: missing; is {folder} a dataset built by `olistvrp build`?")
    manifest = read_manifest(folder)
    section = manifest.get("dataset")
    if not isinstance(section, Mapping) or "files" not in section:
        raise InputError(
            f"{folder / MANIFEST}: no 'dataset' section listing the files; rebuild with "
            "`olistvrp build` (it writes the section at the end)"
        )
    files = listed_files(manifest, str(folder / MANIFEST))
    problems = []
    for name, entry in sorted(files.items()):
        path = folder / name
        escape = outside(name, folder)
        if escape:
            problems.append(f"{name!r}: {escape}; not read")
        elif not path.is_file():
            problems.append(f"{name}: missing")
        elif path.stat().st_size != entry.get("bytes"):
            problems.append(f"{name}: {path.stat().st_size} bytes, the manifest says {entry.get('bytes')}")
        elif sha256_file(path) != entry.get("sha256"):
            problems.append(f"{name}: sha256 differs from the manifest's {str(entry.get('sha256'))[:12]}...")
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        name = path.relative_to(folder).as_posix()
        if name != MANIFEST and name not in files and not name.endswith(".tmp"):
            problems.append(f"{name}: not in the manifest")
    return Verdict(folder, str(section.get("key", "?")), len(files), tuple(problems))
