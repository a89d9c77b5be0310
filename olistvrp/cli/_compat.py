"""Old spellings of renamed options, positionals and commands: accepted for one release, each use said on stderr.

`renamed(parser, "--algo", action)` accepts `--algo` as a hidden spelling of the option `action` (what
`add_argument` returned); `positional(parser, action)` accepts the option's value as a hidden positional
argument too (`olistvrp info DATASET` for `olistvrp info --dataset DATASET`). An option that either
spelling may give is required here, after parsing (`finish`), not by argparse, which knows one spelling.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

# Old command name -> new one (`olistvrp bench` runs `olistvrp perf`).
COMMANDS: dict[str, str] = {"bench": "perf"}


def warn(old: str, new: str) -> None:
    print(f"olistvrp: warning: {old} is deprecated and goes in the next release; use {new}", file=sys.stderr)


class _Renamed(argparse.Action):
    """An old option string: warns, then does what the new option does."""

    def __init__(self, option_strings: list[str], dest: str, *, target: argparse.Action, **kwargs: Any) -> None:
        self.target = target
        super().__init__(option_strings, dest, **kwargs)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        warn(str(option_string), "/".join(self.target.option_strings))
        self.target(parser, namespace, values, self.target.option_strings[0])


# A parser or one of its argument groups (a group shares its parser's defaults).
Container = argparse._ActionsContainer


def _typed(action: argparse.Action) -> dict[str, Any]:
    return {} if action.type is None else {"type": action.type}


def _later_required(parser: Container, action: argparse.Action) -> None:
    if action.required:
        action.required = False
        required = (*(parser.get_default("_required_options") or ()), action.dest)
        parser.set_defaults(_required_options=required)


def renamed(parser: Container, old: str, target: argparse.Action) -> None:
    """Accept `old` as a deprecated spelling of the option `target` (same type, choices and action)."""
    _later_required(parser, target)
    parser.add_argument(
        old,
        action=_Renamed,
        target=target,
        dest=target.dest,
        nargs=target.nargs,
        const=target.const,
        choices=target.choices,
        metavar=target.metavar,
        default=argparse.SUPPRESS,
        help=argparse.SUPPRESS,
        **_typed(target),
    )


def positional(parser: Container, target: argparse.Action) -> None:
    """Accept the value of the option `target` as a deprecated positional argument too."""
    _later_required(parser, target)
    hidden = f"_positional_{target.dest}"
    parser.add_argument(hidden, nargs="?", default=None, help=argparse.SUPPRESS, **_typed(target))
    moved = (*(parser.get_default("_positionals") or ()), (hidden, target.dest, target.option_strings[0]))
    parser.set_defaults(_positionals=moved)


def finish(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Move deprecated positionals onto their options (warning), then require what is still missing.

    Positional values go, in order, to the options not given by name (`export --dataset D OUT` is OUT's)."""
    moved = getattr(args, "_positionals", ())
    values = [getattr(args, hidden) for hidden, _, _ in moved if getattr(args, hidden, None) is not None]
    unset = [(dest, option) for _, dest, option in moved if getattr(args, dest, None) is None]
    if len(values) > len(unset):
        given = ", ".join(option for _, _, option in moved)
        parser.error(f"{args.command}: give each of {given} once (by name or by position, not both)")
    for value, (dest, option) in zip(values, unset, strict=False):
        warn(f"the positional {dest.upper()}", f"{option} {dest.upper()}")
        setattr(args, dest, value)
    missing = [dest for dest in getattr(args, "_required_options", ()) if getattr(args, dest, None) is None]
    if missing:
        names = ", ".join("--" + d.replace("_", "-") for d in missing)
        parser.error(f"{args.command}: the following arguments are required: {names}")
