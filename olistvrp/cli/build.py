"""`olistvrp build`: raw tables -> pools -> matrices -> instances.

Each stage adds its own options (olistvrp/cli/stages/*.py) and runs in order;
`--stage` picks one stage or `all`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from olistvrp.cli import _values
from olistvrp.cli.stages import STAGES, stage_module

EXAMPLES = (
    "olistvrp build --city rio",
    "olistvrp build --city sao-paulo --sizes 100,200 --n-test 64 --seed 1",
    "olistvrp build --orders my-orders.csv --depots my-depots.csv --metric haversine",
    "olistvrp build --city sao-paulo --stage matrices --osm sao-paulo-centro --osrm-algorithm ch",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    stages = [stage_module(name) for name in STAGES]  # import first: a broken stage fails cleanly
    p = sub.add_parser("build", help="build a city benchmark: pools, road matrices, instances")
    p.add_argument(
        "--city",
        default=None,
        help="city preset (sao-paulo, rio, porto-alegre) or a name for --center (default sao-paulo; "
        "with --orders the area is the points' bounding box unless --city/--center/--box-km is given)",
    )
    p.add_argument("--center", type=_values.center, default=None, help="custom centre LAT,LNG")
    p.add_argument(
        "--box-km",
        type=_values.positive_km,
        default=None,
        help="side of the square area in km (default 100: L-inf 50 km)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="dataset folder (default datasets/<city>/, datasets/<city>-geo/ with --locations geolocation, "
        "datasets/<orders file stem>/ with --orders)",
    )
    p.add_argument("--seed", type=_values.seed, default=0, help="seed for every random draw of the build")
    p.add_argument("--stage", choices=[*STAGES, "all"], default="all", help="run one stage, or all in order")
    for module in stages:
        module.add_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from olistvrp.api import build
    from olistvrp.cli import CommandError
    from olistvrp.instances.card import CARD
    from olistvrp.roads import RoadsError

    stages = {name: stage_module(name) for name in STAGES}
    options = {name: module.options(args) for name, module in stages.items()}
    try:
        made = build(
            args.out,
            city=args.city,
            center=args.center,
            box_km=args.box_km,
            seed=args.seed,
            stage=args.stage,
            pools=options["pools"],
            matrices=options["matrices"],
            instances=options["instances"],
            on_stage=print_stage(options),
            say=lambda message: print(message, flush=True),
        )
    except RoadsError as error:
        raise CommandError(str(error)) from None
    if made.dataset is not None:
        print(
            f"dataset {made.dataset.key}: card {made.out / CARD}; "
            f"`olistvrp verify --dataset {made.out}` checks its files"
        )
    return 0


def print_stage(options: dict):
    """The `on_stage` hook that prints each stage's summary (shared with `olistvrp demo`)."""
    return lambda name, result: stage_module(name).summary(result, options[name])
