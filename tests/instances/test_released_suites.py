"""The suites shipped in datasets/suites: complete, small, checked, and the sample one rebuilt from the clone."""

from __future__ import annotations

import json

import pytest

from olistvrp.cli import main
from olistvrp.core.io import sha256_file
from olistvrp.core.paths import CENTRO_PBF, SAMPLE_DIR
from olistvrp.instances import suites as S

RELEASED = ("pa-roads-100", "sample-roads-50", "sp-roads-100", "sp-roads-200", "synthetic-200", "synthetic-500")


@pytest.fixture()
def repo_suites(monkeypatch):
    monkeypatch.delenv("OLISTVRP_SUITES", raising=False)
    return {s.name: s for s in S.list_suites()}


def test_the_released_suites_are_there_and_small(repo_suites):
    assert set(RELEASED) <= set(repo_suites)
    total = sum(p.stat().st_size for p in S.REPO_SUITES.rglob("*") if p.is_file())
    assert total < 15e6
    for name in RELEASED:
        suite = repo_suites[name]
        assert suite.n >= S.MIN_INSTANCES and suite.version == "1.0"
        card = (suite.folder / S.CARD).read_text()
        assert "## Best-known solutions" in card and "## Licences" in card
        assert ("CC BY-NC-SA 4.0" in card and "ODbL" in card) if suite.kind == "pool" else "no third-party" in card
        assert "overlap" in card


@pytest.mark.parametrize("name", RELEASED)
def test_each_released_suite_verifies(repo_suites, name, tmp_path, monkeypatch):
    monkeypatch.setenv("OLISTVRP_CACHE", str(tmp_path / "cache"))  # a recipe regenerates: checked byte for byte
    verdict = S.verify_suite(name)
    assert verdict.ok, verdict.problems
    assert verdict.instances == verdict.solutions == repo_suites[name].n


def test_the_sample_suite_rebuilds_byte_for_byte_from_the_clone(repo_suites, tmp_path, monkeypatch):
    monkeypatch.delenv("OLISTVRP_DATA", raising=False)
    suite = repo_suites["sample-roads-50"]
    dataset = tmp_path / "sample-geo"
    # The first command of the card, with the clone's paths.
    build = suite.meta["build"][0].split()
    assert build[:2] == ["olistvrp", "build"]
    args = [a.replace("olistvrp/sample_data", str(SAMPLE_DIR)) for a in build[2:]]
    args[args.index("--out") + 1] = str(dataset)
    assert str(SAMPLE_DIR / "osm" / CENTRO_PBF) in args
    assert main(["build", *args]) == 0
    out = tmp_path / "suite"
    meta = json.loads((suite.folder / S.SUITE_FILE).read_text())
    code = main(
        [
            "suites",
            "pack",
            "--dataset",
            str(dataset),
            "--size",
            "50",
            "--count",
            "64",
            "--name",
            suite.name,
            "--version",
            suite.version,
            "--title",
            meta["title"],
            "--out",
            str(out),
        ]
    )
    assert code == 0
    assert sha256_file(out / S.INSTANCES) == meta["instances_sha256"] == sha256_file(suite.folder / S.INSTANCES)
