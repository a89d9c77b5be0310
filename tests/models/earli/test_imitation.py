import json

import numpy as np
import pytest
import torch

from olistvrp.core.instance import Instance, Solution
from olistvrp.instances.fleet import fleet_budgets
from olistvrp.instances.synthetic import sample_batch
from olistvrp.models.earli.data import TensorBatch
from olistvrp.models.earli.imitation import (
    Label,
    LabelledSet,
    box_symmetry,
    expert_labels,
    fingerprint,
    forced_rollout,
    imitation_update,
    read_labels,
    teacher_actions,
)

from .conftest import random_batch, tiny_policy

ROUTES = ((1, 2, 3), (4, 5), (6,))


def _label(routes=ROUTES) -> Label:
    return Label(0, 0, 0, routes)


def test_a_spelling_serves_each_customer_once_with_a_depot_move_after_each_route():
    rng = np.random.default_rng(0)
    spellings = set()
    for _ in range(40):
        (seq,) = teacher_actions([_label()], [True], rng).tolist()
        assert sorted(c for c in seq if c) == [1, 2, 3, 4, 5, 6] and seq[-1] == 0 and seq[0] != 0
        routes = tuple(tuple(r) for r in np.split(np.array(seq), np.flatnonzero(np.array(seq) == 0) + 1) if len(r) > 1)
        assert sorted(tuple(sorted(r[:-1])) for r in routes) == sorted(tuple(sorted(r)) for r in ROUTES)
        spellings.add(tuple(seq))
    assert len(spellings) > 6  # route orders and directions both vary


def test_routes_keep_their_direction_on_an_asymmetric_matrix_and_rows_pad_with_depot_moves():
    rng = np.random.default_rng(1)
    for _ in range(20):
        actions = teacher_actions([_label(), _label(((1, 2, 3, 4, 5, 6),))], [False, False], rng)
        first = actions[0].tolist()
        for route in ROUTES:  # each route appears as given, never reversed
            start = first.index(route[0])
            assert tuple(first[start : start + len(route)]) == route
        assert actions[1].tolist() == [1, 2, 3, 4, 5, 6, 0] + [0] * (actions.shape[1] - 7)


def test_forced_rollout_follows_the_label_and_its_cost_is_the_solution_cost():
    batch = random_batch(7, 1, seed=2, capacity=30)
    actions = teacher_actions([_label()], [False], np.random.default_rng(0))
    ro = forced_rollout(batch, actions)
    inst = Instance(
        name="t",
        cost=batch.cost[0].numpy(),
        demand=batch.demand[0].numpy(),
        capacity=30,
        fleet=6,
        x=np.zeros(7),
        y=np.zeros(7),
    )
    assert int(ro.total_cost[0]) == Solution(ROUTES).cost(inst)
    assert int(ro.n_routes[0]) == 3 and int(ro.active.sum()) == 9
    assert ro.mask.shape == (1, actions.shape[1], 7) and bool(ro.mask.gather(2, ro.actions[:, :, None]).all())


@pytest.mark.parametrize(
    "routes, message",
    [
        (((1, 2, 3), (3, 4, 5), (6,)), "not allowed"),  # customer 3 twice
        (((1, 2, 3), (4, 5)), "does not serve every customer"),  # customer 6 missed
        (((1, 2, 3, 4, 5, 6),), "not allowed"),  # over capacity
    ],
)
def test_a_label_the_environment_refuses_is_named(routes, message):
    batch = random_batch(7, 1, seed=2, capacity=12)
    batch = TensorBatch(
        batch.cost, batch.cost_norm, torch.tensor([[0, 2, 2, 2, 3, 3, 3]]), batch.capacity, batch.xy, batch.scale
    )
    with pytest.raises(ValueError, match=message):
        forced_rollout(batch, teacher_actions([_label(routes)], [False], np.random.default_rng(0)))


def test_the_eight_box_symmetries_keep_distances_and_differ():
    batch = random_batch(6, 1, seed=3)
    seen = []
    for k in range(8):
        xy = box_symmetry(batch, k).xy[0]
        np.testing.assert_allclose(torch.cdist(xy, xy), torch.cdist(batch.xy[0], batch.xy[0]), atol=1e-6)
        seen.append(xy)
    assert torch.equal(seen[0], batch.xy[0])
    assert all(not torch.equal(seen[i], seen[j]) for i in range(8) for j in range(i))
    two = TensorBatch(
        *(torch.cat([t, t]) for t in (batch.cost, batch.cost_norm, batch.demand, batch.capacity, batch.xy, batch.scale))
    )
    per_row = box_symmetry(two, torch.tensor([0, 5]))
    assert torch.equal(per_row.xy[0], seen[0]) and torch.equal(per_row.xy[1], seen[5])


def test_teacher_forcing_raises_the_likelihood_of_the_labels():
    batch = random_batch(7, 2, seed=4, capacity=30)
    policy = tiny_policy(0)
    opt = torch.optim.Adam(policy.parameters(), lr=1e-2)
    actions = teacher_actions([_label(), _label(((6, 5, 4), (3, 2, 1)))], [False, False], np.random.default_rng(0))
    first = imitation_update(policy, opt, batch, actions)
    for _ in range(30):
        last = imitation_update(policy, opt, batch, actions)
    assert last["loss"] < 0.5 * first["loss"] and last["agree"] > first["agree"]


def test_expert_labels_are_feasible_cached_and_only_missing_ones_solved(tmp_path):
    batch = sample_batch(12, 3, np.random.default_rng(5))
    path = tmp_path / "labels.jsonl"
    labels = expert_labels(batch.take([0, 1]), path, expert="pyvrp", seconds=0.1, progress=False)
    budgets = fleet_budgets(batch.demand, batch.capacity)
    for i, label in enumerate(labels):
        inst = Instance(
            name="t",
            cost=batch.cost[i],
            demand=batch.demand[i],
            capacity=int(batch.capacity[i]),
            fleet=budgets[i].fleet,
            x=batch.xy[i, :, 0],
            y=batch.xy[i, :, 1],
        )
        # within the benchmark's fleet budget, as the evaluation asks
        assert Solution(label.routes).is_feasible(inst) and label.cost == Solution(label.routes).cost(inst)
        assert label.fingerprint == fingerprint(batch, i)
    with open(path, "a") as fh:
        fh.write('{"index": 2, "finger')  # a torn line, as a killed run leaves
    messages = []
    again = expert_labels(batch, path, expert="pyvrp", seconds=0.1, progress=False, log=messages.append)
    assert again[:2] == labels and messages == [f"{path}: 2 expert solutions kept, 1 to solve"]
    assert len(read_labels(path, batch)) == 3
    other = sample_batch(12, 3, np.random.default_rng(6))  # other instances: nothing matches
    assert read_labels(path, other) == {}
    assert [json.loads(line)["index"] for line in path.read_text().splitlines() if line.endswith("}")] == [0, 1, 2]


def test_a_labelled_set_draws_instances_with_their_own_labels():
    batch = sample_batch(8, 3, np.random.default_rng(7))
    labels = [Label(i, fingerprint(batch, i), 0, ((1, 2, 3), (4, 5, 6, 7))) for i in range(3)]
    labelled = LabelledSet.of(batch, labels)
    assert labelled.symmetric.all()
    tb, actions = labelled.draw(5, np.random.default_rng(0))
    assert tb.batch_size == 5 and actions.shape[0] == 5
    assert bool(forced_rollout(tb, actions).active.any())
    with pytest.raises(ValueError, match="2 labels for 3"):
        LabelledSet.of(batch, labels[:2])
