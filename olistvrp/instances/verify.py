"""Check a built dataset folder against its manifest: every listed file present with
the recorded size and sha256, and no unlisted file that a loader would read."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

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


def listed_files(manifest: dict) -> dict[str, dict]:
    """Every file the manifest vouches for: the build's files and the reference results'."""
    files = dict((manifest.get("dataset") or {}).get("files", {}))
    files.update((manifest.get("best_known") or {}).get("files", {}))
    return files


def verify_dataset(folder: str | Path) -> Verdict:
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such dataset folder")
    if not (folder / MANIFEST).exists():
        raise FileNotFoundError(f"{folder / MANIFEST}: missing; is {folder} a dataset built by `olistvrp build`?")
    manifest = read_manifest(folder)
    section = manifest.get("dataset")
    if not section or "files" not in section:
        raise ValueError(
            f"{folder / MANIFEST}: no 'dataset' section listing the files; rebuild with "
            "`olistvrp build` (it writes the section at the end)"
        )
    files = listed_files(manifest)
    problems = []
    for name, entry in sorted(files.items()):
        path = folder / name
        if not path.is_file():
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
