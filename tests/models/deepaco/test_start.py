import pytest

from olistvrp.initializers import get_initializer, make_starts, verify_result
from olistvrp.models.deepaco.start import deepaco_initializer
from tests.conftest import make_random_instance


@pytest.fixture(scope="module")
def inst():
    return make_random_instance(30, seed=7, capacity=40).replace(fleet=8)


def test_starts_are_distinct_within_the_fleet_cheapest_first(inst):
    res = deepaco_initializer(inst, 6, seed=1)
    verify_result(inst, res)
    assert res.fallback is None and 1 <= res.n_solutions <= 6 and all(res.meets_fleet)
    costs = [s.cost(inst) for s in res.solutions]
    assert costs == sorted(costs) and len({s.routes for s in res.solutions}) == len(costs)
    assert res.extra["ants"] == 6 and res.extra["checkpoint_name"].endswith(".pt")
    assert 0 < res.extra["heatmap_s"] <= res.wall_s
    assert [s.routes for s in deepaco_initializer(inst, 6, seed=1).solutions] == [s.routes for s in res.solutions]


def test_the_time_cap_stops_the_ants_after_the_first(inst):
    assert deepaco_initializer(inst, 6, seed=1, time_cap_s=1e-9).extra["ants"] == 1


def test_through_the_harness_as_a_registered_start(inst):
    assert get_initializer("deepaco") is deepaco_initializer
    starts = make_starts(inst, "deepaco", 4, 0)
    assert starts.n_candidates >= 1 and starts.init_s > 0


def test_a_missing_checkpoint_is_named(inst, tmp_path):
    with pytest.raises(FileNotFoundError, match="nothere.pt: DeepACO checkpoint not found"):
        deepaco_initializer(inst, 2, checkpoint=tmp_path / "nothere.pt")
