import numpy as np
import pytest
import torch

from olistvrp.core.instance import Solution
from olistvrp.models.earli import decode_numpy
from olistvrp.models.earli.decode_torch import rollout
from olistvrp.models.earli.env import CVRPEnv
from olistvrp.models.earli.infer import decoder_for, sample_solutions
from tests.conftest import make_random_instance

from .conftest import random_batch, tiny_policy


def _one(batch, i):
    from olistvrp.models.earli.data import select

    return select(batch, torch.tensor([i]))


def test_step_logits_match_the_torch_policy_at_recorded_states():
    policy = tiny_policy(seed=3)
    batch = _one(random_batch(30, 2, seed=5, capacity=25), 1)
    tables = decode_numpy.decoder_tables(policy, batch)
    env = CVRPEnv(batch, rows=3)
    cache = policy.decoder_cache(batch, 3)
    gen = torch.Generator().manual_seed(0)
    with torch.inference_mode():
        for _ in range(12):  # a dozen states along sampled rollouts, depot returns included
            mask, context, current = env.mask(), env.context(), env.current
            ref, _ = policy.step(cache, current, context, mask)
            got = decode_numpy.step_logits(tables, current.numpy(), context.numpy(), mask.numpy())
            allowed = mask.numpy()
            assert np.array_equal(np.isinf(got), ~allowed)
            assert np.allclose(got[allowed], ref.numpy()[allowed], atol=1e-4)
            probs = torch.softmax(ref, dim=1)
            env.step(torch.multinomial(probs, 1, generator=gen).squeeze(1))


@pytest.mark.parametrize("fleet_aware", [False, True])
def test_greedy_tours_equal_the_torch_rollout(fleet_aware):
    policy = tiny_policy(seed=1)
    batch = random_batch(40, 3, seed=9, capacity=30)
    for i in range(3):
        one = _one(batch, i)
        fleet = int(np.ceil(one.demand.sum().item() / 30)) + 1
        ro = rollout(policy, one, greedy=True, fleet=torch.tensor([fleet]) if fleet_aware else None)
        tables = decode_numpy.decoder_tables(policy, one)
        tours = decode_numpy.decode(tables, one.demand[0].numpy(), 30, 1, fleet=fleet if fleet_aware else None)
        assert Solution.from_giant_tour(tours[0]) == Solution.from_giant_tour(ro.actions[0].tolist())


def test_sampled_tours_are_feasible_seeded_and_unchanged_by_dropping_columns(monkeypatch):
    policy = tiny_policy(seed=2)
    inst = make_random_instance(45, seed=6, capacity=35)
    from olistvrp.instances.sampling import SampledBatch
    from olistvrp.models.earli.data import TensorBatch

    tables = decode_numpy.decoder_tables(policy, TensorBatch.from_sampled(SampledBatch.from_instances([inst])))

    def run(seed):
        return decode_numpy.decode(
            tables,
            inst.demand,
            inst.capacity,
            6,
            temperature=0.5,
            rng=np.random.default_rng(seed),
        )

    a, b, c = run(0), run(0), run(1)
    assert a == b and a != c
    for tour in a + c:
        sol = Solution.from_giant_tour(tour)
        assert sol.is_feasible(inst, respect_fleet=False)
        assert sorted(x for x in tour if x) == list(range(1, inst.size))
    monkeypatch.setattr(decode_numpy, "COMPACT_EVERY", 10**9)  # never drop a column: the same tours
    assert run(0) == a


def test_sample_solutions_picks_numpy_on_cpu_and_both_decoders_agree_on_the_greedy_row():
    policy = tiny_policy(seed=4)
    inst = make_random_instance(30, seed=7, capacity=30)
    fast = sample_solutions(policy, inst, 4, seed=0)
    slow = sample_solutions(policy, inst, 4, seed=0, decoder="torch")
    assert fast[0] == slow[0]
    assert decoder_for("cpu") == "numpy" and decoder_for("cpu", "torch") == "torch"
    with pytest.raises(ValueError, match="decoder must be one of"):
        decoder_for("cpu", "jax")
    with pytest.raises(ValueError, match="numpy decoder runs on the CPU"):
        decoder_for("cuda", "numpy")
    with pytest.raises(ValueError, match="explicit rng"):
        decode_numpy.decode(
            decode_numpy.decoder_tables(policy, _one(random_batch(10, 1, seed=0), 0)),
            np.r_[0, np.ones(9, dtype=int)],
            20,
            2,
        )
