"""What every `--help` shows: each option's default, examples and where the docs are.

A command module names its `EXAMPLES` (command lines); `olistvrp.cli.build_parser` hands each command's
parser (and its sub-commands') to `decorate`.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

DOCS = "docs/cli.md"


def shown(value: object) -> str:
    """A default as it is typed on the command line: `0.5,1` for a tuple, the text itself for a string."""
    if isinstance(value, list | tuple):
        return ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def has_default(action: argparse.Action) -> bool:
    """Whether the option has a default worth showing (not unset, not an off switch, not hidden)."""
    default = action.default
    if action.help == argparse.SUPPRESS or default is argparse.SUPPRESS or default is None or default is False:
        return False
    return not (isinstance(default, list | tuple) and not default) and bool(action.option_strings)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Adds `(default: X)` to each option whose help does not already state its default."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if not has_default(action) or "default" in text.lower():
            return text
        return f"{text} (default: {shown(action.default).replace('%', '%%')})".lstrip()


def epilog(command: str, examples: Sequence[str]) -> str:
    lines = ["examples:", *(f"  {line}" for line in examples), "", f"docs: {DOCS} (`olistvrp {command}`)"]
    return "\n".join(lines)


def decorate(parser: argparse.ArgumentParser, command: str, examples: Sequence[str]) -> None:
    """Give `parser` and every sub-command parser under it the defaults formatter, the examples and the docs."""
    parser.formatter_class = HelpFormatter
    parser.epilog = epilog(command, examples)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                decorate(child, f"{command} {name}", [e for e in examples if f" {name}" in e] or examples)
