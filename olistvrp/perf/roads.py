"""OSRM CH against MLD end to end: fresh graph preparation, the build's requests, a big table (FlatBuffers vs JSON)."""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olistvrp.core.paths import data_root
from olistvrp.perf._format import load_average, load_note, ratio
from olistvrp.roads import ALGORITHMS

# Where each real extract has dense car roads (shared/README.md; Porto Alegre: its header box).
BOXES = {
    "sao-paulo-centro.osm.pbf": (-46.671, -23.587, -46.597, -23.517),
    "porto-alegre.osm.pbf": (-51.266, -30.113, -51.132, -29.988),
}
# The committed datasets whose requests a build makes, with their extracts.
DATASETS = ("datasets/sp-geo/manifest.json", "datasets/pa-geo/manifest.json")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--manifest",
        type=Path,
        action="append",
        default=None,
        help="a dataset manifest.json whose matrices stage to replay (repeatable; default: "
        + ", ".join(DATASETS)
        + "); its extract is looked up by name in $OLISTVRP_DATA/osm",
    )
    parser.add_argument("--osrm-algorithms", default=",".join(ALGORITHMS), help="OSRM algorithms to compare")
    parser.add_argument("--big", type=int, default=2000, help="points of the big table (0: skip it)")
    parser.add_argument("--tile", type=int, default=1000, help="tile size of the big table")
    parser.add_argument("--workers", type=int, default=2, help="Table requests at once for the big table")
    parser.add_argument("--repeat", type=int, default=1, help="big-table timings: median of this many")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random points")


@dataclass(frozen=True)
class Workload:
    """What the matrices stage asks of OSRM for one dataset: per split, the points snapped and the matrix size."""

    name: str
    pbf: Path
    splits: tuple[tuple[str, int, int], ...]  # (split, points snapped, nodes in the matrix)


@dataclass
class Measured:
    prepare_s: float = 0.0
    start_s: float = 0.0
    snap_s: float = 0.0
    matrices_s: float = 0.0
    big: dict[str, float] = field(default_factory=dict)  # output -> seconds

    @property
    def end_to_end_s(self) -> float:
        return self.prepare_s + self.start_s + self.snap_s + self.matrices_s


def workload(manifest: Path) -> Workload:
    """The requests of a dataset's matrices stage, from its manifest (pool sizes, depots, nodes kept)."""
    section = json.loads(Path(manifest).read_text())["matrices"]
    if section.get("metric") != "osrm":
        raise ValueError(f"{manifest}: its matrices are not OSRM road times")
    root = data_root()
    if root is None:
        raise FileNotFoundError("set OLISTVRP_DATA: the extracts are looked up in $OLISTVRP_DATA/osm")
    pbf = root / "osm" / section["server"]["pbf"]
    if not pbf.exists():
        raise FileNotFoundError(f"{manifest}: its extract {pbf} is not there")
    splits = []
    for split, info in section["splits"].items():
        funnel = dict((name, count) for name, count in info["funnel"])
        splits.append((split, int(funnel["customers in pool"]) + int(funnel["depots"]), int(info["nodes"])))
    return Workload(Path(manifest).parent.name, pbf, tuple(splits))


def _points(client, box, n: int, rng: np.random.Generator, max_snap_m: float = 200.0) -> np.ndarray:
    kept = np.empty((0, 2))
    while len(kept) < n:
        draw = np.column_stack([rng.uniform(box[0], box[2], 2 * n), rng.uniform(box[1], box[3], 2 * n)])
        kept = np.vstack([kept, draw[client.snap_distances(draw) <= max_snap_m]])
    return kept[:n]


