import pytest
import torch

from olistvrp.models.earli.checkpoint import load_checkpoint, save_checkpoint
from olistvrp.models.earli.decode_torch import rollout

from .conftest import random_batch, tiny_policy


def test_checkpoint_round_trip_gives_the_same_outputs(tmp_path):
    policy = tiny_policy(seed=3)
    batch = random_batch(15, 3, seed=1)
    path = save_checkpoint(tmp_path / "m.pt", policy, {"kind": "synthetic", "size": 15, "curve": [{"gap": 1.0}]})
    loaded, meta = load_checkpoint(path)
    assert meta == {"kind": "synthetic", "size": 15, "curve": [{"gap": 1.0}]}
    assert loaded.cfg == policy.cfg
    a = rollout(policy, batch, n_per_instance=2, generator=torch.Generator().manual_seed(5))
    b = rollout(loaded, batch, n_per_instance=2, generator=torch.Generator().manual_seed(5))
    assert torch.equal(a.actions, b.actions)
    assert not list(tmp_path.glob("*.tmp")), "the write is atomic: no temporary file left"


def test_bad_checkpoint_files_are_named_in_the_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        load_checkpoint(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match="junk.pt"):
        load_checkpoint(junk)
    other = tmp_path / "other.pt"
    torch.save({"weights": 1}, other)
    with pytest.raises(ValueError, match="not an EARLI checkpoint"):
        load_checkpoint(other)


def test_a_checkpoint_that_would_run_code_is_refused_and_nothing_runs(tmp_path):
    import os
    import pickle

    marker = tmp_path / "pwned"

    class Payload:  # unpickling this would create `marker`
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    evil = tmp_path / "evil.pt"
    torch.save({"format": "olistvrp-earli-1", "meta": {}, "x": Payload()}, evil, pickle_module=pickle)
    with pytest.raises(ValueError, match="evil.pt: refused"):
        load_checkpoint(evil)
    assert not marker.exists(), "the payload ran"


def test_training_state_files_still_load(tmp_path):
    # Optimizer and RNG states (tensors, dicts, ints) are plain data: the safe reader takes them.
    from olistvrp.models.earli.checkpoint import read_checkpoint

    policy = tiny_policy(seed=1)
    optimizer = torch.optim.Adam(policy.parameters())
    path = save_checkpoint(
        tmp_path / "state.pt",
        policy,
        {"kind": "synthetic", "size": 8, "torch": torch.__version__},
        extra={
            "optimizer": optimizer.state_dict(),
            "torch_rng": torch.Generator().get_state(),
            "numpy_rng": {"state": {"state": 2**100, "inc": 7}},
        },
    )
    payload = read_checkpoint(path)
    assert payload["numpy_rng"]["state"]["state"] == 2**100 and payload["meta"]["torch"] == torch.__version__


def test_checkpoint_choice_by_kind_and_size(tmp_path):
    from olistvrp.models.earli.checkpoint import choose_checkpoint, instance_kind
    from tests.conftest import make_random_instance

    for kind, size in (("synthetic", 50), ("synthetic", 100), ("city", 30)):
        save_checkpoint(tmp_path / f"{kind}-{size}.pt", tiny_policy(), {"kind": kind, "size": size})
    syn = make_random_instance(80, seed=0).replace(city="synthetic")
    path, note = choose_checkpoint(syn, tmp_path)
    assert path.name == "synthetic-100.pt" and note is None
    road = syn.replace(city="unknown", cost_unit="s")
    assert instance_kind(road) == "road"
    assert choose_checkpoint(road, tmp_path)[0].name == "city-30.pt", "N=80 on roads: the road model, 2.7x off"
    big_road = make_random_instance(200, seed=3).replace(city="unknown", cost_unit="s")
    path, note = choose_checkpoint(big_road, tmp_path)
    assert path.name == "synthetic-100.pt" and "road instance: used the synthetic checkpoint for N=100" in note, (
        "N=200 on roads: the road N=30 model is 6.7x off, more than 2x times the kind factor 3"
    )
    small_road = make_random_instance(30, seed=1).replace(city="sao-paulo", cost_unit="s")
    path, note = choose_checkpoint(small_road, tmp_path)
    assert path.name == "city-30.pt" and note is None
    only = tmp_path / "only"
    only.mkdir()
    save_checkpoint(only / "s.pt", tiny_policy(), {"kind": "synthetic", "size": 50})
    path, note = choose_checkpoint(small_road, only)
    assert path.name == "s.pt" and "road instance: used the synthetic checkpoint" in note


def test_kind_of_a_file_without_city_or_unit_comes_from_the_matrix():
    import numpy as np

    from olistvrp.models.earli.checkpoint import instance_kind
    from tests.conftest import make_random_instance

    inst = make_random_instance(12, seed=2).replace(city="unknown", cost_unit="unknown")
    sym = np.minimum(inst.cost, inst.cost.T)
    asym = sym.copy()
    asym[1, 2] += 5
    assert instance_kind(inst.replace(cost=sym)) == "synthetic"
    assert instance_kind(inst.replace(cost=asym)) == "road"


def test_another_models_checkpoint_in_the_folder_is_passed_over(tmp_path):
    """The savings heatmap ships beside the EARLI models: choosing EARLI's checkpoint skips it, and reading it
    as EARLI's is still refused naming both formats."""
    from olistvrp.models.deepaco.gnn import GNNConfig, HeatmapGNN
    from olistvrp.models.earli.checkpoint import SHIPPED_DIR, choose_checkpoint, read_checkpoint, shipped_checkpoints
    from olistvrp.models.heatmap import model as heatmap_model
    from tests.conftest import make_random_instance

    save_checkpoint(tmp_path / "earli-synthetic-50.pt", tiny_policy(), {"kind": "synthetic", "size": 50})
    heat = tmp_path / "heat-savings-synthetic.pt"
    heatmap_model.save(heat, HeatmapGNN(GNNConfig(width=4, depth=1)), beta=0.0, k=3, floor=0.03, metadata={})
    assert [p for p, _, _ in shipped_checkpoints(tmp_path)] == [str(tmp_path / "earli-synthetic-50.pt")]
    with pytest.raises(ValueError, match="format 'olistvrp-heat-savings-1', expected 'olistvrp-earli-1'"):
        read_checkpoint(heat)
    shipped = [p for p, _, _ in shipped_checkpoints(SHIPPED_DIR)]
    assert shipped and all(p.rsplit("/", 1)[-1].startswith("earli-") for p in shipped)
    inst = make_random_instance(500, seed=0).replace(city="synthetic")
    assert choose_checkpoint(inst)[0].name == "earli-synthetic-500.pt"
