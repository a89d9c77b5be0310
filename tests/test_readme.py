"""The README is a front door: short, and its Python snippets run as written."""

from __future__ import annotations

import csv
import importlib
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```$", text, flags=re.S | re.M)


def test_readme_is_short_and_cites():
    text = README.read_text(encoding="utf-8")
    assert len(text) < 8000, f"README.md has {len(text)} characters; keep it under 8,000 (details go to docs/)"
    for heading in ("## Two commands", "## Install", "## Quickstart", "## Add your initializer", "## Citation"):
        assert heading in text
    (bibtex,) = _blocks(text, "bibtex")
    assert "@software{olistvrp" in bibtex and "Greenberg, Ido" in bibtex


def test_readme_links_exist():
    text = README.read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    missing = [t for t in targets if "://" not in t and not (ROOT / t).exists()]
    assert not missing, f"README.md links to files that do not exist: {missing}"


HEADLINE = ROOT / "docs/results-headline-sp-roads-200/mean_gap.csv"
BUDGETS = (0.5, 1.0, 2.0, 5.0)


def _headline_rows(text: str) -> list[list[str]]:
    section = text.split("## Headline results", 1)[1].split("\n## ", 1)[0]
    rows = [[c.strip().strip("*") for c in line.strip("|").split("|")] for line in section.splitlines()]
    return [r for r in rows if len(r) == 2 + len(BUDGETS) and r[0] in ("pyvrp", "hgs", "ortools")]


def test_headline_table_matches_the_committed_study():
    """Every number of the headline table is the mean gap of the committed study it names, and every
    empty cell is a budget the study did not run."""
    names = {"own start": "", "nearest neighbour": "nn", "savings": "savings", "earli": "earli"}
    gaps: dict[tuple[str, float], float] = {}
    with open(HEADLINE, newline="") as f:
        for row in csv.DictReader(f):
            gaps[(row["method"], float(row["budget_s"]))] = 100 * float(row["mean_gap"])
    rows = _headline_rows(README.read_text(encoding="utf-8"))
    assert len(rows) == 11
    for solver, start, *values in rows:
        method = f"{solver}+{names[start]}" if names[start] else solver
        for budget, value in zip(BUDGETS, values, strict=True):
            if value:
                assert float(value) == pytest.approx(gaps[(method, budget)], abs=0.006), (method, budget)
            else:
                assert (method, budget) not in gaps, (method, budget)


def test_readme_commands_use_current_options(capsys):
    """Every `olistvrp ...` line of the README parses with the command's current options, none of them a
    deprecated spelling (the parser is the command's own; nothing runs)."""
    from olistvrp.cli import build_parser

    lines = [
        line.split("#", 1)[0].strip()
        for block in _blocks(README.read_text(encoding="utf-8"), "sh")
        for line in block.splitlines()
        if line.startswith("olistvrp ")
    ]
    assert len(lines) >= 3
    for line in lines:
        argv = shlex.split(line)[1:]
        args = build_parser(only=argv[0]).parse_args(argv)
        assert getattr(args, "func", None), line
        assert "deprecated" not in capsys.readouterr().err, line


@pytest.mark.slow
def test_readme_python_snippets_run(tmp_path, monkeypatch, capsys):
    """The quickstart and the initializer snippet, run for real in one namespace (the snippet uses
    the quickstart's instances), in an empty folder."""
    snippets = _blocks(README.read_text(encoding="utf-8"), "python")
    assert len(snippets) == 2, "the README has two Python snippets: the quickstart and the initializer"
    assert len(snippets[0].strip().splitlines()) <= 10, "the quickstart is at most 10 lines"
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": "readme"}
    registry = importlib.import_module("olistvrp.initializers").REGISTRY
    try:
        for snippet in snippets:
            exec(compile(snippet, str(README), "exec"), namespace)
    finally:
        registry.pop("shuffled", None)  # the registry is process-wide; leave it as the other tests expect
    out = capsys.readouterr().out.splitlines()
    assert out[1] == "[]", "check_solution found problems in the quickstart's solution"
    assert out[0].split()[-1] == "True"
    assert int(out[-1]) > 0
