"""Curriculum training of the EARLI policy (PPO, POMO-style REINFORCE or imitation), resumable,
validated every epoch.

A run is a sequence of stages over instance sizes (e.g. 50 -> 100); each
stage fine-tunes the previous stage's weights with its own learning rate and
regularisation, and writes its own checkpoint `earli-<kind>-<size>.pt`
(rewritten after every epoch, so a run can be stopped at any time). The
training state (`state.pt`: weights, optimizer, RNG states, position and
the validation curve) is written after every epoch too; `resume=True`
continues from it.

Validation: a fixed set per size (same seed for every run, disjoint from
training draws), its best-known costs from a short PyVRP run cached in
`val/`, and per epoch the greedy gap to them and the share of instances at the
fleet lower bound ceil(sum d / Q).

Algorithms (`algo`): "ppo" (`rl.ppo.ppo_update`, one rollout per instance,
`stage.batch` instances per iteration) or "pomo" (`rl.pomo.pomo_update`,
`pomo_k` rollouts per instance and their mean return as the baseline). POMO
draws B = max(1, stage.batch // pomo_k) instances per iteration, so both
decode the same number of rollout rows per iteration (B * pomo_k =
stage.batch when pomo_k divides it) and are compared at equal rows.
"imitation" (`rl.imitation`) needs a finite training set: it is solved once by
the expert solver (cached in `labels/`), and every iteration scores
`stage.batch` of its expert solutions by teacher forcing.

Training data: fresh draws from the source every iteration, or with
`train_instances` = K a finite set of K instances per size, drawn once from
its own seed (`finite_source`), from which every iteration draws its batch
with replacement.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from olistvrp.core.instance import Instance
from olistvrp.core.io import sweep_temporaries, write_bytes_atomic, write_json_atomic
from olistvrp.instances.sampling import SampledBatch
from olistvrp.models.earli.checkpoint import read_checkpoint, save_checkpoint
from olistvrp.models.earli.data import TensorBatch
from olistvrp.models.earli.decode_torch import rollout
from olistvrp.models.earli.imitation import imitation_update
from olistvrp.models.earli.infer import resolve_device
from olistvrp.models.earli.policy import AttentionPolicy, PolicyConfig, init_weights
from olistvrp.models.earli.pomo import pomo_update
from olistvrp.models.earli.ppo import PPOConfig, ppo_update

VAL_SEED = 20_240_000  # validation draws: fixed across runs, far from training seeds
ALGOS = ("ppo", "pomo", "imitation")
FINITE_SET_STREAM = 7  # instance i of the finite training set of size N: default_rng([seed, N, 7, i])


@dataclass(frozen=True)
class Stage:
    size: int
    minutes: float | None = None  # wall-time budget of the stage ...
    epochs: int | None = None  # ... or a fixed number of epochs (deterministic)
    lr: float = 3e-4
    lam: float = 0.0
    batch: int = 64


@dataclass(frozen=True)
class TrainConfig:
    dataset: str = "synthetic"  # "synthetic" or a dataset folder built by `olistvrp build`
    stages: tuple[Stage, ...] = (Stage(50, minutes=1.0), Stage(100, minutes=1.0))
    seed: int = 0
    iters_per_epoch: int = 10
    reg: str = "capacity"
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    val_n: int = 32
    val_seconds: float = 2.0  # PyVRP seconds per validation instance (best-known costs)
    threads: int = 1
    init_from: str | None = None  # fine-tune from this checkpoint's weights (its history is carried over)
    device: str = "cpu"  # torch device for the model and its batches, e.g. "cuda"
    algo: str = "ppo"  # "ppo", "pomo" (shared-baseline REINFORCE, see rl.pomo) or "imitation" (rl.imitation)
    pomo_k: int = 8  # pomo: rollouts per instance
    train_instances: int | None = None  # a finite training set of this many instances per size (None: fresh draws)
    expert: str = "hgs"  # imitation: the solver whose solutions are imitated ...
    expert_seconds: float = 2.0  # ... its time per training instance ...
    expert_workers: int = 1  # ... and how many processes solve them

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"unknown training algorithm {self.algo!r}; choose from {', '.join(ALGOS)}")
        if self.pomo_k < 2:
            raise ValueError(f"pomo_k must be >= 2 (the baseline is the mean of an instance's rows), got {self.pomo_k}")
        if self.train_instances is not None and self.train_instances < 1:
            raise ValueError(f"train_instances must be >= 1 (or None for fresh draws), got {self.train_instances}")
        if self.algo == "imitation":
            from olistvrp.models.earli.imitation import EXPERTS

            if self.train_instances is None:
                raise ValueError("imitation learns from a finite set of solved instances: give train_instances")
            if self.expert not in EXPERTS:
                raise ValueError(f"unknown expert {self.expert!r}; choose from {', '.join(EXPERTS)}")
            if self.expert_seconds <= 0 or self.expert_workers < 1:
                raise ValueError(
                    f"expert_seconds must be > 0 and expert_workers >= 1, got "
                    f"{self.expert_seconds} and {self.expert_workers}"
                )

    def instances_per_iteration(self, stage: Stage) -> int:
        """Instances drawn per iteration: the stage's batch for PPO and imitation, batch // pomo_k (at least 1)
        for POMO."""
        return max(1, stage.batch // self.pomo_k) if self.algo == "pomo" else stage.batch

    def rows_per_iteration(self, stage: Stage) -> int:
        """Rollout rows decoded (or, for imitation, scored) per iteration."""
        return self.instances_per_iteration(stage) * self.pomo_k if self.algo == "pomo" else stage.batch

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["stages"] = [asdict(s) for s in self.stages]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        d = dict(d)
        d["stages"] = tuple(Stage(**s) for s in d["stages"])
        d["policy"] = PolicyConfig(**d["policy"])
        d["ppo"] = PPOConfig(**d["ppo"])
        return cls(**d)


# ---------------------------------------------------------------- data sources


@dataclass(frozen=True)
class Source:
    """Where training and validation instances come from."""

    kind: str  # "synthetic" | "city"
    name: str
    sample: Callable[[int, int, np.random.Generator], Any]  # (size, n, rng) -> SampledBatch (train draws)
    sample_val: Callable[[int, int, np.random.Generator], Any]


def finite_set(source: Source, size: int, k: int, seed: int) -> SampledBatch:
    """The finite training set of `size`: K instances, instance i drawn from the source's train sampler
    with its own `default_rng([seed, size, FINITE_SET_STREAM, i])`, so sets of different K nest
    (the first instances are the same) and none shares the batch rng's stream."""
    return SampledBatch.concat(
        [source.sample(size, 1, np.random.default_rng([seed, size, FINITE_SET_STREAM, i])) for i in range(k)]
    )


