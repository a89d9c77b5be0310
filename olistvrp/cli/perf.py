"""`olistvrp perf NAME`: performance benchmarks (never timing assertions in tests). `olistvrp bench NAME`, the
old name, still works for one release (the toolkit's benchmark proper is `olistvrp evaluate`).

Each benchmark is a module in olistvrp/perf/ with `add_arguments(parser)`,
`run(args)` and a one-line docstring."""

from __future__ import annotations

import argparse
import ast
import importlib
import pkgutil
from pathlib import Path

EXAMPLES = (
    "olistvrp perf harness --budgets 0.5",
    "olistvrp perf solvers --help",
    "olistvrp perf matrix --points 500 --repeat 3",
)


class _BenchParser(argparse.ArgumentParser):
    """A benchmark's parser: its module (and what that imports) is loaded only when this
    benchmark is the one parsed, so `olistvrp --help` and `olistvrp perf --help` stay light."""

    def __init__(self, *args, module: str | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._module = module

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        if self._module is not None:
            try:
                module = importlib.import_module(self._module)
            except ImportError as error:  # one broken benchmark must not hide the others
                self.error(f"this benchmark cannot load: {type(error).__name__}: {error}")
            self._module = None
            module.add_arguments(self)
            self.set_defaults(func=module.run)
        return super().parse_known_args(args, namespace)


def _summary(path: Path) -> str | None:
    """A module's one-line docstring, read without importing it."""
    try:
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")))
    except (OSError, SyntaxError, UnicodeDecodeError):
        return None
    return doc.strip().splitlines()[0] if doc and doc.strip() else None


def add_parser(sub: argparse._SubParsersAction) -> None:
    import olistvrp.perf as bench

    p = sub.add_parser(
        "perf",
        aliases=["bench"],  # the old name, deprecated (olistvrp/cli/_compat.py)
        help="performance benchmarks (etl, matrix, sampling_speed, solvers, init, earli_inference, ...)",
    )
    bench_sub = p.add_subparsers(dest="perf", metavar="NAME", required=True, parser_class=_BenchParser)
    for info in sorted(pkgutil.iter_modules(bench.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        source = Path(bench.__path__[0]) / f"{info.name}.py"
        bench_sub.add_parser(info.name, help=_summary(source), module=f"olistvrp.perf.{info.name}")
