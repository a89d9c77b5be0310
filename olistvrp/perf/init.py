"""Initializers: time per solution and mean start cost (before any solver) at N = 100, 200, 500."""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from olistvrp.core.instance import Instance
from olistvrp.core.io import write_json_atomic
from olistvrp.core.plotting import save_figure
from olistvrp.initializers import get_initializer, verify_result
from olistvrp.perf._format import cell, load_average

# (initializer, solutions per call, target seconds per call at N = 500; None = no target)
DEFAULT_CASES = "random:8,nn:1,nn:8,tnt:8,qbl:8,savings:1,savings:8,sweep:8"
# savings: 20 ms per candidate (the fleet repair, where needed, included)
TARGETS_N500_S = {("nn", 1): 0.005, ("tnt", 8): 0.050, ("qbl", 8): 0.050, ("savings", 1): 0.020, ("savings", 8): 0.160}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sizes", default="100,200,500", help="instance sizes N (nodes incl. the depot)")
    parser.add_argument("--instances", type=int, default=4, help="synthetic instances per size")
    parser.add_argument("--repeats", type=int, default=5, help="timed calls per instance (the median is reported)")
    parser.add_argument("--cases", default=DEFAULT_CASES, help="NAME:N_SOLUTIONS,... (registry names)")
    parser.add_argument("--seed", type=int, default=0, help="seed for the instances and the initializers")
    parser.add_argument("--out", type=Path, default=None, help="folder for bench-init.json and bench-init.png")
    parser.add_argument(
        "--dataset",
        type=Path,
        default=None,
        help="a native instances file (.npz) to take the first --instances instances of each size "
        "from, instead of synthetic ones",
    )
    parser.add_argument(
        "--pyvrp-s",
        type=float,
        default=None,
        help="also run PyVRP this many seconds per instance (own start) and report each case's "
        "mean gap of its best within-budget solution to it",
    )


def _parse_cases(text: str) -> list[tuple[str, int]]:
    cases = []
    for part in text.split(","):
        name, _, n = part.strip().partition(":")
        if not name or not n.isdigit():
            raise ValueError(f"--cases: expected NAME:N_SOLUTIONS, got {part!r}")
        get_initializer(name)  # unknown / unavailable names fail here, with the reason
        cases.append((name, int(n)))
    return cases


def _parse_sizes(text: str) -> list[int]:
    try:
        sizes = [int(s) for s in text.split(",") if s.strip()]
    except ValueError as error:
        raise ValueError(f"--sizes: expected integers like 100,200,500, got {text!r}") from error
    if not sizes or min(sizes) < 2:
        raise ValueError(f"--sizes: every size must be >= 2 nodes, got {text!r}")
    return sizes


def _instances(size: int, n: int, seed: int, dataset: Path | None = None) -> list[Instance]:
    if dataset is not None:
        from olistvrp.formats.native import load_native

        found = [inst for inst in load_native(dataset) if inst.size == size][:n]
        if not found:
            raise ValueError(f"--dataset {dataset}: no instance of size {size}")
        return found
    from olistvrp.instances.synthetic import generate

    return generate(size, n, seed + size)


def reference_costs(instances: list[Instance], seconds: float, seed: int) -> dict[str, float | None]:
    """Instance name -> cost of a PyVRP run of `seconds` from its own start (None if infeasible)."""
    from olistvrp.solvers.base import solve

    costs = {}
    for inst in tqdm(instances, desc=f"pyvrp {seconds:g} s references", file=sys.stderr, leave=False):
        run = solve(inst, "pyvrp", seconds, seed=seed)
        costs[inst.name] = float(run.cost) if run.feasible else None
    return costs


def measure(
    instances: list[Instance],
    name: str,
    n_solutions: int,
    repeats: int,
    seed: int,
    reference: dict[str, float | None] | None = None,
) -> dict[str, Any]:
    """Median wall time per call and the start quality of one (initializer, n) case."""
    init = get_initializer(name)
    init(instances[0], n_solutions, seed, None)  # warm-up: first-call import and allocation costs
    times, costs, best, routes, meets, fallbacks = [], [], [], [], [], 0
    any_within, gaps = [], []
    for inst in instances:
        per_call = []
        for r in range(repeats):
            result = init(inst, n_solutions, seed + r, None)
            per_call.append(result.wall_s)
        verify_result(inst, result)
        times.append(statistics.median(per_call))
        if result.solutions:
            c = [s.cost(inst) for s in result.solutions]
            costs.extend(c)
            best.append(min(c))
            routes.extend(s.n_routes - inst.fleet for s in result.solutions)
            meets.extend(result.meets_fleet)
        within = [s.cost(inst) for s, ok in zip(result.solutions, result.meets_fleet, strict=False) if ok]
        any_within.append(bool(within))
        ref = (reference or {}).get(inst.name)
        if within and ref:
            gaps.append(min(within) / ref - 1)
        fallbacks += result.fallback is not None
    call_s = statistics.median(times)
    got = len(costs) / len(instances)
    return {
        "name": name,
        "n_solutions": n_solutions,
        "call_s": call_s,
        "per_solution_s": call_s / max(got, 1),
        "solutions_per_instance": got,
        "mean_cost": float(np.mean(costs)) if costs else None,
        "mean_best_cost": float(np.mean(best)) if best else None,
        "mean_routes_over_budget": float(np.mean(routes)) if routes else None,
        "meets_fleet_share": float(np.mean(meets)) if meets else None,
        "instances_within_fleet_share": float(np.mean(any_within)),
        "mean_best_gap_to_pyvrp": float(np.mean(gaps)) if gaps else None,
        "fallbacks": fallbacks,
    }