def finite_source(source: Source, k: int, seed: int) -> Source:
    """`source` with its training draws replaced by a finite set: K instances per size (`finite_set`,
    drawn at the first request for that size and kept in memory), from which `sample(size, n, rng)`
    picks n with replacement using `rng`. Validation draws are unchanged."""
    if k < 1:
        raise ValueError(f"a finite training set needs k >= 1 instances, got {k}")
    sets: dict[int, Any] = {}

    def sample(size: int, n: int, rng: np.random.Generator) -> Any:
        if size not in sets:
            sets[size] = finite_set(source, size, k, seed)
        return sets[size].take(rng.integers(k, size=n))

    return Source(source.kind, source.name, sample, source.sample_val)


def make_source(dataset: str) -> Source:
    if dataset == "synthetic":
        from olistvrp.instances import synthetic

        return Source(
            "synthetic",
            "synthetic",
            synthetic.sample_batch,
            lambda size, n, rng: synthetic.sample_batch(size, n, rng, split="val"),
        )
    folder = Path(dataset)
    if not folder.is_dir():
        raise FileNotFoundError(
            f"{folder}: dataset folder not found (build it with `olistvrp build`, or use --dataset synthetic)"
        )
    from olistvrp.instances.sampling import PoolSampler

    train = PoolSampler.from_dataset(folder, "train")
    try:
        val = PoolSampler.from_dataset(folder, "val")
    except FileNotFoundError as error:
        raise FileNotFoundError(f"{folder}: the validation pool is missing ({error})") from error
    # PoolSampler.sample takes (n_instances, size, rng); Source callables take (size, n, rng).
    return Source(
        "city",
        folder.name,
        lambda size, n, rng: train.sample(n, size, rng),
        lambda size, n, rng: val.sample(n, size, rng),
    )


# ---------------------------------------------------------------- validation


