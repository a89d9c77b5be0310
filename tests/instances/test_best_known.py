"""The one best-known rule (`check_entry`) and the `.sol` files it writes through formats/cvrplib.py."""

from __future__ import annotations

from olistvrp.core.instance import Solution
from olistvrp.formats.cvrplib import read_cvrplib_solution, write_cvrplib_solution
from olistvrp.instances import best_known as bk
from tests.conftest import make_random_instance


def _instance():
    return make_random_instance(size=8, seed=3, capacity=50).replace(name="tiny")


def test_check_entry_needs_feasible_routes_within_the_fleet_and_the_true_cost():
    inst = _instance()
    sol = Solution(((1, 2, 3), (4, 5, 6, 7)))
    cost = sol.cost(inst)
    assert bk.check_entry(inst, sol, cost) == []
    assert bk.check_entry(inst, sol, cost + 1) == [f"states cost {cost + 1}, but its routes cost {cost} on tiny"]
    (tight,) = bk.check_entry(inst.replace(fleet=1, capacity=10_000), sol, cost)
    assert "exceed the fleet budget of 1" in tight
    (dropped,) = bk.check_entry(inst, Solution(((1, 2, 3),)), cost)
    assert dropped.startswith("not a feasible solution of tiny: customers never visited")


def test_sol_files_round_trip_through_the_one_reader_and_writer(tmp_path):
    inst = _instance()
    sol = Solution(((3, 1), (2,), (7, 6, 5, 4)))
    path = write_cvrplib_solution(tmp_path / "tiny.sol", sol, sol.cost(inst))
    assert read_cvrplib_solution(path) == (sol, sol.cost(inst))
    assert path.read_text().splitlines()[0] == "Route #1: 3 1"