def measure(work: Workload, algorithm: str, args: argparse.Namespace) -> Measured:
    """Prepare into an empty cache, start the server, replay the build's requests, then the big table."""
    from olistvrp.roads import osrm
    from olistvrp.roads.table import TableClient, full_matrix

    box = BOXES.get(work.pbf.name)
    if box is None:
        raise ValueError(f"no dense box known for {work.pbf.name}: one of {sorted(BOXES)}")
    got = Measured()
    with tempfile.TemporaryDirectory(prefix="olistvrp-perf-roads-") as cache:
        start = time.perf_counter()
        prepared = osrm.prepare(work.pbf, algorithm=algorithm, cache=Path(cache), progress=False)
        got.prepare_s = time.perf_counter() - start
        start = time.perf_counter()
        server = osrm.OsrmServer(prepared, max_table_size=max(1000, args.tile, args.big))
        with server, TableClient(server.url) as client:
            got.start_s = time.perf_counter() - start
            rng = np.random.default_rng(args.seed)
            for _, snapped, nodes in work.splits:
                draw = np.column_stack([rng.uniform(box[0], box[2], snapped), rng.uniform(box[1], box[3], snapped)])
                start = time.perf_counter()
                client.snap_distances(draw, chunk=500)  # the stage's k x 1 requests, chunks of --tile-size
                got.snap_s += time.perf_counter() - start
                pts = _points(client, box, nodes, rng)
                start = time.perf_counter()
                full_matrix(client, pts, tile=500, progress=False, workers=2)
                got.matrices_s += time.perf_counter() - start
            if args.big:
                pts = _points(client, box, args.big, rng)
                for output, workers in (("flatbuffers", args.workers), ("json", 1)):
                    times = []
                    with TableClient(server.url, output=output) as other:
                        for _ in range(args.repeat):
                            start = time.perf_counter()
                            full_matrix(other, pts, tile=args.tile, progress=False, workers=workers)
                            times.append(time.perf_counter() - start)
                    got.big[output] = statistics.median(times)
    return got


def run(args: argparse.Namespace) -> int:
    from olistvrp.roads import osrm

    algorithms = [a.strip() for a in args.osrm_algorithms.split(",") if a.strip()]
    if not algorithms or any(a not in ALGORITHMS for a in algorithms):
        raise ValueError(f"--osrm-algorithms: a comma list of {ALGORITHMS}, got {args.osrm_algorithms!r}")
    if args.big < 0 or args.tile < 1 or args.workers < 1 or args.repeat < 1:
        raise ValueError("--big must be >= 0, --tile, --workers and --repeat >= 1")
    works = [workload(m) for m in (args.manifest or [Path(p) for p in DATASETS])]
    osrm.install(quiet=True)
    before = load_average()
    results = {(w.name, a): measure(w, a, args) for w in works for a in algorithms}
    after = load_average()

    print(
        f"perf roads: OSRM {osrm.OSRM_VERSION}, fresh prepare per extract and algorithm, server on 2 threads; "
        f"{load_note(before, after)}"
    )
    head = (
        f"{'dataset':<8} {'alg':<4} {'prepare s':>9} {'start s':>8} {'snaps s':>8} {'matrices s':>10} "
        f"{'end to end s':>12} {'vs ' + algorithms[0]:>8}"
    )
    if args.big:
        head += f" {f'{args.big}^2 fb s':>11} {'M pairs/s':>9} {'json s':>7} {'json/fb':>8}"
    print(head)
    print("-" * len(head))
    for work in works:
        splits = ", ".join(f"{s}: {p:,} snapped, {n} nodes" for s, p, n in work.splits)
        first = results[(work.name, algorithms[0])]
        for algorithm in algorithms:
            got = results[(work.name, algorithm)]
            line = (
                f"{work.name:<8} {algorithm:<4} {got.prepare_s:>9.2f} {got.start_s:>8.2f} {got.snap_s:>8.2f} "
                f"{got.matrices_s:>10.2f} {got.end_to_end_s:>12.2f} {ratio(got.end_to_end_s, first.end_to_end_s)}"
            )
            if args.big:
                fb, js = got.big["flatbuffers"], got.big["json"]
                line += f" {fb:>11.2f} {args.big**2 / fb / 1e6:>9.2f} {js:>7.2f} {ratio(js, fb, '7.2f')}"
            print(line)
        print(f"  {work.name}: {work.pbf.name}; {splits}")
    if args.big:
        print(
            f"big table: {args.big} x {args.big} on-network points in {args.tile} x {args.tile} tiles, "
            f"{args.workers} FlatBuffers requests at once vs JSON one at a time; target >= 1 M pairs/s"
        )
    print("ratios compare figures of this run only; absolute seconds move with the machine's load")
    return 0
