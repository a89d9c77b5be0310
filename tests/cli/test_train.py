"""`olistvrp train` option handling (the training itself is tested in tests/rl/test_train.py)."""

from __future__ import annotations

import argparse

import pytest

from olistvrp.cli import CommandError
from olistvrp.cli import train as cli_train


def _parse(*argv):
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    cli_train.add_parser(sub)
    return parser.parse_args(["train", *argv])


def test_per_stage_options_become_a_curriculum():
    args = _parse("--sizes", "50,100,200", "--minutes", "30", "--lambda", "0,0,8", "--reg", "vehicle")
    cfg = cli_train.earli_config(args)
    assert [s.size for s in cfg.stages] == [50, 100, 200]
    assert [s.minutes for s in cfg.stages] == [10.0, 10.0, 10.0]
    assert [s.lam for s in cfg.stages] == [0.0, 0.0, 8.0]
    assert [s.lr for s in cfg.stages] == [3e-4, 2.5e-4, 1.5e-4]
    assert [s.batch for s in cfg.stages] == [64, 64, 32]
    assert cfg.reg == "vehicle" and cfg.ppo.reg == "vehicle"


def test_epochs_replace_the_time_budget():
    cfg = cli_train.earli_config(_parse("--sizes", "20,30", "--epochs", "3,1"))
    assert [(s.epochs, s.minutes) for s in cfg.stages] == [(3, None), (1, None)]


@pytest.mark.parametrize(
    "argv, message",
    [
        (("--sizes", "50,100", "--lambda", "1,2,3"), "--lambda: 3 values for 2 stages"),
        (("--sizes", "2"), "at least 2 customers"),
        (("--sizes", "50", "--minutes", "0"), "positive"),
    ],
)
def test_bad_options_are_named(argv, message):
    with pytest.raises(CommandError, match=message):
        cli_train.earli_config(_parse(*argv))


def test_unparseable_lists_are_refused():
    with pytest.raises(SystemExit):
        _parse("--sizes", "fifty")


def test_deepaco_options_are_on_the_same_command():
    args = _parse("--method", "deepaco", "--aco-ants", "4")
    assert args.method == "deepaco" and args.aco_ants == 4


def test_deepaco_import_failure_is_reported_clearly(monkeypatch):
    import sys

    args = _parse("--method", "deepaco")
    monkeypatch.setitem(sys.modules, "olistvrp.models.deepaco.train", None)  # makes the import raise ImportError
    with pytest.raises(CommandError, match="--method deepaco is unavailable"):
        cli_train.run(args)


def test_algorithm_and_training_set_options():
    cfg = cli_train.earli_config(_parse("--sizes", "20", "--algo", "pomo", "--pomo-k", "4", "--train-instances", "100"))
    assert (cfg.algo, cfg.pomo_k, cfg.train_instances) == ("pomo", 4, 100)
    default = cli_train.earli_config(_parse("--sizes", "20"))
    assert (default.algo, default.pomo_k, default.train_instances) == ("ppo", 8, None)
    imitation = cli_train.earli_config(
        _parse(
            "--sizes",
            "20",
            "--algo",
            "imitation",
            "--train-instances",
            "50",
            "--expert",
            "pyvrp",
            "--expert-seconds",
            "0.5",
            "--expert-workers",
            "2",
        )
    )
    assert (imitation.algo, imitation.expert, imitation.expert_seconds, imitation.expert_workers) == (
        "imitation",
        "pyvrp",
        0.5,
        2,
    )


@pytest.mark.parametrize(
    "argv, message",
    [
        (("--algo", "pomo", "--pomo-k", "1"), "--pomo-k must be at least 2"),
        (("--train-instances", "0"), "--train-instances must be at least 1"),
        (("--algo", "imitation"), "give --train-instances K"),
        (
            ("--algo", "imitation", "--train-instances", "5", "--expert-seconds", "0"),
            "--expert-seconds must be positive",
        ),
    ],
)
def test_bad_algorithm_options_are_named(argv, message):
    with pytest.raises(CommandError, match=message):
        cli_train.earli_config(_parse("--sizes", "20", *argv))


def test_unknown_algorithm_is_refused_by_the_parser():
    with pytest.raises(SystemExit):
        _parse("--algo", "a2c")
