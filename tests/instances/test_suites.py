"""Released suites: compact pool files that read back as the instances, found by name, verified file by file."""

from __future__ import annotations

import json
import shutil

import pytest

import olistvrp
from olistvrp.core.instance import instance_differences
from olistvrp.instances import suites as S
from tests.instances._suites import N_INSTANCES, SIZE, make_suite, pool


@pytest.fixture()
def suite_root(tmp_path, monkeypatch):
    monkeypatch.setenv("OLISTVRP_SUITES", str(tmp_path / "suites"))
    make_suite(tmp_path / "suites")
    return tmp_path / "suites"


def test_pool_file_reads_back_as_the_instances_and_is_deterministic(tmp_path):
    cost, nodes, instances = pool()
    a = S.write_npz(tmp_path / "a.npz", S.pool_arrays(instances, cost, nodes))
    b = S.write_npz(tmp_path / "b.npz", S.pool_arrays(instances, cost, nodes))
    assert a.read_bytes() == b.read_bytes()
    back = S.read_pool_file(a)
    assert [instance_differences(x, y) for x, y in zip(back, instances, strict=True)] == [[]] * len(instances)


def test_pack_refuses_instances_not_cut_from_the_pool():
    cost, nodes, instances = pool()
    other = cost.copy()
    other[instances[0].provenance["pool_rows"][1], instances[0].provenance["pool_rows"][2]] += 1
    with pytest.raises(S.SuiteError, match=instances[0].name):
        S.pool_arrays(instances, other, nodes)


def test_suite_by_name_names_results_by_version(suite_root):
    suite = next(s for s in S.list_suites() if s.name == "test-roads-8")
    assert suite.key == "test-roads-8@1.0"
    instances = olistvrp.load("test-roads-8")
    assert len(instances) == N_INSTANCES and instances[0].size == SIZE
    assert {i.provenance["dataset_id"] + "@" + i.provenance["dataset_version"] for i in instances} == {suite.key}
    assert S.find_suite("test-roads-8@1.0").folder == suite.folder
    with pytest.raises(S.SuiteError, match="version 1.0 here, not 2.0"):
        S.find_suite("test-roads-8@2.0")
    with pytest.raises(S.SuiteError, match="unknown suite 'nope'"):
        S.find_suite("nope")


def test_card_states_overlap_licences_and_best_known_runs(suite_root):
    card = (suite_root / "test-roads-8" / "README.md").read_text()
    meta = json.loads((suite_root / "test-roads-8" / "suite.json").read_text())
    assert 0 < meta["mean_overlap"] <= 1
    assert f"{100 * meta['mean_overlap']:.1f} %" in card
    assert "CC BY-NC-SA 4.0" in card and "ODbL" in card
    assert "pyvrp at 0.05 s (seed 0) on 6 instances" in card


def test_mean_overlap_counts_shared_customers():
    _, _, instances = pool()
    a, b = instances[0], instances[1]
    shared = len(set(a.provenance["customer_ids"]) & set(b.provenance["customer_ids"])) / (SIZE - 1)
    assert S.mean_overlap([a, b]) == pytest.approx(shared)
    assert S.mean_overlap([a.replace(provenance={}), b]) is None


def test_verify_checks_files_and_every_best_known_solution(suite_root):
    folder = suite_root / "test-roads-8"
    verdict = S.verify_suite("test-roads-8")
    # Fewer than 64 instances is the one complaint about a test fixture.
    assert verdict.problems == (f"{N_INSTANCES} instances, a released suite has at least 64",)
    assert verdict.solutions == N_INSTANCES
    sol = next((folder / "best-known").glob("*.sol"))
    text = sol.read_text()
    cost = int(text.split("Cost ")[1])
    sol.write_text(text.replace(f"Cost {cost}", f"Cost {cost - 1}"))
    (folder / "stray.txt").write_text("x")
    problems = S.verify_suite(folder).problems
    assert any(p.startswith(f"best-known/{sol.name}: sha256 differs") for p in problems)
    assert any(p.startswith(f"best-known/{sol.name}: stat") and f"cost {cost - 1}" in p for p in problems)
    assert "stray.txt: not in SHA256SUMS" in problems


def test_a_damaged_instance_file_is_refused_on_load(suite_root):
    path = suite_root / "test-roads-8" / "instances.npz"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(S.SuiteError, match="instances.npz: sha256 differs"):
        olistvrp.load("test-roads-8")


def test_recipe_suite_is_checked_byte_for_byte(tmp_path, monkeypatch):
    monkeypatch.setenv("OLISTVRP_SUITES", str(tmp_path / "suites"))
    monkeypatch.setenv("OLISTVRP_CACHE", str(tmp_path / "cache"))
    folder = tmp_path / "suites" / "synth-10"
    suite = S.write_recipe_suite(
        folder,
        {"name": "synth-10", "version": "1.0", "title": "t", "licences": ["synthetic"]},
        {"sizes": [10], "n": 3, "seed": 7, "split": "test"},
    )
    instances = olistvrp.load("synth-10")
    assert len(instances) == 3 and instances[0].provenance["suite"] == "synth-10"
    assert "olistvrp synth --sizes 10 --count 3 --seed 7" in suite.meta["recipe"]["command"]
    meta = json.loads((folder / "suite.json").read_text())
    (name,) = meta["recipe"]["outputs"]
    meta["recipe"]["outputs"][name] = "0" * 64
    (folder / "suite.json").write_text(json.dumps(meta))
    shutil.rmtree(tmp_path / "cache")
    with pytest.raises(S.SuiteError, match="does not reproduce the suite"):
        olistvrp.load("synth-10")


def test_a_path_is_never_taken_for_a_suite_name(suite_root, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "test-roads-8").mkdir()
    assert not S.is_suite_reference("test-roads-8")
    assert S.is_suite_reference(suite_root / "test-roads-8")
    assert S.is_suite_reference("test-roads-8@1.0")
