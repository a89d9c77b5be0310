import numpy as np
import pytest
import vrplib

import olistvrp
from olistvrp.core.instance import instance_differences
from olistvrp.formats.vrplib import is_olistvrp_export, read_vrplib, write_vrplib, write_vrplib_folder
from olistvrp.instances import synthetic
from tests.conftest import make_random_instance


def test_round_trip_asymmetric_with_lat_lng(tmp_path):
    inst = make_random_instance(15, asymmetric=True).replace(
        name="sao-paulo-test-n15-0003",
        city="sao-paulo",
        cost_unit="s",
        seed=4,
        lat=np.linspace(-23.6, -23.5, 15),
        lng=np.linspace(-46.7, -46.6, 15),
        provenance={"customer_ids": ["EOF", "x_SECTION: y", "123"], "depot_id": "0042", "fleet_method": "milp"},
    )
    assert not np.array_equal(inst.cost, inst.cost.T)
    path = write_vrplib(tmp_path / "a.vrp", inst)
    assert is_olistvrp_export(path)
    back = read_vrplib(path)
    assert instance_differences(inst, back) == []
    # Other tools see a plain explicit-matrix CVRP with the fleet as VEHICLES.
    plain = vrplib.read_instance(path)
    assert plain["edge_weight_type"] == "EXPLICIT" and plain["edge_weight_format"] == "FULL_MATRIX"
    assert plain["vehicles"] == inst.fleet and plain["capacity"] == inst.capacity
    np.testing.assert_array_equal(plain["edge_weight"], inst.cost)


def test_folder_export_loads_through_olistvrp_load(tmp_path):
    insts = synthetic.generate(25, 3, seed=2)
    write_vrplib_folder(tmp_path, insts)
    assert olistvrp.load(tmp_path) == insts


def test_same_instance_gives_identical_text(tmp_path):
    inst = synthetic.generate(20, 1, seed=2)[0]
    a = write_vrplib(tmp_path / "a.vrp", inst).read_bytes()
    b = write_vrplib(tmp_path / "b.vrp", inst).read_bytes()
    assert a == b


def test_truncated_export_fails_with_file_name(tmp_path):
    path = write_vrplib(tmp_path / "a.vrp", make_random_instance(6))
    text = path.read_text().replace("OLISTVRP_SPLIT", "OTHER_KEY")
    path.write_text(text)
    with pytest.raises(ValueError, match=r"a.vrp: missing OLISTVRP_SPLIT"):
        read_vrplib(path)
