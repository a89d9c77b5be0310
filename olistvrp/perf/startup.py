"""Start-up: `olistvrp --help` and one short PyVRP run through `olistvrp evaluate`, beside references."""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from olistvrp.perf._format import load_average, load_note, ratio

# Targets of the start-up work (wall seconds, quiet machine): see docs/evaluation.md.
HELP_TARGET_S = 0.3
EVALUATE_TARGET_S = 1.5


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--repeat", type=int, default=5, help="runs of each command; the median is shown (default 5)")
    p.add_argument("--size", type=int, default=100, help="nodes of the synthetic instance solved (default 100)")
    p.add_argument("--budget", type=float, default=0.1, help="PyVRP budget in seconds (default 0.1)")
    p.add_argument("--initializer", default="nn", help="the start (default nn)")


def _command() -> list[str]:
    """The installed `olistvrp` script next to this interpreter, else `python -m olistvrp`."""
    script = Path(sys.executable).with_name("olistvrp")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "olistvrp"]


def _wall(argv: list[str], cwd: Path) -> float:
    started = time.perf_counter()
    done = subprocess.run(argv, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    return wall


def run(args: argparse.Namespace) -> int:
    from olistvrp.formats.native import write_native
    from olistvrp.instances import synthetic

    before = load_average()
    with tempfile.TemporaryDirectory(prefix="olistvrp-bench-startup-") as tmp:
        tmp = Path(tmp)
        dataset = write_native(tmp / "ds", synthetic.generate(args.size, 1, seed=0))
        solve = (
            f"import olistvrp; instance = olistvrp.load({str(dataset)!r})[0]; "
            f"olistvrp.solve(instance, 'pyvrp', {args.budget!r}, initializer={args.initializer!r})"
        )
        commands = {
            "python -c pass (reference)": [sys.executable, "-c", "pass"],
            "olistvrp --help": [*_command(), "--help"],
            "olistvrp evaluate --help": [*_command(), "evaluate", "--help"],
            "olistvrp.solve in a new process": [sys.executable, "-c", solve],
        }
        times: dict[str, list[float]] = {name: [] for name in [*commands, "olistvrp evaluate"]}
        for k in range(args.repeat):  # interleaved, so a change of load hits every command alike
            for name, argv in commands.items():
                times[name].append(_wall(argv, tmp))
            results = tmp / f"results-{k}.parquet"
            evaluate = [*_command(), "evaluate", "--dataset", str(dataset), "--solvers", "pyvrp",
                        "--initializers", args.initializer, "--budgets", str(args.budget), "--results",
                        str(results), "--no-progress"]  # fmt: skip
            times["olistvrp evaluate"].append(_wall(evaluate, tmp))
    after = load_average()
    median = {name: statistics.median(values) for name, values in times.items()}
    python = median["python -c pass (reference)"]
    solve_s = median["olistvrp.solve in a new process"]
    print(f"start-up benchmark, {load_note(before, after)}; median of {args.repeat} runs each, "
          f"one {args.budget:g} s PyVRP run from {args.initializer} on a synthetic N={args.size} instance")  # fmt: skip
    print(f"  {'command':<36} {'wall s':>8} {'/ python':>9} {'/ solve':>8}  target")
    for name, wall in median.items():
        target = {"olistvrp --help": HELP_TARGET_S, "olistvrp evaluate": EVALUATE_TARGET_S}.get(name)
        print(f"  {name:<36} {wall:8.3f} {ratio(wall, python, '8.1f')} {ratio(wall, solve_s, '7.2f')}  "
              + (f"<= {target:g} s" if target else ""))  # fmt: skip
    print(f"  (cores: {os.cpu_count()}; the ratios compare commands measured in this same run)")
    return 0
