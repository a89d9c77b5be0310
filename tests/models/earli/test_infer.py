import pytest
import torch

from olistvrp.initializers import get_initializer, verify_result
from olistvrp.models.earli import checkpoint as checkpoint_module
from olistvrp.models.earli import infer
from olistvrp.models.earli.checkpoint import save_checkpoint
from olistvrp.models.local_search import EARLI_POLISH
from tests.conftest import make_random_instance

from .conftest import tiny_policy


@pytest.fixture
def checkpoint(tmp_path):
    return save_checkpoint(tmp_path / "tiny.pt", tiny_policy(seed=1), {"kind": "synthetic", "size": 20})


def test_solutions_are_feasible_polished_and_sorted(checkpoint):
    inst = make_random_instance(25, seed=2, capacity=40).replace(fleet=24)  # a generous budget: all kept
    res = infer.earli_initializer(inst, 8, seed=0, checkpoint=checkpoint)
    verify_result(inst, res)
    assert res.fallback is None and res.n_solutions == 8
    costs = [s.cost(inst) for s in res.solutions]
    x = res.extra
    assert min(costs) <= min(x["decoded_costs"]), "local search never makes the best solution worse"
    assert x["local_search_skipped_over_fleet"] == 0
    assert x["local_search"] == EARLI_POLISH.record()  # stored, so comparisons see the search used
    assert res.wall_s >= x["network_s"] + x["local_search_s"] > 0


def test_same_seed_same_solutions_and_registry_entry(checkpoint, monkeypatch):
    inst = make_random_instance(20, seed=3, capacity=40).replace(fleet=19)
    a = infer.earli_initializer(inst, 6, seed=4, checkpoint=checkpoint)
    b = infer.earli_initializer(inst, 6, seed=4, checkpoint=checkpoint)
    assert a.solutions == b.solutions
    identity = checkpoint_module.checkpoint_identity(checkpoint)
    assert a.extra["checkpoint_name"] == "tiny.pt" and a.extra["checkpoint_sha256"] == identity["sha256"]
    assert len(identity["sha256"]) == 64
    monkeypatch.setattr(checkpoint_module, "SHIPPED_DIR", checkpoint.parent)
    c = get_initializer("earli")(inst, 6, 4, None)
    assert c.solutions == a.solutions and c.extra["checkpoint"] == str(checkpoint)


def test_raw_candidates_are_returned_ungated(checkpoint):
    # Gating is the harness's job: over-fleet candidates come back as decoded, flagged, with no fallback here.
    inst = make_random_instance(20, seed=4, capacity=30)
    tight = inst.replace(fleet=1)  # no capacity-feasible solution has a single route
    res = infer.earli_initializer(tight, 4, seed=0, checkpoint=checkpoint)
    verify_result(tight, res)
    assert res.n_solutions == 4 and res.meets_fleet == (False,) * 4
    assert res.fallback is None and "gate" not in res.extra
    assert res.extra["local_search_skipped_over_fleet"] == 4
    assert [s.n_routes for s in res.solutions] == res.extra["decoded_routes"]


