from __future__ import annotations

import numpy as np

from olistvrp.core.instance import Instance, Solution
from olistvrp.initializers import make_result
from olistvrp.initializers.gating import gate
from olistvrp.initializers.nearest import nearest_neighbour


def tight_instance(fleet: int) -> Instance:
    """Demands 6,5,5,4 with capacity 10: two routes suffice ({1,4},{2,3}) but the
    greedy nearest neighbour goes 0->2->4 and ends with three routes."""
    cost = np.full((5, 5), 50)
    np.fill_diagonal(cost, 0)
    cost[0, 2] = 1  # nearest from the depot: customer 2 (demand 5)
    cost[2, 4] = 2  # then 4 (demand 4): load 9, nothing else fits
    cost[0, 1] = 3  # next route: 1 (demand 6); 3 (demand 5) does not fit the 4 left
    return Instance("tight", cost, [0, 6, 5, 5, 4], capacity=10, fleet=fleet, x=np.zeros(5), y=np.zeros(5))


TWO = Solution(((1, 4), (2, 3)))
TWO_B = Solution(((4, 1), (3, 2)))
THREE = Solution(((1,), (2, 3), (4,)))
FOUR = Solution(((1,), (2,), (3,), (4,)))


def test_the_fixture_is_what_it_claims():
    inst = tight_instance(2)
    assert nearest_neighbour(inst).n_routes == 3
    assert TWO.cost(inst) != TWO_B.cost(inst)


def test_all_meet_kept_sorted_by_cost():
    inst = tight_instance(4)
    result = make_result("x", inst, (TWO, FOUR, THREE, TWO_B), 0.5)
    gated = gate(inst, result)
    costs = [s.cost(inst) for s in (TWO, FOUR, THREE, TWO_B)]
    assert gated.fallback is None
    assert sorted(costs) == [s.cost(inst) for s in gated.solutions]
    assert set(gated.solutions) == {TWO, FOUR, THREE, TWO_B}
    assert gated.meets_fleet == (True,) * 4 and gated.wall_s == 0.5
    assert gated.extra["gate"]["kept"] == 4


def test_only_those_within_the_budget_are_kept():
    inst = tight_instance(2)
    gated = gate(inst, make_result("x", inst, (FOUR, TWO_B, THREE, TWO), 0.1))
    assert set(gated.solutions) == {TWO, TWO_B} and gated.fallback is None
    assert [s.cost(inst) for s in gated.solutions] == sorted(s.cost(inst) for s in (TWO, TWO_B))


def test_none_meet_but_nearest_neighbour_does():
    inst = tight_instance(3)
    gated = gate(inst, make_result("earli", inst, (FOUR,), 0.25))
    assert gated.solutions == (nearest_neighbour(inst),)
    assert gated.fallback.startswith("nn: none of the 1 earli solutions keeps within the fleet budget of 3")
    assert gated.wall_s > 0.25  # the fallback's time is charged
    assert gated.extra["gate"]["nn_routes"] == 3


def test_nothing_meets_the_budget():
    inst = tight_instance(2)
    gated = gate(inst, make_result("earli", inst, (THREE, FOUR), 0.25, extra={"model": "m"}))
    assert gated.solutions == () and gated.meets_fleet == ()
    assert gated.fallback.startswith("none (solver's own start)")
    assert "nearest neighbour uses 3 routes" in gated.fallback
    assert gated.extra["model"] == "m" and gated.extra["gate"]["candidate_routes"] == [3, 4]


def test_no_candidates_at_all():
    inst = tight_instance(3)
    gated = gate(inst, make_result("earli", inst, (), 0.0))
    assert gated.fallback.startswith("nn: earli gave no candidate solutions")


def test_an_earlier_fallback_stays_visible():
    inst = tight_instance(2)
    result = make_result("earli", inst, (FOUR,), 0.0, fallback="cpu: no GPU")
    gated = gate(inst, result)
    assert gated.fallback.startswith("cpu: no GPU; then none")
