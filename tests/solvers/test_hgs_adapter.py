from tests.solvers import _checks


def test_solves_and_verifies():
    _checks.check_solves_and_verifies("hgs")


def test_asymmetric_costs_are_respected():
    _checks.check_asymmetric_costs("hgs")


def test_injected_solution_is_used():
    # 1 s, not 0.3: on a loaded CPU HGS may report nothing of its own within 0.3 s.
    _checks.check_injected_solution_is_used("hgs", budget=1.0)


def test_budget_accounting():
    _checks.check_budget_accounting("hgs")


def test_fleet_cap_respected():
    _checks.check_fleet_cap("hgs")


def test_hgs_slices_keep_the_wall_clock_and_each_slice_is_recorded():
    from olistvrp.solvers import solve
    from tests.conftest import make_random_instance

    inst = make_random_instance(50, seed=2)
    result = solve(inst, "hgs", 0.4, seed=0)
    slices = result.extra["slices"]
    assert slices and all(s["cpu_s"] <= s["wall_s"] + 0.01 for s in slices)
    assert result.extra["cpu_s"] <= result.solver_s + 0.01
    one = solve(inst, "hgs", 0.4, seed=0, sliced=False)
    assert len(one.extra["slices"]) == 1 and one.extra["slices"][0]["cpu_limit_s"] > 0.39
    # unsliced, HGS limits CPU seconds: on a shared CPU it overruns, and the result says so
    from olistvrp.core.budget import tolerance_s as budget_tolerance_s

    late = one.total_s - 0.4 > budget_tolerance_s(0.4)
    assert one.extra["over_budget"] is late
    assert late == any(n.startswith("budget overrun") for n in one.notes) and one.verified


def test_the_first_slice_trusts_the_busier_of_load_average_and_runnable_tasks(monkeypatch):
    import os

    from olistvrp.solvers import hgs_adapter

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr(os, "getloadavg", lambda: (0.3, 0.3, 0.3))  # lagging: the new work is not in it yet
    monkeypatch.setattr(hgs_adapter, "_runnable_now", lambda: 4)
    assert hgs_adapter._cpu_outlook() == (0.5, True)
    monkeypatch.setattr(hgs_adapter, "_runnable_now", lambda: None)  # no /proc: the load average alone
    assert hgs_adapter._cpu_outlook() == (1.0, False)
    monkeypatch.setattr(os, "getloadavg", lambda: (8.0, 8.0, 8.0))
    monkeypatch.setattr(hgs_adapter, "_runnable_now", lambda: 1)
    assert hgs_adapter._cpu_outlook() == (0.25, True)


def test_a_cpu_with_no_spare_core_counts_as_shared_even_at_full_share(monkeypatch):
    import os

    from olistvrp.solvers import hgs_adapter

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr(os, "getloadavg", lambda: (1.9, 1.9, 1.9))  # this run and one other job on 2 cores
    monkeypatch.setattr(hgs_adapter, "_runnable_now", lambda: 2)
    assert hgs_adapter._cpu_outlook() == (1.0, True)
    monkeypatch.setattr(os, "getloadavg", lambda: (0.2, 0.2, 0.2))  # a core to spare
    monkeypatch.setattr(hgs_adapter, "_runnable_now", lambda: 1)
    assert hgs_adapter._cpu_outlook() == (1.0, False)


def test_on_a_shared_cpu_the_first_slice_leaves_room_for_a_drop_in_share(monkeypatch):
    from olistvrp.solvers import hgs_adapter, solve
    from tests.conftest import make_random_instance

    # Full share now, but no core to spare: a task starting mid-slice would slow this one.
    monkeypatch.setattr(hgs_adapter, "_cpu_outlook", lambda: (1.0, True))
    result = solve(make_random_instance(50, seed=2), "hgs", 0.4, seed=0)
    slices = result.extra["slices"]
    assert slices[0]["cpu_limit_s"] <= hgs_adapter.CONTENDED_FRACTION * 0.4 + 1e-9
    assert len(slices) >= 2 and result.verified


def test_runnable_tasks_count_this_process():
    from olistvrp.solvers import hgs_adapter

    count = hgs_adapter._runnable_now()
    assert count is None or count >= 1


def test_with_seeds_the_random_population_shrinks_as_instances_grow():
    from olistvrp.solvers import hgs_adapter

    assert [hgs_adapter.seeded_mu(n) for n in (20, 200, 300, 500, 1000, 5000)] == [5, 5, 3, 2, 1, 1]


def test_a_seeded_run_records_the_population_size_it_used():
    from olistvrp.initializers import get_initializer
    from olistvrp.solvers import hgs_adapter, solve
    from tests.conftest import make_random_instance

    inst = make_random_instance(301, seed=3, capacity=500)  # 300 customers
    nn = get_initializer("nn")(inst, 2, 0, None)
    starts = [s for s, ok in zip(nn.solutions, nn.meets_fleet, strict=False) if ok]
    assert starts
    seeded = solve(inst, "hgs", 0.3, initial_solutions=starts, seed=0)
    assert seeded.extra["mu"] == 3 and seeded.extra["n_seeds"] == len(starts)
    assert solve(inst, "hgs", 0.3, seed=0).extra["mu"] == hgs_adapter.DEFAULT_MU
