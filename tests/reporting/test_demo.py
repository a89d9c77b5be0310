"""`olistvrp demo` end to end on the real data (a reduced grid: the full demo takes minutes)."""

from __future__ import annotations

import json

import pytest

from olistvrp.cli import main
from olistvrp.evaluation.store import read_results

pytestmark = [pytest.mark.realdata, pytest.mark.osrm, pytest.mark.slow]


def test_demo_builds_the_city_evaluates_and_reports(data_root, tmp_path, monkeypatch, capsys):
    from olistvrp.roads import osrm

    osrm.install(quiet=True)  # no-op once `make setup` has run
    monkeypatch.setenv("OLISTVRP_DATA", str(data_root))
    out = tmp_path / "reports"
    code = main(
        [
            "demo",
            "--out",
            str(out),
            "--dataset",
            str(tmp_path / "ds"),
            "--solvers",
            "pyvrp",
            "--initializers",
            "random,nn",
            "--budgets",
            "0.2,0.4",
            "--n-test",
            "2",
            "--workers",
            "1",
            "--synth-solvers",
            "pyvrp",
            "--synth-budgets",
            "0.2",
            "--no-progress",
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0
    for step in (
        "[demo 1/4] build Sao Paulo",
        "[demo 2/4] evaluate",
        "[demo 3/4] synthetic N=100",
        "[demo 4/4] report",
        "demo finished",
    ):
        assert step in printed
    df, meta = read_results(out / "results.parquet")
    city = df[df["city"] == "sao-paulo"]
    synth = df[df["city"] == "synthetic"]
    assert len(city) == 2 * 2 * 2 and set(city["cost_unit"]) == {"s"}
    assert set(city["size"]) == {100}  # geolocation points on the centro roads: benchmark size, not N=20
    assert all("geo-" in " ".join(json.loads(p)["customer_ids"]) for p in city["provenance"])
    assert len(synth) == 2 * 2 * 1 and len(df) == len(city) + len(synth)
    # Budgets long enough that a loaded machine still finds a feasible solution from a random start.
    assert df["feasible"].all() and "demo" in meta
    assert (out / "index.md").exists() and (out / "fig3_gap_vs_budget.png").exists()
    # A second demo reuses the dataset and the stored rows.
    assert (
        main(
            [
                "demo",
                "--out",
                str(out),
                "--dataset",
                str(tmp_path / "ds"),
                "--solvers",
                "pyvrp",
                "--initializers",
                "random,nn",
                "--budgets",
                "0.2,0.4",
                "--n-test",
                "2",
                "--workers",
                "1",
                "--synth-solvers",
                "none",
                "--no-progress",
            ]
        )
        == 0
    )
    again = capsys.readouterr().out
    assert "reusing the built dataset" in again and "wrote 0 rows" in again and "(8 were already stored)" in again