@dataclass(frozen=True)
class ValSet:
    size: int
    batch: TensorBatch
    reference: np.ndarray  # (V,) best-known costs (PyVRP)
    lower_bound: np.ndarray  # (V,) ceil(sum d / Q)
    reference_routes: np.ndarray


def _val_instances(sampled: Any) -> list[Instance]:
    out = []
    for i in range(len(sampled)):
        n = sampled.cost.shape[1]
        out.append(
            Instance(
                name=f"val-{n}-{i}",
                cost=sampled.cost[i],
                demand=sampled.demand[i],
                capacity=int(sampled.capacity[i]),
                fleet=n - 1,
                x=sampled.xy[i, :, 0],
                y=sampled.xy[i, :, 1],
            )
        )
    return out


def validation_set(source: Source, size: int, n: int, seconds: float, cache_dir: Path, log: Callable = print) -> ValSet:
    """The fixed validation instances of `size` and their best-known costs (computed once, cached).

    The reference costs are PyVRP's through `olistvrp.solvers.solve`, the harness's one way to run a
    solver (verified routes, recomputed cost); a run without a verified feasible answer stops here."""
    from olistvrp.solvers import solve

    sampled = source.sample_val(size, n, np.random.default_rng([VAL_SEED, size]))
    instances = _val_instances(sampled)
    key = f"{source.name}-n{size}-v{n}-s{seconds:g}"
    path = cache_dir / f"val-{key}.json"
    fingerprint = int(sum(int(inst.cost.sum()) + int(inst.demand.sum()) for inst in instances))
    cached = json.loads(path.read_text()) if path.exists() else None
    if cached is not None and cached.get("fingerprint") != fingerprint:
        log(f"validation cache {path} was built from other instances; recomputing")
        cached = None
    if cached is None:
        from tqdm import tqdm

        costs, routes, version = [], [], "pyvrp"
        for inst in tqdm(instances, desc=f"best-known costs n={size} (PyVRP {seconds:g} s each)", leave=False):
            result = solve(inst, "pyvrp", seconds, seed=0)
            if not result.feasible:
                why = "; ".join(result.errors) or "none found"
                raise RuntimeError(f"PyVRP gave no verified feasible solution for {inst.name} in {seconds:g} s: {why}")
            costs.append(int(result.cost))
            routes.append(result.n_routes)
            version = result.solver_version
        cached = {
            "dataset": source.name,
            "size": size,
            "n": n,
            "seconds": seconds,
            "solver": f"{version} through olistvrp.solvers.solve",
            "fingerprint": fingerprint,
            "costs": costs,
            "routes": routes,
        }
        write_json_atomic(path, cached)
    lb = np.array([inst.fleet_lower_bound for inst in instances])
    return ValSet(
        size,
        TensorBatch.from_sampled(sampled),
        np.array(cached["costs"], dtype=np.float64),
        lb,
        np.array(cached["routes"]),
    )


def validate(policy: AttentionPolicy, val: ValSet) -> dict[str, float]:
    """Greedy decoding on the validation set: mean gap (%) and fleet-bound rate."""
    ro = rollout(policy, val.batch, greedy=True)
    cost = ro.total_cost.cpu().numpy().astype(np.float64)
    routes = ro.n_routes.cpu().numpy()
    gap = (cost - val.reference) / val.reference * 100
    return {
        "size": val.size,
        "gap_pct": float(gap.mean()),
        "fleet_bound_rate": float((routes <= val.lower_bound).mean()),
        "routes_over_bound": float((routes - val.lower_bound).mean()),
    }


# ---------------------------------------------------------------- training


def _plot_curve(curve: list[dict], path: Path) -> None:
    from olistvrp.core.plotting import pyplot, save_figure

    if not curve:
        return
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    sizes = sorted({v["size"] for e in curve for v in e["val"]})
    for size in sizes:
        pts = [(e["train_minutes"], v) for e in curve for v in e["val"] if v["size"] == size]
        t = [p[0] for p in pts]
        a1.plot(t, [p[1]["gap_pct"] for p in pts], marker=".", label=f"val N={size}")
        a2.plot(t, [100 * p[1]["fleet_bound_rate"] for p in pts], marker=".", label=f"val N={size}")
    for e0, e1 in zip(curve, curve[1:], strict=False):
        if e1["stage_size"] != e0["stage_size"]:
            for ax in (a1, a2):
                ax.axvline(e0["train_minutes"], color="grey", lw=0.8, ls="--")
    a1.set(xlabel="training wall time (min, 1 CPU thread)", ylabel="greedy gap to PyVRP best-known (%)")
    a2.set(xlabel="training wall time (min, 1 CPU thread)", ylabel="instances at fleet lower bound (%)")
    a1.grid(alpha=0.3)
    a2.grid(alpha=0.3)
    a1.legend()
    fig.tight_layout()
    save_figure(fig, path)


