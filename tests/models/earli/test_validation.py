"""The training's validation references are solved through olistvrp.solvers.solve (verified, recomputed)."""

from __future__ import annotations

import json

import pytest

from olistvrp.models.earli import train


def test_references_are_verified_solves_and_are_cached(tmp_path):
    val = train.validation_set(train.make_source("synthetic"), 10, 2, 0.1, tmp_path, log=lambda m: None)
    (cache,) = tmp_path.glob("val-*.json")
    record = json.loads(cache.read_text())
    assert record["solver"].startswith("pyvrp ") and record["solver"].endswith("through olistvrp.solvers.solve")
    assert val.reference.tolist() == [float(c) for c in record["costs"]] and len(record["costs"]) == 2


def test_a_reference_run_that_fails_verification_stops_validation(tmp_path, monkeypatch):
    from olistvrp.solvers import SOLVERS

    monkeypatch.setitem(SOLVERS, "pyvrp", "tests.solvers._planted:infeasible_with_a_cheap_trace")
    with pytest.raises(RuntimeError, match="no verified feasible solution"):
        train.validation_set(train.make_source("synthetic"), 10, 2, 0.1, tmp_path, log=lambda m: None)
    assert not list(tmp_path.glob("val-*.json"))  # nothing unverified is cached
