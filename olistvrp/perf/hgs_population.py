"""HGS with seeds: population size mu vs time to beat the seeds and cost at short budgets."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olistvrp.core.io import write_json_atomic
from olistvrp.perf._format import load_average


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sizes", default="200,500", help="synthetic instance sizes N")
    parser.add_argument("--instances", type=int, default=2, help="synthetic instances per size")
    parser.add_argument("--mus", default="25,10,5", help="values of HGS's mu to compare (25 is HGS's default)")
    parser.add_argument("--budgets", default="1,2", help="budgets, seconds")
    parser.add_argument("--seeds", type=int, default=2, help="solver seeds per instance")
    parser.add_argument("--init", default="nn", help="initializer giving the seeds (8 solutions, fleet-gated)")
    parser.add_argument("--seed", type=int, default=7, help="seed of the synthetic instances")
    parser.add_argument("--out", type=Path, default=None, help="folder for bench-hgs-population.json")


def run(args: argparse.Namespace) -> int:
    from olistvrp.initializers import get_initializer
    from olistvrp.instances.synthetic import generate
    from olistvrp.solvers import get_solver, solve

    get_solver("hgs")
    init = get_initializer(args.init)
    sizes = [int(s) for s in args.sizes.split(",")]
    mus = [int(m) for m in args.mus.split(",")]
    budgets = [float(b) for b in args.budgets.split(",")]
    records = []
    total = len(sizes) * args.instances * len(budgets) * len(mus) * args.seeds
    with tqdm(total=total, desc="bench hgs_population", file=sys.stderr) as bar:
        for size in sizes:
            for inst in generate(size, args.instances, args.seed):
                got = init(inst, 8, 0, None)
                starts = [s for s, ok in zip(got.solutions, got.meets_fleet, strict=False) if ok]
                if not starts:
                    raise ValueError(f"{inst.name}: {args.init} gave no solution within the fleet budget")
                best_start = min(s.cost(inst) for s in starts)
                for budget in budgets:
                    for mu in mus:
                        for seed in range(args.seeds):
                            r = solve(inst, "hgs", budget, initial_solutions=starts, seed=seed, mu=mu)
                            first = next((t for t, c in r.trace if c < best_start), None)
                            records.append(
                                {
                                    "size": size,
                                    "instance": inst.name,
                                    "budget_s": budget,
                                    "mu": mu,
                                    "seed": seed,
                                    "cost": r.cost,
                                    "start_cost": best_start,
                                    "first_improvement_s": first,
                                    "wall_s": r.solver_s,
                                    "cpu_s": r.extra.get("cpu_s"),
                                    "verified": r.verified,
                                }
                            )
                            bar.update()
    rows = []
    for size in sizes:
        for budget in budgets:
            base = {}
            for mu in mus:
                sel = [r for r in records if r["size"] == size and r["budget_s"] == budget and r["mu"] == mu]
                for r in sel:
                    base.setdefault((r["instance"], r["seed"]), {})[mu] = r["cost"]
                firsts = [r["first_improvement_s"] for r in sel if r["first_improvement_s"] is not None]
                rows.append(
                    {
                        "size": size,
                        "budget_s": budget,
                        "mu": mu,
                        "mean_cost": float(np.mean([r["cost"] for r in sel])),
                        "median_first_improvement_s": float(np.median(firsts)) if firsts else None,
                        "never_improved": sum(r["first_improvement_s"] is None for r in sel),
                        "mean_cpu_s": float(np.mean([r["cpu_s"] for r in sel])),
                    }
                )
            ref = mus[0]
            for row in rows:
                if row["size"] == size and row["budget_s"] == budget:
                    ratios = [v[row["mu"]] / v[ref] for v in base.values() if ref in v and row["mu"] in v]
                    row[f"cost_vs_mu{ref}"] = float(np.mean(ratios))
    ref = mus[0]
    print(
        f"{'N':>4} {'t s':>4} {'mu':>3} {'mean cost':>10} {'cost/mu' + str(ref):>10} {'first impr. s':>13} {'cpu s':>6}"
    )
    for r in rows:
        first = "-" if r["median_first_improvement_s"] is None else f"{r['median_first_improvement_s']:.3f}"
        print(
            f"{r['size']:>4} {r['budget_s']:>4g} {r['mu']:>3} {r['mean_cost']:>10.0f} {r[f'cost_vs_mu{ref}']:>10.4f} "
            f"{first:>13} {r['mean_cpu_s']:>6.2f}"
        )
    print(
        f"first impr.: wall seconds until HGS beats the best seed ({args.init}, 8 solutions); load average "
        f"{load_average()} on {os.cpu_count()} CPUs (shared machine: wall times are noisy)"
    )
    if args.out is not None:
        write_json_atomic(Path(args.out) / "bench-hgs-population.json", {"rows": rows, "records": records})
    return 0
