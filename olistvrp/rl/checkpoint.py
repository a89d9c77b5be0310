"""Checkpoint files: weights, model config and training metadata in one torch file.

Format `olistvrp-earli-1`: {"format", "policy_config", "state_dict", "meta"}
where meta holds the kind (synthetic | city), dataset, stage size,
regulariser, seconds trained, epochs, instances seen and the validation curve.
Written atomically; loading checks the format and says what is wrong.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from olistvrp.io import atomic_path
from olistvrp.rl.policy import AttentionPolicy, PolicyConfig

FORMAT = "olistvrp-earli-1"


def save_checkpoint(path: str | Path, policy: AttentionPolicy, meta: dict[str, Any], extra: dict | None = None) -> Path:
    """`extra` (optimizer / RNG states for resuming) is stored only in training state files."""
    payload = {
        "format": FORMAT,
        "policy_config": policy.cfg.to_dict(),
        "state_dict": {k: v.detach().clone() for k, v in policy.state_dict().items()},
        "meta": meta,
    }
    if extra:
        payload.update(extra)
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    return Path(path)


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: checkpoint not found")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # torch raises many types for a corrupt file
        raise ValueError(f"{path}: not a readable torch checkpoint ({type(error).__name__}: {error})") from error
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise ValueError(f"{path}: not an EARLI checkpoint (format {found!r}, expected {FORMAT!r})")
    return payload


def load_checkpoint(path: str | Path) -> tuple[AttentionPolicy, dict[str, Any]]:
    payload = read_checkpoint(path)
    try:
        policy = AttentionPolicy(PolicyConfig(**payload["policy_config"]))
        policy.load_state_dict(payload["state_dict"])
    except (TypeError, RuntimeError, KeyError) as error:
        raise ValueError(f"{path}: weights do not fit the stored policy config ({error})") from error
    policy.eval()
    return policy, payload["meta"]
