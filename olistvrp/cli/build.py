"""`olistvrp build`: raw tables -> pools -> matrices -> instances.

Each stage adds its own options (olistvrp/cli/stages/*.py) and runs in order;
`--stage` picks one stage or `all`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from olistvrp.cities import resolve_city
from olistvrp.cli.stages import STAGES, stage_module
from olistvrp.paths import default_dataset_dir


def add_parser(sub: argparse._SubParsersAction) -> None:
    stages = [stage_module(name) for name in STAGES]  # import first: a broken stage fails cleanly
    p = sub.add_parser("build", help="build a city benchmark: pools, road matrices, instances")
    p.add_argument("--city", default="sao-paulo", help="city preset (sao-paulo, rio, porto-alegre) or a name for --center")
    p.add_argument("--center", default=None, help="custom centre LAT,LNG")
    p.add_argument("--box-km", type=float, default=None, help="side of the square area in km (default 100: L-inf 50 km)")
    p.add_argument("--out", type=Path, default=None, help="dataset folder (default datasets/<city>/)")
    p.add_argument("--seed", type=int, default=0, help="seed for every random draw of the build")
    p.add_argument("--stage", choices=[*STAGES, "all"], default="all", help="run one stage, or all in order")
    for module in stages:
        module.add_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    args.city_area = resolve_city(args.city, args.center, args.box_km)
    if args.out is None:
        args.out = default_dataset_dir(args.city)
    args.out.mkdir(parents=True, exist_ok=True)
    stages = STAGES if args.stage == "all" else (args.stage,)
    for name in stages:
        stage_module(name).run(args)
    return 0
