"""Imitation of a solver's solutions, an alternative to PPO (`olistvrp train --trainer imitation`).

PPO learns from one scalar per rollout; here every decoding step has a target.
A finite training set (`finite_set`) is solved once by a short run of a
metaheuristic (the expert, HGS by default; `expert_labels`, cached in the run
folder, so a stopped run keeps what it solved), within the fleet budget the
benchmark gives the instance. Each iteration then picks B
labelled instances and maximises the log-likelihood of their expert solutions
under the policy, with teacher forcing:

    loss = -mean over the steps t of the B rows of log pi(a*_t | s*_t)

where a* is the expert's tour written as the decoder writes one (customers,
a depot move after each route) and s* the states that tour passes through.
All T steps are scored in one pass (`policy.steps`), as PPO's re-evaluation.

An expert solution has many spellings: its routes may come in any order and,
where the matrix is symmetric, each may run either way. Each iteration draws
one spelling per instance (`teacher_actions`), so the policy learns the
expert's routes, not one arbitrary order; the coordinates also take one of the
8 symmetries of the unit box (costs are unchanged, only the node features
move).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from olistvrp.core.io import write_bytes_atomic
from olistvrp.instances.sampling import SampledBatch
from olistvrp.models.earli.data import TensorBatch
from olistvrp.models.earli.decode_torch import Rollout
from olistvrp.models.earli.env import CVRPEnv
from olistvrp.models.earli.policy import AttentionPolicy

EXPERTS = ("hgs", "pyvrp")


@dataclass(frozen=True)
class Label:
    """The expert's solution of one training instance."""

    index: int  # position in the finite training set
    fingerprint: int  # of the instance it solves (checked when read back)
    cost: int
    routes: tuple[tuple[int, ...], ...]


def fingerprint(batch: SampledBatch, i: int) -> int:
    """64 bits of the sha256 of instance i's matrix, demands and capacity."""
    digest = hashlib.sha256()
    for array in (batch.cost[i], batch.demand[i], batch.capacity[i]):
        digest.update(np.ascontiguousarray(array, dtype=np.int64).tobytes())
    return int.from_bytes(digest.digest()[:8], "little")


def solve_one(args: tuple[SampledBatch, int, str, float, int]) -> Label:
    """The expert's solution of a one-instance batch, labelled as instance i of the training set
    (one process's job). The instance gets the benchmark's fleet budget (`SampledBatch.instances`), so the
    policy does not learn to spend more vehicles than the evaluation allows; the cost is re-computed from
    the routes (`solvers.solve`)."""
    from olistvrp.solvers import solve

    one, i, expert, seconds, seed = args
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    (inst,) = one.instances(names=[f"train-{one.size}-{i}"])
    result = solve(inst, expert, seconds, seed=seed)
    if result.solution is None or not result.feasible:
        raise RuntimeError(
            f"the {expert} expert found no feasible solution for training instance {i} in "
            f"{seconds:g} s: {'; '.join(result.errors) or 'no solution returned'}"
        )
    return Label(i, fingerprint(one, 0), int(result.cost), result.solution.routes)


def _solve_or_reason(args: tuple[SampledBatch, int, str, float, int]) -> Label | str:
    """`solve_one`, with an expert that finds nothing answered by the reason (a process pool's job)."""
    try:
        return solve_one(args)
    except RuntimeError as error:
        return str(error)


def _line(label: Label) -> str:
    return (
        json.dumps(
            {
                "index": label.index,
                "fingerprint": label.fingerprint,
                "cost": label.cost,
                "routes": [list(r) for r in label.routes],
            }
        )
        + "\n"
    )


def read_labels(path: Path, batch: SampledBatch) -> dict[int, Label]:
    """The labels of `path` (JSON lines) that still match `batch`; a torn last line (a killed run) is skipped."""
    labels: dict[int, Label] = {}
    if not path.exists():
        return labels
    for line in path.read_text().splitlines():
        try:
            d = json.loads(line)
            label = Label(
                int(d["index"]),
                int(d["fingerprint"]),
                int(d["cost"]),
                tuple(tuple(int(c) for c in r) for r in d["routes"]),
            )
        except (ValueError, KeyError, TypeError):
            continue
        if label.index < len(batch) and label.fingerprint == fingerprint(batch, label.index):
            labels[label.index] = label
    return labels


