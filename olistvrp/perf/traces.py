"""Anytime traces: a run at budget t vs the trace of one longer run read at t, per solver."""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from olistvrp.core.io import write_json_atomic
from olistvrp.core.plotting import save_figure
from olistvrp.perf._format import cell, load_average, load_note, yardstick_note, yardstick_s

DEFAULT_SOLVERS = "pyvrp,hgs,ortools"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--solvers", default=DEFAULT_SOLVERS, help="registry names, comma-separated")
    parser.add_argument("--sizes", default="100,200", help="synthetic instance sizes N (nodes incl. the depot)")
    parser.add_argument("--instances", type=int, default=1, help="synthetic instances per size")
    parser.add_argument("--seeds", type=int, default=3, help="solver seeds per instance")
    parser.add_argument("--long", type=float, default=2.0, help="budget of the long run, seconds")
    parser.add_argument("--short", default="0.5,1.0", help="shorter budgets answered from its trace, seconds")
    parser.add_argument("--seed", type=int, default=0, help="seed of the synthetic instances")
    parser.add_argument("--out", type=Path, default=None, help="folder for bench-traces.json and bench-traces.png")


def _floats(text: str, flag: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError as error:
        raise ValueError(f"{flag}: expected numbers like 0.5,1.0, got {text!r}") from error
    if not values or min(values) <= 0:
        raise ValueError(f"{flag}: budgets must be positive, got {text!r}")
    return values


def pairs(solver: str, instances: list, seeds: int, long_s: float, short: list[float], bar: Any) -> list[dict]:
    """One record per (instance, seed, short budget): the short run's cost and the long trace at t."""
    from olistvrp.solvers import solve

    records = []
    for inst in instances:
        for seed in range(seeds):
            long_run = solve(inst, solver, long_s, seed=seed)
            bar.update()
            for t in short:
                run = solve(inst, solver, t, seed=seed)
                bar.update()
                records.append(
                    {
                        "solver": solver,
                        "instance": inst.name,
                        "size": inst.size,
                        "seed": seed,
                        "budget_s": t,
                        "run_cost": run.cost,
                        "run_total_s": run.total_s,
                        "run_verified": run.verified,
                        "trace_cost": long_run.best_at(t),
                        "long_cost": long_run.cost,
                        "long_verified": long_run.verified,
                        "run_cpu_s": run.extra.get("cpu_s"),
                    }
                )
    return records


def summarise(records: list[dict]) -> list[dict]:
    """Per (solver, budget): the trace's error vs separate runs, next to the seed-to-seed spread."""
    out = []
    keys = sorted({(r["solver"], r["budget_s"]) for r in records})
    for solver, t in keys:
        sel = [r for r in records if r["solver"] == solver and r["budget_s"] == t]
        ok = [r for r in sel if r["run_cost"] is not None and r["trace_cost"] is not None]
        rel = np.array([(r["trace_cost"] - r["run_cost"]) / r["run_cost"] * 100 for r in ok])
        spread = []
        for name in {r["instance"] for r in ok}:
            costs = np.array([r["run_cost"] for r in ok if r["instance"] == name], dtype=float)
            if len(costs) > 1:
                spread.append(np.std(costs, ddof=1) / np.mean(costs) * 100)
        out.append(
            {
                "solver": solver,
                "budget_s": t,
                "pairs": len(sel),
                "answered": len(ok),
                "mean_trace_minus_run_pct": float(rel.mean()) if len(rel) else None,
                "mean_abs_pct": float(np.abs(rel).mean()) if len(rel) else None,
                "max_abs_pct": float(np.abs(rel).max()) if len(rel) else None,
                "equal_share": float(np.mean(rel == 0)) if len(rel) else None,
                "seed_spread_pct": float(np.mean(spread)) if spread else None,
                "max_run_total_s": max(r["run_total_s"] for r in sel),
            }
        )
    return out


def run(args: argparse.Namespace) -> int:
    from olistvrp.instances.synthetic import generate
    from olistvrp.solvers import get_solver

    solvers = [s.strip() for s in args.solvers.split(",") if s.strip()]
    for name in solvers:
        get_solver(name)  # unknown / unavailable names fail here, with the reason
    sizes = [int(v) for v in _floats(args.sizes, "--sizes")]
    short = _floats(args.short, "--short")
    if max(short) >= args.long:
        raise ValueError(f"--short budgets must be below --long {args.long}")
    if args.instances < 1 or args.seeds < 1:
        raise ValueError("--instances and --seeds must be at least 1")
    instances = [inst for size in sizes for inst in generate(size, args.instances, args.seed + size)]
    records = []
    total = len(solvers) * len(instances) * args.seeds * (1 + len(short))
    with tqdm(total=total, desc="bench traces", file=sys.stderr) as bar:
        for name in solvers:
            records.extend(pairs(name, instances, args.seeds, args.long, short, bar))
    rows = summarise(records)
    context = {
        "instances": f"olistvrp.instances.synthetic.generate(size, {args.instances}, {args.seed} + size), "
        f"sizes {sizes}",
        "long_s": args.long,
        "short_s": short,
        "seeds": args.seeds,
        "start": "the solver's own",
        "cpu_count": os.cpu_count(),
        "load_average": load_average(),
        "yardstick_s": yardstick_s(),
        "python": platform.python_version(),
    }
    print(_table(rows))
    print(
        "trace-run: (long run's trace at t - separate run at t) / run, %, same seed; seed spread: std/mean"
        " of the separate runs over seeds, %; a trace answers t when |trace-run| is within the seed spread."
    )
    print(
        f"{context['instances']}; {load_note(context['load_average'])} on {context['cpu_count']} CPUs"
        f" (shared machine: timings are noisy); {yardstick_note(context['yardstick_s'])}"
    )
    if args.out is not None:
        write_json_atomic(Path(args.out) / "bench-traces.json", {"context": context, "rows": rows, "records": records})
        _plot(records, Path(args.out) / "bench-traces.png")
        print(f"wrote {Path(args.out) / 'bench-traces.json'} and bench-traces.png")
    return 0


def _table(rows: list[dict]) -> str:
    head = (
        f"{'solver':<8} {'t s':>5} {'pairs':>5} {'trace-run %':>11} {'|.| %':>7} {'max|.| %':>8} "
        f"{'equal':>5} {'seed spread %':>13} {'max wall s':>10}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['solver']:<8} {r['budget_s']:>5g} {r['answered']:>5} {cell(r['mean_trace_minus_run_pct'], '11.3f')} "
            f"{cell(r['mean_abs_pct'], '7.3f')} {cell(r['max_abs_pct'], '8.3f')} {cell(r['equal_share'], '5.2f')} "
            f"{cell(r['seed_spread_pct'], '13.3f')} {r['max_run_total_s']:>10.3f}"
        )
    return "\n".join(lines)


def _plot(records: list[dict], path: Path) -> None:
    from olistvrp.core.plotting import pyplot

    plt = pyplot()

    solvers = sorted({r["solver"] for r in records})
    fig, axes = plt.subplots(1, len(solvers), figsize=(4 * len(solvers), 3.8), squeeze=False)
    for ax, solver in zip(axes[0], solvers, strict=False):
        sel = [r for r in records if r["solver"] == solver and r["run_cost"] and r["trace_cost"]]
        x = np.array([r["run_cost"] for r in sel], dtype=float)
        y = np.array([r["trace_cost"] for r in sel], dtype=float)
        for t in sorted({r["budget_s"] for r in sel}):
            m = np.array([r["budget_s"] == t for r in sel])
            ax.scatter(x[m] / 1e3, y[m] / 1e3, s=16, label=f"t = {t:g} s")
        if len(x):
            lo, hi = min(x.min(), y.min()) / 1e3, max(x.max(), y.max()) / 1e3
            ax.plot([lo, hi], [lo, hi], color="black", lw=0.8)
        ax.set(title=solver, xlabel="cost of a run at budget t (x1e3)", ylabel="long run's trace at t (x1e3)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
