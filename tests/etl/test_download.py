from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np
import pytest

from olistvrp.etl.download import DownloadError, download
from tests.local_http import Behaviour, closed_port, serve
from tests.olist_tables import zip_bytes


@pytest.fixture(scope="module")
def payload() -> bytes:
    # A real zip, padded with seeded noise so that it spans many chunks.
    noise = np.random.default_rng(0).bytes(300_000)
    return zip_bytes() + noise


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def test_download_with_checksum(tmp_path: Path, payload: bytes) -> None:
    state = Behaviour(files={"/data.zip": payload})
    with serve(state) as url:
        dest = download(f"{url}/data.zip", tmp_path / "d" / "data.zip", sha256=_sha(payload), progress=False)
        assert dest.read_bytes() == payload
        assert not (tmp_path / "d" / "data.zip.part").exists()
        # Already there with the right checksum: no second request.
        download(f"{url}/data.zip", dest, sha256=_sha(payload), progress=False)
    assert len(state.requests) == 1


def test_broken_transfer_resumes_with_range(tmp_path: Path, payload: bytes) -> None:
    state = Behaviour(files={"/data.zip": payload}, cut_after=100_000)
    dest = tmp_path / "data.zip"
    with serve(state) as url:
        with pytest.raises(DownloadError, match="run again to resume"):
            download(f"{url}/data.zip", dest, progress=False)
        part = tmp_path / "data.zip.part"
        assert not dest.exists()
        have = part.stat().st_size
        assert 0 < have < len(payload)
        download(f"{url}/data.zip", dest, sha256=_sha(payload), progress=False)
    assert dest.read_bytes() == payload
    assert state.requests[-1] == ("/data.zip", f"bytes={have}-")


def test_server_ignoring_range_restarts_cleanly(tmp_path: Path, payload: bytes) -> None:
    (tmp_path / "data.zip.part").write_bytes(b"stale bytes from another file")
    state = Behaviour(files={"/data.zip": payload}, ignore_range=True)
    with serve(state) as url:
        dest = download(f"{url}/data.zip", tmp_path / "data.zip", sha256=_sha(payload), progress=False)
    assert dest.read_bytes() == payload
    assert state.requests[0][1] is not None  # it did ask for a range


def test_complete_part_is_finished_without_body(tmp_path: Path, payload: bytes) -> None:
    (tmp_path / "data.zip.part").write_bytes(payload)  # killed between the last byte and the rename
    state = Behaviour(files={"/data.zip": payload})
    with serve(state) as url:
        dest = download(f"{url}/data.zip", tmp_path / "data.zip", sha256=_sha(payload), progress=False)
    assert dest.read_bytes() == payload


def test_checksum_mismatch_deletes_and_reports(tmp_path: Path, payload: bytes) -> None:
    state = Behaviour(files={"/data.zip": payload})
    wrong = "0" * 64
    mismatch = f"sha256 mismatch: expected {wrong}, got {_sha(payload)}"
    with serve(state) as url, pytest.raises(DownloadError, match=mismatch):
        download(f"{url}/data.zip", tmp_path / "data.zip", sha256=wrong, progress=False)
    assert not (tmp_path / "data.zip").exists() and not (tmp_path / "data.zip.part").exists()


def test_http_error(tmp_path: Path) -> None:
    with serve(Behaviour()) as url, pytest.raises(DownloadError, match="HTTP 404"):
        download(f"{url}/missing.zip", tmp_path / "x.zip", progress=False)
    assert not (tmp_path / "x.zip").exists()


def test_unreachable_port_fails_at_once(tmp_path: Path) -> None:
    port = closed_port()
    clock = time.perf_counter()
    with pytest.raises(DownloadError, match=f"cannot reach http://127.0.0.1:{port}/x.zip"):
        download(f"http://127.0.0.1:{port}/x.zip", tmp_path / "x.zip", timeout=(1.0, 5.0), progress=False)
    # Not a timing benchmark: only that it does not hang for the read timeout.
    assert time.perf_counter() - clock < 5.0
