import pytest

from olistvrp.initializers import fits_solver, get_initializer, make_starts, verify_result
from olistvrp.initializers.portfolio import portfolio_initializer, split
from olistvrp.initializers.savings import savings_initializer
from olistvrp.models.earli.checkpoint import save_checkpoint
from tests.conftest import make_random_instance
from tests.models.earli.conftest import tiny_policy


@pytest.fixture
def checkpoint(tmp_path):
    return save_checkpoint(tmp_path / "tiny.pt", tiny_policy(seed=1), {"kind": "synthetic", "size": 20})


def test_split_gives_savings_the_odd_start():
    assert [split(n) for n in (0, 1, 7, 8)] == [(0, 0), (1, 0), (4, 3), (4, 4)]


def test_half_savings_half_model_both_charged(checkpoint):
    inst = make_random_instance(25, seed=2, capacity=40).replace(fleet=24)
    res = portfolio_initializer(inst, 8, seed=3, checkpoint=checkpoint, start_use="population")
    verify_result(inst, res)
    n_savings, n_model = res.extra["savings"]["n"], res.extra["earli"]["n"]
    assert res.name == "portfolio" and res.fallback is None and res.n_solutions == n_savings + n_model
    assert n_model == 4 and 1 <= n_savings <= 4  # savings keeps distinct solutions only
    assert res.wall_s >= res.extra["savings"]["wall_s"] + res.extra["earli"]["wall_s"]
    assert res.extra["checkpoint_sha256"]  # recorded in the result row like earli's
    # The savings half is savings' own first solutions, unchanged.
    alone = savings_initializer(inst, 4, seed=3)
    assert [s.routes for s in res.solutions[:n_savings]] == [s.routes for s in alone.solutions]


def test_the_gate_hands_a_one_start_solver_the_best_of_both(checkpoint):
    inst = make_random_instance(25, seed=5, capacity=40).replace(fleet=24)
    starts = make_starts(inst, "portfolio", 8, 0, options={"checkpoint": str(checkpoint), "start_use": "best"})
    costs = [s.cost(inst) for s in starts.solutions]
    assert costs == sorted(costs) and len(costs) == starts.n_candidates
    assert costs[0] == min(starts.extra["savings"]["best_cost"], starts.extra["earli"]["best_cost"])


def test_registered_and_fitted_to_the_solver():
    assert get_initializer("portfolio") is portfolio_initializer
    assert fits_solver("portfolio")
