"""The `olistvrp` command. Each sub-command is a module in this package with
`add_parser(subparsers)`; the parser it adds sets `func` to a callable taking
the parsed args. Parsing only here: the work lives in the pipeline modules.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import pkgutil
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path

from olistvrp.cli import _compat, _help
from olistvrp.core.errors import INPUT_FAILURES, describe
from olistvrp.core.version import __version__


class CommandError(Exception):
    """A user-facing failure: printed without a traceback, exit status 2."""


def _command_modules() -> list[str]:
    here = importlib.import_module(__name__)
    names = [m.name for m in pkgutil.iter_modules(here.__path__) if not m.ispkg and not m.name.startswith("_")]
    return sorted(names)


def build_parser(only: str | None = None, *, listing: bool = False) -> argparse.ArgumentParser:
    """The parser of every command, or of the one named `only` (a command's module
    is named like the command), so that a command imports just what it needs.

    With `listing` and no known `only` (`olistvrp --help`), each command is only
    listed, its help read from its module's source: no command module is imported."""
    parser = argparse.ArgumentParser(
        prog="olistvrp",
        description="Benchmark datasets and evaluation for repeated VRP on real delivery data.",
        formatter_class=_help.HelpFormatter,
        epilog=f"`olistvrp COMMAND --help` for a command's options and examples; docs: {_help.DOCS}",
    )
    parser.add_argument("--version", action="version", version=f"olistvrp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    names = _command_modules()
    for name in [only] if only in names else names:
        summary = _summary(name) if listing and only not in names else None
        if summary is not None:  # the list of commands only: each module is imported when its command runs
            help_text, aliases = summary
            sub.add_parser(name, help=help_text, aliases=aliases, add_help=False).set_defaults(_unloaded=name)
            continue
        try:
            module = importlib.import_module(f"{__name__}.{name}")
            module.add_parser(sub)
            _help.decorate(sub.choices[name], name, getattr(module, "EXAMPLES", ()))
        except ImportError as error:
            # One broken command must not take the others down; it says why when called.
            _add_broken(sub, name, error)
    return parser


def _summary(name: str) -> tuple[str | None, list[str]] | None:
    """(help, aliases) of command `name` as its module's `add_parser` call gives them, read from the source
    without importing it; None where they are not literal (the module is imported then)."""
    try:
        tree = ast.parse(Path(__file__).with_name(f"{name}.py").read_text(encoding="utf-8"))
    except (OSError, SyntaxError, UnicodeDecodeError):
        return None
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "add_parser"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and node.args[0].value == name
        ):
            try:
                given = {k.arg: ast.literal_eval(k.value) for k in node.keywords if k.arg in ("help", "aliases")}
            except ValueError:
                return None
            return given.get("help"), list(given.get("aliases", ()))
    return None


def _add_broken(sub: argparse._SubParsersAction, name: str, error: ImportError) -> None:
    reason = f"{type(error).__name__}: {error}"
    p = sub.add_parser(name, help=f"(unavailable: {reason})", add_help=False)

    def fail(args: argparse.Namespace) -> int:
        raise CommandError(f"this command cannot load: {reason}")

    p.set_defaults(func=fail, _broken=True)


def _one_line(error: BaseException | str) -> str:
    return " ".join(str(error).split()) or type(error).__name__


_OS_CAUSES = {
    FileExistsError: "exists and is not a folder",
    NotADirectoryError: "a part of this path is a file, not a folder",
    IsADirectoryError: "is a folder, not a file",
    PermissionError: "permission denied (not writable or not readable by this user)",
}


def _os_error(error: OSError) -> str:
    cause = next((text for kind, text in _OS_CAUSES.items() if isinstance(error, kind)), None)
    cause = cause or _one_line(error.strerror or error)
    return f"{error.filename}: {cause}" if error.filename else cause


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    if command in _compat.COMMANDS:  # an old command name loads its new module
        command = _compat.COMMANDS[command]
    parser = build_parser(only=command, listing=True)
    args, extra = parser.parse_known_args(argv)
    if getattr(args, "_unloaded", None):  # a command the first word did not name (e.g. after an option's value)
        parser = build_parser(only=args._unloaded)
        args, extra = parser.parse_known_args(argv)
    if extra and not getattr(args, "_broken", False):
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    if args.command in _compat.COMMANDS:
        _compat.warn(f"`olistvrp {args.command}`", f"`olistvrp {_compat.COMMANDS[args.command]}`")
    _compat.finish(parser, args)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    restore = _on_sigterm_interrupt()
    try:
        result = args.func(args)
    except (CommandError, FileNotFoundError) as error:
        print(f"olistvrp {args.command}: error: {_one_line(error)}", file=sys.stderr)
        return 2
    except INPUT_FAILURES as error:  # input that cannot be used, however the reader that found out said so
        print(f"olistvrp {args.command}: error: {describe(error)}", file=sys.stderr)
        return 2
    except OSError as error:  # a file that is a folder, not writable, a full disk: the cause and the path
        print(f"olistvrp {args.command}: error: {_os_error(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as stop:  # what was stored is kept; a rerun resumes
        terminated = isinstance(stop, Terminated)
        print(f"olistvrp {args.command}: {'terminated' if terminated else 'interrupted'}", file=sys.stderr)
        return 143 if terminated else 130
    finally:
        restore()
    return int(result or 0)


class Terminated(KeyboardInterrupt):
    """SIGTERM (what `timeout`, systemd and `Popen.terminate()` send), raised where the command is, like Ctrl-C."""


def _on_sigterm_interrupt() -> Callable[[], None]:
    """Turn SIGTERM into `Terminated` while a command runs, so it stops its workers and servers and keeps
    what it stored, as on Ctrl-C (the default would end the process at once and orphan them). A second
    SIGTERM during that clean-up is ignored. Returns what puts the previous handler back."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None  # signal handlers can only be set from the main thread
    raised: list[int] = []

    def handler(signum: int, frame: object) -> None:
        if not raised:
            raised.append(signum)
            raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)

    def restore() -> None:
        signal.signal(signal.SIGTERM, previous)

    return restore


if __name__ == "__main__":
    sys.exit(main())
