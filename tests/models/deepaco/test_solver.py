from __future__ import annotations

import time

import pytest

from olistvrp.core.instance import check_solution
from olistvrp.instances.synthetic import generate
from olistvrp.models.deepaco.gnn import GNNConfig
from olistvrp.models.deepaco.model import save_checkpoint, shipped_checkpoints
from olistvrp.models.deepaco.solver import AcoParams, run_aco, solve_deepaco
from olistvrp.models.deepaco.train import init_model
from olistvrp.models.local_search import DEEPACO_POLISH
from olistvrp.solvers import solve
from tests.initializers._instances import random_instance


@pytest.fixture(scope="module")
def instance():
    return generate(40, 1, seed=3)[0]


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory):
    path = tmp_path_factory.mktemp("ckpt") / "synthetic-40.pt"
    save_checkpoint(path, init_model(GNNConfig(depth=2), seed=0), {"size": 40})
    return path


def test_budget_is_respected_roughly_and_the_trace_is_monotone(instance, tiny_checkpoint):
    t0 = time.perf_counter()
    res = solve(instance, "deepaco", 0.6, seed=1, checkpoint=tiny_checkpoint)
    wall = time.perf_counter() - t0
    assert res.verified and res.feasible, res.errors
    assert check_solution(instance, res.solution) == []
    # Not a timing assertion on speed: the loop must stop near its budget (one LS call late at most, plus slack
    # for a loaded CI machine).
    assert 0.6 <= res.solver_s < 0.6 + 1.0 and wall < 3.0
    times = [t for t, _ in res.trace]
    costs = [c for _, c in res.trace]
    assert times == sorted(times) and all(a > b for a, b in zip(costs, costs[1:], strict=False))
    assert costs[-1] == res.cost == res.solution.cost(instance)
    assert res.extra["iterations"] >= 1 and res.extra["heatmap"] == str(tiny_checkpoint)
    assert res.extra["local_search"] == DEEPACO_POLISH.record()


def test_same_seed_same_solution_with_an_iteration_cap(instance):
    a = run_aco(instance, 60.0, seed=4, heatmap="uniform", max_iterations=3, params=AcoParams(n_ants=5))
    b = run_aco(instance, 60.0, seed=4, heatmap="uniform", max_iterations=3, params=AcoParams(n_ants=5))
    assert a.best == b.best and [c for _, c in a.trace] == [c for _, c in b.trace]
    assert a.iterations == 3 and a.ants == 15


def test_initial_solutions_compete_and_bad_ones_are_refused(instance):
    from olistvrp.initializers.nearest import nearest_neighbour

    start = nearest_neighbour(instance)
    run = solve_deepaco(instance, 0.3, (start,), 0, heatmap="uniform", n_ants=4)
    assert run.solution is not None and run.reported_cost <= start.cost(instance)
    bad = type(start)(((1, 1),))
    with pytest.raises(ValueError, match="initial solution is not valid"):
        run_aco(instance, 0.3, heatmap="uniform", initial_solutions=(bad,))


def test_bad_options_are_clear_errors(instance, tmp_path):
    with pytest.raises(ValueError, match="heatmap must be"):
        run_aco(instance, 0.1, heatmap="random")
    with pytest.raises(FileNotFoundError, match="not found"):
        run_aco(instance, 0.1, checkpoint=tmp_path / "none.pt")
    with pytest.raises(ValueError, match="needs checkpoint="):
        run_aco(instance, 0.1, heatmap="published")
    with pytest.raises(ValueError, match="either params"):
        solve_deepaco(instance, 0.1, heatmap="uniform", params=AcoParams(), n_ants=3)


def test_non_metric_instance_with_slack_fleet():
    inst = random_instance(20, capacity=25, seed=9, fleet_slack=2)
    res = solve(inst, "deepaco", 0.3, heatmap="uniform")
    assert res.verified and res.feasible, res.errors


def test_shipped_checkpoint_loads_and_solves():
    shipped = shipped_checkpoints()
    if not shipped:
        pytest.fail("no checkpoint shipped in olistvrp/models/deepaco/checkpoints/")
    inst = generate(100, 1, seed=0, split="val")[0]
    res = solve(inst, "deepaco", 0.5)
    assert res.verified and res.feasible, res.errors
    assert res.extra["heatmap"].endswith(shipped[min(shipped, key=lambda s: abs(s - 100))].name)


@pytest.mark.parametrize("size", [2, 3, 5])
def test_tiny_instances(size, tiny_checkpoint):
    inst = random_instance(size, capacity=6, seed=size, fleet_slack=1)
    for options in ({"heatmap": "uniform"}, {"checkpoint": tiny_checkpoint}):
        run = run_aco(inst, 5.0, max_iterations=2, params=AcoParams(n_ants=3), **options)
        assert run.best is not None and check_solution(inst, run.best) == []
