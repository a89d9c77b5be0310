"""Solvers on the CVRPLIB X instances: gap to best-known at 1 s and 5 s, per available solver."""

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
from olistvrp.perf._format import load_average, load_note, yardstick_note, yardstick_s


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--data", type=Path, default=None, help="folder with X-*.vrp and .sol files (default $OLISTVRP_DATA/cvrplib)"
    )
    parser.add_argument("--solvers", default="all", help="registry names, comma-separated, or 'all' (available ones)")
    parser.add_argument("--budgets", default="1,5", help="wall-clock budgets, seconds")
    parser.add_argument("--seeds", type=int, default=1, help="solver seeds per (instance, budget)")
    parser.add_argument("--out", type=Path, default=None, help="folder for bench-solvers.json and bench-solvers.png")


def _data_dir(arg: Path | None) -> Path:
    if arg is not None:
        folder = arg
    else:
        root = os.environ.get("OLISTVRP_DATA")
        if not root:
            raise ValueError("no CVRPLIB folder: pass --data or set OLISTVRP_DATA to the shared data folder")
        folder = Path(root) / "cvrplib"
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such CVRPLIB folder")
    return folder


def _instances(folder: Path) -> list[tuple[Any, int, str]]:
    from olistvrp.formats.cvrplib import read_cvrplib, read_cvrplib_solution

    out = []
    for vrp in sorted(folder.glob("X-*.vrp"), key=lambda p: (len(p.stem), p.stem)):
        sol = vrp.with_suffix(".sol")
        if not sol.exists():
            raise FileNotFoundError(f"{sol}: best-known solution missing for {vrp.name}")
        inst = read_cvrplib(vrp)
        routes, stated = read_cvrplib_solution(sol)
        recomputed = routes.cost(inst)
        if recomputed != stated:
            raise ValueError(f"{sol}: stated cost {stated} but the routes cost {recomputed} under {vrp.name}")
        out.append((inst, stated, vrp.name))
    if not out:
        raise FileNotFoundError(f"{folder}: no X-*.vrp files")
    return out


def run(args: argparse.Namespace) -> int:
    from olistvrp.solvers import available_solvers, get_solver, solve, solver_status

    folder = _data_dir(args.data)
    budgets = [float(b) for b in args.budgets.split(",") if b.strip()]
    if args.solvers == "all":
        solvers = available_solvers()
        skipped = {k: v for k, v in solver_status().items() if v is not None}
    else:
        solvers = [s.strip() for s in args.solvers.split(",") if s.strip()]
        for name in solvers:
            get_solver(name)
        skipped = {}
    instances = _instances(folder)
    records = []
    total = len(instances) * len(solvers) * len(budgets) * args.seeds
    with tqdm(total=total, desc="bench solvers", file=sys.stderr) as bar:
        for inst, bks, _ in instances:
            for name in solvers:
                for budget in budgets:
                    for seed in range(args.seeds):
                        rec = {
                            "instance": inst.name,
                            "size": inst.size,
                            "bks": bks,
                            "solver": name,
                            "budget_s": budget,
                            "seed": seed,
                        }
                        try:
                            r = solve(inst, name, budget, seed=seed)
                        except Exception as exc:  # one failing solver is a row, not a dead benchmark
                            rec.update(
                                cost=None,
                                gap_pct=None,
                                verified=False,
                                errors=[f"{type(exc).__name__}: {exc}"],
                                wall_s=None,
                                version=None,
                            )
                        else:
                            gap = (r.cost - bks) / bks * 100 if r.cost is not None and r.feasible else None
                            rec.update(
                                cost=r.cost,
                                gap_pct=gap,
                                verified=r.verified,
                                errors=list(r.errors),
                                notes=list(r.notes),
                                wall_s=r.total_s,
                                version=r.solver_version,
                                n_routes=r.n_routes,
                            )
                        records.append(rec)
                        bar.update()
    rows = []
    for inst, bks, _ in instances:
        for name in solvers:
            for budget in budgets:
                sel = [
                    r for r in records if r["instance"] == inst.name and r["solver"] == name and r["budget_s"] == budget
                ]
                gaps = [r["gap_pct"] for r in sel if r["gap_pct"] is not None]
                rows.append(
                    {
                        "instance": inst.name,
                        "bks": bks,
                        "solver": name,
                        "budget_s": budget,
                        "mean_gap_pct": float(np.mean(gaps)) if gaps else None,
                        "runs": len(sel),
                        "failed": len(sel) - len(gaps),
                        "unverified": sum(not r["verified"] for r in sel),
                        "max_wall_s": max((r["wall_s"] for r in sel if r["wall_s"] is not None), default=None),
                        "version": next((r["version"] for r in sel if r["version"]), None),
                    }
                )
    print(_table(rows, solvers, budgets))
    for name, why in skipped.items():
        print(f"skipped {name}: {why}")
    load = load_average()
    yardstick = yardstick_s()
    print(
        f"gap to best-known %, mean over {args.seeds} seed(s); solver's own start; {load_note(load)} on "
        f"{os.cpu_count()} CPUs (shared machine: a solver gets less than a core, so gaps are pessimistic); "
        f"{yardstick_note(yardstick)}: a budget of t s is t / yardstick of them on this machine"
    )
    if args.out is not None:
        context = {
            "data": str(folder),
            "budgets": budgets,
            "seeds": args.seeds,
            "load_average": load,
            "yardstick_s": yardstick,
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
            "skipped": skipped,
        }
        write_json_atomic(Path(args.out) / "bench-solvers.json", {"context": context, "rows": rows, "records": records})
        _plot(rows, solvers, budgets, Path(args.out) / "bench-solvers.png")
        print(f"wrote {Path(args.out) / 'bench-solvers.json'} and bench-solvers.png")
    return 0