def expert_labels(
    batch: SampledBatch,
    path: Path,
    *,
    expert: str = "hgs",
    seconds: float = 2.0,
    seed: int = 0,
    workers: int = 1,
    progress: bool = True,
    log: Callable[[str], None] = print,
    skip_failed: bool = False,
) -> list[Label | None]:
    """One expert label per instance of `batch`, solving only those `path` does not hold yet (appended as
    they finish, so a stopped run loses at most the solves in flight). Instance i is solved with seed + i.

    An instance the expert finds no feasible solution for stops the run (RuntimeError naming it), or, with
    `skip_failed`, is logged and left out: None in its place (a later run tries it again)."""
    from tqdm import tqdm

    if expert not in EXPERTS:
        raise ValueError(f"unknown expert {expert!r}; choose from {', '.join(EXPERTS)}")
    labels = read_labels(path, batch)
    if path.exists() and not path.read_bytes().endswith(b"\n") and path.stat().st_size:
        # A killed run's torn last line: keep the whole lines only, so the next append starts a line of its own.
        write_bytes_atomic(path, "".join(_line(label) for label in labels.values()).encode())
    missing = [i for i in range(len(batch)) if i not in labels]
    if labels and missing:
        log(f"{path}: {len(labels)} expert solutions kept, {len(missing)} to solve")
    if missing:
        path.parent.mkdir(parents=True, exist_ok=True)
        jobs = [(batch.take([i]), i, expert, seconds, seed + i) for i in missing]
        bar = tqdm(
            total=len(jobs), desc=f"expert solutions ({expert} {seconds:g} s, N={batch.size})", disable=not progress
        )

        def keep(label: Label | str) -> None:
            bar.update(1)
            if isinstance(label, str):
                if not skip_failed:
                    raise RuntimeError(label)
                log(f"{path}: {label}; left out of the labelled set")
                return
            labels[label.index] = label
            with open(path, "a") as fh:
                fh.write(_line(label))

        if workers <= 1:
            for job in jobs:
                keep(_solve_or_reason(job))
        else:
            import multiprocessing

            with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
                for label in pool.map(_solve_or_reason, jobs):
                    keep(label)
        bar.close()
    return [labels.get(i) for i in range(len(batch))]


def teacher_actions(
    labels: Sequence[Label], symmetric: Sequence[bool] | np.ndarray, rng: np.random.Generator
) -> torch.Tensor:
    """(B,T) the decoder's actions spelling each label: its routes in a random order, each reversed with
    probability 1/2 where its instance's matrix is symmetric, a depot move (0) after each route, padded
    with depot moves (what a finished row does)."""
    seqs = []
    for label, sym in zip(labels, symmetric, strict=False):
        order = rng.permutation(len(label.routes))
        flips = rng.random(len(label.routes)) < 0.5
        seq: list[int] = []
        for r, flip in zip(order, flips, strict=False):
            route = label.routes[r]
            seq.extend(reversed(route) if (sym and flip) else route)
            seq.append(0)
        seqs.append(seq)
    t = max(len(s) for s in seqs)
    out = torch.zeros(len(seqs), t, dtype=torch.long)
    for row, seq in enumerate(seqs):
        out[row, : len(seq)] = torch.as_tensor(seq, dtype=torch.long)
    return out


def forced_rollout(batch: TensorBatch, actions: torch.Tensor) -> Rollout:
    """The states a (B,T) action sequence passes through, recorded as `rollout(record=True)` does.
    Every action must be allowed where it is taken (a label that breaks capacity, visits a customer twice
    or misses one is refused)."""
    env = CVRPEnv(batch)
    actions = actions.to(batch.cost.device)
    out: dict[str, list[torch.Tensor]] = {k: [] for k in ("c", "cd", "op", "ac", "cl", "cur", "ctx", "m")}
    for t in range(actions.shape[1]):
        mask = env.mask()
        action = actions[:, t]
        allowed = mask.gather(1, action[:, None]).squeeze(1)
        if not bool(allowed.all()):
            row = int((~allowed).nonzero()[0, 0])
            raise ValueError(f"label of row {row}: move {t} to node {int(action[row])} is not allowed there")
        out["cur"].append(env.current)
        out["ctx"].append(env.context())
        out["m"].append(mask)
        info = env.step(action)
        out["c"].append(info.cost)
        out["cd"].append(info.closed)
        out["op"].append(info.opened)
        out["ac"].append(info.active)
        out["cl"].append(info.closed_load)
    if not env.all_finished():
        raise ValueError("a label does not serve every customer and return to the depot")
    s = {k: torch.stack(v, dim=1) for k, v in out.items()}
    return Rollout(
        actions=actions,
        logp=torch.zeros(actions.shape, device=actions.device),
        values=None,
        step_cost=s["c"],
        closed_load=s["cl"],
        closed=s["cd"],
        opened=s["op"],
        active=s["ac"],
        current=s["cur"],
        context=s["ctx"],
        mask=s["m"],
    )


