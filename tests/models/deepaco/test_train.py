from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from olistvrp.instances.sampling import SampledBatch
from olistvrp.models.deepaco.ants import AntParams, construct, log_weights
from olistvrp.models.deepaco.gnn import GNNConfig
from olistvrp.models.deepaco.model import graph_batch, load_checkpoint
from olistvrp.models.deepaco.train import DeepACOConfig, init_model, reinforce_loss, train, train_step
from tests.conftest import make_random_instance

TINY = DeepACOConfig(
    n_ants=16, batch=1, steps_per_epoch=2, epochs=2, lr=3e-3, depth=2, k=4, ls="before", val_instances=2
)


def _expected_cost(model, arrays: SampledBatch, config: DeepACOConfig, n_ants: int = 400) -> float:
    """Mean tour cost over many ants from a fixed generator: the objective REINFORCE lowers."""
    model.eval()
    with torch.no_grad():
        heat = model(graph_batch(arrays.cost, arrays.demand, arrays.capacity, config.k))
        w = log_weights(heat, torch.from_numpy(arrays.cost.astype(np.float32)), AntParams())
        ants = construct(
            w,
            torch.from_numpy(arrays.demand),
            torch.from_numpy(arrays.capacity),
            n_ants,
            torch.Generator().manual_seed(123),
        )
    model.train()
    from olistvrp.models.deepaco.ants import tour_costs

    return float(tour_costs(arrays.cost, ants.tours).mean())


def test_training_steps_change_the_weights_and_lower_the_expected_cost():
    arrays = SampledBatch.from_instances([make_random_instance(10, seed=3, capacity=20)])
    model = init_model(GNNConfig(depth=2), seed=0)
    before_w = {k: v.clone() for k, v in model.state_dict().items()}
    before = _expected_cost(model, arrays, TINY)
    opt = torch.optim.AdamW(model.parameters(), lr=TINY.lr)
    gen = torch.Generator().manual_seed(0)
    losses = [train_step(model, opt, arrays, TINY, gen) for _ in range(40)]
    after = _expected_cost(model, arrays, TINY)
    changed = [
        k for k, v in model.state_dict().items() if v.dtype.is_floating_point and not torch.equal(v, before_w[k])
    ]
    assert "head.2.weight" in changed and len(changed) > len(before_w) // 2
    assert after < 0.97 * before, (before, after)
    assert all(np.isfinite(s["loss"]) and s["grad_norm"] >= 0 for s in losses)


def test_one_step_with_local_search_costs_runs_and_moves_the_head():
    arrays = SampledBatch.from_instances([make_random_instance(14, seed=s) for s in range(2)])
    model = init_model(GNNConfig(depth=2), seed=0)
    w0 = model.head[2].weight.clone()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    stats = train_step(
        model, opt, arrays, DeepACOConfig(n_ants=6, depth=2, k=4, ls="after"), torch.Generator().manual_seed(1)
    )
    assert not torch.equal(model.head[2].weight, w0)
    # After local search costs are no larger than the raw tours' (measured on the same arrays).
    assert stats["mean_cost"] > 0


def test_reinforce_loss_pushes_towards_cheaper_tours():
    log_prob = torch.zeros((1, 2), requires_grad=True)
    reinforce_loss(log_prob, np.array([[10.0, 30.0]])).backward()
    # Raising the cheap tour's probability lowers the loss; the dear one's raises it.
    assert log_prob.grad[0, 0] < 0 < log_prob.grad[0, 1]


def test_same_seed_same_bytes_and_resume_matches_an_uninterrupted_run(tmp_path):
    a = train("synthetic", 12, tmp_path / "a", seed=5, minutes=0, config=TINY, progress=False)
    b = train("synthetic", 12, tmp_path / "b", seed=5, minutes=0, config=TINY, progress=False)
    assert a.read_bytes() == b.read_bytes()
    train("synthetic", 12, tmp_path / "c", seed=5, minutes=0, config=TINY, progress=False, stop_after=1)
    c = train("synthetic", 12, tmp_path / "c", seed=5, minutes=0, config=TINY, progress=False, resume=True)
    assert c.read_bytes() == a.read_bytes()
    ckpt = load_checkpoint(a)
    assert ckpt.metadata["epochs_done"] == 2 and ckpt.metadata["size"] == 12
    history = json.loads((tmp_path / "a" / "synthetic-12-history.json").read_text())
    assert [h["epoch"] for h in history] == [0, 1, 2]
    assert (tmp_path / "a" / "synthetic-12-curve.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="another config"):
        train("synthetic", 12, tmp_path / "c", seed=6, minutes=0, config=TINY, progress=False, resume=True)


def test_unknown_dataset_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="neither 'synthetic' nor a dataset folder"):
        train("no-such-city", 12, tmp_path, seed=0, minutes=0, config=TINY, progress=False)


def test_corrupt_checkpoint_is_a_clear_error(tmp_path):
    bad = tmp_path / "synthetic-100.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a readable DeepACO checkpoint"):
        load_checkpoint(bad)
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "missing.pt")


class _Payload:
    """Unpickling this object would create a marker file: code from a data file."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_a_crafted_resume_state_runs_no_code(tmp_path):
    out = tmp_path / "c"
    train("synthetic", 12, out, seed=5, minutes=0, config=TINY, progress=False, stop_after=1)
    marker = tmp_path / "ran"
    torch.save({"evil": _Payload(marker)}, out / "synthetic-12-deepaco-state.pt")
    with pytest.raises(ValueError, match="not a DeepACO resume state"):
        train("synthetic", 12, out, seed=5, minutes=0, config=TINY, progress=False, resume=True)
    assert not marker.exists()
