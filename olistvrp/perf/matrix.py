"""OSRM Table matrices: a 500 x 500 request, and Table vs one Route query per ordered pair (the reference's method)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olistvrp.cli import _compat
from olistvrp.core.paths import data_root
from olistvrp.perf._format import load_average, load_note
from olistvrp.roads import ALGORITHMS

# Where the central Sao Paulo extract has dense car roads (shared/README.md).
DENSE_BOX = (-46.671, -23.587, -46.597, -23.517)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    osm = parser.add_argument(
        "--osm", type=Path, default=None, help="OSM extract (default $OLISTVRP_DATA/osm/sao-paulo-centro.osm.pbf)"
    )
    _compat.renamed(parser, "--pbf", osm)
    algorithm = parser.add_argument(
        "--osrm-algorithm", choices=ALGORITHMS, default="mld", help="OSRM routing algorithm"
    )
    _compat.renamed(parser, "--algorithm", algorithm)
    parser.add_argument("--points", type=int, default=500, help="points of the big Table request (default 500)")
    parser.add_argument(
        "--route-points", type=int, default=200, help="points of the Table vs Route comparison (default 200)"
    )
    parser.add_argument(
        "--route-pairs",
        type=int,
        default=None,
        help="time only this many Route queries (random ordered pairs) and extrapolate; default: all n(n-1)",
    )
    parser.add_argument("--repeat", type=int, default=5, help="Table timings: report the median and best of this many")
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the random points (uniform in the extract's dense box, kept when within 200 m of a road)",
    )


def _points(n: int, rng: np.random.Generator) -> np.ndarray:
    lng = rng.uniform(DENSE_BOX[0], DENSE_BOX[2], n)
    lat = rng.uniform(DENSE_BOX[1], DENSE_BOX[3], n)
    return np.column_stack([lng, lat])


def on_network_points(client, n: int, rng: np.random.Generator, max_snap_m: float = 200.0) -> np.ndarray:
    """n uniform points of the dense box that snap within max_snap_m, as the build keeps them.

    (About a fifth of the box snaps farther; for such points Route and Table
    can snap differently, which is not what a build ever asks.)"""
    kept = np.empty((0, 2))
    while len(kept) < n:
        draw = _points(2 * n, rng)
        kept = np.vstack([kept, draw[client.snap_distances(draw) <= max_snap_m]])
    return kept[:n]


def _time_table(client, pts: np.ndarray, repeat: int) -> tuple[float, float, object]:
    times, block = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        block = client.table(pts)
        times.append(time.perf_counter() - start)
    return float(np.median(times)), float(min(times)), block


def run(args: argparse.Namespace) -> int:
    from olistvrp.roads import osrm
    from olistvrp.roads.table import TableClient, round_half_up

    pbf = args.osm
    if pbf is None:
        root = data_root()
        if root is None:
            raise FileNotFoundError("set OLISTVRP_DATA or pass --osm FILE.osm.pbf")
        pbf = root / "osm" / "sao-paulo-centro.osm.pbf"
    if args.points < 2 or args.route_points < 2 or args.repeat < 1:
        raise ValueError("--points and --route-points must be >= 2, --repeat >= 1")
    rng = np.random.default_rng(args.seed)

    osrm.install(quiet=True)
    load_before = load_average()
    start = time.perf_counter()
    prepared = osrm.prepare(pbf, algorithm=args.osrm_algorithm)
    prepare_s = time.perf_counter() - start
    rows: list[tuple[str, str, str]] = []
    with (
        osrm.OsrmServer(prepared, max_table_size=max(args.points, args.route_points, 1000)) as server,
        TableClient(server.url) as client,
    ):
        big = on_network_points(client, args.points, rng)
        small = on_network_points(client, args.route_points, rng)
        client.table(small[:10])  # warm the connection and the server's caches
        med, best, _ = _time_table(client, big, args.repeat)
        rows.append(
            (
                f"Table {args.points} x {args.points} (one request)",
                f"{med:.3f}",
                f"best {best:.3f} s of {args.repeat}; target <= 1 s",
            )
        )

        t_med, t_best, block = _time_table(client, small, args.repeat)
        n = args.route_points
        pairs = [(i, j) for i in range(n) for j in range(n) if i != j]
        extrapolated = args.route_pairs is not None and args.route_pairs < len(pairs)
        if extrapolated:
            pick = rng.choice(len(pairs), args.route_pairs, replace=False)
            timed = [pairs[k] for k in np.sort(pick)]
        else:
            timed = pairs
        agree = 0
        start = time.perf_counter()
        for i, j in tqdm(timed, desc="route queries", unit="q", file=sys.stderr, mininterval=1.0):
            duration, _ = client.route_duration(tuple(small[i]), tuple(small[j]))
            table = block.durations[i, j]
            agree += int(round_half_up(duration) == round_half_up(table) or (np.isnan(duration) and np.isnan(table)))
        route_s = time.perf_counter() - start
        route_total = route_s * len(pairs) / len(timed)
        rows.append((f"Table {n} x {n} (one request)", f"{t_med:.3f}", f"best {t_best:.3f} s of {args.repeat}"))
        rows.append(
            (
                f"Route x {len(pairs):,} ordered pairs",
                f"{route_total:.2f}",
                (f"extrapolated from {len(timed):,} queries; " if extrapolated else "")
                + f"{len(timed) / route_s:,.0f} queries/s",
            )
        )
        rows.append(("ratio Route / Table (median)", f"{route_total / t_med:,.0f}x", "target >= 100x"))
        rows.append(("Route == Table after rounding", f"{agree:,}/{len(timed):,}", "pairs that agree to the second"))

    width = max(len(r[0]) for r in rows)
    print(
        f"perf matrix: {prepared.pbf_name}, OSRM {osrm.OSRM_VERSION} {args.osrm_algorithm}, prepare {prepare_s:.2f} s "
        f"(cached when ~0), seed {args.seed}; server 2 threads on 127.0.0.1"
    )
    print(f"{'measurement':<{width}}  {'seconds':>9}  notes")
    print("-" * (width + 40))
    for name, value, note in rows:
        print(f"{name:<{width}}  {value:>9}  {note}")
    print(f"{load_note(load_before, load_average())}: compare ratios measured in one run, not absolute seconds")
    return 0
