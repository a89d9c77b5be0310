import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from olistvrp.models.earli.checkpoint import load_checkpoint, read_checkpoint
from olistvrp.models.earli.train import Stage, TrainConfig, finite_set, finite_source, make_source, train

from .conftest import TINY


def _config(**changes) -> TrainConfig:
    base = dict(
        dataset="synthetic",
        stages=(Stage(8, epochs=2, batch=8), Stage(10, epochs=1, batch=8, lam=1.0)),
        seed=3,
        iters_per_epoch=2,
        policy=TINY,
        val_n=2,
        val_seconds=0.05,
    )
    base.update(changes)
    return TrainConfig(**base)


def _quiet(_msg: str) -> None:
    pass


def test_curriculum_writes_one_checkpoint_per_stage_with_metadata(tmp_path):
    paths = train(_config(), tmp_path, log=_quiet, progress=False)
    assert [p.name for p in paths] == ["earli-synthetic-8.pt", "earli-synthetic-10.pt"]
    policy, meta = load_checkpoint(paths[1])
    assert meta["kind"] == "synthetic" and meta["size"] == 10 and meta["lam"] == 1.0
    assert meta["epochs"] == 3 and meta["instances_seen"] == 3 * 2 * 8 and meta["seconds_trained"] > 0
    assert len(meta["curve"]) == 3
    val = meta["curve"][-1]["val"]
    assert {v["size"] for v in val} == {8, 10}
    assert all(0 <= v["fleet_bound_rate"] <= 1 for v in val)
    # the stage-1 checkpoint is the model as it was when stage 1 ended
    assert read_checkpoint(paths[0])["meta"]["epochs"] == 2
    log = [json.loads(line) for line in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert [e["stage_size"] for e in log] == [8, 8, 10]
    assert (tmp_path / "curve.png").stat().st_size > 0
    cached = json.loads(next((tmp_path / "val").glob("val-synthetic-n10-*.json")).read_text())
    assert len(cached["costs"]) == 2 and all(c > 0 for c in cached["costs"])


def test_same_seed_gives_the_same_weights_and_resume_continues(tmp_path):
    train(_config(), tmp_path / "a", log=_quiet, progress=False)
    # b: stop after stage 1, then resume the full curriculum
    train(_config(stages=_config().stages[:1]), tmp_path / "b", log=_quiet, progress=False)
    messages = []
    train(_config(), tmp_path / "b", resume=True, log=messages.append, progress=False)
    assert any("resuming" in m for m in messages)
    a = read_checkpoint(tmp_path / "a" / "earli-synthetic-10.pt")
    b = read_checkpoint(tmp_path / "b" / "earli-synthetic-10.pt")
    assert a["meta"]["epochs"] == b["meta"]["epochs"] == 3
    for k in a["state_dict"]:
        assert torch.equal(a["state_dict"][k], b["state_dict"][k]), k


def test_init_from_carries_weights_and_history(tmp_path):
    first = train(_config(stages=(Stage(8, epochs=1, batch=8),)), tmp_path / "a", log=_quiet, progress=False)[0]
    paths = train(
        _config(stages=(Stage(10, epochs=1, batch=8),), init_from=str(first)),
        tmp_path / "b",
        log=_quiet,
        progress=False,
    )
    meta = read_checkpoint(paths[0])["meta"]
    assert meta["epochs"] == 2 and len(meta["curve"]) == 2
    assert meta["init_from"]["size"] == 8


def test_resume_refuses_a_different_model(tmp_path):
    train(_config(stages=(Stage(8, epochs=1, batch=8),)), tmp_path, log=_quiet, progress=False)
    other = TINY.__class__(width=16, heads=2, layers=1, ff=32)
    with pytest.raises(ValueError, match="same model"):
        train(_config(policy=other), tmp_path, resume=True, log=_quiet, progress=False)


def test_missing_dataset_folder_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere"):
        train(_config(dataset=str(tmp_path / "nowhere")), tmp_path / "out", log=_quiet, progress=False)


def test_trains_on_a_city_dataset_folder_through_the_pool_sampler(tmp_path):
    from tests.instances.test_sampling import write_dataset

    folder = tmp_path / "mini-city"
    folder.mkdir()
    write_dataset(folder, "train", n_customers=40, n_depots=3, seed=1)
    write_dataset(folder, "val", n_customers=15, n_depots=2, seed=2)
    paths = train(
        _config(dataset=str(folder), stages=(Stage(12, epochs=1, batch=8),)),
        tmp_path / "out",
        log=_quiet,
        progress=False,
    )
    meta = read_checkpoint(paths[0])["meta"]
    assert paths[0].name == "earli-city-12.pt" and meta["kind"] == "city" and meta["dataset"] == "mini-city"
    with pytest.raises(ValueError, match="only 15 customers"):
        train(
            _config(dataset=str(folder), stages=(Stage(20, epochs=1, batch=8),)),
            tmp_path / "out2",
            log=_quiet,
            progress=False,
        )


def test_the_device_option_selects_the_device_and_cpu_matches_the_default(tmp_path):
    one = _config(stages=(Stage(8, epochs=1, batch=8),))
    a = train(one, tmp_path / "a", log=_quiet, progress=False)[0]
    b = train(TrainConfig(**{**one.__dict__, "device": "cpu"}), tmp_path / "b", log=_quiet, progress=False)[0]
    wa, wb = read_checkpoint(a)["state_dict"], read_checkpoint(b)["state_dict"]
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    assert read_checkpoint(b)["meta"]["train_config"]["device"] == "cpu"
    if not torch.cuda.is_available():
        with pytest.raises(RuntimeError, match="no CUDA device"):
            train(TrainConfig(**{**one.__dict__, "device": "cuda"}), tmp_path / "c", log=_quiet, progress=False)


# ---------------------------------------------------------------- POMO and finite training sets


def _pomo(**changes) -> TrainConfig:
    stages = (Stage(8, epochs=1, batch=8), Stage(10, epochs=1, batch=8))
    return _config(**{"stages": stages, "iters_per_epoch": 1, "algo": "pomo", "pomo_k": 4, **changes})


def _weights(path):
    return read_checkpoint(path)["state_dict"]


def test_pomo_runs_are_deterministic_and_resume_like_an_uninterrupted_run(tmp_path):
    a = train(_pomo(), tmp_path / "a", log=_quiet, progress=False)[1]
    b = train(_pomo(), tmp_path / "b", log=_quiet, progress=False)[1]
    train(_pomo(stages=_pomo().stages[:1]), tmp_path / "c", log=_quiet, progress=False)
    c = train(_pomo(), tmp_path / "c", resume=True, log=_quiet, progress=False)[1]
    wa, wb, wc = _weights(a), _weights(b), _weights(c)
    assert all(torch.equal(wa[k], wb[k]) and torch.equal(wa[k], wc[k]) for k in wa)
    meta = read_checkpoint(c)["meta"]
    assert meta["algo"] == "pomo" and meta["pomo_k"] == 4 and meta["train_config"]["algo"] == "pomo"
    # 8 // 4 = 2 instances x 4 rollouts per iteration: the rows PPO decodes with batch 8
    assert meta["instances_seen"] == 2 * 2 and meta["rows_seen"] == 2 * 8
    assert set(meta["curve"][-1]["train"]) == {
        "policy_loss",
        "value_loss",
        "entropy",
        "clip_frac",
        "approx_kl",
        "cost",
        "routes",
    }
    ppo = train(_pomo(algo="ppo", stages=_pomo().stages[:1]), tmp_path / "p", log=_quiet, progress=False)[0]
    assert not torch.equal(_weights(ppo)["embed.weight"], _weights(tmp_path / "a" / ppo.name)["embed.weight"])


def test_resume_refuses_another_algorithm_or_training_set(tmp_path):
    one = _pomo(stages=(Stage(8, epochs=1, batch=8),))
    train(one, tmp_path, log=_quiet, progress=False)
    for change, name in (
        ({"algo": "ppo"}, "algo"),
        ({"pomo_k": 2}, "pomo_k"),
        ({"train_instances": 3}, "train_instances"),
    ):
        with pytest.raises(ValueError, match=f"same {name}"):
            train(
                replace(one, stages=(Stage(8, epochs=2, batch=8),), **change),
                tmp_path,
                resume=True,
                log=_quiet,
                progress=False,
            )


def test_older_configs_without_the_new_fields_load_as_ppo_on_fresh_draws():
    old = _config().to_dict()
    for name in ("algo", "pomo_k", "train_instances"):
        del old[name]
    cfg = TrainConfig.from_dict(old)
    assert (cfg.algo, cfg.pomo_k, cfg.train_instances) == ("ppo", 8, None) and cfg == _config()


@pytest.mark.parametrize(
    "change, message",
    [
        ({"algo": "a2c"}, "unknown training algorithm"),
        ({"pomo_k": 1}, "pomo_k"),
        ({"train_instances": 0}, "train_instances"),
    ],
)
def test_bad_algorithm_settings_are_refused(change, message):
    with pytest.raises(ValueError, match=message):
        _config(**change)


def test_a_finite_source_only_returns_its_pre_drawn_instances_and_sets_nest():
    source = make_source("synthetic")
    two = finite_set(source, 10, 2, seed=3)
    five = finite_set(source, 10, 5, seed=3)
    np.testing.assert_array_equal(two.cost, five.cost[:2])  # a larger set starts with the smaller one
    np.testing.assert_array_equal(two.demand, five.demand[:2])
    wrapped = finite_source(source, 2, seed=3)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(5):
        batch = wrapped.sample(10, 8, rng)
        assert len(batch) == 8
        for cost in batch.cost:
            matches = [i for i in range(2) if np.array_equal(cost, two.cost[i])]
            assert len(matches) == 1
            seen.add(matches[0])
    assert seen == {0, 1}
    assert wrapped.sample_val is source.sample_val


def test_training_with_two_instances_only_ever_sees_those_two(tmp_path, monkeypatch):
    import olistvrp.models.earli.train as train_module

    seen, real = [], train_module.ppo_update

    def spy(policy, optimizer, batch, *args):
        seen.append(batch.cost.numpy())
        return real(policy, optimizer, batch, *args)

    monkeypatch.setattr(train_module, "ppo_update", spy)
    path = train(
        _config(stages=(Stage(10, epochs=1, batch=8),), train_instances=2), tmp_path, log=_quiet, progress=False
    )[0]
    allowed = finite_set(make_source("synthetic"), 10, 2, seed=_config().seed).cost
    assert len(seen) == 2 and all(len(c) == 8 for c in seen)
    assert all(any(np.array_equal(m, a) for a in allowed) for c in seen for m in c)
    meta = read_checkpoint(path)["meta"]
    assert meta["train_instances"] == 2 and meta["train_config"]["train_instances"] == 2


# ---------------------------------------------------------------- imitation


def _imitation(**changes) -> TrainConfig:
    return _config(
        **{
            "stages": (Stage(8, epochs=1, batch=4), Stage(10, epochs=1, batch=4)),
            "iters_per_epoch": 2,
            "algo": "imitation",
            "train_instances": 3,
            "expert": "pyvrp",
            "expert_seconds": 0.05,
            **changes,
        }
    )


def test_imitation_solves_its_training_set_once_and_resumes_like_an_uninterrupted_run(tmp_path):
    a = train(_imitation(), tmp_path / "a", log=_quiet, progress=False)[1]
    train(_imitation(stages=_imitation().stages[:1]), tmp_path / "b", log=_quiet, progress=False)
    messages = []
    b = train(_imitation(), tmp_path / "b", resume=True, log=messages.append, progress=False)[1]
    wa, wb = _weights(a), _weights(b)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    labels = sorted(p.name for p in (tmp_path / "b" / "labels").iterdir())
    assert labels == ["n10-k3-pyvrp-0.05s-fleet.jsonl", "n8-k3-pyvrp-0.05s-fleet.jsonl"]
    assert all(len((tmp_path / "b" / "labels" / n).read_text().splitlines()) == 3 for n in labels)
    meta = read_checkpoint(b)["meta"]
    assert meta["algo"] == "imitation" and meta["expert"] == {"solver": "pyvrp", "seconds": 0.05}
    assert meta["instances_seen"] == 2 * 2 * 4
    assert set(meta["curve"][-1]["train"]) == {"loss", "agree", "cost", "routes"}
    # a new run over the same folder solves nothing again
    before = (tmp_path / "b" / "labels" / labels[1]).read_bytes()
    (tmp_path / "b" / "state.pt").unlink()
    train(_imitation(stages=(Stage(8, epochs=1, batch=4),)), tmp_path / "b", log=_quiet, progress=False)
    assert (tmp_path / "b" / "labels" / labels[1]).read_bytes() == before


def test_imitation_needs_a_finite_training_set_and_a_known_expert(tmp_path):
    with pytest.raises(ValueError, match="give train_instances"):
        _imitation(train_instances=None)
    with pytest.raises(ValueError, match="unknown expert"):
        _imitation(expert="lkh")
    one = _imitation(stages=(Stage(8, epochs=1, batch=4),))
    train(one, tmp_path, log=_quiet, progress=False)
    with pytest.raises(ValueError, match="same expert_seconds"):
        train(
            replace(one, stages=(Stage(8, epochs=2, batch=4),), expert_seconds=0.1),
            tmp_path,
            resume=True,
            log=_quiet,
            progress=False,
        )
