import numpy as np
import pytest

from olistvrp.core.instance import Solution, check_solution, solution_cost
from tests.conftest import make_random_instance


def test_cost_is_asymmetric_matrix_sum():
    inst = make_random_instance(6)
    sol = Solution(((1, 2), (3, 4, 5)))
    c = inst.cost
    expected = c[0, 1] + c[1, 2] + c[2, 0] + c[0, 3] + c[3, 4] + c[4, 5] + c[5, 0]
    assert sol.cost(inst) == expected
    reversed_sol = Solution(((2, 1), (5, 4, 3)))
    assert reversed_sol.cost(inst) != expected  # asymmetric


def test_check_solution_finds_each_problem():
    inst = make_random_instance(6, capacity=50)
    assert check_solution(inst, Solution(((1, 2), (3, 4, 5)))) == []
    problems = check_solution(inst, Solution(((1, 2, 2), (3, 4))))
    assert any("never visited: [5]" in p for p in problems)
    assert any("more than once: [2]" in p for p in problems)
    assert any("invalid node 9" in p for p in check_solution(inst, Solution(((1, 2, 3, 4, 5, 9),))))
    heavy = inst.replace(capacity=int(inst.demand.max()), fleet=5)
    assert any("capacity" in p for p in check_solution(heavy, Solution(((1, 2, 3, 4, 5),))))
    one = inst.replace(fleet=1)
    assert any("fleet budget" in p for p in check_solution(one, Solution(((1,), (2, 3, 4, 5)))))


def test_instance_validation_messages():
    inst = make_random_instance(5)
    with pytest.raises(ValueError, match="impossible demand: node"):
        inst.replace(capacity=1)
    bad = inst.demand.copy()
    bad[0] = 3
    with pytest.raises(ValueError, match="depot"):
        inst.replace(demand=bad)
    with pytest.raises(ValueError, match="square"):
        inst.replace(cost=np.zeros((5, 4)))


def test_instance_is_frozen_and_comparable():
    inst = make_random_instance(5)
    with pytest.raises(ValueError):
        inst.cost[0, 1] = 7  # read-only array
    assert inst == make_random_instance(5)
    assert inst != make_random_instance(5, seed=1)
    assert solution_cost(inst, [[1, 2, 3, 4]]) == Solution.from_giant_tour([0, 1, 2, 3, 4, 0]).cost(inst)


def test_a_stored_fleet_below_the_demand_bound_is_refused_on_load(tmp_path):
    import dataclasses

    import olistvrp
    from olistvrp.formats.native import write_native
    from olistvrp.formats.vrplib import write_vrplib
    from tests.conftest import make_random_instance

    inst = make_random_instance(10, 3)
    lower = inst.fleet_lower_bound
    short = dataclasses.replace(inst, fleet=lower - 1)  # code may build one on purpose
    assert short.fleet == lower - 1 and inst.check_fleet() is inst
    write_native(tmp_path, [short])
    write_vrplib(tmp_path / "short.vrp", short)
    says = rf"fleet {lower - 1} is below ceil\(sum of demands / capacity\) = {lower}"
    with pytest.raises(ValueError, match=r"instances-test-n10.npz: instance row 0 .*" + says):
        olistvrp.load(tmp_path / "instances-test-n10.npz")
    with pytest.raises(ValueError, match=r"short.vrp: " + says):
        olistvrp.load(tmp_path / "short.vrp")


def test_an_instance_pickles_as_it_is_with_its_provenance_read_only():
    import pickle

    from tests.conftest import make_random_instance

    inst = make_random_instance(9, seed=4).replace(provenance={"dataset_id": "x@1", "customer_ids": [3, 1]})
    again = pickle.loads(pickle.dumps(inst))
    assert again == inst and again.provenance == {"dataset_id": "x@1", "customer_ids": [3, 1]}
    with pytest.raises(TypeError):
        again.provenance["dataset_id"] = "changed"  # still the read-only view
    assert not again.cost.flags.writeable
