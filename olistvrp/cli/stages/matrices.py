"""Stage `matrices` of `olistvrp build`: per split, the driving-time matrix over pool plus depots."""

from __future__ import annotations

import argparse

from olistvrp.api import BuildResult, MatrixOptions
from olistvrp.cli import _compat, _values
from olistvrp.instances.manifest import format_funnel
from olistvrp.roads import ALGORITHMS, METRICS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("stage matrices")
    g.add_argument(
        "--metric",
        choices=METRICS,
        default="osrm",
        help="osrm: driving seconds (default); haversine / euclidean: straight-line metres, an explicit choice",
    )
    g.add_argument(
        "--osm",
        default=None,
        metavar="FILE|NAME",
        help="an .osm.pbf file, or a named extract from olistvrp/roads/extracts.json (default: the city preset's)",
    )
    g.add_argument(
        "--max-snap-m",
        type=_values.SNAP_M,
        default=200.0,
        help="drop points farther than this from the road network (default 200 m)",
    )
    algorithm = g.add_argument("--osrm-algorithm", choices=ALGORITHMS, default="mld", help="OSRM routing algorithm")
    _compat.renamed(g, "--algorithm", algorithm)
    g.add_argument(
        "--tile-size",
        type=_values.TILE,
        default=500,
        help="sources x destinations per Table request; finished tiles are kept for a resume (default 500)",
    )


def options(args: argparse.Namespace) -> MatrixOptions:
    return MatrixOptions(
        metric=args.metric,
        osm=args.osm,
        max_snap_m=args.max_snap_m,
        osrm_algorithm=args.osrm_algorithm,
        tile_size=args.tile_size,
    )


def summary(result: BuildResult, options: MatrixOptions) -> None:
    """The metric and server used, each split's node funnel, what was dropped and what was resumed."""
    made, city = result.matrices, result.city
    assert made is not None and city is not None, "summary of a matrices stage that ran"
    server = made.section.get("server")
    source = f"OSRM {server['algorithm']} on {server['pbf']}" if server else f"{options.metric} (straight line)"
    print(f"\nmatrices ({city.name}): {source}, cost unit {made.section['cost_unit']}")
    for split in made.splits:
        print()
        print(format_funnel(list(split.funnel), title=f"nodes ({split.split})"))
        dropped = made.section["splits"][split.split].get("dropped")
        if dropped:
            off, bad = dropped["off-network"], dropped["unroutable"]
            print(
                f"dropped as off-network (> {options.max_snap_m:g} m): {off['customer']:,} customers, "
                f"{off['depot']:,} depots; unroutable: {bad['customer']:,} customers, {bad['depot']:,} depots "
                f"(listed in dropped-{split.split}.parquet)"
            )
        if split.tiles_reused:
            print(
                f"resumed: {split.tiles_reused} of {split.tiles_computed + split.tiles_reused} tiles were kept "
                "from an earlier run"
            )
