"""The `earli` initializer: K solutions from one pass of the trained policy
(1 greedy + K-1 sampled at temperature 0.3; numpy decoding on the CPU), those
over the fleet budget repaired where the fleet repair manages it, the
fleet-feasible ones polished by PyVRP's local search. It returns its raw
candidates: the fleet gating rule runs once, in the harness
(`olistvrp.evaluation.grid`).

The checkpoint is the given one (argument, `--checkpoint` /
`--init-option earli.checkpoint=PATH` of `olistvrp evaluate`, else
$OLISTVRP_EARLI_CHECKPOINT), else the shipped one chosen by kind and size
(`olistvrp.models.earli.checkpoint.choose_checkpoint`). Its file name and sha256 go
into `extra` (and from there into every result row). With no checkpoint at
all the initializer says so (stderr and `fallback`) and returns no candidate.
The call is timed and that is what the solver's budget is charged, less the
one-time set-up a process pays on its first call (finding and loading the
model, hashing it: `extra["setup_s"]`), which a deployment that solves
instance after instance pays once.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch

from olistvrp.core.instance import Instance, Solution
from olistvrp.initializers import InitResult, check_arguments, make_result
from olistvrp.instances.sampling import SampledBatch
from olistvrp.models.earli import checkpoint as checkpoints
from olistvrp.models.earli import decode_numpy
from olistvrp.models.earli.checkpoint import SHIPPED_DIR, checkpoint_identity, choose_checkpoint, load_checkpoint
from olistvrp.models.earli.data import TensorBatch
from olistvrp.models.earli.decode_torch import rollout
from olistvrp.models.earli.policy import AttentionPolicy

__all__ = [
    "CHECKPOINT_ENV",
    "SHIPPED_DIR",
    "START_PROFILES",
    "StartProfile",
    "choose_checkpoint",
    "earli_initializer",
    "sample_solutions",
    "warm_up",
]

TEMPERATURE = 0.3  # sampling temperature of the reference implementation
DECODERS = ("auto", "numpy", "torch")


@dataclass(frozen=True)
class StartProfile:
    """How many solutions to decode and whether to polish them, for one way a solver uses starts."""

    max_solutions: int | None  # None: as many as requested
    polish: bool


# Fitted to the solver (`SolverFacts.start_use`, passed by the harness as `start_use`), from side-by-side runs
# (docs/earli.md, "Starts fitted to the solver"): a solver that keeps one warm start gains from polished
# starts, and from 8 of them rather than 4 where few decoded solutions keep within the fleet (roads); a
# solver that educates a population itself (HGS) gains nothing from polishing, so its starts come unpolished,
# and it gains from more of them (8 against 4: lower mean gap at 1 s in three runs at N=200-500).
START_PROFILES = {
    "best": StartProfile(max_solutions=8, polish=True),
    "population": StartProfile(max_solutions=8, polish=False),
}
# Lets a harness that calls initializers by registry name (4 arguments) pick a checkpoint.
CHECKPOINT_ENV = "OLISTVRP_EARLI_CHECKPOINT"


@lru_cache(maxsize=8)
def _policy(path: str, mtime_ns: int, device: str) -> tuple[AttentionPolicy, dict]:
    return load_checkpoint(path, device)


def resolve_device(device: str | None) -> torch.device:
    """The torch device named by `device` (default cpu); a clear error if it is not usable here."""
    dev = torch.device(device or "cpu")
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise RuntimeError(f"device {device!r} asked for, but torch finds no CUDA device here")
    return dev


def sample_solutions(
    policy: AttentionPolicy,
    instance: Instance,
    n_solutions: int,
    seed: int,
    temperature: float = TEMPERATURE,
    device: torch.device | str = "cpu",
    fleet_aware: bool = False,
    decoder: str = "auto",
) -> list[Solution]:
    """Row 0 greedy, rows 1.. sampled with an explicit generator seeded by `seed`.
    `fleet_aware` masks depot returns that would leave too much demand for the
    vehicles left (see `CVRPEnv`). `decoder`: "numpy" (`decode_numpy`, the CPU's
    fast path), "torch" (`decode.rollout`, one batched pass; any device), or
    "auto" (numpy on the CPU, torch elsewhere). Both give the same greedy
    solution; the sampled ones come from different generators."""
    device = torch.device(device)
    decoder = decoder_for(device, decoder)
    batch = TensorBatch.from_sampled(SampledBatch.from_instances([instance]), device)
    if decoder == "numpy":
        tables = decode_numpy.decoder_tables(policy, batch)
        tours = decode_numpy.decode(
            tables,
            instance.demand,
            instance.capacity,
            n_solutions,
            n_greedy=1,
            temperature=temperature,
            rng=np.random.default_rng(int(seed)),
            fleet=instance.fleet if fleet_aware else None,
        )
    else:
        greedy = torch.zeros(n_solutions, dtype=torch.bool, device=device)
        greedy[0] = True
        gen = torch.Generator(device=device).manual_seed(int(seed))
        fleet = torch.tensor([instance.fleet], device=device) if fleet_aware else None
        tours = (
            rollout(
                policy,
                batch,
                n_per_instance=n_solutions,
                greedy=greedy,
                temperature=temperature,
                generator=gen,
                fleet=fleet,
            )
            .actions.cpu()
            .tolist()
        )
    return [Solution.from_giant_tour(row) for row in tours]


def decoder_for(device: torch.device | str, decoder: str = "auto") -> str:
    """The decoder `sample_solutions` runs: "numpy" or "torch"."""
    if decoder not in DECODERS:
        raise ValueError(f"earli: decoder must be one of {', '.join(DECODERS)}, got {decoder!r}")
    if decoder == "auto":
        return "numpy" if torch.device(device).type == "cpu" else "torch"
    if decoder == "numpy" and torch.device(device).type != "cpu":
        raise ValueError(f"earli: the numpy decoder runs on the CPU, not on {device}")
    return decoder


def _flag(name: str, value: bool) -> bool:
    # Options arrive typed (the command types --init-option values once, olistvrp/cli/evaluate.py).
    if not isinstance(value, bool):
        raise ValueError(f"earli: {name} must be true or false, got {value!r}")
    return value


def _temperature(value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"earli: temperature must be a number, got {value!r}")
    if not (value > 0 and value < float("inf")):
        raise ValueError(f"earli: temperature must be positive and finite, got {value!r}")
    return float(value)


def _checkpoint_path(instance: Instance, checkpoint: str | Path | None) -> tuple[Path | None, str, str | None]:
    """(path or None, where it came from, note on a kind mismatch)."""
    source = "argument"
    if checkpoint is None and os.environ.get(CHECKPOINT_ENV):
        checkpoint, source = os.environ[CHECKPOINT_ENV], f"${CHECKPOINT_ENV}"
    if checkpoint is not None:
        path = Path(checkpoint)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: EARLI checkpoint not found (given by {source})")
        return path, source, None
    path, note = choose_checkpoint(instance)
    return path, "shipped", note


def earli_initializer(
    instance: Instance,
    n_solutions: int = 8,
    seed: int = 0,
    time_cap_s: float | None = None,
    checkpoint: str | Path | None = None,
    *,
    local_search: bool | None = None,
    device: str | None = None,
    fleet_aware: bool = False,
    start_use: str | None = None,
    repair: bool = True,
    decoder: str = "auto",
    temperature: float = TEMPERATURE,
) -> InitResult:
    """Registry entry `earli`. `time_cap_s` stops the local search early (the
    solutions not yet polished are kept as decoded; `extra` says how many).
    `start_use` ("best" or "population", the solver's `SolverFacts.start_use`, passed by the
    harness) picks a `START_PROFILES` entry: at most that many solutions, polished or not; an
    explicit `local_search` wins over the profile's polish. Without it: `n_solutions`, polished.
    `repair` empties decoded solutions that use more routes than the fleet budget into the
    others' spare capacity (`baselines.fleet_repair`, as savings and sweep do) before polishing;
    `extra` keeps the decoded costs and routes and counts the repairs. `decoder`: see
    `sample_solutions`. `temperature`: of the sampled rows (row 0 is greedy). Options are typed
    values (booleans, a number): `olistvrp evaluate --init-option` types its text once, at the
    command line; text here is refused, naming the option."""
    check_arguments("earli", n_solutions, time_cap_s)
    if start_use is not None and start_use not in START_PROFILES:
        raise ValueError(f"earli: start_use must be one of {', '.join(START_PROFILES)}, got {start_use!r}")
    profile = START_PROFILES.get(start_use, StartProfile(max_solutions=None, polish=True))
    if profile.max_solutions is not None:
        n_solutions = min(int(n_solutions), profile.max_solutions)
    local_search = profile.polish if local_search is None else _flag("local_search", local_search)
    fleet_aware = _flag("fleet_aware", fleet_aware)
    repair = _flag("repair", repair)
    temperature = _temperature(temperature)
    start = time.perf_counter()
    # One-time set-up (scanning the shipped checkpoints, loading the model, hashing its file, importing the
    # repair and polish code) is cached per process and timed apart: a deployment that solves instance after
    # instance pays it once, so it is not charged to any one instance's budget (`extra["setup_s"]`).
    path, source, note = _checkpoint_path(instance, checkpoint)
    dev = resolve_device(device)
    decoder = decoder_for(dev, decoder)
    extra: dict = {
        "decoder": decoder,
        "repair": repair,
        "n_requested": int(n_solutions),
        "seed": int(seed),
        "temperature": temperature,
        "checkpoint_source": source,
        "device": str(dev),
        "fleet_aware": fleet_aware,
        "start_profile": {"start_use": start_use, "n_solutions": int(n_solutions), "polish": local_search},
    }
    if path is None or n_solutions == 0:
        why = (
            f"earli: no checkpoint in {checkpoints.SHIPPED_DIR} (train one with `olistvrp train` or pass --checkpoint)"
            if path is None
            else "earli: 0 solutions requested"
        )
        if path is None:
            print(f"warning: {why}; the harness's gating rule decides the start", file=sys.stderr)
        return make_result("earli", instance, (), time.perf_counter() - start, fallback=why, extra=extra)
    policy, meta = _policy(str(path), path.stat().st_mtime_ns, str(dev))
    identity = checkpoint_identity(path)
    _helpers()
    setup_s = time.perf_counter() - start
    extra.update(
        {
            "checkpoint": str(path),
            "checkpoint_name": identity["name"],
            "checkpoint_sha256": identity["sha256"],
            "checkpoint_kind": meta["kind"],
            "checkpoint_size": meta["size"],
            "setup_s": setup_s,
            "setup_charged": False,
        }
    )
    if note:
        extra["checkpoint_note"] = note
    t_net = time.perf_counter()
    decoded = sample_solutions(
        policy,
        instance,
        n_solutions,
        seed,
        temperature=temperature,
        device=dev,
        fleet_aware=fleet_aware,
        decoder=decoder,
    )
    extra["network_s"] = time.perf_counter() - t_net
    extra["decoded_costs"] = [s.cost(instance) for s in decoded]
    extra["decoded_routes"] = [s.n_routes for s in decoded]
    if repair:
        decoded = _repair(instance, decoded, extra)
    solutions = decoded
    if local_search:
        solutions = _polish(instance, decoded, seed, start + setup_s, time_cap_s, extra)
    return make_result("earli", instance, solutions, time.perf_counter() - start - setup_s, extra=extra)


def warm_up(
    instances: Sequence[Instance] = (),
    checkpoint: str | Path | None = None,
    device: str | None = None,
    decoder: str = "auto",
    **_options: str,
) -> None:
    """What a process's first call on each of `instances` would pay once, paid now: the checkpoint found,
    loaded and hashed, the repair and polish code imported, one greedy decode (torch's first pass is slow).

    The evaluation's workers call it before their first job (olistvrp/evaluation/warm.py); `checkpoint`,
    `device` and `decoder` as for `earli_initializer` (other initializer options are ignored)."""
    dev = resolve_device(device)
    for instance in instances:
        path, _, _ = _checkpoint_path(instance, checkpoint)
        if path is None:
            continue
        policy, _ = _policy(str(path), path.stat().st_mtime_ns, str(dev))
        checkpoint_identity(path)
        sample_solutions(policy, instance, 1, 0, device=dev, decoder=decoder_for(dev, decoder))
    _helpers()


def _helpers() -> None:
    """Imports the polishing search and compiles the fleet repair (part of the uncharged set-up; later calls
    cost a dictionary look-up)."""
    import olistvrp.models.local_search  # noqa: F401
    from olistvrp.initializers import fleet_repair_kernel

    fleet_repair_kernel.warm_up()


def _repair(instance: Instance, decoded: list[Solution], extra: dict) -> list[Solution]:
    """Each decoded solution over the fleet budget repaired where the repair manages it."""
    from olistvrp.initializers.fleet_repair import repair_fleet, repair_summary

    t = time.perf_counter()
    repaired = [repair_fleet(instance, sol) for sol in decoded]
    extra.update(repair_summary([info for _, info in repaired]))
    extra["repair_s"] = time.perf_counter() - t
    return [sol for sol, _ in repaired]


def _polish(
    instance: Instance, decoded: list[Solution], seed: int, start: float, time_cap_s: float | None, extra: dict
) -> list[Solution]:
    """PyVRP local search on the decoded solutions that keep within the fleet
    budget. The others are passed on as decoded: the gating rule drops them
    anyway, and the search does not remove routes, so polishing them would only
    spend the solver's time. Past `time_cap_s` the rest are passed on unpolished."""
    from olistvrp.models.local_search import EARLI_POLISH, PolishSearch

    extra["local_search"] = EARLI_POLISH.record()
    t_ls = time.perf_counter()
    polished, skipped_cap, skipped_fleet = [], 0, 0
    search = None
    for sol in decoded:
        if sol.n_routes > instance.fleet:
            skipped_fleet += 1
            polished.append(sol)
        elif time_cap_s is not None and time.perf_counter() - start >= time_cap_s:
            skipped_cap += 1
            polished.append(sol)
        else:
            if search is None:  # built lazily: nothing to polish, nothing to build
                search = PolishSearch(instance, EARLI_POLISH, seed=seed)
            polished.append(search.improve(sol))
    extra["local_search_s"] = time.perf_counter() - t_ls
    extra["local_search_skipped_time_cap"] = skipped_cap
    extra["local_search_skipped_over_fleet"] = skipped_fleet
    return polished
