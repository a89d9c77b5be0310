"""DeepACO: trained heatmap vs the same ACO with a uniform heatmap, at equal time budgets, on synthetic validation."""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from olistvrp.core.io import atomic_path, write_json_atomic
from olistvrp.core.plotting import save_figure
from olistvrp.perf._format import load_average, load_note, yardstick_note, yardstick_s

METHODS = ("learned", "uniform")
PUBLISHED = "published"  # optional: the published DeepACO weights (fidelity check)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--size", type=int, default=100, help="instance size N (nodes incl. the depot)")
    parser.add_argument("--instances", type=int, default=32, help="synthetic validation instances")
    parser.add_argument("--budgets", default="1", help="seconds per run, comma-separated (each method gets the same)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the validation set and of every run")
    parser.add_argument(
        "--checkpoint", type=Path, default=None, help="heatmap checkpoint (default: the shipped one nearest in size)"
    )
    parser.add_argument(
        "--reference-s",
        type=float,
        default=0.0,
        help="also run PyVRP this long per instance as a reference for the gaps (0: gap to the best DeepACO run)",
    )
    parser.add_argument(
        "--published",
        type=Path,
        default=None,
        help="also run the published DeepACO weights (e.g. cvrp100_nls.pt) with their own ant rule "
        "(heatmap only, beta=0); a fidelity check, not shipped",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("runs/bench-deepaco"),
        help="folder for results.jsonl (resumable), bench-deepaco.json and bench-deepaco.png",
    )


