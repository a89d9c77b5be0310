"""Stage `instances` of `olistvrp build`: pools + matrices -> benchmark instance files (no OSRM call)."""

from __future__ import annotations

import argparse

from olistvrp.api import BuildResult, InstanceOptions
from olistvrp.cli import _values
from olistvrp.cli._lists import comma_list
from olistvrp.instances.fleet import DEFAULT_NODE_LIMIT, DEFAULT_TIME_CAP_S, EXACT_METHODS
from olistvrp.instances.sampling import DEFAULT_CAPACITY

# Sizes count nodes including the depot.
_sizes = comma_list(int, "sizes (nodes including the depot)", minimum=2)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("stage instances")
    g.add_argument(
        "--sizes",
        type=_sizes,
        default=(100, 200, 500),
        metavar="N1,N2,...",
        help="instance sizes N, nodes including the depot (default 100,200,500)",
    )
    g.add_argument("--n-train", type=_values.COUNT, default=1000, help="train instances per size (default 1000)")
    g.add_argument("--n-val", type=_values.COUNT, default=64, help="validation instances per size (default 64)")
    g.add_argument("--n-test", type=_values.COUNT, default=256, help="test instances per size (default 256)")
    g.add_argument(
        "--capacity",
        type=_values.CAPACITY,
        default=DEFAULT_CAPACITY,
        help=f"vehicle capacity in mL (default {DEFAULT_CAPACITY}: 160 L)",
    )
    g.add_argument(
        "--fleet-search",
        choices=EXACT_METHODS,
        default="bnb",
        help="exact search when first-fit decreasing misses the lower bound: bnb (branch and bound, "
        "deterministic; default), milp (scipy/HiGHS with a time cap) or none",
    )
    g.add_argument(
        "--fleet-node-limit",
        type=_values.NODE_LIMIT,
        default=DEFAULT_NODE_LIMIT,
        help=f"nodes per exact fleet search and K (default {DEFAULT_NODE_LIMIT})",
    )
    g.add_argument(
        "--fleet-time-cap",
        type=_values.TIME_CAP_S,
        default=DEFAULT_TIME_CAP_S,
        help=f"seconds per MILP fleet search and K (milp only; default {DEFAULT_TIME_CAP_S:g})",
    )


def options(args: argparse.Namespace) -> InstanceOptions:
    return InstanceOptions(
        sizes=args.sizes,
        n_train=args.n_train,
        n_val=args.n_val,
        n_test=args.n_test,
        capacity=args.capacity,
        fleet_search=args.fleet_search,
        fleet_node_limit=args.fleet_node_limit,
        fleet_time_cap_s=args.fleet_time_cap,
    )


def summary(result: BuildResult, options: InstanceOptions) -> None:
    """One line per instance file: how many, how many with the fleet at its lower bound, by which method."""
    print(f"\ninstances ({result.out}): seed {result.seed}, capacity {options.capacity:,} mL")
    print(f"{'file':<28} {'n':>6}  {'fleet = bound':>13}  fleet methods")
    for r in result.instances or ():
        name = r.path.name if r.path else "-"
        note = " (kept from an earlier run)" if r.reused else ""
        methods = ", ".join(f"{k}: {v}" for k, v in sorted(r.fleet_methods.items()))
        print(f"{name:<28} {r.n:>6}  {r.fleet_at_lower_bound:>6}/{r.n:<6}  {methods}{note}")
