"""The package layout: the facade (olistvrp/__init__.py, olistvrp/api.py) sits above the pipeline's stages, so
no module below it imports the package root (which imports the facade, and so every stage)."""

from __future__ import annotations

import ast
from pathlib import Path

import olistvrp.core.version

PACKAGE = Path(olistvrp.core.version.__file__).resolve().parents[1]
ROOT = PACKAGE.name
# The facade itself and `python -m olistvrp`. The command (cli/) reaches the stages through olistvrp.api.
ABOVE = {"__init__.py", "__main__.py", "api.py"}


def _subpackages() -> set[str]:
    return {
        p.stem if p.is_file() else p.name
        for p in PACKAGE.iterdir()
        if p.suffix == ".py" or (p / "__init__.py").is_file()
    }


def root_imports(source: str, subpackages: set[str]) -> list[tuple[int, str]]:
    """(line, statement) of every import of the package root itself in `source`: `import olistvrp`, or
    `from olistvrp import NAME` where NAME is not a module of the package."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, f"import {a.name}") for a in node.names if a.name == ROOT]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module == ROOT:
            found += [(node.lineno, f"from {ROOT} import {a.name}") for a in node.names if a.name not in subpackages]
    return found


def _below_facade() -> list[Path]:
    files = sorted(PACKAGE.rglob("*.py"))
    return [p for p in files if not (p.parent == PACKAGE and p.name in ABOVE)]


def test_no_module_below_the_facade_imports_the_package_root():
    subpackages = _subpackages()
    offenders = [
        f"{path.relative_to(PACKAGE.parent)}:{line}: {statement}"
        for path in _below_facade()
        for line, statement in root_imports(path.read_text(encoding="utf-8"), subpackages)
    ]
    assert not offenders, "modules below the facade import the package root:\n" + "\n".join(offenders)


def test_the_walk_finds_root_imports_in_every_spelling():
    subpackages = {"core", "api"}
    source = (
        "import olistvrp\nfrom olistvrp import __version__\nfrom olistvrp import core\nimport olistvrp.core\n"
        "def f():\n    from olistvrp import load, api\n"
    )
    assert root_imports(source, subpackages) == [
        (1, "import olistvrp"),
        (2, "from olistvrp import __version__"),
        (6, "from olistvrp import load"),
    ]


def test_the_walk_covers_every_stage_folder():
    seen = {p.relative_to(PACKAGE).parts[0] for p in _below_facade()}
    assert {
        "core",
        "etl",
        "roads",
        "instances",
        "formats",
        "initializers",
        "solvers",
        "models",
        "evaluation",
        "reporting",
        "cli",
    } <= seen


def test_the_version_lives_in_a_leaf_module():
    tree = ast.parse(Path(olistvrp.core.version.__file__).read_text(encoding="utf-8"))
    assert not [n for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom)]
    import olistvrp as package

    assert package.__version__ == olistvrp.core.version.__version__
