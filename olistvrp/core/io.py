"""Atomic writes and content hashes: a killed process never leaves half a file."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import re
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, TypeVar


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside `path`; move it into place only on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # The writer's pid in the name lets `sweep_temporaries` tell a killed writer's leftovers from live ones.
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.pid{os.getpid()}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as handle:
            os.fsync(handle.fileno())
        os.chmod(tmp_path, 0o644)  # mkstemp's 0600 would hide datasets from other users
        os.replace(tmp_path, path)
    except OSError as error:
        # A full disk (ENOSPC) or a file-size limit fails a write() that names no file: name the output.
        if error.filename is None or error.filename == str(tmp_path):
            raise OSError(error.errno, error.strerror or str(error), str(path)) from error
        raise
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


_TMP_NAME = re.compile(r"^\..+\.pid(\d+)\.[^.]+\.tmp$")


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # alive, another user's
    return True


def sweep_temporaries(folder: str | os.PathLike, *, recursive: bool = False) -> list[Path]:
    """Delete the temporary files of `atomic_path` whose writing process is gone (killed mid-write);
    return them. Files of live writers are left alone, so a concurrent run is not disturbed."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed = []
    for path in folder.rglob(".*.tmp") if recursive else folder.glob(".*.tmp"):
        match = _TMP_NAME.match(path.name)
        if match and int(match.group(1)) != os.getpid() and not pid_alive(int(match.group(1))):
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_npy_atomic(path: str | os.PathLike, array: Any) -> None:
    import numpy as np

    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        np.save(handle, array)


def write_json_atomic(path: str | os.PathLike, payload: Any) -> None:
    text = json.dumps(payload, indent=2, sort_keys=True, default=str) + "\n"
    write_bytes_atomic(path, text.encode())


_UNSAFE_NAME = re.compile(r"[/\\\x00-\x1f]")


def safe_file_name(name: str, what: str = "name") -> str:
    """`name` unchanged when it can be one file name inside an output folder; else a ValueError.

    Names read from input files (instance names, splits) become file names on
    export: a separator, `..`, a leading dot or a control character could
    write outside the folder or hide the file, so such names are refused."""
    text = str(name)
    if not text or text in {".", ".."} or text.startswith(".") or _UNSAFE_NAME.search(text) or len(text) > 200:
        raise ValueError(
            f"{what} {text!r} cannot be a file name (empty, over 200 characters, a leading dot, "
            "a path separator or a control character); rename it in the input"
        )
    return text


def overwritten_input(outputs: Iterable[str | os.PathLike], inputs: Iterable[str | os.PathLike]) -> Path | None:
    """The first of `outputs` that is one of `inputs` (the same file by device and inode, so that a link
    or another spelling of the path is caught too), or None: no command writes over a file it reads."""
    read = set()
    for path in inputs:
        with contextlib.suppress(OSError, ValueError):  # missing, or a name no file can have
            info = os.stat(path)
            read.add((info.st_dev, info.st_ino))
    for path in outputs:
        with contextlib.suppress(OSError, ValueError):  # missing, or a name no file can have
            info = os.stat(path)
            if (info.st_dev, info.st_ino) in read:
                return Path(path)
    return None


def files_of(path: str | os.PathLike) -> list[Path]:
    """The files a dataset path stands for: a file (with its native `.npz` / `.parquet` sibling), or every
    file directly inside a folder."""
    path = Path(path)
    if path.is_dir():
        return sorted(p for p in path.iterdir() if p.is_file())
    native = (path.with_suffix(".npz"), path.with_suffix(".parquet")) if path.suffix in (".npz", ".parquet") else ()
    return [p for p in (path, *native) if p.is_file()]


def sha256_file(path: str | os.PathLike, chunk: int = 1 << 20) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(chunk), b""):
            digest.update(block)
    return digest.hexdigest()


T = TypeVar("T")


def per_file_version(maxsize: int) -> Callable[[Callable[[Path], T]], Callable[[str | os.PathLike], T]]:
    """Cache a function of one existing file on the file's version (resolved path, modification time and
    size): a file rewritten in place is read again, an unchanged one once per process."""

    def wrap(read: Callable[[Path], T]) -> Callable[[str | os.PathLike], T]:
        @functools.lru_cache(maxsize=maxsize)
        def cached(path: str, _mtime_ns: int, _size: int) -> T:
            return read(Path(path))

        @functools.wraps(read)
        def call(path: str | os.PathLike) -> T:
            path = Path(path)
            stat = path.stat()
            return cached(str(path.resolve()), stat.st_mtime_ns, stat.st_size)

        call.cache_clear = cached.cache_clear  # type: ignore[attr-defined]
        return call

    return wrap
