"""Stage `matrices`: one cost matrix per split over its pool plus the depots.

Reads `pool-<split>.parquet` and `depots.parquet`, writes per split
`nodes-<split>.parquet`, `cost-<split>.npy` (int32), `metres-<split>.npy`
(int32, osrm only) and `dropped-<split>.parquet` (every point left out, with
why), the manifest section `matrices` (docs/contracts.md, docs/roads.md) and
`matrices.png`.

Policies (osrm metric):
- snapping: a point whose snap distance (Table `sources[i].distance`) is more
  than `max_snap_m` from the road network is dropped;
- unroutable pairs (null durations): the point with the most unroutable pairs
  is dropped, repeatedly, until every remaining pair routes both ways. The
  submatrix of the points kept is unchanged by dropping others, so nothing is
  recomputed;
- rounding: half up to integer seconds and metres.
"""

from __future__ import annotations

import shutil
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from olistvrp.core.io import atomic_path, sha256_file, sweep_temporaries, write_npy_atomic
from olistvrp.etl.splits import SPLITS
from olistvrp.instances.manifest import update_manifest
from olistvrp.roads import METRICS
from olistvrp.roads.figures import plot_matrices
from olistvrp.roads.flying import flying_matrix, to_int32
from olistvrp.roads.table import ROUNDING, OsrmUnavailable, TableClient, full_matrix

POOL_COLUMNS = ("order_id", "lat", "lng", "x", "y", "demand")
DEPOT_COLUMNS = ("seller_id", "lat", "lng", "x", "y")
NODE_COLUMNS = ("kind", "id", "lat", "lng", "x", "y", "demand", "snap_m")
TILES = ".matrix-tiles"


@dataclass(frozen=True)
class SplitResult:
    split: str
    customers: int
    depots: int
    funnel: tuple[tuple[str, int], ...]
    tiles_computed: int = 0
    tiles_reused: int = 0


@dataclass(frozen=True)
class MatricesResult:
    section: dict
    splits: tuple[SplitResult, ...] = field(default_factory=tuple)


def _read(path: Path, columns: tuple[str, ...]) -> pd.DataFrame:
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: run `olistvrp build --stage pools` first")
    frame = pd.read_parquet(path)
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise ValueError(f"{path}: missing columns {missing} (see docs/contracts.md, stage pools)")
    for column in ("lat", "lng", "x", "y"):
        values = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=np.float64)
        bad = ~np.isfinite(values)
        if column in ("lat", "lng"):
            bad |= np.abs(values) > (90 if column == "lat" else 180)
        if bad.any():
            rows = np.flatnonzero(bad)[:5].tolist()
            raise ValueError(
                f"{path}: column {column!r} has invalid values at rows {rows} (first: {frame[column].iloc[rows[0]]})"
            )
    if "demand" in columns:
        demand = pd.to_numeric(frame["demand"], errors="coerce").to_numpy(dtype=np.float64)
        bad = ~np.isfinite(demand) | (demand < 0) | (demand != np.round(demand))
        if bad.any():
            rows = np.flatnonzero(bad)[:5].tolist()
            raise ValueError(f"{path}: column 'demand' must be non-negative integers (mL); bad at rows {rows}")
    id_column = columns[0]
    missing_ids = frame[id_column].isna().to_numpy()
    if missing_ids.any():
        raise ValueError(f"{path}: column {id_column!r} is empty at rows {np.flatnonzero(missing_ids)[:5].tolist()}")
    return frame


