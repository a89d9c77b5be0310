from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from olistvrp.core.instance import Instance, check_solution
from olistvrp.initializers import savings_kernel, verify_result
from olistvrp.initializers.savings import (
    clarke_wright,
    parallel_savings,
    savings_initializer,
    savings_matrix,
    savings_population,
)
from tests.initializers._instances import instances, random_instance


def literal_savings(s: np.ndarray, demand, capacity: int) -> list[list[int]]:
    """The parallel rule written out: every positive pair by decreasing saving, routes as lists."""
    m = s.shape[0]
    pairs = sorted((-s[a, b], a + 1, b + 1) for a in range(m) for b in range(m) if a != b and s[a, b] > 0)
    routes = {c: [c] for c in range(1, m + 1)}  # keyed by first customer
    for _, i, j in pairs:
        ri = next((r for r in routes.values() if r[-1] == i), None)
        rj = routes.get(j)
        if ri is None or rj is None or ri is rj:
            continue
        if sum(demand[c] for c in ri) + sum(demand[c] for c in rj) > capacity:
            continue
        ri.extend(rj)
        del routes[j]
    return sorted(routes.values())


@settings(max_examples=60, deadline=None)
@given(instances(), st.sampled_from([1.0, 0.7, 1.3]), st.integers(1, 50))
def test_join_matches_the_literal_rule_in_any_round_size(instance, lam, block):
    s = savings_matrix(instance.cost, lam)
    solution = parallel_savings(s, instance.demand, instance.capacity, block=block)
    assert check_solution(instance, solution, respect_fleet=False) == []
    assert sorted(list(r) for r in solution.routes) == literal_savings(s, instance.demand, instance.capacity)


def test_savings_follow_the_driving_direction():
    # Going 1 -> 2 is cheap, 2 -> 1 dear: the joined route must be (1, 2), and the transpose gives (2, 1).
    cost = np.array([[0, 10, 10], [10, 0, 1], [10, 50, 0]])
    instance = Instance("dir", cost, [0, 1, 1], capacity=2, fleet=1, x=np.zeros(3), y=np.zeros(3))
    assert clarke_wright(instance).routes == ((1, 2),)
    assert clarke_wright(instance.replace(cost=cost.T.copy())).routes == ((2, 1),)
    # No positive saving, no join.
    far = Instance(
        "far", [[0, 1, 1], [1, 0, 5], [1, 5, 0]], [0, 1, 1], capacity=2, fleet=2, x=np.zeros(3), y=np.zeros(3)
    )
    assert clarke_wright(far).n_routes == 2


def test_noise_needs_an_rng():
    with pytest.raises(ValueError, match="explicit rng"):
        clarke_wright(random_instance(10, 20, 0), noise=0.1)


@settings(max_examples=30, deadline=None)
@given(instances(min_size=2, max_size=30), st.integers(0, 8), st.integers(0, 1000))
def test_initializer_result(instance, n, seed):
    result = savings_initializer(instance, n, seed, None)
    verify_result(instance, result)  # capacity-feasible, true fleet flags
    again = savings_initializer(instance, n, seed, None)
    assert again.solutions == result.solutions and again.extra == result.extra  # deterministic in the seed
    assert result.name == "savings" and result.fallback is None
    assert len({s.routes for s in result.solutions}) == len(result.solutions) <= n
    extra = result.extra
    if n:
        plain = clarke_wright(instance)
        assert extra["routes_before_repair"][0] == plain.n_routes
        if plain.n_routes <= instance.fleet:
            assert result.solutions[0] == plain
        assert extra["repair_needed"] == sum(r > instance.fleet for r in extra["routes_before_repair"])
        assert extra["repair_succeeded"] <= extra["repair_needed"]
        assert len(result.solutions) + extra["duplicates_dropped"] == n
    # A candidate is over the budget only where a repair was needed and failed.
    failed = extra.get("repair_needed", 0) - extra.get("repair_succeeded", 0)
    assert sum(not m for m in result.meets_fleet) <= failed


