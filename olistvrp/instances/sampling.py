"""Instances from a pool: N-1 distinct customers (drawn WITHOUT replacement)
and one depot, costs cut from the stored pool matrix (no OSRM call).

`PoolSampler` keeps the pool in memory (or memory-mapped) and samples batches
with numpy fancy indexing, fast enough for RL training to never wait on I/O;
`SampledBatch.instances()` turns a batch into `Instance`s with fleet budgets.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from olistvrp.core.instance import Instance
from olistvrp.instances.fleet import DEFAULT_NODE_LIMIT, DEFAULT_TIME_CAP_S, fleet_budgets

DEFAULT_CAPACITY = 160_000  # millilitres (160 L, the paper's vehicle)


# The per-instance arrays of a SampledBatch (first axis = instance); the other fields are shared.
_ROW_ARRAYS = ("nodes", "cost", "demand", "xy", "capacity", "lat", "lng", "ids")


@dataclass(frozen=True, eq=False)
class SampledBatch:
    """B instances of N nodes each, as stacked arrays (column 0 is the depot)."""

    nodes: np.ndarray  # (B, N) int64 pool rows (matrix rows); column 0 the depot
    cost: np.ndarray  # (B, N, N) int64
    demand: np.ndarray  # (B, N) int64, 0 at the depot
    xy: np.ndarray  # (B, N, 2) float64
    capacity: np.ndarray  # (B,) int64
    lat: np.ndarray | None = None  # (B, N) float64 where nodes are real places
    lng: np.ndarray | None = None
    ids: np.ndarray | None = None  # (B, N) object: order ids / seller id
    city: str = "unknown"
    split: str = "unknown"
    cost_unit: str = "unknown"
    dataset: str = "unknown"
    meta: dict[str, Any] = field(default_factory=dict)  # extra provenance shared by the batch

    def __len__(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def size(self) -> int:
        return int(self.nodes.shape[1])

    def take(self, indices: Sequence[int] | np.ndarray) -> SampledBatch:
        """The batch of the given rows, in that order (repeats allowed); provenance kept."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        rows = {name: None if getattr(self, name) is None else getattr(self, name)[idx] for name in _ROW_ARRAYS}
        return replace(self, **rows, meta=dict(self.meta))

    @classmethod
    def concat(cls, parts: Sequence[SampledBatch]) -> SampledBatch:
        """The rows of `parts` (same size, same optional arrays) as one batch; provenance of the first."""
        rows: dict[str, Any] = {
            name: None if getattr(parts[0], name) is None else np.concatenate([getattr(p, name) for p in parts])
            for name in _ROW_ARRAYS
        }
        return replace(parts[0], **rows, meta=dict(parts[0].meta))

    @classmethod
    def from_instances(cls, instances: Sequence[Instance]) -> SampledBatch:
        """Same-size instances stacked as a batch (rows `nodes` are their own node
        indices), e.g. to run the policy on instances read from files."""
        sizes = {inst.size for inst in instances}
        if len(sizes) != 1:
            raise ValueError(f"a batch needs instances of one size, got sizes {sorted(sizes)}")
        (n,) = sizes
        return cls(
            nodes=np.tile(np.arange(n, dtype=np.int64), (len(instances), 1)),
            cost=np.stack([inst.cost for inst in instances]),
            demand=np.stack([inst.demand for inst in instances]),
            xy=np.stack([inst.coords for inst in instances]),
            capacity=np.array([inst.capacity for inst in instances], dtype=np.int64),
        )

    def instances(
        self,
        *,
        names: Sequence[str] | None = None,
        seed: int | None = None,
        exact_fleet: bool | str = "bnb",
        node_limit: int = DEFAULT_NODE_LIMIT,
        time_cap_s: float = DEFAULT_TIME_CAP_S,
        fleet: Sequence[int] | None = None,
        extra_provenance: Sequence[dict] | None = None,
        progress: bool = False,
    ) -> list[Instance]:
        """One `Instance` per row, with its fleet budget (see olistvrp.instances.fleet).

        `fleet` overrides the computed budgets (e.g. read back from a file);
        the budget's method is then stated as "given".
        """
        b, n = self.nodes.shape
        if names is None:
            names = [f"{self.dataset}-{self.split}-n{n}-{i:04d}" for i in range(b)]
        if len(names) != b:
            raise ValueError(f"{len(names)} names for {b} instances")
        if fleet is None:
            budgets = fleet_budgets(
                self.demand,
                self.capacity,
                exact=exact_fleet,
                node_limit=node_limit,
                time_cap_s=time_cap_s,
                progress=progress,
                desc=f"fleet budgets {self.split} n{n}",
            )
            fleets = [fb.fleet for fb in budgets]
            fleet_prov = [fb.provenance() for fb in budgets]
        else:
            fleets = [int(k) for k in fleet]
            bounds = -(-self.demand.sum(axis=1) // self.capacity)
            if len(fleets) != b or any(k < lb for k, lb in zip(fleets, bounds, strict=False)):
                raise ValueError("given fleets must be one per instance and at least ceil(sum d / Q) each")
            fleet_prov = [{"fleet_method": "given", "fleet_lower_bound": int(lb)} for lb in bounds]
        out = []
        for i in range(b):
            prov: dict[str, Any] = {"dataset": self.dataset, "split": self.split, **self.meta}
            if self.ids is not None:
                prov["depot_id"] = str(self.ids[i, 0])
                prov["customer_ids"] = [str(v) for v in self.ids[i, 1:]]
            prov["pool_rows"] = [int(v) for v in self.nodes[i]]
            prov.update(fleet_prov[i])
            if extra_provenance is not None:
                prov.update(extra_provenance[i])
            try:
                out.append(
                    Instance(
                        name=str(names[i]),
                        cost=self.cost[i],
                        demand=self.demand[i],
                        capacity=int(self.capacity[i]),
                        fleet=fleets[i],
                        x=self.xy[i, :, 0],
                        y=self.xy[i, :, 1],
                        lat=None if self.lat is None else self.lat[i],
                        lng=None if self.lng is None else self.lng[i],
                        city=self.city,
                        split=self.split,
                        cost_unit=self.cost_unit,
                        seed=seed,
                        provenance=prov,
                    )
                )
            except ValueError as error:
                raise ValueError(
                    f"{self.dataset} {self.split}: instance {names[i]} (pool rows "
                    f"{self.nodes[i, :5].tolist()}...): {error}"
                ) from None
        return out


def _check_matrix_inputs(folder: Path, matrices: dict[str, Any], split: str) -> None:
    """The matrices are trusted only for the pools they were built from (the manifest's input hashes):
    pools rebuilt since (another seed, other orders) make them stale."""
    from olistvrp.core.io import sha256_file

    recorded = matrices.get("inputs") or {}
    for name in (f"pool-{split}.parquet", "depots.parquet"):
        path = folder / name
        if name in recorded and path.exists() and sha256_file(path) != recorded[name]:
            raise ValueError(
                f"{path}: changed since the matrices were built from it (pools rebuilt?); rerun "
                "`olistvrp build --stage matrices` before the instances stage"
            )


class PoolSampler:
    """Samples instances from one pool: a (M, M) cost matrix over customers and depots."""

    def __init__(
        self,
        cost: np.ndarray,
        demand: np.ndarray,
        xy: np.ndarray,
        is_depot: np.ndarray,
        capacity: int = DEFAULT_CAPACITY,
        *,
        lat: np.ndarray | None = None,
        lng: np.ndarray | None = None,
        ids: np.ndarray | None = None,
        city: str = "unknown",
        split: str = "unknown",
        cost_unit: str = "unknown",
        dataset: str | None = None,
        source: str = "pool",
    ) -> None:
        m = len(demand)
        if cost.ndim != 2 or cost.shape != (m, m):
            raise ValueError(
                f"{source}: cost matrix has shape {cost.shape}, expected ({m}, {m}) to match the node table"
            )
        self.cost = cost  # may be a read-only memmap; only ever indexed
        self.demand = np.asarray(demand, dtype=np.int64)
        self.xy = np.asarray(xy, dtype=np.float64).reshape(m, 2)
        self.is_depot = np.asarray(is_depot, dtype=bool)
        self.capacity = int(capacity)
        self.lat = None if lat is None else np.asarray(lat, dtype=np.float64)
        self.lng = None if lng is None else np.asarray(lng, dtype=np.float64)
        self.ids = None if ids is None else np.asarray(ids, dtype=object)
        self.city, self.split, self.cost_unit = city, split, cost_unit
        self.dataset = dataset or city
        self.source = source
        self.customers = np.flatnonzero(~self.is_depot)
        self.depots = np.flatnonzero(self.is_depot)
        if self.capacity <= 0:
            raise ValueError(f"capacity must be positive, got {self.capacity}")
        if self.depots.size == 0:
            raise ValueError(f"{source}: the pool has no depot rows")
        if self.customers.size == 0:
            raise ValueError(f"{source}: the pool has no customer rows")
        cd = self.demand[self.customers]
        if np.any(cd <= 0):
            row = int(self.customers[np.argmax(cd <= 0)])
            raise ValueError(f"{source}: row {row}, column demand: customer demand {self.demand[row]} is not positive")
        if np.any(cd > self.capacity):
            row = int(self.customers[np.argmax(cd > self.capacity)])
            raise ValueError(f"{source}: row {row}, column demand: {self.demand[row]} exceeds capacity {self.capacity}")
        if np.any(self.demand[self.depots] != 0):
            row = int(self.depots[np.argmax(self.demand[self.depots] != 0)])
            raise ValueError(f"{source}: row {row}, column demand: a depot must have demand 0, got {self.demand[row]}")

    @classmethod
    def from_dataset(
        cls, folder: str | Path, split: str, capacity: int = DEFAULT_CAPACITY, *, mmap: bool = True
    ) -> PoolSampler:
        """Read `nodes-<split>.parquet` and `cost-<split>.npy` of the matrices stage."""
        import pandas as pd

        from olistvrp.instances.manifest import read_manifest

        folder = Path(folder)
        nodes_path, cost_path = folder / f"nodes-{split}.parquet", folder / f"cost-{split}.npy"
        for p in (nodes_path, cost_path):
            if not p.exists():
                raise FileNotFoundError(f"{p}: missing; run `olistvrp build --stage matrices` first")
        nodes = pd.read_parquet(nodes_path)
        missing = {"kind", "id", "lat", "lng", "x", "y", "demand"} - set(nodes.columns)
        if missing:
            raise ValueError(f"{nodes_path}: missing column(s) {sorted(missing)}")
        bad_kind = ~nodes["kind"].isin(["customer", "depot"])
        if bad_kind.any():
            row = int(np.flatnonzero(bad_kind.to_numpy())[0])
            raise ValueError(
                f"{nodes_path}: row {row}, column kind: {nodes['kind'].iloc[row]!r} is neither customer nor depot"
            )
        for col in ("lat", "lng", "x", "y"):
            bad = ~np.isfinite(nodes[col].to_numpy(dtype=np.float64))
            if bad.any():
                raise ValueError(f"{nodes_path}: row {int(np.flatnonzero(bad)[0])}, column {col}: not a finite number")
        cost = np.load(cost_path, mmap_mode="r" if mmap else None, allow_pickle=False)
        if cost.dtype.kind not in "iu":
            raise ValueError(f"{cost_path}: cost matrix must be integer, got {cost.dtype}")
        manifest = read_manifest(folder)
        matrices = manifest.get("matrices", {})
        if matrices.get("complete") is False:
            raise ValueError(f"{folder}: the matrices stage did not finish; rerun `olistvrp build --stage matrices`")
        _check_matrix_inputs(folder, matrices, split)
        city = (manifest.get("pools", {}).get("parameters", {}).get("city") or {}).get("name", folder.name)
        return cls(
            cost,
            nodes["demand"].to_numpy(dtype=np.int64),
            nodes[["x", "y"]].to_numpy(dtype=np.float64),
            (nodes["kind"] == "depot").to_numpy(),
            capacity,
            lat=nodes["lat"].to_numpy(dtype=np.float64),
            lng=nodes["lng"].to_numpy(dtype=np.float64),
            ids=nodes["id"].astype(str).to_numpy(dtype=object),
            city=str(city),
            split=split,
            cost_unit=str(matrices.get("cost_unit", "unknown")),
            dataset=str(city),
            source=f"{nodes_path} / {cost_path.name}",
        )

    @property
    def n_customers(self) -> int:
        return int(self.customers.size)

    def draw_nodes(self, n_instances: int, size: int, rng: np.random.Generator) -> np.ndarray:
        """(B, N) pool rows: a depot, then N-1 distinct customers per instance."""
        if size < 2:
            raise ValueError(f"size must be at least 2 (a depot and a customer), got {size}")
        if size - 1 > self.n_customers:
            raise ValueError(
                f"size {size} needs {size - 1} distinct customers but the {self.split} pool of "
                f"{self.source} has only {self.n_customers} customers (pool size {self.n_customers})"
            )
        nodes = np.empty((n_instances, size), dtype=np.int64)
        nodes[:, 0] = self.depots[rng.integers(self.depots.size, size=n_instances)]
        mc = self.n_customers
        for b in range(n_instances):
            # Generator.choice without replacement is O(size) (Floyd / hash set) for size << pool.
            nodes[b, 1:] = self.customers[rng.choice(mc, size - 1, replace=False)]
        return nodes

    def batch_from_nodes(self, nodes: np.ndarray, meta: dict | None = None) -> SampledBatch:
        nodes = np.asarray(nodes, dtype=np.int64)
        b, n = nodes.shape
        cost = np.empty((b, n, n), dtype=np.int64)
        source = np.asarray(self.cost)  # a memmap stays a memmap view: nothing is read in full
        for i in range(b):
            # Rows first (contiguous reads), then columns: measured ~2x faster than np.ix_ (bench sampling_speed).
            cost[i] = source.take(nodes[i], axis=0).take(nodes[i], axis=1)
        demand = self.demand[nodes]
        xy = self.xy[nodes]
        return SampledBatch(
            nodes=nodes,
            cost=cost,
            demand=demand,
            xy=xy,
            capacity=np.full(b, self.capacity, dtype=np.int64),
            lat=None if self.lat is None else self.lat[nodes],
            lng=None if self.lng is None else self.lng[nodes],
            ids=None if self.ids is None else self.ids[nodes],
            city=self.city,
            split=self.split,
            cost_unit=self.cost_unit,
            dataset=self.dataset,
            meta=dict(meta or {}),
        )

    def sample(self, n_instances: int, size: int, rng: np.random.Generator) -> SampledBatch:
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy Generator (np.random.default_rng(seed)); no global state")
        return self.batch_from_nodes(self.draw_nodes(n_instances, size, rng))
