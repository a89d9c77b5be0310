"""`olistvrp demo` on a machine with no data folder: the embedded sample, said and recorded."""

from __future__ import annotations

import pytest

from olistvrp.cli import main
from olistvrp.core import paths
from olistvrp.evaluation.store import read_results
from olistvrp.instances.verify import verify_dataset

pytestmark = [pytest.mark.osrm, pytest.mark.slow]


def test_demo_without_data_uses_the_embedded_sample(tmp_path, monkeypatch, capsys):
    from olistvrp.roads import osrm

    osrm.install(quiet=True)  # no-op once `make setup` has run
    monkeypatch.delenv("OLISTVRP_DATA", raising=False)
    monkeypatch.setattr(paths, "cache_dir", lambda: tmp_path / "empty-cache")  # nothing fetched
    out, ds = tmp_path / "reports", tmp_path / "ds"
    code = main(
        [
            "demo",
            "--out",
            str(out),
            "--dataset",
            str(ds),
            "--solvers",
            "pyvrp",
            "--initializers",
            "random",
            "--budgets",
            "0.05",
            "--n-test",
            "2",
            "--workers",
            "1",
            "--synth-solvers",
            "none",
            "--no-progress",
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0
    assert "data: embedded sample" in printed and "CC BY-NC-SA 4.0" in printed and "ODbL" in printed
    df, _ = read_results(out / "results.parquet")
    keys = set(df["dataset"])
    assert len(keys) == 1 and keys.pop().startswith("olist-geo-sao-paulo-osrm-v1@")  # the id, not the typed path
    assert len(df) == 2 and df["feasible"].all()
    verdict = verify_dataset(ds)
    assert verdict.ok and verdict.key == df["dataset"].iloc[0]
    assert "<sample>/olist" in (ds / "DATASET.md").read_text()
