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
COMMANDS: dict[str, str] = {}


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


def _later_required(parser: argparse.ArgumentParser, action: argparse.Action) -> None:
    if action.required:
        action.required = False
        required = (*(parser.get_default("_required_options") or ()), action.dest)
        parser.set_defaults(_required_options=required)


def renamed(parser: argparse.ArgumentParser, old: str, target: argparse.Action) -> None:
    """Accept `old` as a deprecated spelling of the option `target` (same type, choices and action)."""
    _later_required(parser, target)
    parser.add_argument(
        old,
        action=_Renamed,
        target=target,
        dest=target.dest,
        nargs=target.nargs,
        const=target.const,
        type=target.type,
        choices=target.choices,
        metavar=target.metavar,
        default=argparse.SUPPRESS,
        help=argparse.SUPPRESS,
    )


def positional(parser: argparse.ArgumentParser, target: argparse.Action) -> None:
    """Accept the value of the option `target` as a deprecated positional argument too."""
    _later_required(parser, target)
    hidden = f"_positional_{target.dest}"
    parser.add_argument(hidden, nargs="?", type=target.type, default=None, help=argparse.SUPPRESS)
    moved = (*(parser.get_default("_positionals") or ()), (hidden, target.dest, target.option_strings[0]))
    parser.set_defaults(_positionals=moved)


def finish(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Move deprecated positionals onto their options (warning), then require what is still missing."""
    for hidden, dest, option in getattr(args, "_positionals", ()):
        value = getattr(args, hidden, None)
        if value is None:
            continue
        if getattr(args, dest, None) is not None:
            parser.error(f"{args.command}: give {option} once (a {dest.upper()} positional and {option} both given)")
        warn(f"the positional {dest.upper()}", f"{option} {dest.upper()}")
        setattr(args, dest, value)
    missing = [dest for dest in getattr(args, "_required_options", ()) if getattr(args, dest, None) is None]
    if missing:
        names = ", ".join("--" + d.replace("_", "-") for d in missing)
        parser.error(f"{args.command}: the following arguments are required: {names}")
