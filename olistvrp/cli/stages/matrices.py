"""Stage `matrices` of `olistvrp build`: per split, the driving-time matrix over pool plus depots."""

from __future__ import annotations

import argparse
from pathlib import Path

from olistvrp.manifest import format_funnel
from olistvrp.roads import METRICS, RoadsError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("stage matrices")
    g.add_argument("--metric", choices=METRICS, default="osrm",
                   help="osrm: driving seconds (default); haversine / euclidean: straight-line metres, an explicit choice")
    g.add_argument("--osm", default=None, metavar="FILE|NAME",
                   help="an .osm.pbf file, or a named extract from osrm/extracts.json (default: the city preset's)")
    g.add_argument("--max-snap-m", type=float, default=200.0,
                   help="drop points farther than this from the road network (default 200 m)")
    g.add_argument("--algorithm", choices=("mld", "ch"), default="mld", help="OSRM algorithm (default mld)")
    g.add_argument("--tile-size", type=int, default=500,
                   help="sources x destinations per Table request; finished tiles are kept for a resume (default 500)")


def resolve_pbf(osm: str | None, city) -> Path:
    """--osm as a file, else as a named extract, else the city preset's extract."""
    from olistvrp.roads import extracts

    if osm is not None and (osm.endswith(".pbf") or Path(osm).exists()):
        return Path(osm)  # a missing file is reported by prepare(), naming it
    name = osm if osm is not None else getattr(city, "extract", None)
    if name is None:
        raise ValueError(f"city {city.name!r} has no named OSM extract: pass --osm FILE.osm.pbf or --metric haversine")
    return extracts.resolve(name)


def run(args: argparse.Namespace) -> int:
    from olistvrp.cli import CommandError
    from olistvrp.roads.matrices import build_matrices

    try:
        pbf = resolve_pbf(args.osm, args.city_area) if args.metric == "osrm" else None
        result = build_matrices(args.out, metric=args.metric, pbf=pbf, max_snap_m=args.max_snap_m,
                                algorithm=args.algorithm, tile_size=args.tile_size)
    except RoadsError as error:
        raise CommandError(str(error)) from None
    server = result.section.get("server")
    source = f"OSRM {server['algorithm']} on {server['pbf']}" if server else f"{args.metric} (straight line)"
    print(f"\nmatrices ({args.city_area.name}): {source}, cost unit {result.section['cost_unit']}")
    for split in result.splits:
        print()
        print(format_funnel(list(split.funnel), title=f"nodes ({split.split})"))
        dropped = result.section["splits"][split.split].get("dropped")
        if dropped:
            off, bad = dropped["off-network"], dropped["unroutable"]
            print(f"dropped as off-network (> {args.max_snap_m:g} m): {off['customer']:,} customers, {off['depot']:,} depots; "
                  f"unroutable: {bad['customer']:,} customers, {bad['depot']:,} depots (listed in dropped-{split.split}.parquet)")
        if split.tiles_reused:
            print(f"resumed: {split.tiles_reused} of {split.tiles_computed + split.tiles_reused} tiles were kept from an earlier run")
    return 0
