"""The etl benchmark runs (at a small scale here; timings are never asserted)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from olistvrp.etl.raw import read_raw
from olistvrp.perf import etl


@pytest.mark.realdata
def test_generated_raw_folder_is_valid(data_root: Path, tmp_path: Path) -> None:
    sizes = etl.make_raw_folder(data_root / "olist-full-partial", tmp_path, scale=0.02, geo_rows=40_000, seed=1)
    raw = read_raw(tmp_path)
    assert len(raw.orders) == sizes["orders"] == round(0.02 * 99_441)
    assert len(raw.geolocation) == 40_000
    assert raw.geolocation["geolocation_zip_code_prefix"].nunique() == 19_015
    assert set(raw.items["order_id"]) <= set(raw.orders["order_id"])
    years = raw.orders["order_estimated_delivery_date"].dt.year
    assert set(years) == {2016, 2017, 2018}


@pytest.mark.realdata
def test_bench_runs_and_prints_steps(data_root: Path, capsys: pytest.CaptureFixture) -> None:
    parser = argparse.ArgumentParser()
    etl.add_arguments(parser)
    args = parser.parse_args(
        ["--source", str(data_root / "olist-full-partial"), "--scale", "0.02", "--geo-rows", "40000"]
    )
    assert etl.run(args) == 0
    out = capsys.readouterr().out
    for step in ("read and validate", "locate orders", "write", "total pools stage", "stage / baseline"):
        assert step in out