def test_missing_checkpoint_falls_back_loudly(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(checkpoint_module, "SHIPPED_DIR", tmp_path / "empty")
    inst = make_random_instance(15, seed=5, capacity=40).replace(fleet=14)
    res = infer.earli_initializer(inst, 8, seed=0)
    assert "no checkpoint" in res.fallback and res.solutions == ()  # the harness's gating rule decides the start
    assert "no checkpoint" in capsys.readouterr().err
    with pytest.raises(FileNotFoundError, match="nope.pt"):
        infer.earli_initializer(inst, 8, seed=0, checkpoint=tmp_path / "nope.pt")


def test_time_cap_skips_the_local_search_and_says_so(checkpoint):
    inst = make_random_instance(25, seed=6, capacity=40).replace(fleet=24)
    res = infer.earli_initializer(inst, 4, seed=0, time_cap_s=1e-9, checkpoint=checkpoint)
    assert res.extra["local_search_skipped_time_cap"] == 4
    assert sorted(s.cost(inst) for s in res.solutions) == sorted(res.extra["decoded_costs"])


def test_checkpoint_from_the_environment_is_used_and_recorded(checkpoint, monkeypatch, tmp_path):
    inst = make_random_instance(15, seed=7, capacity=40).replace(fleet=14)
    monkeypatch.setenv(infer.CHECKPOINT_ENV, str(checkpoint))
    res = infer.earli_initializer(inst, 2, seed=0)
    assert res.extra["checkpoint"] == str(checkpoint) and res.extra["checkpoint_source"] == "$OLISTVRP_EARLI_CHECKPOINT"
    monkeypatch.setenv(infer.CHECKPOINT_ENV, str(tmp_path / "gone.pt"))
    with pytest.raises(FileNotFoundError, match="OLISTVRP_EARLI_CHECKPOINT"):
        infer.earli_initializer(inst, 2, seed=0)


def test_shipped_checkpoints_load_and_serve_their_kind():
    from olistvrp.instances import synthetic
    from olistvrp.models.earli.checkpoint import load_checkpoint

    shipped = sorted(infer.SHIPPED_DIR.glob("earli-*.pt"))  # the savings heatmap ships beside them
    if not shipped:
        pytest.skip("no checkpoint shipped in olistvrp/checkpoints/")
    kinds = set()
    for path in shipped:
        _, meta = load_checkpoint(path)
        assert meta["seconds_trained"] > 0 and meta["curve"], path
        kinds.add(meta["kind"])
    inst = synthetic.generate(60, 1, seed=3, exact_fleet=False)[0]
    res = infer.earli_initializer(inst, 4, seed=0)
    verify_result(inst, res)
    assert res.extra["checkpoint_source"] == "shipped"
    if "synthetic" in kinds:
        assert res.extra["checkpoint_kind"] == "synthetic" and "checkpoint_note" not in res.extra


def test_fleet_aware_decoding_never_adds_routes_and_is_reported(checkpoint):
    inst = make_random_instance(40, seed=8, capacity=30)
    tight = inst.replace(fleet=inst.fleet_lower_bound + 1)
    plain = infer.earli_initializer(tight, 8, seed=0, checkpoint=checkpoint, local_search=False)
    aware = infer.earli_initializer(tight, 8, seed=0, checkpoint=checkpoint, local_search=False, fleet_aware=True)
    verify_result(tight, aware)
    assert aware.extra["fleet_aware"] is True and plain.extra["fleet_aware"] is False
    assert sum(aware.meets_fleet) >= sum(plain.meets_fleet)


def test_options_are_typed_values_and_a_missing_device_is_a_clear_error(checkpoint):
    inst = make_random_instance(15, seed=9, capacity=40).replace(fleet=14)
    res = infer.earli_initializer(inst, 2, seed=0, checkpoint=str(checkpoint), local_search=False, device="cpu")
    assert "local_search_s" not in res.extra and "local_search" not in res.extra and res.extra["device"] == "cpu"
    # Text is typed once, at the command line (olistvrp/cli/evaluate.py), never re-parsed here.
    with pytest.raises(ValueError, match="earli: local_search must be true or false, got 'false'"):
        infer.earli_initializer(inst, 2, seed=0, checkpoint=checkpoint, local_search="false")
    if not torch.cuda.is_available():
        with pytest.raises(RuntimeError, match="no CUDA device"):
            infer.earli_initializer(inst, 2, seed=0, checkpoint=checkpoint, device="cuda")


def test_the_sampling_temperature_is_an_option_recorded_with_the_start(checkpoint):
    inst = make_random_instance(30, seed=5, capacity=40).replace(fleet=29)
    hot = infer.earli_initializer(inst, 8, seed=0, checkpoint=checkpoint, local_search=False, temperature=5.0)
    cold = infer.earli_initializer(inst, 8, seed=0, checkpoint=checkpoint, local_search=False, temperature=0.01)
    assert hot.extra["temperature"] == 5.0 and cold.extra["temperature"] == 0.01
    assert infer.earli_initializer(inst, 2, seed=0, checkpoint=checkpoint).extra["temperature"] == infer.TEMPERATURE
    # Row 0 is greedy either way; near zero the sampled rows collapse onto it, hot ones spread out.
    assert hot.solutions[0] == cold.solutions[0]
    assert len(set(cold.solutions)) < len(set(hot.solutions))
    for bad in ("warm", 0, -1.0, float("inf"), "0.5", True):
        with pytest.raises(ValueError, match="temperature must be"):
            infer.earli_initializer(inst, 2, seed=0, checkpoint=checkpoint, temperature=bad)


def test_start_use_fits_the_number_and_polish_to_the_solver(checkpoint):
    inst = make_random_instance(25, seed=2, capacity=40).replace(fleet=24)
    population = infer.earli_initializer(inst, 12, seed=0, checkpoint=checkpoint, start_use="population")
    assert population.n_solutions == infer.START_PROFILES["population"].max_solutions == 8
    assert "local_search_s" not in population.extra  # HGS educates its starts itself: none polished
    assert population.extra["start_profile"] == {"start_use": "population", "n_solutions": 8, "polish": False}
    best = infer.earli_initializer(inst, 12, seed=0, checkpoint=checkpoint, start_use="best")
    assert best.n_solutions == infer.START_PROFILES["best"].max_solutions == 8 and best.extra["local_search_s"] > 0
    # An explicit local_search wins over the profile; no start use keeps the plain behaviour.
    forced = infer.earli_initializer(inst, 8, seed=0, checkpoint=checkpoint, start_use="population", local_search=True)
    assert forced.extra["start_profile"]["polish"] is True and forced.extra["local_search_s"] > 0
    plain = infer.earli_initializer(inst, 8, seed=0, checkpoint=checkpoint)
    assert plain.n_solutions == 8 and plain.extra["start_profile"]["start_use"] is None
    with pytest.raises(ValueError, match="start_use must be one of best, population"):
        infer.earli_initializer(inst, 8, seed=0, checkpoint=checkpoint, start_use="many")


def test_over_fleet_candidates_are_repaired_and_counted(checkpoint):
    inst = make_random_instance(40, seed=8, capacity=30)
    tight = inst.replace(fleet=inst.fleet_lower_bound + 1)
    plain = infer.earli_initializer(tight, 6, seed=0, checkpoint=checkpoint, local_search=False, repair=False)
    fixed = infer.earli_initializer(tight, 6, seed=0, checkpoint=checkpoint, local_search=False)
    verify_result(tight, fixed)
    assert plain.extra["repair"] is False and "repair_needed" not in plain.extra
    x = fixed.extra
    assert x["repair"] is True and x["decoded_routes"] == plain.extra["decoded_routes"]
    over = sum(r > tight.fleet for r in x["decoded_routes"])
    assert over > 0, "the tiny model must overshoot this budget for the test to mean anything"
    assert x["repair_needed"] == over and x["routes_after_repair"] == [s.n_routes for s in fixed.solutions]
    assert sum(fixed.meets_fleet) == sum(plain.meets_fleet) + x["repair_succeeded"]
    assert x["decoder"] == "numpy"


def test_first_call_set_up_is_timed_apart_and_not_charged(checkpoint):
    inst = make_random_instance(20, seed=5, capacity=40).replace(fleet=19)
    infer._policy.cache_clear()
    first = infer.earli_initializer(inst, 2, seed=0, checkpoint=checkpoint, local_search=False)
    later = infer.earli_initializer(inst, 2, seed=0, checkpoint=checkpoint, local_search=False)
    assert first.extra["setup_charged"] is False
    # The first call loaded the model; the later one found it cached.
    assert first.extra["setup_s"] > later.extra["setup_s"]
    for res in (first, later):
        assert res.wall_s >= res.extra["network_s"] > 0
    assert [s.routes for s in first.solutions] == [s.routes for s in later.solutions]
