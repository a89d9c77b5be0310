"""`olistvrp suites`: list the released benchmark suites; `pack`, `recipe` and `seal` make new ones."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

EXAMPLES = (
    "olistvrp suites",
    "olistvrp suites pack --dataset datasets/sp-geo --size 200 --name sp-roads-200 --version 1.0 --title TITLE "
    "--out datasets/suites/sp-roads-200",
    "olistvrp suites recipe --size 100 --seed 1 --name synth-100 --version 1.0 --title TITLE --out DIR",
    "olistvrp suites seal --suite datasets/suites/sp-roads-200",
    "olistvrp suites improve --suite sp-roads-200 --from docs/results-headline-sp-roads-200",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("suites", help="list the released benchmark suites (or pack / seal a new one)")
    p.set_defaults(func=run_list)
    actions = p.add_subparsers(dest="action", metavar="ACTION")

    pack = actions.add_parser("pack", help="pack the test instances of a built dataset as a pool suite")
    pack.add_argument("--dataset", type=Path, required=True, help="a dataset folder built by `olistvrp build`")
    pack.add_argument("--size", type=int, required=True, help="instance size N (nodes including the depot)")
    _naming(pack)
    pack.add_argument("--count", type=int, default=64, help="the first COUNT test instances (default 64)")
    pack.add_argument(
        "--built-with",
        action="append",
        default=[],
        metavar="COMMAND",
        help="the command that built the dataset, for the card (repeatable)",
    )
    pack.set_defaults(func=run_pack)

    recipe = actions.add_parser("recipe", help="a synthetic suite as a recipe (command + seed), checked by sha256")
    recipe.add_argument("--size", type=int, required=True, help="instance size N (nodes including the depot)")
    recipe.add_argument("--seed", type=int, required=True, help="seed of the set")
    _naming(recipe)
    recipe.add_argument("--count", type=int, default=64, help="instances (default 64)")
    recipe.set_defaults(func=run_recipe)

    seal = actions.add_parser(
        "seal", help="after `olistvrp bks`: record the best-known runs, write the card and SHA256SUMS"
    )
    seal.add_argument("--suite", type=Path, required=True, dest="folder", help="the suite folder")
    seal.set_defaults(func=run_seal)

    improve = actions.add_parser(
        "improve",
        help="lower the best-known solutions from the checked rows of study runs on the suite, then seal it",
    )
    improve.add_argument("--suite", required=True, help="a released suite's name (or NAME@VERSION, or its folder)")
    improve.add_argument(
        "--from",
        dest="studies",
        type=Path,
        action="append",
        required=True,
        metavar="DIR",
        help="a study's result folder (study.toml and results.parquet); repeatable",
    )
    improve.set_defaults(func=run_improve)


def _naming(p: argparse.ArgumentParser) -> None:
    p.add_argument("--name", required=True, help="suite name, e.g. sp-roads-200")
    p.add_argument("--version", required=True, help="suite version, e.g. 1.0 (results name the suite NAME@VERSION)")
    p.add_argument("--title", required=True, help="one line for the card")
    p.add_argument("--description", default="", help="a sentence or two for the card")
    p.add_argument("--out", type=Path, required=True, help="the suite folder to write")


def run_list(args: argparse.Namespace) -> int:
    from olistvrp.instances.suites import list_suites, suite_roots

    suites = list_suites()
    if not suites:
        print("no suites found in " + ", ".join(str(r) for r in suite_roots()) + " (set OLISTVRP_SUITES)")
        return 1
    print(f"{'suite':<18} {'version':<8} {'N':>4} {'inst':>5} {'kind':<7} {'overlap':>8}  best-known  title")
    for s in suites:
        overlap = s.meta.get("mean_overlap")
        bk = s.meta.get("best_known") or {}
        runs = ", ".join(f"{b:g} s" for b in bk.get("budget_s", [])) or "-"
        print(
            f"{s.name:<18} {s.version:<8} {s.size:>4} {s.n:>5} {s.kind:<7} "
            f"{'-' if overlap is None else f'{100 * overlap:.1f} %':>8}  {runs:<10}  {s.title}"
        )
    return 0


def _meta(args: argparse.Namespace, **extra) -> dict:
    return {"name": args.name, "version": args.version, "title": args.title, "description": args.description, **extra}


def run_pack(args: argparse.Namespace) -> int:
    import numpy as np
    import pandas as pd

    from olistvrp.api import load
    from olistvrp.instances.card import identity_of_manifest
    from olistvrp.instances.manifest import read_manifest
    from olistvrp.instances.suites import pack_pool_suite

    folder = Path(args.dataset)
    instances = load(folder / f"instances-test-n{args.size}.npz")[: args.count]
    if len(instances) < args.count:
        raise ValueError(
            f"{folder}: only {len(instances)} test instances of size {args.size}, --count asks {args.count}"
        )
    manifest = read_manifest(folder)
    nodes = pd.read_parquet(folder / "nodes-test.parquet")
    licences = ["olist", "osm"] if manifest.get("matrices", {}).get("metric") == "osrm" else ["olist"]
    command = shlex.join(
        [
            "olistvrp",
            "suites",
            "pack",
            "--dataset",
            str(folder),
            "--size",
            str(args.size),
            "--count",
            str(args.count),
            "--name",
            args.name,
            "--version",
            args.version,
            "--title",
            args.title,
            "--out",
            str(args.out),
        ]
    )
    meta = _meta(
        args,
        source_dataset=identity_of_manifest(manifest).key,
        licences=licences,
        pool_customers=int((nodes["kind"] == "customer").sum()),
        build=[
            *args.built_with,
            command,
            f"olistvrp bks --dataset {args.out} --budget SECONDS --solver hgs",
            f"olistvrp suites seal --suite {args.out}",
        ],
    )
    suite = pack_pool_suite(args.out, instances, np.load(folder / "cost-test.npy"), nodes, meta)
    print(
        f"{suite.folder}: {suite.n} instances of {suite.size} nodes packed as {suite.key}; mean overlap "
        f"{100 * (suite.meta.get('mean_overlap') or 0):.1f} %; next: `olistvrp bks --dataset {suite.folder}`, "
        "then `olistvrp suites seal`"
    )
    return 0


def run_recipe(args: argparse.Namespace) -> int:
    from olistvrp.instances.suites import write_recipe_suite

    meta = _meta(
        args,
        licences=["synthetic"],
        build=[
            f"olistvrp suites recipe --size {args.size} --seed {args.seed} --count {args.count} --name {args.name} "
            f"--version {args.version} --out {args.out} --title ...",
            f"olistvrp bks --dataset {args.out} --budget SECONDS --solver hgs",
            f"olistvrp suites seal --suite {args.out}",
        ],
    )
    suite = write_recipe_suite(
        args.out, meta, {"sizes": [args.size], "n": args.count, "seed": args.seed, "split": "test"}
    )
    print(f"{suite.folder}: recipe {suite.meta['recipe']['command']} ({suite.key})")
    return 0


def run_seal(args: argparse.Namespace) -> int:
    from olistvrp.instances.suites import seal

    suite = seal(args.folder)
    print(f"{suite.folder}: {suite.key} sealed: README.md and SHA256SUMS written")
    return 0


def run_improve(args: argparse.Namespace) -> int:
    from olistvrp.api import improve_suite

    made = improve_suite(args.suite, args.studies, say=print)
    lowered = sum(made.entered.values())
    print(f"{made.suite}: {lowered} best-known solution(s) lowered; README.md and SHA256SUMS written")
    return 0