def nodes_table(pool: pd.DataFrame, depots: pd.DataFrame) -> pd.DataFrame:
    """Customers (pool order) then depots, in the contract's columns; snap_m 0 until measured."""
    customers = pd.DataFrame(
        {
            "kind": "customer",
            "id": pool["order_id"].astype(str).to_numpy(),
            "lat": pool["lat"].to_numpy(np.float64),
            "lng": pool["lng"].to_numpy(np.float64),
            "x": pool["x"].to_numpy(np.float64),
            "y": pool["y"].to_numpy(np.float64),
            "demand": pool["demand"].to_numpy(np.int64),
        }
    )
    sites = pd.DataFrame(
        {
            "kind": "depot",
            "id": depots["seller_id"].astype(str).to_numpy(),
            "lat": depots["lat"].to_numpy(np.float64),
            "lng": depots["lng"].to_numpy(np.float64),
            "x": depots["x"].to_numpy(np.float64),
            "y": depots["y"].to_numpy(np.float64),
            "demand": np.zeros(len(depots), dtype=np.int64),
        }
    )
    nodes = pd.concat([customers, sites], ignore_index=True)
    nodes["snap_m"] = 0.0
    return nodes


def unroutable_drops(durations: np.ndarray) -> np.ndarray:
    """Indices to drop so that no pair among the rest is NaN: greedily the worst point first.

    Ties go to the lowest index, so the result is deterministic.
    """
    bad = np.isnan(durations)
    np.fill_diagonal(bad, False)
    counts = bad.sum(0) + bad.sum(1)
    alive = np.ones(len(durations), dtype=bool)
    dropped = []
    while counts.max(initial=0) > 0:
        worst = int(np.argmax(counts))
        dropped.append(worst)
        alive[worst] = False
        counts -= (bad[worst] & alive).astype(np.int64) + (bad[:, worst] & alive)
        counts[worst] = 0
        bad[worst, :] = False
        bad[:, worst] = False
    return np.array(sorted(dropped), dtype=np.int64)


def _write_parquet(path: Path, frame: pd.DataFrame) -> None:
    with atomic_path(path) as tmp:
        frame.to_parquet(tmp, index=False)


def _split_osrm(
    nodes: pd.DataFrame,
    client: TableClient,
    max_snap_m: float,
    tile_size: int,
    tile_dir: Path,
    key_extra: str,
    progress: bool,
    on_tile: Callable[[int, int], None] | None,
    split: str,
    workers: int = 1,
):
    points = nodes[["lng", "lat"]].to_numpy(np.float64)
    is_depot = (nodes["kind"] == "depot").to_numpy()
    snap = client.snap_distances(points, chunk=max(1, tile_size))
    near = snap <= max_snap_m
    kept = np.flatnonzero(near)
    funnel = [
        (f"customers within {max_snap_m:g} m of a road", int((near & ~is_depot).sum())),
        (f"depots within {max_snap_m:g} m of a road", int((near & is_depot).sum())),
    ]
    matrix = full_matrix(
        client,
        points[kept],
        tile=tile_size,
        tile_dir=tile_dir,
        key_extra=key_extra,
        progress=progress,
        desc=f"{split} tiles",
        on_tile=on_tile,
        workers=workers,
    )
    drops = unroutable_drops(matrix.durations)
    routable = np.setdiff1d(np.arange(len(kept)), drops)
    final = kept[routable]
    funnel += [
        ("customers routable to and from all others", int((~is_depot[final]).sum())),
        ("depots routable to and from all others", int(is_depot[final].sum())),
    ]
    sub = np.ix_(routable, routable)
    cost = to_int32(matrix.durations[sub], f"{split} durations")
    metres = to_int32(matrix.distances[sub], f"{split} distances")
    reasons = np.full(len(nodes), "", dtype=object)
    reasons[~near] = f"off-network: snapped more than {max_snap_m:g} m away"
    reasons[kept[drops]] = "unroutable: no route to or from other points"
    kept_nodes = nodes.iloc[final].reset_index(drop=True)
    kept_nodes["snap_m"] = matrix.snap_m[routable]
    dropped = nodes.assign(snap_m=snap, reason=reasons)[reasons != ""].reset_index(drop=True)
    return kept_nodes, dropped, cost, metres, funnel, matrix.tiles_computed, matrix.tiles_reused


