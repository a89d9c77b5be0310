"""EARLI checkpoint files, in one place: writing, safe reading, identity
(file name and sha256) and the choice of a shipped checkpoint for an instance.

Format `olistvrp-earli-1`: {"format", "policy_config", "state_dict", "meta"}
where meta holds the kind (synthetic | city), dataset, stage size,
regulariser, seconds trained, epochs, instances seen and the validation curve.
Training state files add optimizer and RNG states. Written atomically.

Reading never runs code from the file: torch's weights-only unpickler
accepts tensors, containers and plain values (plus torch's version string
class, which `meta["torch"]` holds), and refuses any other object with an
error naming the file.
"""

from __future__ import annotations

import math
import pickle
from functools import cache
from pathlib import Path
from typing import Any

import torch
from torch.torch_version import TorchVersion

from olistvrp.core.instance import Instance
from olistvrp.core.io import atomic_path, per_file_version, sha256_file
from olistvrp.models.earli.policy import AttentionPolicy, PolicyConfig

FORMAT = "olistvrp-earli-1"
SHIPPED_DIR = Path(__file__).resolve().parents[2] / "checkpoints"
_SAFE_GLOBALS: list[Any] = [TorchVersion]  # a str subclass: torch.__version__ as stored in meta
# A checkpoint of the other kind counts as this many times further off in size
# (on roads, a synthetic N=100 model beats the road N=20 one at N=200).
KIND_MISMATCH_FACTOR = 3.0
SYNTHETIC_COST_UNIT = "1e-4 unit"
ROAD_COST_UNITS = ("s", "m")
NOT_A_CITY = ("synthetic", "unknown", "cvrplib", "")


def save_checkpoint(path: str | Path, policy: AttentionPolicy, meta: dict[str, Any], extra: dict | None = None) -> Path:
    """`extra` (optimizer / RNG states for resuming) is stored only in training state files."""
    payload = {
        "format": FORMAT,
        "policy_config": policy.cfg.to_dict(),
        "state_dict": {k: v.detach().cpu().clone() for k, v in policy.state_dict().items()},
        "meta": meta,
    }
    if extra:
        payload.update(extra)
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    return Path(path)


class OtherModelCheckpoint(ValueError):
    """The file is a checkpoint of another olistvrp model (e.g. the savings heatmap), not EARLI's."""


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: checkpoint not found")
    try:
        with torch.serialization.safe_globals(_SAFE_GLOBALS):
            payload = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as error:
        first = str(error).split("WeightsUnpickler error:")[-1].strip().splitlines()[0]
        raise ValueError(
            f"{path}: refused: the file holds more than weights, config and metadata ({first}); nothing from it was run"
        ) from None
    except Exception as error:  # torch raises many types for a corrupt file
        raise ValueError(f"{path}: not a readable torch checkpoint ({type(error).__name__}: {error})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        kind = OtherModelCheckpoint if isinstance(found, str) and found.startswith("olistvrp-") else ValueError
        raise kind(f"{path}: not an EARLI checkpoint (format {found!r}, expected {FORMAT!r})")
    return payload


def load_checkpoint(path: str | Path, device: str | torch.device = "cpu") -> tuple[AttentionPolicy, dict[str, Any]]:
    payload = read_checkpoint(path)
    try:
        policy = AttentionPolicy(PolicyConfig(**payload["policy_config"]))
        policy.load_state_dict(payload["state_dict"])
    except (TypeError, RuntimeError, KeyError) as error:
        raise ValueError(f"{path}: weights do not fit the stored policy config ({error})") from error
    policy.eval()
    return policy.to(device), payload["meta"]


_sha256 = per_file_version(maxsize=32)(sha256_file)


def checkpoint_identity(path: str | Path) -> dict[str, str]:
    """{"name", "sha256"} of a checkpoint file (hashed once per file version)."""
    path = Path(path)
    return {"name": path.name, "sha256": _sha256(path)}


def instance_kind(instance: Instance) -> str:
    """'synthetic' or 'road', from the cost unit, then the city, then the matrix
    itself (files without either, e.g. the published pickle: road matrices are
    asymmetric, the synthetic Euclidean ones symmetric)."""
    if instance.cost_unit == SYNTHETIC_COST_UNIT or instance.city == "synthetic":
        return "synthetic"
    if instance.cost_unit in ROAD_COST_UNITS or instance.city not in NOT_A_CITY:
        return "road"
    return "synthetic" if (instance.cost == instance.cost.T).all() else "road"


def checkpoint_kind(meta: dict[str, Any]) -> str:
    """Checkpoints store kind 'city' for models trained on road pools."""
    return "synthetic" if meta.get("kind") == "synthetic" else "road"


@cache
def _shipped(folder: str, stamp: tuple) -> tuple[tuple[str, str, int], ...]:
    found = []
    for path in sorted(Path(folder).glob("*.pt")):
        try:
            meta = read_checkpoint(path)["meta"]
        except OtherModelCheckpoint:
            continue  # another model's file shares the folder (the savings heatmap ships there too)
        found.append((str(path), checkpoint_kind(meta), int(meta["size"])))
    return tuple(found)


def shipped_checkpoints(folder: str | Path | None = None) -> tuple[tuple[str, str, int], ...]:
    """(path, kind, size) of every checkpoint in `folder` (default: the shipped ones)."""
    folder = Path(SHIPPED_DIR if folder is None else folder)
    if not folder.is_dir():
        return ()
    stamp = tuple((p.name, p.stat().st_mtime_ns) for p in sorted(folder.glob("*.pt")))
    return _shipped(str(folder), stamp)


def choose_checkpoint(instance: Instance, folder: str | Path | None = None) -> tuple[Path | None, str | None]:
    """The checkpoint nearest to the instance in log size, one of the other kind
    counting KIND_MISMATCH_FACTOR times further off; and a note when the one
    chosen is of the other kind (None if it matches)."""
    shipped = shipped_checkpoints(folder)
    if not shipped:
        return None, None
    kind = instance_kind(instance)
    penalty = math.log(KIND_MISMATCH_FACTOR)
    path, found_kind, size = min(
        shipped,
        key=lambda s: (
            abs(math.log(s[2] / instance.size)) + (penalty if s[1] != kind else 0.0),
            s[1] != kind,
            s[2],
            s[0],
        ),
    )
    note = (
        None
        if found_kind == kind
        else f"{kind} instance: used the {found_kind} checkpoint for N={size} (nearer in size)"
    )
    return Path(path), note
