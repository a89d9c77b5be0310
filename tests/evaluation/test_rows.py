"""The typed result row and its schema (olistvrp/evaluation/rows.py)."""

from __future__ import annotations

import json
from dataclasses import fields

import pytest

from olistvrp.evaluation import rows


def _row(**changes):
    """A row with its key; every other column keeps its default."""
    key = {"dataset": "d", "instance": "i", "solver": "pyvrp", "initializer": "nn", "budget_s": 1.0, "seed": 1}
    return rows.ResultRow(**{**key, **changes})


def test_the_schema_is_the_rows_fields_in_order():
    assert rows.schema().names == [f.name for f in fields(rows.ResultRow)] == list(rows.COLUMNS)
    assert {"failed", "init_reported_s", "command", "versions"} <= set(rows.COLUMNS)
    assert set(rows.KEY_COLUMNS) <= set(rows.COLUMNS) and set(rows.ADDED_COLUMNS) <= set(rows.COLUMNS)


def test_rows_become_a_table_and_mappings_must_hold_every_column():
    table = rows.rows_to_table([_row(cost=12, failed=True, command="olistvrp evaluate --dataset d")])
    (record,) = table.to_pylist()
    assert record["cost"] == 12 and record["failed"] is True and record["command"].startswith("olistvrp")
    assert rows.row_key(_row()) == rows.row_key(record)
    with pytest.raises(ValueError, match="lack columns"):
        rows.rows_to_table([{"instance": "x"}])


def test_versions_name_the_installed_packages_and_the_solver():
    record = json.loads(rows.versions("pyvrp 9"))
    assert record["solver"] == "pyvrp 9" and {"olistvrp", "python", "numpy", "pyvrp"} <= set(record)


def test_the_command_line_names_the_program_not_where_it_is_installed():
    assert rows.command_line(["/opt/venv/bin/olistvrp", "evaluate", "--dataset", "a b"]) == (
        "olistvrp evaluate --dataset 'a b'"
    )
    assert rows.command_line(["/x/olistvrp/__main__.py", "report"]) == "python -m olistvrp report"