def build_matrices(
    out_dir: str | Path,
    metric: str = "osrm",
    pbf: str | Path | None = None,
    max_snap_m: float = 200.0,
    algorithm: str = "mld",
    profile: str = "car",
    tile_size: int = 500,
    server=None,
    cache: Path | None = None,
    progress: bool = True,
    on_tile: Callable[[int, int], None] | None = None,
    workers: int = 2,
) -> MatricesResult:
    """Compute and store every split's matrix; returns the manifest section and per-split stats.

    `server`: a running `OsrmServer` to use (else one is prepared from `pbf`
    and started here, and stopped when done or on any error). `workers`: Table
    requests at once (the server runs 2 threads); the files do not depend on it.
    """
    out = Path(out_dir)
    if metric not in METRICS:
        raise ValueError(f"--metric must be one of {METRICS}, got {metric!r}")
    if max_snap_m <= 0:
        raise ValueError(f"--max-snap-m must be positive, got {max_snap_m}")
    if tile_size < 1:
        raise ValueError(f"--tile-size must be >= 1, got {tile_size}")
    sweep_temporaries(out)  # left by a killed earlier run (its tiles are kept and resumed)
    sweep_temporaries(out / TILES, recursive=True)
    depots_path = out / "depots.parquet"
    depots = _read(depots_path, DEPOT_COLUMNS)
    pool_paths = {split: out / f"pool-{split}.parquet" for split in SPLITS}
    pools = {split: _read(path, POOL_COLUMNS) for split, path in pool_paths.items()}
    inputs = {p.name: sha256_file(p) for p in [*pool_paths.values(), depots_path]}

    if metric != "osrm":
        _mark_incomplete(out, metric)
        return _build_flying(out, metric, pools, depots, inputs)
    if server is None and pbf is None:
        raise ValueError("--metric osrm needs an OSM extract: --osm FILE.osm.pbf or a named extract")

    from olistvrp.roads.osrm import OsrmServer, prepare

    own = server is None
    if own:
        # OSRM refuses sources x destinations > max-table-size^2: fit the tiles.
        server = OsrmServer(
            prepare(pbf, algorithm=algorithm, profile=profile, cache=cache), max_table_size=max(1000, tile_size)
        )
        server.start()
    try:
        described = server.prepared.describe()
        key_extra = f"{described['pbf_sha256']}|{described['algorithm']}|{described['profile']}|{max_snap_m}"
        results, dropped_counts = [], {}
        with TableClient(server.url) as client:
            for split in SPLITS:
                nodes = nodes_table(pools[split], depots)
                try:
                    kept, dropped, cost, metres, funnel, computed, reused = _split_osrm(
                        nodes,
                        client,
                        max_snap_m,
                        tile_size,
                        out / TILES / split,
                        key_extra,
                        progress,
                        on_tile,
                        split,
                        workers,
                    )
                except OsrmUnavailable as error:
                    process = getattr(server, "process", None)
                    died = (
                        ""
                        if process is None or process.poll() is None
                        else f"; osrm-routed has exited with status {process.returncode}"
                    )
                    kept_tiles = len(list((out / TILES / split).glob("*/tile-*.npy")))
                    raise OsrmUnavailable(
                        f"matrices, split {split}: {error}{died}. {kept_tiles} finished tiles are kept in "
                        f"{out / TILES / split}; rerun the same command to resume from them"
                    ) from None
                n_customers = int((kept["kind"] == "customer").sum())
                n_depots = int((kept["kind"] == "depot").sum())
                funnel = [
                    ("customers in pool", len(pools[split])),
                    ("depots", len(depots)),
                    *funnel,
                    ("nodes in the matrix", len(kept)),
                ]
                if n_customers == 0 or n_depots == 0:
                    raise ValueError(
                        f"split {split}: {n_customers} customers and {n_depots} depots are on the road network "
                        f"of {described['pbf']} (max snap {max_snap_m:g} m): does the extract cover the city?"
                    )
                if split == SPLITS[0]:
                    _mark_incomplete(out, metric)
                _write_split(out, split, kept, dropped, cost, metres)
                reason = dropped["reason"].str.split(":").str[0]
                dropped_counts[split] = {
                    why: {
                        kind: int(((reason == why) & (dropped["kind"] == kind)).sum()) for kind in ("customer", "depot")
                    }
                    for why in ("off-network", "unroutable")
                }
                results.append(SplitResult(split, n_customers, n_depots, tuple(funnel), computed, reused))
    finally:
        if own:
            server.stop()
    section = {
        "complete": True,
        "metric": "osrm",
        "cost_unit": "s",
        "distance_unit": "m",
        "rounding": ROUNDING,
        "server": described,
        "max_snap_m": float(max_snap_m),
        "unroutable_policy": "drop the point with the most unroutable pairs, repeatedly, until all pairs route",
        "inputs": inputs,
        "splits": {
            r.split: {
                "customers": r.customers,
                "depots": r.depots,
                "nodes": r.customers + r.depots,
                "dropped": dropped_counts[r.split],
                "funnel": [list(step) for step in r.funnel],
            }
            for r in results
        },
    }
    update_manifest(out, "matrices", section)
    shutil.rmtree(out / TILES, ignore_errors=True)  # all splits stored: the tiles have served
    plot_matrices(out, max_snap_m, "s")
    return MatricesResult(section, tuple(results))