def _init_from(policy: AttentionPolicy, state: dict, cfg: TrainConfig, log: Callable) -> None:
    payload = read_checkpoint(cfg.init_from)
    if PolicyConfig(**payload["policy_config"]) != cfg.policy:
        raise ValueError(
            f"{cfg.init_from}: its model {payload['policy_config']} differs from the requested "
            f"{cfg.policy.to_dict()} (pass the same --width/--heads/--layers/--ff)"
        )
    policy.load_state_dict(payload["state_dict"])
    meta = payload["meta"]
    # Time and instances already spent count towards this model's training budget.
    state["seconds"] = float(meta.get("seconds_trained", 0.0))
    state["instances"] = int(meta.get("instances_seen", 0))
    state["rows"] = int(meta.get("rows_seen", state["instances"]))
    state["epochs_total"] = int(meta.get("epochs", 0))
    state["curve"] = list(meta.get("curve", []))
    state["init_from"] = {
        "path": str(cfg.init_from),
        "kind": meta.get("kind"),
        "dataset": meta.get("dataset"),
        "size": meta.get("size"),
    }
    log(
        f"initialised from {cfg.init_from} ({meta.get('kind')} N={meta.get('size')}, "
        f"{state['seconds'] / 60:.1f} min trained)"
    )


def _meta(cfg: TrainConfig, source: Source, stage_index: int, state: dict) -> dict[str, Any]:
    stage = cfg.stages[stage_index]
    return {
        "kind": source.kind,
        "dataset": source.name,
        "size": stage.size,
        "stage_index": stage_index,
        "reg": cfg.reg,
        "lam": stage.lam,
        "seed": cfg.seed,
        "algo": cfg.algo,
        "pomo_k": cfg.pomo_k if cfg.algo == "pomo" else None,
        "train_instances": cfg.train_instances,
        "expert": {"solver": cfg.expert, "seconds": cfg.expert_seconds} if cfg.algo == "imitation" else None,
        "train_config": cfg.to_dict(),
        "seconds_trained": state["seconds"],
        "epochs": state["epochs_total"],
        "instances_seen": state["instances"],
        "rows_seen": state.get("rows", state["instances"]),
        "curve": state["curve"],
        "init_from": state.get("init_from"),
        "last_val": state["curve"][-1]["val"] if state["curve"] else None,
        "torch": torch.__version__,
    }


def _log_up_to(path: Path, epochs: int, log: Callable[[str], None]) -> None:
    """Keep only the log lines of the epochs the training state holds: a run killed after an
    epoch's line but before its state write redoes that epoch on resume (a torn line goes too)."""
    if not path.exists():
        return
    kept, dropped = [], 0
    for line in path.read_text().splitlines():
        try:
            epoch = json.loads(line)["epoch"]
        except (ValueError, KeyError, TypeError):
            epoch = None
        if isinstance(epoch, int) and epoch <= epochs:
            kept.append(line + "\n")
        else:
            dropped += 1
    if dropped:
        write_bytes_atomic(path, "".join(kept).encode())
        log(f"{path}: dropped {dropped} line(s) past the saved state (epoch {epochs}); those epochs run again")


def _labelled_set(cfg: TrainConfig, source: Source, size: int, out: Path, progress: bool, log: Callable[[str], None]):
    """The finite training set of `size` drawn from `source` with its expert solutions (solved once, cached
    in `out`)."""
    from olistvrp.models.earli.imitation import LabelledSet, expert_labels

    train_set = finite_set(source, size, cfg.train_instances, cfg.seed)
    path = out / "labels" / f"n{size}-k{cfg.train_instances}-{cfg.expert}-{cfg.expert_seconds:g}s-fleet.jsonl"
    labels = expert_labels(
        train_set,
        path,
        expert=cfg.expert,
        seconds=cfg.expert_seconds,
        seed=cfg.seed,
        workers=cfg.expert_workers,
        progress=progress,
        log=log,
    )
    costs = np.array([lab.cost for lab in labels], dtype=np.float64)
    log(
        f"imitating {len(labels)} {cfg.expert} solutions of N={size} ({cfg.expert_seconds:g} s each, "
        f"mean cost {costs.mean():.1f}, {np.mean([len(lab.routes) for lab in labels]):.1f} routes)"
    )
    return LabelledSet.of(train_set, labels)


