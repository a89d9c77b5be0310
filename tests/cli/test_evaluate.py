"""`olistvrp evaluate`'s exit status: non-zero while stored rows failed; a rerun retries them."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from olistvrp.evaluation.store import read_results
from olistvrp.formats.native import write_native
from tests.conftest import make_random_instance

pytestmark = pytest.mark.slow


def test_a_raising_initializer_exits_non_zero_and_the_rerun_retries_its_rows(tmp_path):
    write_native(tmp_path / "ds", [make_random_instance(8, s) for s in range(2)])
    bad = tmp_path / "bad.pt"
    bad.write_text("not a checkpoint")
    cmd = [
        sys.executable,
        "-m",
        "olistvrp",
        "evaluate",
        "--dataset",
        str(tmp_path / "ds"),
        "--solvers",
        "pyvrp",
        "--initializers",
        "earli,random",
        "--budgets",
        "0.2",
        "--seeds",
        "1",
        "--workers",
        "1",
        "--results",
        str(tmp_path / "r.parquet"),
        "--no-progress",
    ]
    env = {k: v for k, v in os.environ.items() if k != "OLISTVRP_EARLI_CHECKPOINT"}
    first = subprocess.run(cmd, capture_output=True, text=True, env={**env, "OLISTVRP_EARLI_CHECKPOINT": str(bad)})
    assert first.returncode == 1, first.stderr
    assert "2 stored row(s)" in first.stderr and "rerun the same command to retry" in first.stderr
    assert "Traceback" not in first.stderr
    df, _ = read_results(tmp_path / "r.parquet")
    assert len(df) == 4 and df["cost"].isna().sum() == 2
    second = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert second.returncode == 0, second.stderr
    assert "2 were already stored" in second.stdout
    df, _ = read_results(tmp_path / "r.parquet")
    assert len(df) == 4 and df["cost"].notna().all()
    assert all(json.loads(e) == [] for e in df["errors"])


def test_failed_rows_of_another_grid_do_not_fail_this_command(tmp_path):
    write_native(tmp_path / "ds", [make_random_instance(8, 0)])
    bad = tmp_path / "bad.pt"
    bad.write_text("not a checkpoint")
    base = [
        sys.executable,
        "-m",
        "olistvrp",
        "evaluate",
        "--dataset",
        str(tmp_path / "ds"),
        "--solvers",
        "pyvrp",
        "--budgets",
        "0.2",
        "--seeds",
        "1",
        "--workers",
        "1",
        "--results",
        str(tmp_path / "r.parquet"),
        "--no-progress",
    ]
    env = {k: v for k, v in os.environ.items() if k != "OLISTVRP_EARLI_CHECKPOINT"}
    failing = subprocess.run(
        [*base, "--initializers", "earli"],
        capture_output=True,
        text=True,
        env={**env, "OLISTVRP_EARLI_CHECKPOINT": str(bad)},
    )
    assert failing.returncode == 1, failing.stderr
    other = subprocess.run([*base, "--initializers", "random"], capture_output=True, text=True, env=env)
    assert other.returncode == 0, other.stderr


def test_the_summary_counts_every_failed_row_not_only_dead_workers():
    from pathlib import Path

    from olistvrp.cli.evaluate import summary
    from olistvrp.evaluation.grid import GridReport

    text = summary(GridReport(rows_written=4, failed_rows=2, failed_jobs=0, wall_s=1.0), Path("r.parquet"))
    assert "failed rows 2" in text and "0 worker failure(s)" in text


def test_initializer_options_are_typed_once_at_the_command_line():
    from olistvrp.cli.evaluate import parse_init_option

    assert parse_init_option("earli.local_search=false") == ("earli", "local_search", False)
    assert parse_init_option("earli.temperature=0.5") == ("earli", "temperature", 0.5)
    assert parse_init_option("savings.k=3") == ("savings", "k", 3)
    assert parse_init_option("earli.device=cuda") == ("earli", "device", "cuda")
    assert parse_init_option("earli.temperature=inf") == ("earli", "temperature", "inf")  # refused by name later
    assert parse_init_option("earli.checkpoint=models/m.pt") == ("earli", "checkpoint", "models/m.pt")