def box_symmetry(batch: TensorBatch, k: torch.Tensor | int) -> TensorBatch:
    """The batch with its (unit-box) coordinates under symmetry k of 8 (one per row, or one for all):
    bit 0 mirrors x, bit 1 mirrors y, bit 2 swaps the axes. Costs are untouched."""
    k = torch.as_tensor(k, device=batch.xy.device).reshape(-1, 1).expand(batch.batch_size, 1)
    x, y = batch.xy[..., 0], batch.xy[..., 1]
    x = torch.where((k & 1).bool(), 1.0 - x, x)
    y = torch.where((k & 2).bool(), 1.0 - y, y)
    swap = (k & 4).bool()
    x, y = torch.where(swap, y, x), torch.where(swap, x, y)
    return TensorBatch(
        batch.cost, batch.cost_norm, batch.demand, batch.capacity, torch.stack([x, y], dim=-1), batch.scale
    )


def imitation_update(
    policy: AttentionPolicy,
    optimizer: torch.optim.Optimizer,
    batch: TensorBatch,
    actions: torch.Tensor,
    max_grad_norm: float = 1.0,
) -> dict[str, float]:
    """One teacher-forced step: minimise the mean negative log-likelihood of the labels' moves.
    Returns the loss, the share of moves the policy's argmax already takes, and the labels' cost."""
    ro = forced_rollout(batch, actions)
    logits, _ = policy.steps(policy.encode(batch), ro.current, ro.context, ro.mask)
    logp_all = torch.log_softmax(logits, dim=-1)
    logp = logp_all.gather(2, ro.actions[:, :, None]).squeeze(2)
    act = ro.active
    n_act = act.sum().clamp_min(1)
    loss = -torch.where(act, logp, torch.zeros_like(logp)).sum() / n_act
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(policy.parameters(), max_grad_norm)
    optimizer.step()
    with torch.no_grad():
        agree = ((logits.argmax(dim=2) == ro.actions) & act).sum() / n_act
    return {
        "loss": float(loss.detach()),
        "agree": float(agree),
        "cost": float((ro.total_cost.double() / batch.scale).mean()),
        "routes": float(ro.n_routes.double().mean()),
    }


@dataclass(frozen=True)
class LabelledSet:
    """A finite training set with one expert solution per instance."""

    batch: SampledBatch
    labels: tuple[Label, ...]
    symmetric: np.ndarray  # (K,) bool: cost[i, j] == cost[j, i] everywhere (its routes may be reversed)

    @classmethod
    def of(cls, batch: SampledBatch, labels: Sequence[Label]) -> LabelledSet:
        if len(labels) != len(batch):
            raise ValueError(f"{len(labels)} labels for {len(batch)} instances")
        sym = np.array([np.array_equal(c, c.T) for c in batch.cost])
        return cls(batch, tuple(labels), sym)

    def draw(
        self, n: int, rng: np.random.Generator, device: torch.device | str = "cpu"
    ) -> tuple[TensorBatch, torch.Tensor]:
        """n labelled instances drawn with replacement, each under a random box symmetry, and the actions of
        one random spelling of each one's expert solution."""
        idx = rng.integers(len(self.labels), size=n)
        actions = teacher_actions([self.labels[i] for i in idx], self.symmetric[idx], rng)
        batch = box_symmetry(
            TensorBatch.from_sampled(self.batch.take(idx), device),
            torch.as_tensor(rng.integers(8, size=n), device=device),
        )
        return batch, actions.to(device)
