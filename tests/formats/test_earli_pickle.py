import pickle

import numpy as np
import pytest

import olistvrp
from olistvrp.core.instance import instance_differences
from olistvrp.formats.earli_pickle import read_pickle, write_pickle
from olistvrp.instances import synthetic


def test_round_trip_keeps_what_the_format_holds(tmp_path):
    insts = synthetic.generate(30, 4, seed=5)
    path = write_pickle(tmp_path / "test.pkl", insts)
    payload = pickle.loads(path.read_bytes())
    assert sorted(payload) == ["capacities", "demands", "distance_matrix", "positions"]
    assert payload["positions"].shape == (4, 30, 2) and payload["distance_matrix"].shape == (4, 30, 30)
    back = olistvrp.load(path)
    for a, b in zip(insts, back, strict=False):
        # name, city, split, cost unit, seed and provenance are not in the format.
        assert set(instance_differences(a, b)) <= {"name", "city", "split", "cost_unit", "seed", "provenance"}
        assert b.fleet == a.fleet  # rebuilt with the same rule
        assert "rebuilt_on_read" in b.provenance and b.provenance["fleet_method"]


def test_float_costs_are_rounded_and_said_so(tmp_path):
    insts = synthetic.generate(10, 2, seed=5)
    path = write_pickle(tmp_path / "f.pkl", insts)
    payload = pickle.loads(path.read_bytes())
    payload["distance_matrix"] = payload["distance_matrix"] + 0.25
    path.write_bytes(pickle.dumps(payload))
    back = read_pickle(path)
    np.testing.assert_array_equal(back[0].cost, insts[0].cost)
    assert "rounded" in back[0].provenance["cost_rounding"]


class _Evil:
    def __reduce__(self):
        return (print, ("pwned",))


def test_refuses_code_and_bad_shapes(tmp_path):
    evil = tmp_path / "evil.pkl"
    evil.write_bytes(pickle.dumps({"positions": _Evil()}))
    with pytest.raises(ValueError, match="refusing to load builtins.print"):
        read_pickle(evil)
    bad = tmp_path / "bad.pkl"
    bad.write_bytes(
        pickle.dumps(
            {
                "positions": np.zeros((2, 5, 2)),
                "distance_matrix": np.zeros((2, 5, 4)),
                "demands": np.zeros((2, 5)),
                "capacities": np.ones(2),
            }
        )
    )
    with pytest.raises(ValueError, match=r"distance_matrix has shape \(2, 5, 4\), expected \(2, 5, 5\)"):
        read_pickle(bad)
    with pytest.raises(ValueError, match="missing key"):
        (tmp_path / "m.pkl").write_bytes(pickle.dumps({"positions": np.zeros((1, 2, 2))}))
        read_pickle(tmp_path / "m.pkl")


def test_folder_of_pickles_loads_sorted(tmp_path):
    write_pickle(tmp_path / "b.pkl", synthetic.generate(12, 2, seed=1))
    write_pickle(tmp_path / "a.pkl", synthetic.generate(10, 1, seed=1))
    assert [i.name for i in olistvrp.load(tmp_path)] == ["a-0000", "b-0000", "b-0001"]
