from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import pytest

from olistvrp.cli import CommandError, fetch
from olistvrp.etl.raw import read_raw
from tests.local_http import Behaviour, closed_port, serve
from tests.olist_tables import N_ORDERS, zip_bytes


def _args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    fetch.add_parser(sub)
    return parser.parse_args(["fetch", *argv])


@pytest.fixture(autouse=True)
def no_kaggle_credentials(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    # The plain-HTTP path is what these tests exercise; a developer's own
    # Kaggle login must not send them to kaggle.com.
    for var in ("KAGGLE_USERNAME", "KAGGLE_KEY", "KAGGLE_API_TOKEN"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("KAGGLE_CONFIG_DIR", str(tmp_path / "no-kaggle"))


def test_fetch_over_http_unpacks_the_tables(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    data = zip_bytes(prefix="")
    state = Behaviour(files={"/brazilian-ecommerce.zip": data})
    dest = tmp_path / "olist"
    with serve(state) as url:
        args = _args(
            [
                "--dest",
                str(dest),
                "--url",
                f"{url}/brazilian-ecommerce.zip",
                "--sha256",
                hashlib.sha256(data).hexdigest(),
            ]
        )
        assert args.func(args) == 0
        assert "--raw-dir" in capsys.readouterr().out
        raw = read_raw(dest)
        assert len(raw.orders) == N_ORDERS
        assert raw.labels["orders"] == "olist_orders_dataset.csv"  # unpacked, not read from the zip
        # A second fetch finds them and downloads nothing.
        args = _args(["--dest", str(dest), "--url", f"{url}/brazilian-ecommerce.zip"])
        assert args.func(args) == 0
        assert "already in" in capsys.readouterr().out
    assert len(state.requests) == 1


def test_fetch_offline_says_how_to_pass_raw_dir(tmp_path: Path) -> None:
    args = _args(
        ["--dest", str(tmp_path / "olist"), "--url", f"http://127.0.0.1:{closed_port()}/x.zip", "--timeout", "1"]
    )
    with pytest.raises(CommandError) as error:
        args.func(args)
    message = str(error.value)
    assert "cannot reach" in message and "--raw-dir" in message


def test_fetch_of_something_else(tmp_path: Path) -> None:
    state = Behaviour(files={"/x.zip": b"<html>login required</html>"})
    with serve(state) as url:
        args = _args(["--dest", str(tmp_path / "olist"), "--url", f"{url}/x.zip"])
        with pytest.raises(CommandError, match="is not a zip file"):
            args.func(args)


def test_credentials_are_detected(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert not fetch.kaggle_credentials()
    (tmp_path / "no-kaggle").mkdir()
    (tmp_path / "no-kaggle" / "kaggle.json").write_text('{"username": "u", "key": "k"}')
    assert fetch.kaggle_credentials()
