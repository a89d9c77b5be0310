"""Time accounting: the tolerance, charging, the no-time-left answer, trace answers, finite times."""

from __future__ import annotations

import pytest

from olistvrp.core import budget
from olistvrp.core.instance import Solution
from tests.conftest import make_random_instance


def test_the_tolerance_is_a_tenth_of_a_second_or_five_percent():
    assert budget.tolerance_s(0.5) == 0.1 and budget.tolerance_s(2.0) == 0.1
    assert budget.tolerance_s(10.0) == 0.5
    assert not budget.over_budget(1.0, 1.09) and budget.over_budget(1.0, 1.11)
    assert budget.over_budget(10.0, 10.51) and not budget.over_budget(10.0, 10.49)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), -0.1, "1", None, True, [1.0]])
def test_seconds_refuses_what_is_not_finite_non_negative_time(value):
    with pytest.raises(ValueError, match="budget_s"):
        budget.seconds(value, "budget_s")


def test_seconds_accepts_numbers_and_positive_refuses_zero():
    assert budget.seconds(0, "init") == 0.0 and budget.seconds(2, "b", positive=True) == 2.0
    with pytest.raises(ValueError, match="positive"):
        budget.seconds(0.0, "budget_s", positive=True)


def test_init_time_is_charged_to_the_budget():
    assert budget.solver_time_s(1.0, 0.25) == 0.75
    assert budget.solver_time_s(0.5, 0.6) < 0
    with pytest.raises(ValueError, match="init time"):
        budget.solver_time_s(1.0, float("nan"))


def _greedy(inst) -> Solution:
    routes, route, load = [], [], 0
    for c in range(1, inst.size):
        if load + int(inst.demand[c]) > inst.capacity:
            routes.append(tuple(route))
            route, load = [], 0
        route.append(c)
        load += int(inst.demand[c])
    return Solution((*routes, tuple(route)))


def test_no_time_left_answers_with_the_best_feasible_start():
    inst = make_random_instance(10, seed=4, capacity=20)
    good = _greedy(inst)
    worse = Solution(tuple((c,) for c in range(1, inst.size)))  # over the fleet budget
    answer = budget.answer_from_start(inst, [worse, good], init_s=0.3, budget_s=0.25)
    assert answer.solution == good and answer.cost == good.cost(inst)
    assert answer.trace == ((0.3, good.cost(inst)),) and "best initial solution" in answer.note
    assert not answer.over_budget  # 0.05 s late is within the 0.1 s tolerance
    none = budget.answer_from_start(inst, [worse], init_s=0.5, budget_s=0.25)
    assert none.solution is None and none.cost is None and none.trace == () and none.over_budget
    assert "no feasible solution" in none.note


def test_shorter_budgets_are_answered_from_the_trace():
    trace = ((0.1, 50), (0.4, 40), (1.0, 30))
    assert budget.trace_answer(trace, 0.05) is None
    assert budget.trace_answer(trace, 0.4) == 40 and budget.trace_answer(trace, 2.0) == 30
    assert budget.trace_until(trace, 0.5) == ((0.1, 50), (0.4, 40))


def test_normalised_traces_keep_improvements_in_budget_time_and_refuse_nan():
    assert budget.normalise_trace([(0.2, 9.6), (0.0, 12), (0.3, 11)], 0.5) == ((0.5, 12), (0.7, 10))
    with pytest.raises(ValueError, match="not finite"):
        budget.normalise_trace([(float("nan"), 3)], 0.0)
    with pytest.raises(ValueError, match="not finite"):
        budget.normalise_trace([(0.1, float("inf"))], 0.0)


def test_a_cpu_limit_follows_the_wall_time_left():
    assert budget.cpu_limit_s(2.0, 0.5, False) == 1.0
    assert budget.cpu_limit_s(2.0, 0.5, True) == 0.5
    assert budget.cpu_limit_s(-1.0, 1.0, False) == 0.0


def test_overrun_notes():
    assert budget.overrun_note(1.0, 1.04) is None
    assert budget.overrun_note(1.0, 1.08).startswith("the solver call ended")
    assert budget.overrun_note(1.0, 1.2).startswith("budget overrun")