def _mark_incomplete(out: Path, metric: str) -> None:
    """Split files are replaced one by one: until all are, the manifest must not vouch for them.

    Called just before the first file is replaced, so that a build failing
    earlier (a missing or corrupt extract, no server) leaves a good dataset good."""
    update_manifest(
        out,
        "matrices",
        {
            "complete": False,
            "metric": metric,
            "note": "being built or interrupted: rerun `olistvrp build --stage matrices`",
        },
    )


def _write_split(
    out: Path, split: str, nodes: pd.DataFrame, dropped: pd.DataFrame, cost: np.ndarray, metres: np.ndarray | None
) -> None:
    _write_parquet(out / f"nodes-{split}.parquet", nodes[list(NODE_COLUMNS)])
    _write_parquet(out / f"dropped-{split}.parquet", dropped[[*NODE_COLUMNS, "reason"]])
    write_npy_atomic(out / f"cost-{split}.npy", cost)
    if metres is not None:
        write_npy_atomic(out / f"metres-{split}.npy", metres)
    else:
        # A flying build has no driving metres: a file left by an earlier osrm build would lie.
        (out / f"metres-{split}.npy").unlink(missing_ok=True)


def _build_flying(
    out: Path, metric: str, pools: dict[str, pd.DataFrame], depots: pd.DataFrame, inputs: dict[str, str]
) -> MatricesResult:
    results = []
    for split in SPLITS:
        nodes = nodes_table(pools[split], depots)
        cost = flying_matrix(
            metric, nodes["lat"].to_numpy(), nodes["lng"].to_numpy(), nodes["x"].to_numpy(), nodes["y"].to_numpy()
        )
        dropped = nodes.iloc[:0].assign(reason=pd.Series(dtype=object))
        _write_split(out, split, nodes, dropped, cost, None)
        funnel = (
            ("customers in pool", len(pools[split])),
            ("depots", len(depots)),
            ("nodes in the matrix", len(nodes)),
        )
        results.append(SplitResult(split, len(pools[split]), len(depots), funnel))
    print(f"matrices: metric {metric}: straight-line metres, chosen explicitly (no road network)", file=sys.stderr)
    section = {
        "complete": True,
        "metric": metric,
        "cost_unit": "m",
        "rounding": "round half up of float metres: floor(v + 0.5)",
        "server": None,
        "inputs": inputs,
        "splits": {
            r.split: {
                "customers": r.customers,
                "depots": r.depots,
                "nodes": r.customers + r.depots,
                "funnel": [list(step) for step in r.funnel],
            }
            for r in results
        },
    }
    update_manifest(out, "matrices", section)
    plot_matrices(out, None, "m")
    return MatricesResult(section, tuple(results))
