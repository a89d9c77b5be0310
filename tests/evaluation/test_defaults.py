"""The grid's defaults are written once (olistvrp/evaluation/defaults.py): the CLI and the API read them there."""

from __future__ import annotations

import argparse
import inspect

from olistvrp import api
from olistvrp.cli import evaluate as cli_evaluate
from olistvrp.evaluation import defaults


def test_the_command_and_the_api_share_the_grid_defaults():
    parser = argparse.ArgumentParser()
    cli_evaluate.add_grid_arguments(parser)
    args = parser.parse_args([])
    given = inspect.signature(api.evaluate).parameters
    for option, name in (
        ("solvers", "SOLVERS"),
        ("initializers", "INITIALIZERS"),
        ("budgets", "BUDGETS"),
        ("seeds", "SEEDS"),
        ("workers", "WORKERS"),
        ("backend", "BACKEND"),
        ("n_init", "N_INIT"),
    ):
        assert getattr(args, option) == getattr(defaults, name) == given[option].default, option
    assert given["split"].default == defaults.SPLIT and api.DEFAULT_BUDGETS == defaults.BUDGETS