def test_bad_arguments():
    instance = random_instance(10, 20, 0)
    with pytest.raises(ValueError, match="savings: n_solutions"):
        savings_initializer(instance, -1, 0)
    with pytest.raises(ValueError, match="savings: time_cap_s"):
        savings_initializer(instance, 2, 0, 0.0)


@pytest.mark.parametrize("seed", [0, 1])
def test_default_rounds_match_the_literal_rule_on_a_larger_instance(seed):
    # 150 customers: several rounds of 8 (N - 1) pairs each, with the numpy filter between them.
    instance = random_instance(151, 40, seed, max_cost=10_000)
    s = savings_matrix(instance.cost)
    solution = parallel_savings(s, instance.demand, instance.capacity)
    assert sorted(list(r) for r in solution.routes) == literal_savings(s, instance.demand, instance.capacity)


# The compiled kernel against the Python reference (kept in the module) and the literal rule.


@settings(max_examples=60, deadline=None)
@given(instances(), st.sampled_from([1.0, 0.7, 1.3]), st.integers(1, 400))
def test_kernel_join_matches_the_literal_rule_for_any_first_level(instance, lam, first):
    s = savings_matrix(instance.cost, lam)
    succ, pred = savings_kernel.join(s, instance.demand, instance.capacity, first=first)
    solution = parallel_savings(s, instance.demand, instance.capacity)
    routes = []
    for start in range(1, instance.size):
        if not pred[start]:
            route, node = [start], int(succ[start])
            while node:
                route.append(node)
                node = int(succ[node])
            routes.append(route)
    assert sorted(routes) == sorted(list(r) for r in solution.routes)
    assert sorted(routes) == literal_savings(s, instance.demand, instance.capacity)


@settings(max_examples=60, deadline=None)
@given(instances(), st.floats(0.5, 1.5), st.sampled_from([0.0, 0.002, 0.5]), st.integers(0, 2**32 - 1))
def test_kernel_construction_is_the_reference_construction(instance, lam, noise, seed):
    # Same savings values bit for bit (the kernel computes them itself), same noise draw, same routes.
    kernel = clarke_wright(instance, lam, noise, np.random.default_rng(seed))
    reference = clarke_wright(instance, lam, noise, np.random.default_rng(seed), reference=True)
    assert kernel == reference


@pytest.mark.parametrize("size", [200, 500])
def test_kernel_population_is_the_reference_population_on_synthetic_instances(size):
    from olistvrp.instances.synthetic import generate

    instance = generate(size, 1, size + 3)[0]
    kernel, kernel_info = savings_population(instance, 8, 5)
    reference, reference_info = savings_population(instance, 8, 5, reference=True)
    assert kernel == reference and kernel_info == reference_info


def test_ties_keep_the_row_major_order_in_the_kernel():
    # Every saving equal: the first pair (1, 2) joins first, then (1, 3)? no: 1 has a successor; (2, 3) does.
    cost = np.full((4, 4), 10)
    np.fill_diagonal(cost, 0)
    instance = Instance("ties", cost, [0, 1, 1, 1], capacity=3, fleet=1, x=np.zeros(4), y=np.zeros(4))
    assert clarke_wright(instance).routes == clarke_wright(instance, reference=True).routes == ((1, 2, 3),)


def test_warm_kernel_reports_no_compile_time(capsys):
    savings_kernel.warm_up()
    assert savings_kernel.compiled() and savings_kernel.warm_up() == 0.0
    savings_initializer(random_instance(30, 20, 1), 4, 0)
    assert "compiling" not in capsys.readouterr().err


def test_kernel_refuses_a_bad_noise_draw():
    instance = random_instance(10, 20, 0)
    with pytest.raises(ValueError, match="noise draw must have shape"):
        savings_kernel.construct(instance.cost, 1.0, 0.1, np.zeros((3, 3)), instance.demand, instance.capacity)
