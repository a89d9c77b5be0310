"""Studies: a TOML file names a result; one command runs it, resumes after a kill, and plans it first."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from olistvrp.evaluation import studies as St
from olistvrp.evaluation.store import read_results
from tests.instances._suites import make_suite

STUDY = """
[study]
name = "tiny"
suite = "test-roads-8"
suite_version = "{version}"
status = "current"
workers = 1

[best_known]
solver = "pyvrp"
budget_s = 0.05
seeds = [0, 1]

[[grid]]
solvers = ["pyvrp", "hgs"]
initializers = ["nn", "savings"]
budgets = [0.05, 0.1]
seeds = [1]
limit = {limit}
"""


@pytest.fixture()
def suite_env(tmp_path, monkeypatch):
    monkeypatch.setenv("OLISTVRP_SUITES", str(tmp_path / "suites"))
    make_suite(tmp_path / "suites")
    return tmp_path


def write_study(folder: Path, version: str = "1.0", limit: int = 3) -> Path:
    path = folder / "tiny.toml"
    path.write_text(STUDY.format(version=version, limit=limit))
    return path


def test_a_bad_study_file_is_refused_naming_the_file_and_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(STUDY.format(version="1.0", limit=3).replace("budgets = [0.05, 0.1]", "budgets = [0.05, -1]"))
    with pytest.raises(St.StudyError, match=r"bad.toml: \[grid 1\] budgets must be positive"):
        St.read_study(path)
    path.write_text(STUDY.format(version="1.0", limit=3).replace('status = "current"', 'status = "old"'))
    with pytest.raises(St.StudyError, match=r"bad.toml: \[study\] status = 'old'"):
        St.read_study(path)
    path.write_text("[study\n")
    with pytest.raises(St.StudyError, match="bad.toml: not valid TOML"):
        St.read_study(path)
    path.write_text(
        STUDY.format(version="1.0", limit=3).replace('status = "current"', 'status = "current"\nfocs = "x"')
    )
    with pytest.raises(St.StudyError, match=r"bad.toml: \[study\] unknown key\(s\) focs"):
        St.read_study(path)


def test_the_study_names_the_start_its_report_centres_on(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(STUDY.format(version="1.0", limit=3))
    assert St.read_study(path).focus == "earli"
    path.write_text(
        STUDY.format(version="1.0", limit=3).replace('status = "current"', 'status = "current"\nfocus = "savings"')
    )
    assert St.read_study(path).focus == "savings"


def test_dry_run_counts_trace_reuse_and_the_shipped_best_known_runs(suite_env):
    study = St.read_study(write_study(suite_env))
    plan = St.plan_study(study, suite_env / "out")
    # The suite ships pyvrp 0.05 s seed 0 for every instance: only seed 1 is left to run.
    best = [r for r in plan.runs if r.stage == "best-known"]
    assert [(r.seed, r.count) for r in best] == [(1, 6)]
    pyvrp = [r for r in plan.runs if r.solver == "pyvrp" and r.stage == "grid 1"]
    hgs = [r for r in plan.runs if r.solver == "hgs"]
    assert {r.answers for r in pyvrp} == {(0.05, 0.1)} and sum(r.count for r in pyvrp) == 6  # 3 instances x 2 starts
    assert sorted({r.budget_s for r in hgs}) == [0.05, 0.1] and sum(r.count for r in hgs) == 12  # no trace reuse
    assert plan.budget_s == pytest.approx(6 * 0.05 + 6 * 0.1 + 6 * 0.05 + 6 * 0.1)
    assert plan.nominal_s > plan.budget_s


def test_a_study_for_another_suite_version_is_refused(suite_env):
    study = St.read_study(write_study(suite_env, version="0.9"))
    with pytest.raises(St.StudyError, match="the study is for test-roads-8@0.9, this checkout has test-roads-8@1.0"):
        St.plan_study(study, suite_env / "out")


def _run(args: list[str], env: dict, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "olistvrp", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        **kwargs,
    )


def test_study_run_resumes_after_a_kill(suite_env):
    path = write_study(suite_env, limit=4)
    out = suite_env / "out"
    env = {**os.environ, "OLISTVRP_SUITES": str(suite_env / "suites")}
    args = ["study", "run", str(path), "--out", str(out), "--no-report", "--no-progress"]
    first = _run(args, env, start_new_session=True)
    parts = out / "results.parquet.parts"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (parts.is_dir() and len(list(parts.glob("*.parquet"))) >= 2):
        if first.poll() is not None:
            break
        time.sleep(0.05)
    if first.poll() is None:
        os.killpg(first.pid, signal.SIGKILL)  # the driver and its workers, as a stopped machine would
    first.wait(timeout=30)
    assert not (out / St.RUN_RECORD).exists(), "the first run finished before it could be killed"
    second = _run(args, env)
    text, _ = second.communicate(timeout=300)
    assert second.returncode == 0, text
    assert "rows already stored" in text
    df, meta = read_results(out / "results.parquet")
    keys = df[["instance", "solver", "initializer", "budget_s", "seed"]].apply(tuple, axis=1)
    assert len(df) == 4 * 2 * 2 * 2 and keys.is_unique
    assert (df["dataset"] == "test-roads-8@1.0").all()
    assert meta["study"]["name"] == "tiny"
    record = json.loads((out / St.RUN_RECORD).read_text())
    assert record["suite"] == "test-roads-8@1.0" and record["measured"]["worker_s"] > 0
    assert (out / "study.toml").read_bytes() == path.read_bytes()
    # Done: a dry run now has nothing left.
    assert St.plan_study(St.read_study(path), out).runs == ()
    # A rerun with nothing to do measures no work, and keeps the record of the run before it. It takes
    # the suite's best-known solution where that is lower than the study's copy (as after `suites improve`).
    from olistvrp.instances import best_known as bk

    table = bk.read_table(out / "best-known" / bk.TABLE)
    name = sorted(table)[0]
    shipped = table[name]
    table[name] = bk.Entry(name, shipped.cost + 10**6, "hgs", 9.0, 3, "solved", shipped.sol)
    (out / "best-known" / bk.TABLE).write_bytes(bk.table_bytes(table.values()))
    runs_before = len(read_results(out / "results.parquet")[1]["runs"])
    third = _run(args, env)
    text, _ = third.communicate(timeout=300)
    assert third.returncode == 0, text
    again = json.loads((out / St.RUN_RECORD).read_text())
    assert again["measured"]["worker_s"] == 0 and again["estimate"]["runs"] == 0
    assert again["measured"]["stages"]["best-known"]["taken_from_suite"] == 1
    assert len(read_results(out / "results.parquet")[1]["runs"]) == runs_before  # no empty invocation recorded
    suite_table = bk.read_table(suite_env / "suites" / "test-roads-8" / "best-known" / bk.TABLE)
    assert bk.read_table(out / "best-known" / bk.TABLE)[name] == suite_table[name]
    assert again["measured"]["worker_s_all_rows"] == pytest.approx(record["measured"]["worker_s"], abs=0.1)
    assert record["earlier"] == [] and again["earlier"] == [{k: v for k, v in record.items() if k != "earlier"}]


def test_an_edited_study_may_extend_a_run_but_not_change_it(suite_env):
    old = St.read_study(write_study(suite_env))
    text = STUDY.format(version="1.0", limit=3)

    def edited(new_text: str) -> St.Study:
        path = suite_env / "edited.toml"
        path.write_text(new_text)
        return St.read_study(path)

    more = edited(text.replace("budgets = [0.05, 0.1]", "budgets = [0.05, 0.1, 0.2]").replace('"current"', '"planned"'))
    assert St.extension_problem(old, more) is None
    extra_grid = edited(
        text + '\n[[grid]]\nsolvers = ["hgs"]\ninitializers = ["sweep"]\nbudgets = [0.1]\nseeds = [1]\n'
    )
    assert St.extension_problem(old, extra_grid) is None
    fewer = edited(text.replace('initializers = ["nn", "savings"]', 'initializers = ["nn"]'))
    assert "grid 1" in St.extension_problem(old, fewer)
    other_checkpoint = edited(text.replace("limit = 3", 'limit = 3\ncheckpoints = { savings = "x.pt" }'))
    assert "grid 1" in St.extension_problem(old, other_checkpoint)
    other_bks = edited(text.replace("budget_s = 0.05", "budget_s = 0.1"))
    assert "best_known" in St.extension_problem(old, other_bks)


def test_study_reproduce_reruns_into_a_fresh_folder_and_compares(suite_env, monkeypatch, capsys):
    from olistvrp.cli import main

    monkeypatch.chdir(suite_env)
    path = write_study(suite_env, limit=2)
    committed = suite_env / "docs" / "results-tiny"
    St.run_study(St.read_study(path), committed, progress=False, say=lambda _: None)
    study = St.read_study(path)
    assert St.committed_folder(study) == Path("docs/results-tiny")
    # The default folders: the committed one found by the study's name, the rerun under reports/reproduce/.
    assert main(["study", "reproduce", str(path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert out.rstrip().endswith("reproduced")
    rerun = suite_env / "reports" / "reproduce" / "tiny"
    assert (rerun / "mean_gap.csv").is_file() and (rerun / "study.toml").read_bytes() == path.read_bytes()
    # An edited study file is not what the committed folder ran: refused before any run.
    path.write_text(path.read_text().replace("budgets = [0.05, 0.1]", "budgets = [0.05, 0.2]"))
    assert main(["study", "reproduce", str(path), "--out", "reports/other"]) == 2
    assert "another version of" in capsys.readouterr().err and not (suite_env / "reports" / "other").exists()


def test_study_report_rewrites_the_report_with_the_suites_lower_solutions_and_runs_nothing(suite_env, capsys):
    from olistvrp.cli import main
    from olistvrp.instances import best_known as bk

    path = write_study(suite_env, limit=2)
    out = suite_env / "out"
    St.run_study(St.read_study(path), out, progress=False, say=lambda _: None, command="olistvrp study run x")
    rows_before = len(read_results(out / "results.parquet")[0])
    record = json.loads((out / St.RUN_RECORD).read_text())
    table = bk.read_table(out / "best-known" / bk.TABLE)
    name = sorted(table)[0]
    table[name] = bk.Entry(name, table[name].cost + 10**6, "hgs", 9.0, 3, "solved", table[name].sol)
    (out / "best-known" / bk.TABLE).write_bytes(bk.table_bytes(table.values()))
    (out / "mean_gap.csv").unlink()
    assert main(["study", "report", str(path), "--out", str(out)]) == 0
    assert "1 lower solution(s) taken" in capsys.readouterr().out
    suite_table = bk.read_table(suite_env / "suites" / "test-roads-8" / "best-known" / bk.TABLE)
    assert bk.read_table(out / "best-known" / bk.TABLE)[name] == suite_table[name]
    assert (out / "mean_gap.csv").is_file() and len(read_results(out / "results.parquet")[0]) == rows_before
    again = json.loads((out / St.RUN_RECORD).read_text())
    assert again["report_rewrites"] == [{"taken_from_suite": 1}] and again["measured"] == record["measured"]
    assert "```\nolistvrp study run x\n```" in (out / "index.md").read_text()
    # A folder another study file ran, or one without results, is refused.
    assert main(["study", "report", str(path), "--out", str(suite_env / "empty")]) == 2
    assert "no study.toml" in capsys.readouterr().err


def test_study_list_names_each_study_and_its_committed_result(capsys, monkeypatch):
    from olistvrp.cli import main

    monkeypatch.chdir(Path(__file__).resolve().parents[2])
    assert main(["study", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    headline = next(line for line in lines if line.startswith("headline-sp-roads-200 [current]"))
    assert headline.endswith("committed result: docs/results-headline-sp-roads-200")
    assert len(lines) == len(list(Path("studies").glob("*.toml")))
