"""The docs site's structure: an API page per public name, a section per command, one version, and
no paths a user does not have. (`make docs`, run by `make test`, builds the site in strict mode.)"""

from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

import pytest

import olistvrp

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _page(name: str) -> str:
    return "version" if name == "__version__" else name


def _home(name: str) -> str:
    """The module that defines a public name (the docs read its docstrings there, not through the lazy
    package root)."""
    return "olistvrp.core.version" if name == "__version__" else getattr(olistvrp, name).__module__


@pytest.mark.parametrize("name", olistvrp.__all__)
def test_every_public_name_has_an_api_page_in_the_nav(name):
    page = DOCS / "api" / f"{_page(name)}.md"
    expected = f"# olistvrp.{name}\n\n::: {_home(name)}.{name}\n"
    assert page.exists(), f"{page.relative_to(ROOT)} is missing; it holds: {expected!r}"
    assert page.read_text(encoding="utf-8") == expected, f"{page.relative_to(ROOT)} should hold {expected!r}"
    assert f"api/{_page(name)}.md" in (ROOT / "mkdocs.yml").read_text(encoding="utf-8"), "add it to the nav"
    assert f"({_page(name)}.md)" in (DOCS / "api" / "index.md").read_text(encoding="utf-8"), "list it in the index"


def test_static_readers_see_every_public_name():
    """IDEs, type checkers and the docs generator read the package root without running it: its
    TYPE_CHECKING imports (and the version import) must name every entry of __all__."""
    tree = ast.parse((ROOT / "olistvrp" / "__init__.py").read_text(encoding="utf-8"))
    seen = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            seen.update(alias.asname or alias.name for alias in node.names)
    assert sorted(set(olistvrp.__all__) - seen) == []


def test_no_api_page_for_a_name_that_is_not_public():
    pages = {p.stem for p in (DOCS / "api").glob("*.md")} - {"index"}
    assert pages == {_page(n) for n in olistvrp.__all__}


def test_every_command_has_a_section_in_the_command_reference():
    from olistvrp.cli import build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    text = (DOCS / "cli.md").read_text(encoding="utf-8")
    missing = [name for name in sub.choices if f"## olistvrp {name}\n" not in text]
    assert not missing, f"docs/cli.md has no section for: {missing}"


def test_nav_pages_exist():
    text = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    nav = text.split("\nnav:\n", 1)[1]
    targets = re.findall(r"(?:^\s*-\s+|:\s+)([\w./-]+\.md)\s*$", nav, flags=re.M)
    assert targets, "mkdocs.yml has no nav"
    assert [t for t in targets if not (DOCS / t).exists()] == []


def test_every_page_is_in_the_nav():
    """A page outside the nav builds but cannot be found; the result folders' reports are linked from
    the results page instead."""
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8").split("\nnav:\n", 1)[1]
    pages = [p.relative_to(DOCS).as_posix() for p in [*DOCS.glob("*.md"), *DOCS.glob("notes/*.md")]]
    assert [p for p in pages if p not in nav] == []


def test_one_version_everywhere():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    version = project["version"]
    assert olistvrp.__version__ == version
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    releases = [r for r in re.findall(r"^## \[([^\]]+)\]", changelog, flags=re.M) if r != "Unreleased"]
    (latest,) = releases[:1]  # an [Unreleased] section above it collects what is not released yet
    assert latest == version, "the newest CHANGELOG.md release is the package version"
    assert re.search(rf"^version: {re.escape(version)}$", (ROOT / "CITATION.cff").read_text(), flags=re.M)
    assert f"version = {{{version}}}" in (ROOT / "README.md").read_text(encoding="utf-8")


def test_citation_names_the_paper_authors():
    text = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert 'name: "olistvrp contributors"' in text
    for family in ("Greenberg", "Sielski", "Linsenmaier", "Gandham", "Mannor", "Fender", "Chechik", "Meirom"):
        assert f"family-names: {family}" in text


def test_no_paths_a_user_does_not_have():
    files = [
        ROOT / "README.md",
        ROOT / "Makefile",
        ROOT / "osrm" / "README.md",
        *DOCS.glob("*.md"),
        *DOCS.glob("*/*.md"),
    ]
    found = [
        f"{path.relative_to(ROOT)}: {pattern}"
        for path in files
        if path.exists()
        for pattern in ("../shared", "shared/reference", "shared/data")
        if pattern in path.read_text(encoding="utf-8")
    ]
    assert not found, found


def test_lab_notes_are_in_the_notes_section():
    """The notes index lists every notes page, and every notes page says it is a lab notebook."""
    index = (DOCS / "notes" / "index.md").read_text(encoding="utf-8")
    for page in (DOCS / "notes").glob("*.md"):
        if page.name != "index.md":
            assert f"({page.name})" in index, f"docs/notes/index.md does not list {page.name}"
            assert "lab notebook" in page.read_text(encoding="utf-8")