def train(
    cfg: TrainConfig,
    out: str | Path,
    *,
    resume: bool = False,
    log: Callable[[str], None] = print,
    progress: bool = True,
) -> list[Path]:
    """Run (or continue) the curriculum; returns the per-stage checkpoint paths."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    state_path = out / "state.pt"
    for path in sweep_temporaries(out, recursive=True):
        log(f"removed {path} (half-written by a killed earlier run)")
    torch.set_num_threads(cfg.threads)
    base_source = make_source(cfg.dataset)
    source = base_source
    if cfg.train_instances is not None:
        source = finite_source(base_source, cfg.train_instances, cfg.seed)
    dev = resolve_device(cfg.device)
    policy = AttentionPolicy(cfg.policy)
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator(device=dev).manual_seed(cfg.seed)
    init_weights(policy, torch.Generator().manual_seed(cfg.seed))  # explicit generator, not torch's global RNG
    policy.to(dev)
    state: dict[str, Any] = {
        "stage": 0,
        "stage_epochs": 0,
        "stage_seconds": 0.0,
        "seconds": 0.0,
        "epochs_total": 0,
        "instances": 0,
        "rows": 0,
        "curve": [],
    }
    optim_state = None
    if resume and state_path.exists():
        payload = read_checkpoint(state_path)
        saved = TrainConfig.from_dict(payload["meta"]["train_config"])
        if saved.policy != cfg.policy or saved.dataset != cfg.dataset:
            raise ValueError(
                f"{state_path}: resuming needs the same model and dataset as the saved run "
                f"(saved {saved.policy}, dataset {saved.dataset!r})"
            )
        for name in ("algo", "pomo_k", "train_instances", "expert", "expert_seconds"):
            relevant = {
                "pomo_k": cfg.algo == "pomo",
                "expert": cfg.algo == "imitation",
                "expert_seconds": cfg.algo == "imitation",
            }.get(name, True)
            if getattr(saved, name) != getattr(cfg, name) and relevant:
                raise ValueError(
                    f"{state_path}: resuming needs the same {name} as the saved run "
                    f"(saved {getattr(saved, name)!r}, now {getattr(cfg, name)!r}); "
                    "start a new run with --init to change it"
                )
        policy.load_state_dict(payload["state_dict"])
        state = payload["train_state"]
        state.setdefault("rows", state["instances"])  # states written before rows were counted (PPO: one each)
        rng.bit_generator.state = payload["numpy_rng"]
        gen.set_state(payload["torch_rng"])
        optim_state = payload["optimizer"]
        _log_up_to(out / "log.jsonl", state["epochs_total"], log)
        log(
            f"resuming from {state_path}: stage {state['stage']} "
            f"(N={cfg.stages[min(state['stage'], len(cfg.stages) - 1)].size}), "
            f"{state['stage_epochs']} epochs, {state['seconds'] / 60:.1f} min trained"
        )
    else:
        if resume:
            log(f"--resume: no {state_path} yet; starting a new run")
        if cfg.init_from:
            _init_from(policy, state, cfg, log)
    val_sizes = sorted({s.size for s in cfg.stages})
    val_sets = {size: validation_set(source, size, cfg.val_n, cfg.val_seconds, out / "val", log) for size in val_sizes}
    val_sets = {size: replace(v, batch=v.batch.to(dev)) for size, v in val_sets.items()}
    paths = [out / f"earli-{source.kind}-{s.size}.pt" for s in cfg.stages]
    while state["stage"] < len(cfg.stages):
        si = state["stage"]
        stage = cfg.stages[si]
        ppo_cfg = replace(cfg.ppo, lr=stage.lr, lam=stage.lam, reg=cfg.reg)
        optimizer = torch.optim.Adam(policy.parameters(), lr=stage.lr)
        if optim_state is not None:
            optimizer.load_state_dict(optim_state)
            optim_state = None
            for group in optimizer.param_groups:  # the configuration given now wins (e.g. a new --lr on resume)
                if group["lr"] != stage.lr:
                    log(f"learning rate {group['lr']:g} -> {stage.lr:g} (from the current configuration)")
                    group["lr"] = stage.lr
        labelled = _labelled_set(cfg, base_source, stage.size, out, progress, log) if cfg.algo == "imitation" else None
        budget_s = None if stage.minutes is None else stage.minutes * 60
        if budget_s is None and stage.epochs is None:
            raise ValueError(f"stage N={stage.size} has neither minutes nor epochs")
        bar = tqdm(
            total=stage.epochs if stage.epochs is not None else round(budget_s),
            initial=(
                state["stage_epochs"]
                if stage.epochs is not None
                else min(round(state["stage_seconds"]), round(budget_s))
            ),
            desc=f"stage {si + 1}/{len(cfg.stages)} N={stage.size}",
            unit="ep" if stage.epochs is not None else "s",
            disable=not progress,
        )
        while True:
            done_by_epochs = stage.epochs is not None and state["stage_epochs"] >= stage.epochs
            done_by_time = budget_s is not None and state["stage_seconds"] >= budget_s
            if done_by_epochs or done_by_time:
                break
            t0 = time.perf_counter()
            stats = []
            n_inst = cfg.instances_per_iteration(stage)
            for _ in range(cfg.iters_per_epoch):
                if labelled is not None:
                    batch, actions = labelled.draw(n_inst, rng, dev)
                    stats.append(imitation_update(policy, optimizer, batch, actions, cfg.ppo.max_grad_norm))
                elif cfg.algo == "pomo":
                    batch = TensorBatch.from_sampled(source.sample(stage.size, n_inst, rng), dev)
                    stats.append(pomo_update(policy, optimizer, batch, ppo_cfg, gen, cfg.pomo_k))
                else:
                    batch = TensorBatch.from_sampled(source.sample(stage.size, n_inst, rng), dev)
                    stats.append(ppo_update(policy, optimizer, batch, ppo_cfg, gen))
                state["instances"] += n_inst
                state["rows"] += cfg.rows_per_iteration(stage)
            vals = [validate(policy, val_sets[size]) for size in val_sizes]
            dt = time.perf_counter() - t0
            state["stage_seconds"] += dt
            state["seconds"] += dt
            state["stage_epochs"] += 1
            state["epochs_total"] += 1
            mean = {k: float(np.mean([s[k] for s in stats])) for k in stats[0]}
            entry = {
                "epoch": state["epochs_total"],
                "stage_size": stage.size,
                "train_minutes": state["seconds"] / 60,
                "instances": state["instances"],
                "rows": state["rows"],
                "train": mean,
                "val": vals,
            }
            state["curve"].append(entry)
            here = next(v for v in vals if v["size"] == stage.size)
            bar.set_postfix(gap=f"{here['gap_pct']:.1f}%", fleet=f"{100 * here['fleet_bound_rate']:.0f}%")
            bar.update(1 if stage.epochs is not None else min(round(dt), max(0, bar.total - bar.n)))
            with open(out / "log.jsonl", "a") as fh:
                fh.write(json.dumps(entry) + "\n")
            meta = _meta(cfg, source, si, state)
            save_checkpoint(paths[si], policy, meta)
            save_checkpoint(
                state_path,
                policy,
                meta,
                extra={
                    "train_state": state,
                    "optimizer": optimizer.state_dict(),
                    "numpy_rng": rng.bit_generator.state,
                    "torch_rng": gen.get_state(),
                },
            )
            _plot_curve(state["curve"], out / "curve.png")
        bar.close()
        log(
            f"stage N={stage.size} done: {state['stage_epochs']} epochs, {state['stage_seconds'] / 60:.1f} min "
            f"-> {paths[si]}"
        )
        state["stage"] += 1
        state["stage_epochs"] = 0
        state["stage_seconds"] = 0.0
        meta = _meta(cfg, source, si, state)
        # The next stage starts a fresh optimizer (its own learning rate), so none is stored here.
        save_checkpoint(
            state_path,
            policy,
            meta,
            extra={
                "train_state": state,
                "optimizer": None,
                "numpy_rng": rng.bit_generator.state,
                "torch_rng": gen.get_state(),
            },
        )
    return paths
