"""Streamed, resumable, checksummed downloads (the Kaggle tables, road extracts).

`download(url, dest)` writes to `dest.part` while streaming; a rerun after a
kill asks the server for the rest (HTTP Range) and appends. Only a complete
file whose checksum matches (when one is given) is moved onto `dest`, so
`dest` is never half written.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from pathlib import Path

import requests
from tqdm import tqdm

from olistvrp.core.io import sha256_file

CHUNK = 1 << 16


class DownloadError(RuntimeError):
    """The server could not be reached, refused the file, or sent something else than expected."""


def download(
    url: str,
    dest: str | os.PathLike,
    sha256: str | None = None,
    *,
    timeout: tuple[float, float] = (5.0, 60.0),
    headers: Mapping[str, str] | None = None,
    progress: bool = True,
    overwrite: bool = False,
) -> Path:
    """Fetch `url` into `dest` and return `dest`.

    timeout: (connect, read) seconds; a short connect timeout makes an offline
    machine fail at once. An existing `dest` is kept when it matches `sha256`
    (or when no checksum is given and `overwrite` is false). Raises
    DownloadError on network / HTTP failures and on a checksum mismatch (the
    bad file is deleted, so the next run starts afresh).
    """
    dest = Path(dest)
    expected = sha256.lower() if sha256 else None
    if dest.exists() and not overwrite and (expected is None or sha256_file(dest) == expected):
        return dest
    dest.parent.mkdir(parents=True, exist_ok=True)
    part = dest.with_name(dest.name + ".part")
    have = part.stat().st_size if part.exists() else 0
    request_headers = dict(headers or {})
    if have:
        request_headers["Range"] = f"bytes={have}-"
    try:
        response = requests.get(url, stream=True, timeout=timeout, headers=request_headers)
    except requests.RequestException as error:
        raise DownloadError(f"cannot reach {url}: {error.__class__.__name__}: {error}") from None
    with response:
        if have and response.status_code == 416:
            # The part may already hold the whole file (killed between the last byte and the rename).
            total = _range_total(response.headers.get("Content-Range", ""))
            if total != have:
                part.unlink()
                return download(
                    url, dest, sha256, timeout=timeout, headers=headers, progress=progress, overwrite=overwrite
                )
        elif response.status_code not in (200, 206):
            raise DownloadError(f"{url}: HTTP {response.status_code} {response.reason}")
        else:
            append = have > 0 and response.status_code == 206
            if not append:
                have = 0  # the server ignored the Range header: start again
            length = response.headers.get("Content-Length")
            total = have + int(length) if length and length.isdigit() else None
            bar = tqdm(
                total=total,
                initial=have,
                unit="B",
                unit_scale=True,
                desc=dest.name,
                disable=not progress,
                file=sys.stderr,
                leave=False,
            )
            try:
                with open(part, "ab" if append else "wb") as handle:
                    for block in response.iter_content(CHUNK):
                        handle.write(block)
                        bar.update(len(block))
                    handle.flush()
                    os.fsync(handle.fileno())
            except requests.RequestException as error:
                raise DownloadError(
                    f"{url}: transfer broke off after {part.stat().st_size} bytes ({error}); run again to resume"
                ) from None
            finally:
                bar.close()
            if total is not None and part.stat().st_size != total:
                raise DownloadError(f"{url}: got {part.stat().st_size} of {total} bytes; run again to resume")
    if expected is not None:
        actual = sha256_file(part)
        if actual != expected:
            part.unlink()
            raise DownloadError(f"{url}: sha256 mismatch: expected {expected}, got {actual}; the file was deleted")
    os.replace(part, dest)
    return dest


def _range_total(content_range: str) -> int | None:
    # "bytes */12345" -> 12345
    tail = content_range.rsplit("/", 1)[-1].strip()
    return int(tail) if tail.isdigit() else None
