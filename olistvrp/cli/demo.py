"""`olistvrp demo`: build -> evaluate -> report on real roads, in about five minutes.

The build is the real one (olistvrp.build, as `olistvrp build` runs it): every distinct
Sao Paulo geolocation point of the data (`--locations geolocation`: real
addresses, not orders; demands drawn from the city's order volumes), the
central Sao Paulo OSM extract, OSRM driving seconds, instances of 100 nodes:
large enough that the initial solutions matter within the short budgets.
Then every available solver and initializer on the test instances. An
optional second grid (`--synth-solvers pyvrp,hgs`) runs on the paper's
synthetic N=100 set, where the shipped EARLI model was trained. Then the
report.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from olistvrp.cli import CommandError, _compat
from olistvrp.cli.evaluate import parse_budgets, parse_names
from olistvrp.evaluation import defaults

EXAMPLES = (
    "olistvrp demo",
    "olistvrp demo --synthetic --n-test 4 --budgets 0.1,0.2",
    "olistvrp demo --synth-solvers pyvrp,hgs --out reports/",
)

SIZE = 100
SYNTH_SIZE = 100
# The centro extract holds only ~50 km2 of dense roads: about 730 geolocation
# points lie within 200 m of them; a 40/30/30 split leaves 200+ per split.
SPLIT_FRACTIONS = (0.4, 0.3, 0.3)
# More geolocation points of the same cities (one per zip prefix), when the data folder has them.
EXTRA_GEOLOCATION = Path("olist-full-partial") / "olist_geolocation_first_per_zip_prefix.csv.gz"


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="build Sao Paulo (centro, OSRM), evaluate a small grid, write reports/index.md")
    p.add_argument("--out", type=Path, default=Path("reports"), help="report folder (default reports/)")
    dataset = p.add_argument(
        "--dataset",
        type=Path,
        default=Path("datasets") / "demo-sao-paulo-geo",
        help="where the demo dataset is built (default datasets/demo-sao-paulo-geo)",
    )
    _compat.renamed(p, "--dataset-dir", dataset)
    p.add_argument("--results", type=Path, default=None, help="results parquet (default <out>/results.parquet)")
    p.add_argument("--solvers", type=parse_names, default=defaults.SOLVERS, help="default: every available solver")
    p.add_argument(
        "--initializers", type=parse_names, default=defaults.INITIALIZERS, help="default: every available initializer"
    )
    p.add_argument(
        "--budgets", type=parse_budgets, default=(0.1, 0.2, 0.5, 1.0), help="seconds (default 0.1,0.2,0.5,1)"
    )
    n_test = p.add_argument("--n-test", type=int, default=8, help="test instances built and evaluated (default 8)")
    _compat.renamed(p, "--instances", n_test)
    p.add_argument(
        "--workers", type=int, default=defaults.WORKERS, help=f"worker processes (default {defaults.WORKERS})"
    )
    p.add_argument("--seed", type=int, default=0, help="build seed (default 0); the grid uses seed 1")
    p.add_argument(
        "--synth-solvers",
        type=parse_names,
        default="none",
        help="solvers of an extra grid on the synthetic N=100 set, e.g. pyvrp,hgs (default none: skipped)",
    )
    p.add_argument(
        "--synth-budgets",
        type=parse_budgets,
        default=(0.25, 0.5, 1.0, 2.0),
        help="seconds for the synthetic N=100 grid (default 0.25,0.5,1,2)",
    )
    p.add_argument(
        "--synthetic",
        action="store_true",
        help="use synthetic instances (olistvrp synth) instead of building the city, e.g. without the data",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def _step(number: int, text: str) -> float:
    print(f"[demo {number}/4] {text}", flush=True)
    return time.perf_counter()


def build_city(folder: Path, n_test: int, seed: int, progress: bool = True) -> Path:
    from olistvrp.api import InstanceOptions, MatrixOptions, PoolOptions, build
    from olistvrp.cli.build import print_stage
    from olistvrp.core.paths import data_root, resolve_data

    # $OLISTVRP_DATA, else fetched tables, else the embedded sample: said, and stored with the results.
    data = resolve_data()
    pbf = data.centro_pbf()
    print(f"  {data.describe()}; roads: {pbf}", flush=True)
    target = folder / f"instances-test-n{SIZE}.npz"
    if target.exists():
        print(f"  {target} exists: reusing the built dataset (delete {folder} to rebuild)")
        return target
    root = data_root()
    extra = () if root is None or not (root / EXTRA_GEOLOCATION).is_file() else (root / EXTRA_GEOLOCATION,)
    pools = PoolOptions(
        raw_dir=data.olist_dir, locations="geolocation", geolocation=extra, split_fractions=SPLIT_FRACTIONS
    )
    matrices = MatrixOptions(metric="osrm", osm=pbf)
    instances = InstanceOptions(sizes=(SIZE,), n_train=n_test, n_val=n_test, n_test=n_test)
    options: dict[str, object] = {"pools": pools, "matrices": matrices, "instances": instances}
    print(
        f"  olistvrp.build({str(folder)!r}, city='sao-paulo', seed={seed}, "
        + ", ".join(f"{name}={value}" for name, value in options.items())
        + ")",
        flush=True,
    )
    build(
        folder,
        city="sao-paulo",
        seed=seed,
        pools=pools,
        matrices=matrices,
        instances=instances,
        progress=progress,
        on_stage=print_stage(options),
        say=lambda message: print(message, flush=True),
    )
    if not target.exists():
        raise CommandError(f"the build finished but {target} is missing")
    return target


def build_synthetic(folder: Path, n_test: int, seed: int, size: int = SIZE) -> Path:
    from olistvrp.api import synth

    target = folder / f"instances-test-n{size}.npz"
    if target.exists():
        print(f"  {target} exists: reusing it")
        return target
    (made,) = synth(folder, (size,), n_test, seed)
    print(f"  {made.path}: {made.n} synthetic instances of {made.size} nodes (seed {seed})")
    return target


def _grid(args: argparse.Namespace, results: Path, dataset: Path, solvers, budgets, synthetic: bool):
    from olistvrp.api import evaluate
    from olistvrp.cli.evaluate import summary

    report = evaluate(
        dataset,
        results,
        solvers=solvers,
        initializers=args.initializers,
        budgets=budgets,
        seeds=(1,),
        workers=args.workers,
        n_init=8,
        limit=args.n_test,
        progress=not args.no_progress,
        extra_meta={"demo": {"synthetic": synthetic}},
    )
    print(summary(report, results))


def run(args: argparse.Namespace) -> int:
    from olistvrp.api import report

    started = time.perf_counter()
    results = args.results or args.out / "results.parquet"
    if args.synthetic:
        folder = args.dataset.with_name(args.dataset.name + "-synthetic")
        t = _step(1, f"synthetic instances (--synthetic: NOT the city benchmark) into {folder}")
        dataset = build_synthetic(folder, args.n_test, args.seed)
    else:
        t = _step(
            1,
            f"build Sao Paulo (geolocation points on the centro extract, OSRM driving seconds, N={SIZE}) "
            f"into {args.dataset}",
        )
        dataset = build_city(args.dataset, args.n_test, args.seed, progress=not args.no_progress)
    print(f"  done in {time.perf_counter() - t:.1f} s: {dataset}")

    t = _step(
        2,
        f"evaluate solvers={args.solvers} initializers={args.initializers} budgets={list(args.budgets)} "
        f"on {args.n_test} test instances -> {results}",
    )
    _grid(args, results, dataset, args.solvers, args.budgets, bool(args.synthetic))
    print(f"  done in {time.perf_counter() - t:.1f} s")

    if args.synth_solvers != "all" and list(args.synth_solvers) == ["none"]:
        _step(3, "synthetic N=100 grid skipped (--synth-solvers none)")
    else:
        folder = args.dataset.with_name(f"demo-synthetic-n{SYNTH_SIZE}")
        t = _step(
            3,
            f"synthetic N={SYNTH_SIZE} (the paper's set; the shipped EARLI model's size): "
            f"solvers={args.synth_solvers} budgets={list(args.synth_budgets)} -> {results}",
        )
        synth = build_synthetic(folder, args.n_test, args.seed + 1, size=SYNTH_SIZE)
        _grid(args, results, synth, args.synth_solvers, args.synth_budgets, True)
        print(f"  done in {time.perf_counter() - t:.1f} s")

    t = _step(4, f"report into {args.out}")
    made = report(results, args.out, say=lambda m: print("  " + m, file=sys.stderr))
    print(f"  {len(made.figures)} figures ({', '.join(made.figures)}); {len(made.skipped)} skipped for lack of data")
    print(f"  done in {time.perf_counter() - t:.1f} s")
    print(f"demo finished in {time.perf_counter() - started:.1f} s: open {args.out / 'index.md'}")
    return 0
