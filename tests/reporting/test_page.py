"""index.md and index.html from hostile names: nothing a result holds is read as markup, every
failed row is counted, and the leaderboard ranks the starts with their intervals."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest

from olistvrp.evaluation.store import ResultStore
from olistvrp.reporting.index import md_escape, write_report
from tests.reporting.test_index import make_rows

HOSTILE = "a|b](x)`c`<script>alert(1)</script>"


@pytest.fixture(scope="module")
def hostile_report(tmp_path_factory):
    root = tmp_path_factory.mktemp("hostile")
    rows, meta = make_rows(np.random.default_rng(3))
    rows = [r for r in rows if r["dataset"] == "sp" and r["tags"] == "{}" and r["size"] == 21]
    for row in rows:
        row["dataset"] = HOSTILE
        row["instance"] = row["instance"] + "|x"
    failed = dict(
        rows[0],
        initializer="nn",
        budget_s=9.0,
        feasible=False,
        cost=None,
        routes=None,
        trace="[]",
        errors=json.dumps(["initializer 'nn' failed: RuntimeError: boom"]),
    )
    if "failed" in failed:
        failed["failed"] = True
    rows.append(failed)
    store = ResultStore(root / "r.parquet")
    store.append(rows, "x")
    store.save_meta({"instances": {}})
    store.compact()
    out = root / "out"
    write_report(root / "r.parquet", out, say=lambda m: None)
    return out


def test_markdown_escapes_every_name(hostile_report):
    text = (hostile_report / "index.md").read_text()
    assert HOSTILE not in text and md_escape(HOSTILE) in text
    # Every table keeps its columns: each `|` of a name is escaped, so every row splits like its header.
    tables, current = [], []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            current.append(len(re.findall(r"(?<!\\)\|", line)))
        elif current:
            tables.append(current)
            current = []
    assert len(tables) > 5 and all(len(set(t)) == 1 for t in tables)
    assert "](x)" not in text.replace("\\](x)", "").replace("\\]\\(x\\)", "")
    assert "<script>" not in text


def test_html_escapes_every_name_and_holds_its_parts(hostile_report):
    page = (hostile_report / "index.html").read_text()
    assert page.count("<script>") == 1 and "alert(1)</script>" not in page  # only the page's own sorting script
    assert "a|b](x)`c`&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert 'id="leaderboard"' in page and 'id="run-summary"' in page and 'id="machine"' in page
    assert not re.search(r'(src|href)="(https?:|//)', page)  # self-contained: nothing loaded from elsewhere
    assert page.count('<table class="sortable"') >= 5 and "<svg" in page
    assert '<a href="leaderboard.csv">leaderboard.csv</a>' in page and "[leaderboard.csv]" not in page
    assert page.count("<h1>") == 1 and "<p>Regenerated from " in page and "<code>olistvrp report</code>" in page


def test_the_summary_counts_failed_initializer_rows(hostile_report):
    summary = (hostile_report / "index.md").read_text().split("## Machine")[0]
    assert "| failed rows (a run raised, died or hung) | 1 (1 of an initializer) |" in summary


def test_the_leaderboard_ranks_each_solvers_starts(hostile_report):
    board = pd.read_csv(hostile_report / "leaderboard.csv")
    pyvrp = board[board["solver"] == "pyvrp"].sort_values("rank")
    assert list(pyvrp["rank"]) == [1, 2, 3, 4]
    assert pyvrp["pi"].is_monotonic_increasing and pyvrp.iloc[0]["start"] == "earli"
    own = pyvrp.set_index("start")
    assert own.loc["earli", "wins"] > own.loc["earli", "losses"] and np.isnan(own.loc["none", "win_ratio"])
    assert {"fallbacks", "overruns", "gap@0.5", "gap_lo@0.5", "gap_hi@2"} <= set(board.columns)
    text = (hostile_report / "index.md").read_text()
    assert "## Leaderboard" in text and "| rank | start | primal integral (2 s) |" in text
