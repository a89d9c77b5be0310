"""Every command's --help shows each default, an example and the docs; old spellings still work, with a warning."""

from __future__ import annotations

import argparse

import pytest

from olistvrp.cli import _compat, _help, build_parser, main


def _parsers() -> list[tuple[str, argparse.ArgumentParser]]:
    """(command line, parser) of every command and sub-command."""
    found = []

    def walk(name: str, parser: argparse.ArgumentParser) -> None:
        found.append((name, parser))
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for child_name, child in action.choices.items():
                    walk(f"{name} {child_name}", child)

    top = build_parser()
    seen: set[int] = set()
    for action in top._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, parser in sorted(action.choices.items()):
                if not parser.get_default("_broken") and id(parser) not in seen and name not in _compat.COMMANDS:
                    seen.add(id(parser))
                    walk(name, parser)
    return found


PARSERS = _parsers()


def test_every_command_is_checked():
    names = {name for name, _ in PARSERS}
    assert {"build", "evaluate", "report", "train", "info", "bks", "synth", "osrm prepare"} <= names


@pytest.mark.parametrize("name, parser", PARSERS, ids=[name for name, _ in PARSERS])
def test_help_shows_every_default_an_example_and_the_docs(name, parser):
    text = parser.format_help()
    assert "examples:\n  olistvrp " in text, f"`olistvrp {name} --help` has no example"
    assert f"docs: {_help.DOCS}" in text
    formatter = parser._get_formatter()
    for action in parser._actions:
        if not _help.has_default(action):
            continue
        line = formatter._expand_help(action)
        assert "default" in line.lower(), f"`olistvrp {name}` {action.option_strings[0]}: no default shown"
        if "(default: " in line:
            assert _help.shown(action.default) in line


def test_examples_name_their_own_command():
    for name, parser in PARSERS:
        examples = [line.strip() for line in parser.epilog.split("docs:")[0].splitlines()[1:] if line.strip()]
        assert examples and all(e.startswith(f"olistvrp {name.split()[0]}") for e in examples), name


def test_defaults_read_as_typed_on_the_command_line():
    assert _help.shown((0.5, 1.0, 2.0)) == "0.5,1,2"
    assert _help.shown(["a", "b"]) == "a,b" and _help.shown(60.0) == "60" and _help.shown("mld") == "mld"


def _tiny_dataset(path):
    from dataclasses import replace

    from olistvrp.formats.native import write_native
    from tests.conftest import make_random_instance

    write_native(path, [replace(make_random_instance(6, seed=s), name=f"t{s}") for s in range(2)])
    return path


def test_a_dataset_positional_still_works_with_a_deprecation_warning(tmp_path, capsys):
    folder = _tiny_dataset(tmp_path)
    assert main(["info", str(folder), "--json"]) == 0
    captured = capsys.readouterr()
    assert "the positional DATASET is deprecated" in captured.err and "--dataset DATASET" in captured.err
    assert '"instances": 2' in captured.out


def test_the_dataset_given_twice_or_not_at_all_is_one_line(tmp_path, capsys):
    folder = _tiny_dataset(tmp_path)
    with pytest.raises(SystemExit) as raised:
        main(["info", str(folder), "--dataset", str(folder)])
    assert raised.value.code == 2 and "give each of --dataset once" in capsys.readouterr().err
    with pytest.raises(SystemExit) as raised:
        main(["info", "--json"])
    assert raised.value.code == 2 and "required: --dataset" in capsys.readouterr().err


def test_the_old_command_name_still_runs_with_a_warning(capsys):
    with pytest.raises(SystemExit) as raised:
        main(["bench", "--help"])
    assert raised.value.code == 0
    captured = capsys.readouterr()
    assert "usage: olistvrp perf" in captured.out and "sampling_speed" in captured.out
    assert main(["bench", "sampling_speed", "--pool", "50", "--depots", "10", "--size", "45"]) == 2
    assert "`olistvrp bench` is deprecated" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, dest, value, old",
    [
        (["report", "r.parquet"], "results", "r.parquet", "the positional RESULTS"),
        (["report", "--results", "r.parquet", "--instances", "d"], "dataset", ["d"], "--instances"),
        (["evaluate", "--dataset", "d", "--out", "r.parquet"], "results", "r.parquet", "--out"),
        (["osrm", "prepare", "--pbf", "x.osm.pbf", "--algorithm", "ch"], "osm", "x.osm.pbf", "--pbf"),
        (["osrm", "prepare", "--osm", "x.osm.pbf", "--algorithm", "ch"], "osrm_algorithm", "ch", "--algorithm"),
        (["demo", "--instances", "3"], "n_test", 3, "--instances"),
        (["verify", "d"], "dataset", "d", "the positional DATASET"),
    ],
)
def test_every_old_spelling_lands_on_its_new_name(argv, dest, value, old, capsys):
    parser = build_parser(only=argv[0])
    args = parser.parse_args(argv)
    _compat.finish(parser, args)
    got = getattr(args, dest)
    assert ([str(v) for v in got] if isinstance(got, list) else str(got)) == (
        value if isinstance(value, list) else str(value)
    )
    assert f"{old} is deprecated" in capsys.readouterr().err


def test_every_example_parses():
    import shlex

    for name, parser in PARSERS:
        examples = [line.strip() for line in parser.epilog.split("docs:")[0].splitlines()[1:] if line.strip()]
        for example in examples:
            argv = shlex.split(example)[1:]
            if "--help" in argv:
                continue
            top = build_parser(only=argv[0])
            args = top.parse_args(argv)  # a stale option or value exits here, naming the example's error
            _compat.finish(top, args)
            assert args.command == name.split()[0], example
