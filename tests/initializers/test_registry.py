from __future__ import annotations

import pytest

from olistvrp import initializers
from olistvrp.core.instance import Solution
from olistvrp.initializers import (
    InitResult,
    available_initializers,
    get_initializer,
    initializer_order,
    initializer_status,
    make_result,
    parse_initializer_names,
    unavailable_initializers,
    verify_result,
)
from tests.initializers._instances import random_instance


def run_initializer(name, instance, n_solutions, seed, time_cap_s=None):
    """The registered callable, its promise checked (what the harness does before gating)."""
    result = get_initializer(name)(instance, n_solutions, seed, time_cap_s)
    verify_result(instance, result)
    return result


def test_registry_names():
    assert list(initializers.REGISTRY) == [
        *("random", "nn", "tnt", "qbl", "earli", "savings", "sweep", "portfolio", "heat-savings", "deepaco")
    ]
    assert {"random", "nn", "tnt", "qbl", "savings", "sweep"} <= set(available_initializers())


def test_unavailable_ones_are_listed_with_the_import_error(monkeypatch):
    monkeypatch.setitem(initializers.REGISTRY, "ghost", "olistvrp.initializers.no_such_module:init")
    reasons = unavailable_initializers()
    assert "ghost" in reasons and "ModuleNotFoundError" in reasons["ghost"]
    assert "ghost" not in available_initializers()
    assert initializer_status()["nn"] is None
    with pytest.raises(ValueError, match="ghost.*unavailable.*no_such_module"):
        get_initializer("ghost")
    with pytest.raises(ValueError, match="ghost.*unavailable"):
        parse_initializer_names("nn,ghost")


def test_earli_is_available_or_says_why():
    status = initializer_status()["earli"]
    assert status is None or "olistvrp.models.earli.infer" in status


def test_unknown_and_repeated_names():
    with pytest.raises(ValueError, match="unknown initializer 'lhs'; registered: random, nn"):
        get_initializer("lhs")
    with pytest.raises(ValueError, match="named twice"):
        parse_initializer_names("nn,nn")
    with pytest.raises(ValueError, match="no initializer"):
        parse_initializer_names(" , ")
    assert parse_initializer_names("random, nn,tnt") == ("random", "nn", "tnt")


@pytest.mark.parametrize("name", ["random", "nn", "tnt", "qbl"])
def test_every_baseline_through_the_registry(name):
    instance = random_instance(40, 30, 7, fleet_slack=1)
    result = run_initializer(name, instance, 4, seed=3, time_cap_s=5.0)
    assert result.name == name
    again = run_initializer(name, instance, 4, seed=3, time_cap_s=5.0)
    assert again.solutions == result.solutions


def test_the_results_order_is_the_registry_order():
    assert initializer_order(["zeta", "none", "earli", "nn", "random", "alpha", "nn"]) == [
        "random",
        "nn",
        "earli",
        "alpha",
        "zeta",
        "none",
    ]


def test_verify_catches_broken_results():
    instance = random_instance(6, 10, 0)
    missing = Solution(((1, 2),))
    with pytest.raises(ValueError, match="infeasible: customers never visited"):
        verify_result(instance, InitResult("bad", (missing,), 0.0, (True,)))
    one_each = Solution(tuple((c,) for c in range(1, 6)))
    lie = InitResult("liar", (one_each,), 0.0, (not one_each.n_routes <= instance.fleet,))
    with pytest.raises(ValueError, match="meets_fleet"):
        verify_result(instance, lie)
    verify_result(instance, make_result("ok", instance, (one_each,), 0.0))


def test_result_validates_its_fields():
    with pytest.raises(ValueError, match="meets_fleet flags"):
        InitResult("x", (Solution(((1,),)),), 0.0, ())
    with pytest.raises(ValueError, match="negative wall_s"):
        InitResult("x", (), -1.0, ())
    with pytest.raises(ValueError, match="wall_s must be a finite number"):
        InitResult("x", (), float("nan"), ())


@pytest.mark.realdata
@pytest.mark.parametrize("stem", ["X-n101-k25", "X-n200-k36"])
def test_baselines_on_cvrplib_never_beat_the_best_known(cvrplib_dir, stem):
    from olistvrp.formats.cvrplib import read_cvrplib, read_cvrplib_solution
    from olistvrp.initializers.gating import gate

    instance = read_cvrplib(cvrplib_dir / f"{stem}.vrp")
    _, best_known = read_cvrplib_solution(cvrplib_dir / f"{stem}.sol")
    k_min = int(stem.rsplit("-k", 1)[1])
    # Hold the budget to the published minimal fleet, as the paper's gating does.
    tight = instance.replace(fleet=k_min)
    for name in ("nn", "tnt", "qbl"):
        result = run_initializer(name, tight, 8, seed=0)
        assert len(result.solutions) == 8
        costs = [s.cost(tight) for s in result.solutions]
        assert min(costs) >= best_known, (name, min(costs), best_known)
        assert all(s.n_routes >= k_min for s in result.solutions)
        gated = gate(tight, result)
        assert all(s.n_routes <= k_min for s in gated.solutions)
        assert (gated.fallback is None) == any(result.meets_fleet)


def test_baselines_on_the_synthetic_set():
    from olistvrp.instances.synthetic import generate

    for instance in generate(500, 1, seed=11) + generate(100, 1, seed=12):
        for name in ("nn", "tnt", "qbl"):
            result = run_initializer(name, instance, 8, seed=1)
            assert len(result.solutions) == 8
            assert all(s.n_routes >= instance.fleet_lower_bound for s in result.solutions)