def run(args: argparse.Namespace) -> int:
    sizes = _parse_sizes(args.sizes)
    cases = _parse_cases(args.cases)
    if args.instances < 1 or args.repeats < 1:
        raise ValueError("--instances and --repeats must be at least 1")
    rows = []
    with tqdm(total=len(sizes) * len(cases), desc="bench init", file=sys.stderr) as bar:
        for size in sizes:
            instances = _instances(size, args.instances, args.seed, args.dataset)
            reference = reference_costs(instances, args.pyvrp_s, args.seed) if args.pyvrp_s else None
            nn_cost = nn_time = None
            for name, n in cases:
                row = {"size": size, **measure(instances, name, n, args.repeats, args.seed, reference)}
                target = TARGETS_N500_S.get((name, n)) if size == 500 else None
                row["target_call_s"] = target
                row["meets_target"] = None if target is None else row["call_s"] <= target
                if (name, n) == ("nn", 1):
                    nn_cost, nn_time = row["mean_cost"], row["per_solution_s"]
                rows.append(row)
                bar.update()
            for row in rows:
                if row["size"] == size:
                    row["cost_vs_nn"] = (row["mean_cost"] / nn_cost) if nn_cost and row["mean_cost"] else None
                    has_time = nn_time and row["solutions_per_instance"]
                    row["time_per_solution_vs_nn"] = row["per_solution_s"] / nn_time if has_time else None
    context = {
        "instances": (
            f"first {args.instances} of each size in {args.dataset}"
            if args.dataset
            else f"olistvrp.instances.synthetic.generate(size, {args.instances}, seed + size), seed={args.seed}"
        ),
        "repeats": args.repeats,
        "pyvrp_reference_s": args.pyvrp_s,
        "cpu_count": os.cpu_count(),
        "load_average": load_average(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    print(_table(rows))
    print(
        "t/nn, cost/nn: per-solution time and mean cost over the greedy nn (nn x1) of the same run and size;"
        " routes-K: mean routes minus the fleet budget K; fleet%: solutions within K; inst%: instances with a"
        " solution within K; gap: mean gap of the best solution within K to PyVRP run --pyvrp-s from its own start"
    )
    print(
        f"instances: {context['instances']}; median of {args.repeats} calls per instance, median over instances;"
        f" load average {context['load_average']} on {context['cpu_count']} CPUs"
        " (timings on a shared machine are noisy)"
    )
    if args.out is not None:
        write_json_atomic(Path(args.out) / "bench-init.json", {"context": context, "rows": rows})
        _plot(rows, Path(args.out) / "bench-init.png")
        print(f"wrote {Path(args.out) / 'bench-init.json'} and bench-init.png")
    return 0


def _table(rows: list[dict[str, Any]]) -> str:
    head = (
        f"{'N':>4} {'init':<7} {'sols':>4} {'call ms':>8} {'ms/sol':>7} {'t/nn':>6} {'target':>8} {'ok':>3} "
        f"{'mean cost':>10} {'best cost':>10} {'cost/nn':>7} {'routes-K':>8} {'fleet%':>6} {'inst%':>5} {'gap%':>6}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        target = "-" if r["target_call_s"] is None else f"<={r['target_call_s'] * 1e3:g}"
        ok = "-" if r["meets_target"] is None else ("yes" if r["meets_target"] else "NO")
        share = None if r["meets_fleet_share"] is None else 100 * r["meets_fleet_share"]
        gap = None if r.get("mean_best_gap_to_pyvrp") is None else 100 * r["mean_best_gap_to_pyvrp"]
        lines.append(
            f"{r['size']:>4} {r['name']:<7} {r['n_solutions']:>4} {r['call_s'] * 1e3:>8.3f} "
            f"{r['per_solution_s'] * 1e3:>7.3f} {cell(r.get('time_per_solution_vs_nn'), '6.2f')} {target:>8} {ok:>3} "
            f"{cell(r['mean_cost'], '10.0f')} "
            f"{cell(r['mean_best_cost'], '10.0f')} {cell(r.get('cost_vs_nn'), '7.3f')} "
            f"{cell(r['mean_routes_over_budget'], '8.2f')} {cell(share, '6.1f')} "
            f"{100 * r['instances_within_fleet_share']:>5.0f} {cell(gap, '6.2f')}"
        )
    return "\n".join(lines)


def _plot(rows: list[dict[str, Any]], path: Path) -> None:
    from olistvrp.core.plotting import pyplot

    plt = pyplot()

    fig, (ax_t, ax_c) = plt.subplots(1, 2, figsize=(10, 4))
    for key in sorted({(r["name"], r["n_solutions"]) for r in rows}):
        sel = [r for r in rows if (r["name"], r["n_solutions"]) == key]
        sizes = [r["size"] for r in sel]
        label = f"{key[0]} x{key[1]}"
        if key[0] != "random":
            ax_t.plot(sizes, [r["call_s"] * 1e3 for r in sel], marker="o", label=label)
        if all(r.get("cost_vs_nn") is not None for r in sel):
            ax_c.plot(sizes, [r["cost_vs_nn"] for r in sel], marker="o", label=label)
    for target in TARGETS_N500_S.values():
        ax_t.scatter([500], [target * 1e3], marker="_", s=400, color="black")
    ax_t.set(xlabel="N (nodes)", ylabel="wall ms per call", yscale="log", title="time (black bars: targets at N=500)")
    ax_c.set(xlabel="N (nodes)", ylabel="mean cost / greedy nn cost", title="start quality before any solver")
    ax_t.legend(fontsize=8)
    ax_c.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