def _budgets(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--budgets: expected comma-separated seconds, got {text!r}") from None
    if not values or min(values) <= 0:
        raise ValueError(f"--budgets: need positive seconds, got {text!r}")
    return values


def _read_done(path: Path, settings: dict) -> dict[tuple, dict]:
    """Rows already measured by an earlier (possibly killed) run with the same settings."""
    done: dict[tuple, dict] = {}
    if not path.exists():
        return done
    for lineno, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as error:
            raise ValueError(f"{path}: line {lineno} is not JSON ({error}); remove the file to start over") from error
        if row.get("settings") != settings:
            raise ValueError(f"{path}: line {lineno} was measured with other settings; use another --out or remove it")
        done[(row["instance"], row["method"], row["budget_s"])] = row
    return done


def _append(path: Path, rows: list[dict]) -> None:
    # Rewrite atomically: a kill leaves the previous complete file.
    text = "".join(json.dumps(r, sort_keys=True) + "\n" for r in rows)
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _ci(values: np.ndarray, seed: int) -> tuple[float, float]:
    from scipy.stats import bootstrap

    if values.size < 2 or np.all(values == values[0]):
        return float(values.mean()), float(values.mean())
    res = bootstrap(
        (values,),
        np.mean,
        confidence_level=0.95,
        n_resamples=9999,
        method="percentile",
        random_state=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def summarise(rows: list[dict], seed: int) -> dict[str, Any]:
    """Mean gap (%) per method and budget to the best cost any run found on the instance, with 95% CIs."""
    best: dict[str, float] = {}
    for r in rows:
        if r["cost"] is not None:
            best[r["instance"]] = min(best.get(r["instance"], float("inf")), r["cost"])
    out: dict[str, Any] = {}
    methods = list(METHODS) + ([PUBLISHED] if any(r["method"] == PUBLISHED for r in rows) else [])
    budgets = sorted({r["budget_s"] for r in rows if r["method"] in METHODS})
    for b in budgets:
        per: dict[str, dict[str, float]] = {}
        for m in methods:
            sel = {r["instance"]: r for r in rows if r["method"] == m and r["budget_s"] == b}
            per[m] = {
                i: (100.0 * (r["cost"] / best[i] - 1.0) if r["cost"] is not None else float("nan"))
                for i, r in sel.items()
            }
        common = sorted(set(per["learned"]) & set(per["uniform"]))
        entry: dict[str, Any] = {"n_instances": len(common)}
        for m in methods:
            g = np.array([per[m][i] for i in common])
            infeasible = int(np.isnan(g).sum())
            g = g[~np.isnan(g)]
            lo, hi = _ci(g, seed) if g.size else (float("nan"), float("nan"))
            entry[m] = {
                "mean_gap_pct": float(g.mean()) if g.size else float("nan"),
                "ci95": [lo, hi],
                "no_feasible_solution": infeasible,
            }
        diff = np.array([per["uniform"][i] - per["learned"][i] for i in common])
        diff = diff[~np.isnan(diff)]
        if diff.size:
            lo, hi = _ci(diff, seed)
            entry["uniform_minus_learned_pct"] = {
                "mean": float(diff.mean()),
                "ci95": [lo, hi],
                "learned_better": int((diff > 0).sum()),
                "ties": int((diff == 0).sum()),
                "uniform_better": int((diff < 0).sum()),
            }
        entry["iterations_mean"] = {
            m: float(np.mean([r["iterations"] for r in rows if r["method"] == m and r["budget_s"] == b]))
            for m in methods
        }
        out[f"{b:g}"] = entry
    ref = [r for r in rows if r["method"] == "pyvrp"]
    if ref:
        g = np.array([100.0 * (r["cost"] / best[r["instance"]] - 1.0) for r in ref if r["cost"] is not None])
        lo, hi = _ci(g, seed) if g.size else (float("nan"), float("nan"))
        out["pyvrp_reference"] = {
            "budget_s": ref[0]["budget_s"],
            "n_instances": len(ref),
            "mean_gap_pct": float(g.mean()) if g.size else float("nan"),
            "ci95": [lo, hi],
            "no_feasible_solution": int(sum(r["cost"] is None for r in ref)),
        }
    return out


def _plot(rows: list[dict], summary: dict, path: Path, title: str) -> None:
    from olistvrp.core.plotting import pyplot

    plt = pyplot()

    best: dict[str, float] = {}
    for r in rows:
        if r["cost"] is not None:
            best[r["instance"]] = min(best.get(r["instance"], float("inf")), r["cost"])
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    budgets = sorted(float(b) for b in summary if b != "pyvrp_reference")
    top = max(budgets)
    grid = np.linspace(0, top, 101)[1:]
    shown = [m for m in (*METHODS, PUBLISHED) if m in summary[f"{budgets[0]:g}"]]
    for m, colour in zip(shown, ("tab:blue", "tab:orange", "tab:green"), strict=False):
        curves = []
        for r in rows:
            if r["method"] != m or r["budget_s"] != top or not r["trace"]:
                continue
            t = np.array([p[0] for p in r["trace"]])
            c = np.array([p[1] for p in r["trace"]], dtype=float)
            idx = np.searchsorted(t, grid, side="right") - 1
            gap = np.where(idx >= 0, 100.0 * (c[np.maximum(idx, 0)] / best[r["instance"]] - 1.0), np.nan)
            curves.append(gap)
        if curves:
            stacked = np.array(curves)
            # Before an instance's first solution its gap is unknown: average over those that have one.
            counts = np.sum(~np.isnan(stacked), axis=0)
            mean = np.where(counts > 0, np.nansum(stacked, axis=0) / np.maximum(counts, 1), np.nan)
            axes[0].plot(grid, mean, color=colour, label=f"{m} heatmap")
        means = [summary[f"{b:g}"][m]["mean_gap_pct"] for b in budgets]
        lo = [summary[f"{b:g}"][m]["ci95"][0] for b in budgets]
        hi = [summary[f"{b:g}"][m]["ci95"][1] for b in budgets]
        axes[1].errorbar(
            budgets,
            means,
            yerr=[np.subtract(means, lo), np.subtract(hi, means)],
            marker="o",
            capsize=3,
            color=colour,
            label=f"{m} heatmap",
        )
    axes[0].set_xlabel("seconds into the run")
    axes[0].set_ylabel("mean gap to best of all runs (%)")
    axes[0].set_title(f"anytime, {top:g} s runs", fontsize=9)
    axes[1].set_xlabel("budget (s)")
    axes[1].set_ylabel("mean gap (%), 95% bootstrap CI")
    axes[1].set_title("final gap per budget", fontsize=9)
    for ax in axes:
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def run(args: argparse.Namespace) -> int:
    from olistvrp.instances import synthetic
    from olistvrp.models.deepaco.model import nearest_checkpoint
    from olistvrp.solvers import solve

    budgets = _budgets(args.budgets)
    if args.instances < 2:
        raise ValueError(f"--instances: need at least 2 for a confidence interval, got {args.instances}")
    checkpoint = Path(args.checkpoint) if args.checkpoint else nearest_checkpoint(args.size)
    if not checkpoint.exists():
        raise FileNotFoundError(f"{checkpoint}: checkpoint not found")
    from olistvrp.models.deepaco.model import load_checkpoint

    meta = load_checkpoint(checkpoint).metadata
    if meta.get("size") != args.size:
        print(
            f"bench deepaco_heatmap: note: checkpoint {checkpoint.name} was trained at N={meta.get('size')}, "
            f"evaluated at N={args.size}",
            file=sys.stderr,
        )
    settings = {
        "size": args.size,
        "n": args.instances,
        "seed": args.seed,
        "checkpoint": checkpoint.name,
        "reference_s": args.reference_s,
    }
    methods = list(METHODS)
    if args.published is not None:
        if not Path(args.published).exists():
            raise FileNotFoundError(f"{args.published}: published weights not found")
        settings["published"] = Path(args.published).name
        methods.append(PUBLISHED)
    out = Path(args.out)
    results_path = out / "results.jsonl"
    done = _read_done(results_path, settings)
    rows = list(done.values())
    instances = synthetic.generate(args.size, args.instances, args.seed, split="val")
    jobs = [(inst, m, b) for inst in instances for b in budgets for m in methods]
    if args.reference_s > 0:
        jobs += [(inst, "pyvrp", args.reference_s) for inst in instances]
    todo = [j for j in jobs if (j[0].name, j[1], j[2]) not in done]
    if done:
        print(
            f"bench deepaco_heatmap: resuming, {len(done)} of {len(jobs)} runs already in {results_path}",
            file=sys.stderr,
        )
    for inst, method, budget in tqdm(todo, desc="bench deepaco_heatmap", file=sys.stderr):
        if method == "pyvrp":
            res = solve(inst, "pyvrp", budget, seed=args.seed)
        else:
            options: dict[str, Any] = {"heatmap": method}
            if method == "learned":
                options["checkpoint"] = checkpoint
            elif method == PUBLISHED:
                # The published ants use the heatmap alone as heuristic (no inverse cost).
                options.update(checkpoint=args.published, beta=0.0)
            res = solve(inst, "deepaco", budget, seed=args.seed, **options)
        if not res.verified and res.solution is not None:
            raise RuntimeError(f"{inst.name} {method}: result failed verification: {res.errors}")
        rows.append(
            {
                "settings": settings,
                "instance": inst.name,
                "method": method,
                "budget_s": budget,
                "cost": res.cost if res.feasible else None,
                "solver_s": round(res.solver_s, 4),
                "trace": [list(p) for p in res.trace],
                "iterations": int(res.extra.get("iterations", 0)),
                "fleet_repairs": int(res.extra.get("fleet_repairs", 0)),
                "notes": list(res.notes),
            }
        )
        _append(results_path, rows)
    summary = summarise(rows, args.seed)
    load, yardstick = load_average(), yardstick_s()
    report = {
        "benchmark": "deepaco",
        "settings": settings,
        "budgets_s": budgets,
        "checkpoint_metadata": {
            k: meta.get(k)
            for k in ("dataset", "size", "seed", "epochs_done", "epochs_planned", "stopped_by_time_limit")
        },
        "gap_reference": "pyvrp + both heatmaps: best of all runs"
        if args.reference_s > 0
        else "best of all DeepACO runs",
        "summary": summary,
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "note": "shared CPU: both methods run side by side, instance by instance, under the same load",
            "load_average": load,
            "yardstick_s": yardstick,
        },
    }
    write_json_atomic(out / "bench-deepaco.json", report)
    _plot(
        rows, summary, out / "bench-deepaco.png", f"DeepACO on synthetic-{args.size} val ({args.instances} instances)"
    )
    for b, entry in summary.items():
        if b == "pyvrp_reference":
            print(
                f"PyVRP reference, {entry['budget_s']:g} s: {entry['mean_gap_pct']:.3f}% "
                f"[{entry['ci95'][0]:.3f}, {entry['ci95'][1]:.3f}]"
            )
            continue
        line = ", ".join(
            f"{m} {entry[m]['mean_gap_pct']:.3f}% [{entry[m]['ci95'][0]:.3f}, {entry[m]['ci95'][1]:.3f}]"
            for m in (*METHODS, PUBLISHED)
            if m in entry
        )
        d = entry.get("uniform_minus_learned_pct")
        extra = (
            (
                f"; uniform - learned {d['mean']:.3f} pp [{d['ci95'][0]:.3f}, {d['ci95'][1]:.3f}], "
                f"learned better on {d['learned_better']}/{entry['n_instances']}"
            )
            if d
            else ""
        )
        print(f"budget {b} s: {line}{extra}")
    print(
        f"gaps are to the best run of this benchmark ({report['gap_reference']}); {load_note(load)}; "
        f"{yardstick_note(yardstick)}"
    )
    print(f"wrote {out / 'bench-deepaco.json'} and {out / 'bench-deepaco.png'}")
    return 0
