"""`olistvrp train` option handling and `olistvrp.train`'s checks (the training itself: tests/models/)."""

from __future__ import annotations

import argparse
import sys

import pytest

from olistvrp.cli import CommandError, _compat
from olistvrp.cli import train as cli_train
from olistvrp.models.deepaco.options import DeepACOConfig
from olistvrp.models.training import EarliOptions, earli_config


def _parse(*argv):
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    cli_train.add_parser(sub)
    args = parser.parse_args(["train", *argv])
    _compat.finish(parser, args)
    return args


def _config(*argv):
    args = _parse(*argv)
    return earli_config(
        args.dataset,
        args.sizes,
        minutes=args.minutes,
        stage_minutes=args.stage_minutes,
        epochs=args.epochs,
        seed=args.seed,
        options=cli_train.earli_options(args),
    )


def test_per_stage_options_become_a_curriculum():
    cfg = _config("--sizes", "50,100,200", "--minutes", "30", "--lambda", "0,0,8", "--reg", "vehicle")
    assert [s.size for s in cfg.stages] == [50, 100, 200]
    assert [s.minutes for s in cfg.stages] == [10.0, 10.0, 10.0]
    assert [s.lam for s in cfg.stages] == [0.0, 0.0, 8.0]
    assert [s.lr for s in cfg.stages] == [3e-4, 2.5e-4, 1.5e-4]
    assert [s.batch for s in cfg.stages] == [64, 64, 32]
    assert cfg.reg == "vehicle" and cfg.ppo.reg == "vehicle"


def test_epochs_replace_the_time_budget():
    cfg = _config("--sizes", "20,30", "--epochs", "3,1")
    assert [(s.epochs, s.minutes) for s in cfg.stages] == [(3, None), (1, None)]


@pytest.mark.parametrize(
    "argv, message",
    [
        (("--sizes", "50,100", "--lambda", "1,2,3"), "lambda: 3 values for 2 stages"),
        (("--sizes", "2"), "at least 2 customers"),
        (("--sizes", "50", "--minutes", "0"), "positive"),
    ],
)
def test_bad_options_are_named(argv, message):
    with pytest.raises(ValueError, match=message):
        _config(*argv)


def test_unparseable_lists_are_refused():
    with pytest.raises(SystemExit):
        _parse("--sizes", "fifty")


def test_deepaco_options_are_on_the_same_command():
    args = _parse("--model", "deepaco", "--aco-ants", "4")
    assert args.model == "deepaco" and cli_train.deepaco_config(args) == DeepACOConfig(n_ants=4)


def test_deepaco_config_refuses_bad_values_naming_the_option():
    with pytest.raises(ValueError, match=r"n_ants \(--aco-ants\) must be at least 1"):
        cli_train.deepaco_config(_parse("--model", "deepaco", "--aco-ants", "0"))
    with pytest.raises(ValueError, match="lr .* must be positive"):
        DeepACOConfig(lr=0.0)


def test_old_spellings_still_work_with_a_warning(capsys):
    args = _parse("--method", "deepaco", "--algo", "pomo")
    assert (args.model, args.trainer) == ("deepaco", "pomo")
    err = capsys.readouterr().err
    assert "--method is deprecated" in err and "use --model" in err
    assert "--algo is deprecated" in err and "use --trainer" in err


def test_deepaco_import_failure_is_reported_clearly(monkeypatch, tmp_path):
    args = _parse("--model", "deepaco", "--out", str(tmp_path))
    monkeypatch.setitem(sys.modules, "olistvrp.models.deepaco.train", None)  # makes the import raise ImportError
    with pytest.raises(CommandError, match="--model deepaco is unavailable"):
        cli_train.run(args)


def test_trainer_and_training_set_options():
    cfg = _config("--sizes", "20", "--trainer", "pomo", "--pomo-k", "4", "--train-instances", "100")
    assert (cfg.algo, cfg.pomo_k, cfg.train_instances) == ("pomo", 4, 100)
    default = _config("--sizes", "20")
    assert (default.algo, default.pomo_k, default.train_instances) == ("ppo", 8, None)
    imitation = _config(
        "--sizes",
        "20",
        "--trainer",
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
    assert (imitation.algo, imitation.expert, imitation.expert_seconds, imitation.expert_workers) == (
        "imitation",
        "pyvrp",
        0.5,
        2,
    )


@pytest.mark.parametrize(
    "argv, message",
    [
        (("--trainer", "pomo", "--pomo-k", "1"), "pomo_k must be >= 2"),
        (("--train-instances", "0"), "train_instances must be >= 1"),
        (
            (
                "--trainer",
                "imitation",
            ),
            "give train_instances",
        ),
        (("--trainer", "imitation", "--train-instances", "5", "--expert-seconds", "0"), "expert_seconds must be > 0"),
    ],
)
def test_bad_trainer_options_are_refused_once_by_the_config(argv, message):
    with pytest.raises(ValueError, match=message):
        _config("--sizes", "20", *argv)


def test_unknown_trainer_is_refused_by_the_parser():
    with pytest.raises(SystemExit):
        _parse("--trainer", "a2c")


def test_the_api_refuses_an_unknown_model_before_any_work(tmp_path):
    from olistvrp import api

    with pytest.raises(ValueError, match="model must be one of earli, deepaco"):
        api.train(tmp_path, model="a2c")
    assert not any(tmp_path.iterdir())


def test_the_api_trains_deepaco_one_network_per_size(tmp_path):
    from olistvrp import api
    from olistvrp.models.deepaco.model import load_checkpoint

    config = DeepACOConfig(n_ants=4, batch=1, steps_per_epoch=1, depth=2, ls="before", val_instances=2)
    made = api.train(tmp_path, model="deepaco", sizes=(10, 12), epochs=(1,), seed=3, deepaco=config, progress=False)
    assert made.checkpoints == (tmp_path / "synthetic-10.pt", tmp_path / "synthetic-12.pt")
    for path in made.checkpoints:
        meta = load_checkpoint(path).metadata
        assert meta["epochs_done"] == 1 and meta["seed"] == 3 and not meta["stopped_by_time_limit"]


def test_earli_options_are_typed_once():
    options = EarliOptions(lam=[1, 2], lr=[1e-3], init="m.pt")
    assert options.lam == (1.0, 2.0) and options.lr == (1e-3,) and str(options.init) == "m.pt"


def test_heat_savings_options_are_on_the_same_command():
    from olistvrp.models.heatmap.options import HeatmapConfig

    args = _parse("--model", "heat-savings", "--hs-k", "6", "--hs-expert-seconds", "0.5")
    assert cli_train.heat_savings_config(args) == HeatmapConfig(k=6, expert_seconds_per_100=0.5)
    with pytest.raises(ValueError, match=r"--hs-batch must be at least 1"):
        cli_train.heat_savings_config(_parse("--model", "heat-savings", "--hs-batch", "0"))
