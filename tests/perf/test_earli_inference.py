"""`olistvrp perf earli_inference` runs end to end on tiny sizes (timings are measured, never asserted)."""

from __future__ import annotations

import argparse
import json

import pytest
import torch

from olistvrp.models.earli.checkpoint import save_checkpoint
from olistvrp.models.earli.policy import AttentionPolicy, PolicyConfig, init_weights
from olistvrp.perf import earli_inference as bench_earli


def _args(tmp_path, *extra):
    ckpt = tmp_path / "tiny.pt"
    if not ckpt.exists():
        policy = init_weights(
            AttentionPolicy(PolicyConfig(width=16, heads=2, layers=1, ff=32)), torch.Generator().manual_seed(0)
        )
        save_checkpoint(ckpt, policy, {"kind": "synthetic", "size": 20})
    parser = argparse.ArgumentParser()
    bench_earli.add_arguments(parser)
    return parser.parse_args(
        [
            "--sizes",
            "20,30",
            "--instances",
            "1",
            "--repeat",
            "1",
            "--checkpoint",
            str(ckpt),
            "--out",
            str(tmp_path),
            *extra,
        ]
    )


def test_bench_writes_split_timings_json_and_plot(tmp_path, capsys):
    assert bench_earli.run(_args(tmp_path)) == 0
    assert "network" in capsys.readouterr().out
    stored = json.loads((tmp_path / "bench-earli.json").read_text())
    assert [s["size"] for s in stored["summary"]] == [20, 30]
    for row in stored["rows"]:
        assert row["earli_s"] >= row["network_s"] > 0 and row["nn_s"] > 0
        assert row["decoder"] == "numpy" and row["network_decoder_s"] > 0 and row["network_torch_s"] > 0
        assert row["checkpoint"] == "tiny.pt" and len(row["checkpoint_sha256"]) == 64
        assert 0 <= row["tight_within"] <= 8 and 0 <= row["tight_within_fleet_aware"] <= 8
        assert row["tight_within"] <= row["tight_within_repaired"] <= 8  # the repair never loses a solution
    assert all(0 <= s["tight_within_share_fleet_aware"] <= 1 for s in stored["summary"])
    assert (tmp_path / "bench-earli.png").stat().st_size > 0


@pytest.mark.parametrize("extra, message", [(("--sizes", "a"), "--sizes"), (("--sizes", "2"), ">= 3")])
def test_bad_options_are_refused(tmp_path, extra, message):
    with pytest.raises(ValueError, match=message):
        bench_earli.run(_args(tmp_path, *extra))


def test_training_throughput_bench_runs_on_tiny_cases(tmp_path, capsys):
    from olistvrp.perf import earli_train

    parser = argparse.ArgumentParser()
    earli_train.add_arguments(parser)
    args = parser.parse_args(
        ["--sizes", "10", "--models", "16x1", "--threads", "1", "--iters", "1", "--out", str(tmp_path)]
    )
    assert earli_train.run(args) == 0
    rows = json.loads((tmp_path / "bench-earli-train.json").read_text())["rows"]
    assert len(rows) == 1 and rows[0]["instances_per_s"] > 0
    bad = parser.parse_args(["--models", "wide", "--out", str(tmp_path)])
    with pytest.raises(ValueError, match="WIDTHxLAYERS"):
        earli_train.run(bad)
