import pytest

from olistvrp.initializers import get_initializer, verify_result
from olistvrp.rl import infer
from olistvrp.rl.checkpoint import save_checkpoint

from ..conftest import make_random_instance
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
    assert costs == sorted(costs)
    x = res.extra
    assert min(costs) <= min(x["decoded_costs"]), "local search never makes the best solution worse"
    assert x["local_search_skipped_over_fleet"] == 0
    assert res.wall_s >= x["network_s"] + x["local_search_s"] > 0


def test_same_seed_same_solutions_and_registry_entry(checkpoint, monkeypatch):
    inst = make_random_instance(20, seed=3, capacity=40).replace(fleet=19)
    a = infer.earli_initializer(inst, 6, seed=4, checkpoint=checkpoint)
    b = infer.earli_initializer(inst, 6, seed=4, checkpoint=checkpoint)
    assert a.solutions == b.solutions
    monkeypatch.setattr(infer, "SHIPPED_DIR", checkpoint.parent)
    infer._shipped.cache_clear()
    c = get_initializer("earli")(inst, 6, 4, None)
    assert c.solutions == a.solutions and c.extra["checkpoint"] == str(checkpoint)


def test_no_solution_within_the_fleet_goes_through_the_shared_gating_rule(checkpoint):
    inst = make_random_instance(20, seed=4, capacity=30)
    tight = inst.replace(fleet=1)  # no capacity-feasible solution has a single route
    res = infer.earli_initializer(tight, 4, seed=0, checkpoint=checkpoint)
    assert res.solutions == ()
    assert "none of the 4 earli solutions" in res.fallback and "solver's own start" in res.fallback
    assert res.extra["local_search_skipped_over_fleet"] == 4
    assert res.extra["gate"]["candidate_routes"] == res.extra["decoded_routes"]


def test_missing_checkpoint_falls_back_loudly(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(infer, "SHIPPED_DIR", tmp_path / "empty")
    inst = make_random_instance(15, seed=5, capacity=40).replace(fleet=14)
    res = infer.earli_initializer(inst, 8, seed=0)
    assert "no checkpoint" in res.fallback and "nn:" in res.fallback
    assert len(res.solutions) == 1  # the greedy nearest neighbour, by the gating rule
    assert "no checkpoint" in capsys.readouterr().err
    with pytest.raises(FileNotFoundError, match="nope.pt"):
        infer.earli_initializer(inst, 8, seed=0, checkpoint=tmp_path / "nope.pt")


def test_time_cap_skips_the_local_search_and_says_so(checkpoint):
    inst = make_random_instance(25, seed=6, capacity=40).replace(fleet=24)
    res = infer.earli_initializer(inst, 4, seed=0, time_cap_s=1e-9, checkpoint=checkpoint)
    assert res.extra["local_search_skipped_time_cap"] == 4
    assert sorted(s.cost(inst) for s in res.solutions) == sorted(res.extra["decoded_costs"])


def test_checkpoint_choice_prefers_kind_then_nearest_size(tmp_path):
    for kind, size in (("synthetic", 50), ("synthetic", 100), ("city", 30)):
        save_checkpoint(tmp_path / f"{kind}-{size}.pt", tiny_policy(), {"kind": kind, "size": size})
    infer._shipped.cache_clear()
    syn = make_random_instance(80, seed=0)
    path, note = infer.choose_checkpoint(syn, tmp_path)
    assert path.name == "synthetic-100.pt" and note is None
    city = syn.replace(city="sao-paulo")
    assert infer.choose_checkpoint(city, tmp_path)[0].name == "city-30.pt"
    only = tmp_path / "only"
    only.mkdir()
    save_checkpoint(only / "s.pt", tiny_policy(), {"kind": "synthetic", "size": 50})
    path, note = infer.choose_checkpoint(city, only)
    assert path.name == "s.pt" and "no city checkpoint" in note


def test_checkpoint_from_the_environment_is_used_and_recorded(checkpoint, monkeypatch, tmp_path):
    inst = make_random_instance(15, seed=7, capacity=40).replace(fleet=14)
    monkeypatch.setenv(infer.CHECKPOINT_ENV, str(checkpoint))
    res = infer.earli_initializer(inst, 2, seed=0)
    assert res.extra["checkpoint"] == str(checkpoint) and res.extra["checkpoint_source"] == "$OLISTVRP_EARLI_CHECKPOINT"
    monkeypatch.setenv(infer.CHECKPOINT_ENV, str(tmp_path / "gone.pt"))
    with pytest.raises(FileNotFoundError, match="OLISTVRP_EARLI_CHECKPOINT"):
        infer.earli_initializer(inst, 2, seed=0)


def test_shipped_checkpoints_load_and_serve_their_kind():
    from olistvrp import synthetic
    from olistvrp.rl.checkpoint import load_checkpoint

    shipped = sorted(infer.SHIPPED_DIR.glob("*.pt"))
    if not shipped:
        pytest.skip("no checkpoint shipped in olistvrp/checkpoints/")
    kinds = set()
    for path in shipped:
        _, meta = load_checkpoint(path)
        assert meta["seconds_trained"] > 0 and meta["curve"], path
        kinds.add(meta["kind"])
    infer._shipped.cache_clear()
    inst = synthetic.generate(60, 1, seed=3, exact_fleet=False)[0]
    res = infer.earli_initializer(inst, 4, seed=0)
    verify_result(inst, res)
    assert res.extra["checkpoint_source"] == "shipped"
    if "synthetic" in kinds:
        assert res.extra["checkpoint_kind"] == "synthetic" and "checkpoint_note" not in res.extra
