import pytest

import olistvrp
from olistvrp.formats.cvrplib import read_cvrplib_solution
from olistvrp.formats.vrplib import is_olistvrp_export

X_NAMES = ["X-n101-k25", "X-n157-k13", "X-n200-k36"]


@pytest.mark.realdata
@pytest.mark.parametrize("name", X_NAMES)
def test_x_instances_load_and_best_known_costs_match(cvrplib_dir, name):
    vrp = cvrplib_dir / f"{name}.vrp"
    if not vrp.exists():
        pytest.skip(f"{vrp} not in the shared data")
    assert not is_olistvrp_export(vrp)
    (inst,) = olistvrp.load(vrp)
    assert inst.name == name and inst.city == "cvrplib"
    solution, stated = read_cvrplib_solution(cvrplib_dir / f"{name}.sol")
    assert solution.is_feasible(inst)
    assert solution.cost(inst) == stated
    assert solution.n_routes >= inst.fleet_lower_bound


@pytest.mark.realdata
def test_folder_of_x_instances_loads_sorted(cvrplib_dir):
    names = [inst.name for inst in olistvrp.load(cvrplib_dir)]
    assert names == sorted(names) and set(X_NAMES) <= set(names)


def test_bad_solution_files_name_the_file_and_the_cause(tmp_path):
    no_cost = tmp_path / "no-cost.sol"
    no_cost.write_text("Route #1: 1 2\n")
    with pytest.raises(ValueError, match=r"no-cost\.sol: no COST"):
        read_cvrplib_solution(no_cost)
    with pytest.raises(FileNotFoundError, match=r"missing\.sol: no such CVRPLIB solution file"):
        read_cvrplib_solution(tmp_path / "missing.sol")


@pytest.mark.parametrize(
    "demand,says",
    [
        ("1 0\n2 4\n3 0\n", r"DEMAND_SECTION node 3: demand 0 is not positive"),
        ("1 0\n2 4\n3 99\n", r"DEMAND_SECTION node 3: demand 99 exceeds CAPACITY 10"),
        ("1 2\n2 4\n3 1\n", r"DEMAND_SECTION node 1 \(the depot\) must have demand 0"),
    ],
)
def test_demand_errors_name_the_file_and_its_1_based_node(tmp_path, demand, says):
    from olistvrp.formats.cvrplib import read_cvrplib

    path = tmp_path / "tiny.vrp"
    path.write_text(
        "NAME : tiny\nTYPE : CVRP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\nCAPACITY : 10\n"
        "NODE_COORD_SECTION\n1 0 0\n2 3 4\n3 6 8\nDEMAND_SECTION\n" + demand + "DEPOT_SECTION\n1\n-1\nEOF\n"
    )
    with pytest.raises(ValueError, match=r"tiny.vrp: " + says):
        read_cvrplib(path)
