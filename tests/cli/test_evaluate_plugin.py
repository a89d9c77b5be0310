"""`olistvrp evaluate --plugin`: the custom initializer of docs/plugins.md, written to a file and run by the
real command in worker processes."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from olistvrp.evaluation.store import read_results
from olistvrp.formats.native import write_native
from tests.conftest import make_random_instance

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow


def _docs_plugin() -> str:
    """The first Python block of docs/plugins.md: the example users copy."""
    text = (ROOT / "docs" / "plugins.md").read_text()
    return re.search(r"```python\n(.*?)```", text, re.S).group(1)


def test_the_documented_plugin_runs_through_olistvrp_evaluate(tmp_path):
    plugin = tmp_path / "my_start.py"
    plugin.write_text(_docs_plugin())
    assert 10 <= len(plugin.read_text().strip().splitlines()) <= 25  # "about 15 lines"
    dataset = write_native(tmp_path / "ds", [make_random_instance(15, seed=s) for s in range(2)])
    out = tmp_path / "results.parquet"
    command = [
        sys.executable,
        "-m",
        "olistvrp",
        "evaluate",
        "--dataset",
        str(dataset),
        "--plugin",
        str(plugin),
        "--solvers",
        "pyvrp",
        "--initializers",
        "shuffled,nn",
        "--budgets",
        "0.2",
        "--workers",
        "2",
        "--n-init",
        "3",
        "--results",
        str(out),
        "--no-progress",
    ]
    run = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    df, _ = read_results(out)
    assert sorted(df["initializer"]) == ["nn", "nn", "shuffled", "shuffled"]
    assert (df["errors"] == "[]").all() and df["verified"].all()
    # The workers ran the plugin's own code: three candidates per instance, as asked, each checked.
    shuffled = df[df["initializer"] == "shuffled"]
    assert (shuffled["init_n_candidates"] == 3).all() and (shuffled["init_s"] > 0).all()


def test_a_missing_or_broken_plugin_is_one_line_and_nothing_runs(tmp_path):
    dataset = write_native(tmp_path / "ds", [make_random_instance(10, seed=0)])
    broken = tmp_path / "broken.py"
    broken.write_text("import olistvrp\nolistvrp.register_initializer('nn', lambda *a: None)\n")  # a taken name
    for plugin, message in (
        (str(tmp_path / "absent.py"), "plugin file .*absent.py not found"),
        ("no_such_plugin_module", "plugin module 'no_such_plugin_module' not found"),
        (str(broken), "initializer 'nn' is already registered"),
    ):
        run = subprocess.run(
            [
                sys.executable,
                "-m",
                "olistvrp",
                "evaluate",
                "--dataset",
                str(dataset),
                "--plugin",
                plugin,
                "--solvers",
                "pyvrp",
                "--initializers",
                "nn",
                "--budgets",
                "0.1",
                "--results",
                str(tmp_path / "r.parquet"),
                "--no-progress",
            ],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            timeout=120,
        )
        assert run.returncode == 2 and re.search(message, run.stderr), run.stderr
        assert len(run.stderr.strip().splitlines()) == 1 and not (tmp_path / "r.parquet").exists()
