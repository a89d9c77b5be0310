import pytest
import torch

from olistvrp.rl.checkpoint import load_checkpoint, save_checkpoint
from olistvrp.rl.decode import rollout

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
