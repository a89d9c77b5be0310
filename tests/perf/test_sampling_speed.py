import json

from olistvrp.cli import main


def test_bench_sampling_runs_small_and_writes_figures(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert (
        main(
            [
                "perf",
                "sampling_speed",
                "--pool",
                "120",
                "--depots",
                "10",
                "--size",
                "30",
                "--n",
                "16",
                "--repeat",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    figures = json.loads(out.read_text())
    assert figures["n"] == 16 and figures["instances_per_s"] > 0 and sum(figures["fleet_methods"].values()) == 16
    assert "instances/s" in capsys.readouterr().out


def test_bench_sampling_rejects_too_large_size(capsys):
    assert main(["perf", "sampling_speed", "--pool", "50", "--depots", "10", "--size", "45"]) == 2
    assert "the pool has 40" in capsys.readouterr().err
