"""Kill-and-resume of EARLI training: a run SIGKILLed while it writes its training state, resumed with
--resume, ends with the weights and log of an uninterrupted run of the same seed, and leaves no temporary
file or process behind."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from olistvrp.models.earli.checkpoint import read_checkpoint
from tests.reliability.test_kill_resume import _children_of

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]
ARGS = [
    "train",
    "--model",
    "earli",
    "--sizes",
    "8,10",
    "--epochs",
    "2,2",
    "--val-n",
    "2",
    "--val-seconds",
    "0.1",
    "--iters-per-epoch",
    "1",
    "--batch",
    "4",
    "--width",
    "16",
    "--heads",
    "2",
    "--layers",
    "1",
    "--ff",
    "32",
    "--seed",
    "7",
    "--no-progress",
]
STAGES = ("earli-synthetic-8.pt", "earli-synthetic-10.pt")
WALL_CLOCK = {"train_minutes", "seconds_trained"}  # the only fields that legitimately differ between runs

# The 4th training-state write (stage 2, epoch 1: after its log line and stage checkpoint) is killed half-way:
# the worst moment, with a half-written temporary and a log one epoch ahead of the state.
KILLED_AT_THE_4TH_STATE_WRITE = """
import os, sys
import olistvrp.models.earli.train as train
from olistvrp.cli import main
from olistvrp.core.io import atomic_path

real, writes = train.save_checkpoint, []

def save_checkpoint(path, *args, **kwargs):
    if os.path.basename(path) == "state.pt":
        writes.append(path)
        if len(writes) == 4:
            with atomic_path(path) as tmp:
                tmp.write_bytes(b"half a state")
                os.kill(os.getpid(), 9)
    return real(path, *args, **kwargs)

train.save_checkpoint = save_checkpoint
sys.exit(main(sys.argv[1:]))
"""


def _train(out: Path, *extra: str, script: str | None = None) -> subprocess.Popen:
    head = [sys.executable, "-c", script] if script else [sys.executable, "-m", "olistvrp"]
    return subprocess.Popen(
        [*head, *ARGS, "--out", str(out), *extra],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )


def _without_wall_clock(value):
    if isinstance(value, dict):
        return {k: _without_wall_clock(v) for k, v in value.items() if k not in WALL_CLOCK}
    if isinstance(value, list):
        return [_without_wall_clock(v) for v in value]
    return value


def _log(folder: Path) -> list[dict]:
    return [_without_wall_clock(json.loads(line)) for line in (folder / "log.jsonl").read_text().splitlines()]


def _assert_same_checkpoint(a: Path, b: Path) -> None:
    # The files hold the wall time trained, so their bytes differ; the tensors and the rest of meta may not.
    one, two = read_checkpoint(a), read_checkpoint(b)
    assert one["state_dict"].keys() == two["state_dict"].keys()
    for key in one["state_dict"]:
        assert torch.equal(one["state_dict"][key], two["state_dict"][key]), f"{a.name}: {key} differs"
    assert _without_wall_clock(one["meta"]) == _without_wall_clock(two["meta"])


def test_training_killed_mid_state_write_resumes_to_the_uninterrupted_run(tmp_path):
    reference, victim = tmp_path / "ref", tmp_path / "victim"
    first = _train(reference)
    assert first.wait(120) == 0, first.stderr.read().decode()
    # The same best-known validation costs (from time-limited PyVRP runs, so a loaded machine could change them).
    shutil.copytree(reference / "val", victim / "val")
    killed = _train(victim, script=KILLED_AT_THE_4TH_STATE_WRITE)
    assert killed.wait(120) == -signal.SIGKILL, killed.stderr.read().decode()
    assert list(victim.glob(".state.pt.*.tmp")), "the kill should leave the half-written temporary"
    assert len(_log(victim)) == 3 and (victim / STAGES[1]).exists()  # both one epoch ahead of the state
    rerun = _train(victim, "--resume")
    assert rerun.wait(120) == 0, rerun.stderr.read().decode()
    assert "resuming from" in rerun.stderr.read().decode()
    assert _log(victim) == _log(reference)
    assert [e["epoch"] for e in _log(victim)] == [1, 2, 3, 4]
    for name in (*STAGES, "state.pt"):
        _assert_same_checkpoint(victim / name, reference / name)
    assert not list(victim.rglob("*.tmp")) and not _children_of(rerun.pid)
    with pytest.raises(ProcessLookupError):
        os.killpg(killed.pid, 0)  # the killed run's group is gone: nothing of it still runs
