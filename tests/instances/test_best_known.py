"""The one best-known rule (`check_entry`) and the `.sol` files it writes through formats/cvrplib.py."""

from __future__ import annotations

import pytest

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


def test_merge_lower_takes_only_lower_entries_with_their_solutions(tmp_path):
    instance = _instance()
    solution = Solution(((1, 2, 3), (4, 5, 6, 7)))
    cost = solution.cost(instance)
    theirs, ours = tmp_path / "suite", tmp_path / "study"
    theirs.mkdir()
    write_cvrplib_solution(theirs / "a.sol", solution, cost)
    (theirs / bk.RUNS).write_text("name,solver,budget_s,seed,cost,improved\n")
    table = {
        "a": bk.Entry("a", cost, "hgs", 5.0, 0, "study", "a.sol"),
        "b": bk.Entry("b", 100, "published", 0.0, 0, "published", ""),
    }
    (theirs / bk.TABLE).write_bytes(bk.table_bytes(table.values()))
    # First into an empty folder: everything, with the other files.
    assert bk.merge_lower(theirs, ours) == ["a", "b"]
    assert (ours / bk.RUNS).exists() and read_cvrplib_solution(ours / "a.sol")[1] == cost
    # The study holds a lower cost for b: it stays; a lower one for a in the suite comes in.
    mine = bk.read_table(ours / bk.TABLE)
    mine["b"] = bk.Entry("b", 90, "hgs", 5.0, 1, "solved", "")
    (ours / bk.TABLE).write_bytes(bk.table_bytes(mine.values()))
    assert bk.merge_lower(theirs, ours) == []
    table["a"] = bk.Entry("a", cost - 1, "hgs", 5.0, 2, "study", "a.sol")
    (theirs / bk.TABLE).write_bytes(bk.table_bytes(table.values()))
    assert bk.merge_lower(theirs, ours) == ["a"]
    merged = bk.read_table(ours / bk.TABLE)
    assert merged["a"].cost == cost - 1 and merged["b"].cost == 90


def test_import_found_checks_each_solution_and_keeps_the_lowest(tmp_path):
    instance = _instance()
    singles = Solution(((1, 2, 3), (4, 5, 6, 7)))
    cost = singles.cost(instance)
    said = []

    def found(c: int, solution: Solution = singles, study: str = "s") -> bk.Found:
        return bk.Found(instance.name, c, solution, "hgs", "savings", 5.0, 1, study)

    # A stated cost that is not the routes' is rejected, and named.
    assert bk.import_found([instance], tmp_path, [found(cost - 5)], say=said.append) == []
    assert "rejected" in said[0] and f"states cost {cost - 5}" in said[0]
    entered = bk.import_found([instance], tmp_path, [found(cost, study="a"), found(cost + 3, study="b")])
    assert [f.study for f in entered] == ["a"]
    assert bk.read_table(tmp_path / bk.TABLE)[instance.name].source == "study"
    assert [r["study"] for r in bk.imported_in_use(tmp_path)] == ["a"]
    # Not lower than the table: nothing entered, nothing written.
    assert bk.import_found([instance], tmp_path, [found(cost, study="c")]) == []
    with pytest.raises(ValueError, match="is not one of the 1 instances given"):
        bk.import_found([instance], tmp_path, [bk.Found("other", 1, singles, "hgs", "nn", 1.0, 1, "s")])
