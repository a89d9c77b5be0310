"""The `earli` initializer: K solutions from one batched pass of the trained
policy (1 greedy + K-1 sampled at temperature 0.3), each polished by PyVRP's
local search, then the shared fleet gating rule (`baselines.gating.gate`).

The checkpoint is the given one (argument, else $OLISTVRP_EARLI_CHECKPOINT),
else the shipped one (olistvrp/checkpoints/)
of the instance's kind (synthetic vs city) trained nearest to its size. With
no checkpoint at all the initializer says so (stderr and `fallback`) and the
gating rule's fallback (nearest neighbour, else the solver's own start) takes
over. The whole call is timed: that is what the solver's budget is charged.
"""

from __future__ import annotations

import math
import os
import sys
import time
from functools import lru_cache
from pathlib import Path

import torch

from olistvrp.initializers import InitResult, check_arguments, make_result
from olistvrp.instance import Instance, Solution
from olistvrp.rl.checkpoint import load_checkpoint, read_checkpoint
from olistvrp.rl.data import from_instances
from olistvrp.rl.decode import rollout
from olistvrp.rl.policy import AttentionPolicy

SHIPPED_DIR = Path(__file__).resolve().parents[1] / "checkpoints"
TEMPERATURE = 0.3  # sampling temperature of the reference implementation
# Lets a harness that calls initializers by registry name (4 arguments) pick a checkpoint.
CHECKPOINT_ENV = "OLISTVRP_EARLI_CHECKPOINT"


def instance_kind(instance: Instance) -> str:
    return "synthetic" if instance.city == "synthetic" else "city"


@lru_cache(maxsize=None)
def _shipped(folder: str) -> tuple[tuple[str, str, int], ...]:
    """(path, kind, size) of every checkpoint in `folder`."""
    found = []
    for path in sorted(Path(folder).glob("*.pt")):
        meta = read_checkpoint(path)["meta"]
        found.append((str(path), str(meta["kind"]), int(meta["size"])))
    return tuple(found)


def choose_checkpoint(instance: Instance, folder: Path | None = None) -> tuple[Path | None, str | None]:
    """The shipped checkpoint of the instance's kind nearest in size (log scale),
    and a note when only another kind was available (None if it matched)."""
    folder = SHIPPED_DIR if folder is None else Path(folder)
    shipped = _shipped(str(folder)) if folder.is_dir() else ()
    if not shipped:
        return None, None
    kind = instance_kind(instance)
    same = [s for s in shipped if s[1] == kind]
    pool = same or list(shipped)
    path, found_kind, size = min(pool, key=lambda s: (abs(math.log(s[2] / instance.size)), s[2], s[0]))
    note = None if same else f"no {kind} checkpoint shipped; used the {found_kind} one for N={size}"
    return Path(path), note


@lru_cache(maxsize=8)
def _policy(path: str, mtime: float) -> tuple[AttentionPolicy, dict]:
    return load_checkpoint(path)


def sample_solutions(
    policy: AttentionPolicy, instance: Instance, n_solutions: int, seed: int, temperature: float = TEMPERATURE
) -> list[Solution]:
    """One batched pass: row 0 greedy, rows 1.. sampled with an explicit generator."""
    batch = from_instances([instance])
    greedy = torch.zeros(n_solutions, dtype=torch.bool)
    greedy[0] = True
    gen = torch.Generator().manual_seed(int(seed))
    ro = rollout(policy, batch, n_per_instance=n_solutions, greedy=greedy, temperature=temperature, generator=gen)
    return [Solution.from_giant_tour(row) for row in ro.actions.tolist()]


def earli_initializer(
    instance: Instance,
    n_solutions: int = 8,
    seed: int = 0,
    time_cap_s: float | None = None,
    checkpoint: str | Path | None = None,
    *,
    local_search: bool = True,
) -> InitResult:
    """Registry entry `earli`. `time_cap_s` stops the local search early (the
    solutions not yet polished are kept as decoded; `extra` says how many)."""
    from baselines.gating import gate

    check_arguments("earli", n_solutions, time_cap_s)
    start = time.perf_counter()
    note = None
    source = "argument"
    if checkpoint is None and os.environ.get(CHECKPOINT_ENV):
        checkpoint, source = os.environ[CHECKPOINT_ENV], f"${CHECKPOINT_ENV}"
    if checkpoint is not None:
        path = Path(checkpoint)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: EARLI checkpoint not found (given by {source})")
    else:
        path, note = choose_checkpoint(instance)
        source = "shipped"
    extra: dict = {"n_requested": int(n_solutions), "seed": int(seed), "temperature": TEMPERATURE,
                   "checkpoint_source": source}
    if path is None or n_solutions == 0:
        why = (f"earli: no checkpoint in {SHIPPED_DIR} (train one with `olistvrp train` or pass --checkpoint)"
               if path is None else "earli: 0 solutions requested")
        if path is None:
            print(f"warning: {why}; falling back to the gating rule's fallback", file=sys.stderr)
        result = make_result("earli", instance, (), time.perf_counter() - start, fallback=why, extra=extra)
        return gate(instance, result)
    t_load = time.perf_counter()
    policy, meta = _policy(str(path), path.stat().st_mtime)
    extra.update({"checkpoint": str(path), "checkpoint_kind": meta["kind"], "checkpoint_size": meta["size"],
                  "load_s": time.perf_counter() - t_load})
    if note:
        extra["checkpoint_note"] = note
    t_net = time.perf_counter()
    decoded = sample_solutions(policy, instance, n_solutions, seed)
    extra["network_s"] = time.perf_counter() - t_net
    extra["decoded_costs"] = [s.cost(instance) for s in decoded]
    extra["decoded_routes"] = [s.n_routes for s in decoded]
    solutions = decoded
    if local_search:
        solutions = _polish(instance, decoded, seed, start, time_cap_s, extra)
    result = make_result("earli", instance, solutions, time.perf_counter() - start, extra=extra)
    return gate(instance, result)


def _polish(instance: Instance, decoded: list[Solution], seed: int, start: float, time_cap_s: float | None,
            extra: dict) -> list[Solution]:
    """PyVRP local search on the decoded solutions that keep within the fleet
    budget. The others are passed on as decoded: the gating rule drops them
    anyway, and the search does not remove routes, so polishing them would only
    spend the solver's time. Past `time_cap_s` the rest are passed on unpolished."""
    from olistvrp.rl.search import InstanceSearch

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
                search = InstanceSearch(instance, instance.fleet, seed=seed)
            polished.append(search.improve(sol))
    extra["local_search_s"] = time.perf_counter() - t_ls
    extra["local_search_skipped_time_cap"] = skipped_cap
    extra["local_search_skipped_over_fleet"] = skipped_fleet
    return polished
