"""Data resolution: $OLISTVRP_DATA, else fetched tables, else the embedded sample; always said."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from olistvrp.core import paths
from olistvrp.etl.raw import read_raw

EXTRACTS = Path(__file__).resolve().parents[2] / "olistvrp" / "roads" / "extracts.json"


@pytest.fixture
def clean_env(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    monkeypatch.delenv("OLISTVRP_DATA", raising=False)
    monkeypatch.setenv("OLISTVRP_CACHE", str(tmp_path / "cache"))
    return tmp_path


def _tables(folder: Path) -> Path:
    folder.mkdir(parents=True)
    (folder / "olist_orders_dataset.csv").write_text("order_id\n")
    return folder


def test_nothing_set_gives_the_embedded_sample_and_says_why(clean_env: Path) -> None:
    source = paths.resolve_data()
    assert source.kind == "embedded sample" and source.is_sample
    assert source.olist_dir == paths.SAMPLE_DIR / "olist"
    text = source.describe()
    assert "embedded sample" in text and "CC BY-NC-SA 4.0" in text and "ODbL" in text
    assert "nothing fetched into" in text
    assert paths.default_raw_dir() == paths.SAMPLE_DIR / "olist"


def test_fetched_tables_come_before_the_sample(clean_env: Path) -> None:
    _tables(clean_env / "cache" / "olist")
    source = paths.resolve_data()
    assert (source.kind, source.olist_dir) == ("fetched", clean_env / "cache" / "olist")
    # No OSM folder with fetched tables: the centro extract is the embedded copy.
    assert source.centro_pbf() == paths.SAMPLE_DIR / "osm" / paths.CENTRO_PBF


def test_valid_olistvrp_data_comes_first(clean_env: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _tables(clean_env / "cache" / "olist")
    root = clean_env / "data"
    _tables(root / "olist")
    (root / "osm").mkdir()
    (root / "osm" / paths.CENTRO_PBF).write_bytes(b"x")
    monkeypatch.setenv("OLISTVRP_DATA", str(root))
    source = paths.resolve_data()
    assert (source.kind, source.olist_dir, source.note) == ("OLISTVRP_DATA", root / "olist", "")
    assert source.centro_pbf() == root / "osm" / paths.CENTRO_PBF


def test_olistvrp_data_without_tables_is_passed_over_saying_so(
    clean_env: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (clean_env / "empty").mkdir()
    monkeypatch.setenv("OLISTVRP_DATA", str(clean_env / "empty"))
    source = paths.resolve_data()
    assert source.kind == "embedded sample"
    assert f"OLISTVRP_DATA={clean_env / 'empty'} holds no Olist tables" in source.describe()


def test_embedded_tables_are_real_and_valid(sample_olist_dir: Path) -> None:
    raw = read_raw(sample_olist_dir)
    assert len(raw.orders) == 427 and len(raw.customers) == 427
    assert set(raw.orders["customer_id"]) <= set(raw.customers["customer_id"])
    assert set(raw.items["order_id"]) <= set(raw.orders["order_id"])


def test_embedded_extract_is_the_pinned_file_with_its_licences() -> None:
    pbf = paths.SAMPLE_DIR / "osm" / paths.CENTRO_PBF
    pinned = json.loads(EXTRACTS.read_text())["sao-paulo-centro"]["sha256"]
    assert hashlib.sha256(pbf.read_bytes()).hexdigest() == pinned
    assert "ODbL" in (paths.SAMPLE_DIR / "LICENSE-osm.txt").read_text()
    assert "CC BY-NC-SA 4.0" in (paths.SAMPLE_DIR / "LICENSE-olist.txt").read_text()
    total = sum(p.stat().st_size for p in paths.SAMPLE_DIR.rglob("*") if p.is_file())
    assert total < 3_000_000  # "a few MB at most"
