"""Checked submissions: a results file is re-verified row by row against the suite's own instance files."""

from __future__ import annotations

import json
import shutil

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import olistvrp
from olistvrp.cli import main
from olistvrp.evaluation.store import read_results
from olistvrp.evaluation.submissions import check_submission, checked_results
from tests.evaluation.test_studies import write_study
from tests.instances._suites import make_suite


@pytest.fixture(scope="module")
def submission(tmp_path_factory):
    root = tmp_path_factory.mktemp("submission")
    mp = pytest.MonkeyPatch()
    mp.setenv("OLISTVRP_SUITES", str(root / "suites"))
    make_suite(root / "suites")
    study = write_study(root, limit=3)
    results = root / "results.parquet"
    olistvrp.evaluate(
        "test-roads-8",
        results,
        solvers=["pyvrp", "hgs"],
        initializers=["nn", "savings"],
        budgets=(0.05, 0.1),
        seeds=(1,),
        workers=1,
        limit=3,
        progress=False,
        say=lambda _: None,
    )
    yield root, results, study
    mp.undo()


@pytest.fixture()
def env(submission, monkeypatch):
    root, results, study = submission
    monkeypatch.setenv("OLISTVRP_SUITES", str(root / "suites"))
    return submission


def _altered(results, tmp_path, change) -> tuple:
    df, _ = read_results(results)
    df = df.reset_index(drop=True)
    row = change(df)
    out = tmp_path / "altered.parquet"
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), out)
    return out, row, df


def test_an_honest_submission_is_accepted(env, capsys):
    _, results, study = env
    verdict = check_submission(results, study)
    assert verdict.ok, verdict.lines()
    assert verdict.rows == 3 * 2 * 2 * 2 and verdict.trace_rows > 0 and verdict.routes_checked > 0
    assert main(["submit", "check", str(results), "--study", str(study)]) == 0
    assert "accepted" in capsys.readouterr().out


def test_one_altered_cost_is_refused_naming_the_row(env, tmp_path, capsys):
    _, results, study = env

    def cheaper(df):
        k = int(df.index[df["routes"].notna()][2])
        df.loc[k, "cost"] = int(df.loc[k, "cost"]) - 1
        return k

    altered, k, df = _altered(results, tmp_path, cheaper)
    verdict = check_submission(altered, study)
    rows = {p.row for p in verdict.problems}
    assert k in rows and "re-computed from the suite's matrix" in str(verdict.problems[0])
    assert main(["submit", "check", str(altered), "--study", str(study)]) == 1
    out = capsys.readouterr().out
    assert f"row {k} ({df.loc[k, 'instance']} / {df.loc[k, 'solver']}" in out and "refused" in out
    kept, _ = checked_results(altered, study)
    assert len(kept) == len(df) - len(rows)


def test_a_route_that_repeats_a_customer_is_refused_naming_the_row(env, tmp_path):
    _, results, study = env

    def repeat(df):
        k = int(df.index[df["routes"].notna()][0])
        routes = json.loads(df.loc[k, "routes"])
        routes[0] = routes[0] + [routes[0][0]]
        df.loc[k, "routes"] = json.dumps(routes)
        return k

    altered, k, _ = _altered(results, tmp_path, repeat)
    problems = [p for p in check_submission(altered, study).problems if p.row == k]
    assert problems and "customers visited more than once" in problems[0].problem


def test_a_trace_row_cheaper_than_its_run_is_refused(env, tmp_path):
    _, results, study = env

    def trace_cheat(df):
        k = int(df.index[df["trace_derived"].astype(bool)][0])
        df.loc[k, "cost"] = 1
        return k

    altered, k, _ = _altered(results, tmp_path, trace_cheat)
    problems = [p for p in check_submission(altered, study).problems if p.row == k]
    assert problems and "is not the best of its trace" in problems[0].problem


def test_a_suite_version_mismatch_is_refused_naming_the_rows(env, tmp_path, monkeypatch):
    root, results, _ = env
    # The same suite released again as 1.1: results run on 1.0 do not answer a study of 1.1.
    suites = tmp_path / "suites"
    shutil.copytree(root / "suites", suites)
    meta = json.loads((suites / "test-roads-8" / "suite.json").read_text())
    meta["version"] = "1.1"
    (suites / "test-roads-8" / "suite.json").write_text(json.dumps(meta))
    monkeypatch.setenv("OLISTVRP_SUITES", str(suites))
    study = write_study(tmp_path, version="1.1")
    verdict = check_submission(results, study)
    assert not verdict.ok and {p.row for p in verdict.problems} == set(range(verdict.rows))
    assert "suite version mismatch" in verdict.problems[0].problem
    (tmp_path / "old").mkdir()
    with pytest.raises(ValueError, match="the study is for test-roads-8@1.0, this checkout has test-roads-8@1.1"):
        check_submission(results, write_study(tmp_path / "old", version="1.0"))