def _table(rows: list[dict], solvers: list[str], budgets: list[float]) -> str:
    cols = [(s, b) for s in solvers for b in budgets]
    head = f"{'instance':<12} {'BKS':>7} " + " ".join(f"{f'{s}@{b:g}s':>12}" for s, b in cols)
    lines = [head, "-" * len(head)]
    for name in dict.fromkeys(r["instance"] for r in rows):
        by = {(r["solver"], r["budget_s"]): r for r in rows if r["instance"] == name}
        bks = next(r["bks"] for r in rows if r["instance"] == name)
        cells = []
        for key in cols:
            r = by[key]
            cell = "failed" if r["mean_gap_pct"] is None else f"{r['mean_gap_pct']:.2f}%"
            if r["unverified"]:
                cell += "!"
            cells.append(f"{cell:>12}")
        lines.append(f"{name:<12} {bks:>7} " + " ".join(cells))
    walls = []
    for key in cols:
        w = [r["max_wall_s"] for r in rows if (r["solver"], r["budget_s"]) == key and r["max_wall_s"] is not None]
        walls.append(f"{max(w):>11.2f}s" if w else f"{'-':>12}")
    lines.append(f"{'max wall':<12} {'':>7} " + " ".join(walls))
    lines.append("(! = a run whose result failed verification; see the JSON)")
    return "\n".join(lines)


def _plot(rows: list[dict], solvers: list[str], budgets: list[float], path: Path) -> None:
    from olistvrp.core.plotting import pyplot

    plt = pyplot()

    names = list(dict.fromkeys(r["instance"] for r in rows))
    fig, axes = plt.subplots(1, len(budgets), figsize=(5 * len(budgets), 3.8), squeeze=False, sharey=True)
    width = 0.8 / max(1, len(solvers))
    for ax, budget in zip(axes[0], budgets, strict=False):
        for k, solver in enumerate(solvers):
            gaps = [
                next(
                    (
                        r["mean_gap_pct"]
                        for r in rows
                        if r["instance"] == n and r["solver"] == solver and r["budget_s"] == budget
                    ),
                    None,
                )
                for n in names
            ]
            ax.bar(
                np.arange(len(names)) + k * width, [g if g is not None else np.nan for g in gaps], width, label=solver
            )
        ax.set_xticks(np.arange(len(names)) + width * (len(solvers) - 1) / 2, names, fontsize=8)
        ax.set(title=f"budget {budget:g} s", ylabel="gap to best-known, %")
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
