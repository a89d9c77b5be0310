"""The `instances` stage of `olistvrp build`: every (split, size) instance file of a dataset folder.

Instances are drawn by `olistvrp.instances.sampling.PoolSampler` from the stored pool
matrices, one independent random stream per (seed, split, size), budgeted
(olistvrp.instances.fleet) and written in fixed-size chunks (olistvrp.formats.native).
A file already there with the same parameters and intact bytes is kept, so a
killed build resumes.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from olistvrp.etl.splits import SPLITS
from olistvrp.instances.fleet import DEFAULT_NODE_LIMIT, DEFAULT_TIME_CAP_S
from olistvrp.instances.sampling import DEFAULT_CAPACITY, PoolSampler

CHUNK = 64  # instances sampled, budgeted and written at a time by the instances stage


@dataclass(frozen=True)
class InstanceSetResult:
    split: str
    size: int
    n: int
    path: Path | None
    reused: bool
    fleet_methods: dict[str, int]
    fleet_at_lower_bound: int


def _intact(path: Path, recorded_sha256: str | None) -> bool:
    """A native file kept on resume must be the bytes recorded when it was written (or, with no
    record, pass every entry's CRC check): a damaged file is rebuilt, never re-hashed and vouched for."""
    import zipfile

    from olistvrp.core.io import sha256_file

    if recorded_sha256:
        return sha256_file(path) == recorded_sha256
    try:
        with zipfile.ZipFile(path) as archive:
            return archive.testzip() is None
    except (zipfile.BadZipFile, OSError, EOFError, ValueError):
        return False
    except Exception:  # zlib.error and kin from a damaged deflate stream
        return False


def split_rng(seed: int, split: str, size: int) -> np.random.Generator:
    """An independent stream per (split, size): adding a size leaves the other files unchanged."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), SPLITS.index(split), int(size)]))


def build_instance_sets(
    folder: str | Path,
    sizes: Sequence[int],
    counts: dict[str, int],
    seed: int,
    capacity: int = DEFAULT_CAPACITY,
    *,
    exact: str = "bnb",
    node_limit: int = DEFAULT_NODE_LIMIT,
    time_cap_s: float = DEFAULT_TIME_CAP_S,
    progress: bool = True,
) -> tuple[dict[str, Any], list[InstanceSetResult]]:
    """Sample, budget and write every (split, size) set of a dataset folder; returns the manifest section.

    Every size is checked against every pool before anything is written. A
    file already there with the same parameters and inputs is kept (resume).
    """
    import json

    import pandas as pd

    from olistvrp.core.io import sha256_file, sweep_temporaries
    from olistvrp.formats.native import NativeWriter, native_stem, read_native_meta
    from olistvrp.instances.card import identity_for_build
    from olistvrp.instances.manifest import read_manifest, update_manifest

    folder = Path(folder)
    sweep_temporaries(folder)  # a killed earlier run's half-written files
    sizes = [int(s) for s in sizes]
    if not sizes or any(s < 2 for s in sizes):
        raise ValueError(f"--sizes must be integers >= 2 (nodes including the depot), got {sizes}")
    bad = {k: v for k, v in counts.items() if k not in SPLITS or v < 0}
    if bad:
        raise ValueError(f"instance counts must be >= 0 for splits {SPLITS}, got {bad}")
    splits = [s for s in SPLITS if counts.get(s, 0) > 0]
    samplers = {s: PoolSampler.from_dataset(folder, s, capacity) for s in splits}
    for split in splits:
        largest = max(sizes)
        if largest - 1 > samplers[split].n_customers:
            raise ValueError(
                f"size {largest} needs {largest - 1} distinct customers but the {split} pool has only "
                f"{samplers[split].n_customers} (pool size {samplers[split].n_customers}, "
                f"nodes-{split}.parquet); use smaller --sizes"
            )
    inputs = {}
    for split in splits:
        for name in (f"nodes-{split}.parquet", f"cost-{split}.npy"):
            inputs[name] = sha256_file(folder / name)
    # Every instance carries the dataset's id and content version (olistvrp.instances.card).
    identity = identity_for_build(folder, inputs, seed, capacity, exact)
    results: list[InstanceSetResult] = []
    files: dict[str, Any] = {}
    previous = (read_manifest(folder).get("instances") or {}).get("files") or {}
    for split in splits:
        sampler = samplers[split]
        for size in sizes:
            n = int(counts[split])
            params = {
                "split": split,
                "size": size,
                "n": n,
                "seed": int(seed),
                "capacity": int(capacity),
                "fleet_search": exact,
                "fleet_node_limit": int(node_limit),
                "fleet_time_cap_s": float(time_cap_s),
                "inputs": {
                    k: v for k, v in inputs.items() if k.endswith(f"-{split}.parquet") or k.endswith(f"-{split}.npy")
                },
                "sampling": "N-1 customers without replacement, 1 depot uniformly; "
                "stream SeedSequence([seed, split, size])",
                "chunk": CHUNK,
                "dataset": identity.key,
            }
            stem = native_stem(split, size)
            path = folder / f"{stem}.npz"
            reused = False
            if path.exists() and (folder / f"{stem}.parquet").exists():
                try:
                    reused = read_native_meta(path).get("parameters") == json_roundtrip(params)
                except Exception:  # unreadable meta (damage of any kind): rebuilt below
                    reused = False
                if reused and not _intact(path, previous.get(path.name, {}).get("sha256")):
                    print(
                        f"instances: {path} is damaged (its bytes differ from the recorded hash or fail their "
                        "CRC check); rebuilding it",
                        file=sys.stderr,
                    )
                    reused = False
            if reused:
                index = pd.read_parquet(
                    folder / f"{stem}.parquet", columns=["fleet", "fleet_lower_bound", "provenance"]
                )
                fleet_info = [
                    (int(f), int(lb), json.loads(p).get("fleet_method", "unknown"))
                    for f, lb, p in zip(index["fleet"], index["fleet_lower_bound"], index["provenance"], strict=False)
                ]
            else:
                rng = split_rng(seed, split, size)
                fleet_info = []
                meta = {"stage": "instances", "parameters": params}
                with NativeWriter(
                    folder,
                    stem,
                    n=n,
                    size=size,
                    cost_dtype=np.int32 if sampler.cost.dtype.itemsize <= 4 else np.int64,
                    meta=meta,
                ) as writer:
                    # Fixed-size chunks: memory stays at CHUNK instances whatever n is, and the
                    # draws (hence the files) do not depend on anything but seed, split and size.
                    for start in range(0, n, CHUNK):
                        count = min(CHUNK, n - start)
                        batch = sampler.sample(count, size, rng)
                        names = [f"{sampler.dataset}-{split}-n{size}-{i:04d}" for i in range(start, start + count)]
                        extra = [
                            {
                                "seed": int(seed),
                                "index": i,
                                "dataset_id": identity.id,
                                "dataset_version": identity.version,
                            }
                            for i in range(start, start + count)
                        ]
                        insts = batch.instances(
                            names=names,
                            seed=int(seed),
                            exact_fleet=exact,
                            node_limit=node_limit,
                            time_cap_s=time_cap_s,
                            extra_provenance=extra,
                            progress=progress,
                        )
                        writer.add(insts)
                        fleet_info += [(i.fleet, i.fleet_lower_bound, i.provenance["fleet_method"]) for i in insts]
                path = writer.path
            methods: dict[str, int] = {}
            for _, _, key in fleet_info:
                methods[key] = methods.get(key, 0) + 1
            tight = sum(f == lb for f, lb, _ in fleet_info)
            results.append(InstanceSetResult(split, size, n, path, reused, methods, tight))
            files[path.name] = {
                "split": split,
                "size": size,
                "n": n,
                "sha256": sha256_file(path),
                "index": f"{stem}.parquet",
                "fleet_methods": methods,
                "fleet_at_lower_bound": tight,
            }
    section = {
        "parameters": {
            "sizes": sizes,
            "counts": {s: int(counts.get(s, 0)) for s in SPLITS},
            "seed": int(seed),
            "capacity": int(capacity),
            "fleet_search": exact,
            "fleet_node_limit": int(node_limit),
            "fleet_time_cap_s": float(time_cap_s),
        },
        "inputs": inputs,
        "files": files,
        "fleet_rule": "smallest K with a known packing: ceil(sum d / Q), FFD, Martello-Toth L2, "
        f"then exact search '{exact}' (olistvrp.instances.fleet)",
    }
    stale = sorted(p.name for p in folder.glob("instances-*.npz") if p.name not in files)
    if stale:
        # Not deleted (nothing is lost), but `olistvrp.load(folder)` would read them too: say so.
        section["stale_files"] = stale
        print(
            f"instances: warning: {', '.join(stale)} in {folder} are not part of this build "
            "(other sizes or splits); olistvrp.load(folder) still reads them",
            file=sys.stderr,
        )
    update_manifest(folder, "instances", section)
    return section, results


def json_roundtrip(value: Any) -> Any:
    import json

    return json.loads(json.dumps(value, sort_keys=True, default=str))
