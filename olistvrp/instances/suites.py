"""Released benchmark suites: named, versioned instance sets with a card, checksums and best-known solutions.

A suite is a folder `<name>/` (found under `datasets/suites/` of a clone, or
under any folder of `$OLISTVRP_SUITES`) holding:

    suite.json            name, version, kind, size, instance count, how it was built, licences, best-known runs
    README.md             the card
    SHA256SUMS            sha256 of every other file of the folder (`sha256sum -c SHA256SUMS` checks them)
    instances.npz         kind "pool": one int32 pool matrix and, per instance, its pool rows and demands
    best-known/           best-known.csv, runs.csv and one checked `.sol` per instance

A "pool" suite stores real-road instances compactly: the instances of one
split share one pool matrix, so the pool (M x M int32 seconds, coordinates,
ids) plus each instance's pool rows, demands, capacity and fleet are enough;
the full (N, N) matrices are cut from the pool on load. A "recipe" suite
(synthetic) stores the command and seed that generate it; the output is
generated into the cache on first use and checked byte for byte against the
sha256 in `suite.json`.

Results name a suite `<name>@<version>` (the dataset column), so a
submission can be checked against the suite version it was run on.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from olistvrp.core.instance import Instance
from olistvrp.core.io import atomic_path, sha256_file, write_bytes_atomic

SUITE_FILE = "suite.json"
INSTANCES = "instances.npz"
SUMS = "SHA256SUMS"
CARD = "README.md"
BEST_KNOWN = "best-known"
KINDS = ("pool", "recipe")
MIN_INSTANCES = 64
FORMAT = "olistvrp-suite"
FORMAT_VERSION = 1
# Provenance entries re-derived from the pool on load (not stored per instance).
_DERIVED = ("pool_rows", "customer_ids", "depot_id")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
REPO_SUITES = Path(__file__).resolve().parents[2] / "datasets" / "suites"


class SuiteError(ValueError):
    """A suite that cannot be found, read or trusted; the message names the suite and the file."""


@dataclass(frozen=True)
class Suite:
    """One released suite, as its `suite.json` describes it."""

    name: str
    version: str
    kind: str
    folder: Path
    size: int
    n: int
    meta: Mapping[str, Any] = field(default_factory=dict)

    @property
    def key(self) -> str:
        """How result rows name the suite: `<name>@<version>`."""
        return f"{self.name}@{self.version}"

    @property
    def title(self) -> str:
        return str(self.meta.get("title", self.name))

    @property
    def best_known_dir(self) -> Path:
        return self.folder / BEST_KNOWN


# -- finding suites --------------------------------------------------------------------------


def suite_roots() -> list[Path]:
    """Where suites are looked for, in order: every folder of `$OLISTVRP_SUITES`, then the clone's datasets/suites."""
    roots = [Path(p) for p in os.environ.get("OLISTVRP_SUITES", "").split(os.pathsep) if p]
    return [*roots, REPO_SUITES]


def read_suite(folder: str | Path) -> Suite:
    """The suite of a folder holding `suite.json`."""
    folder = Path(folder)
    path = folder / SUITE_FILE
    try:
        meta = json.loads(path.read_text())
    except FileNotFoundError:
        raise SuiteError(f"{path}: missing; {folder} is not a suite folder") from None
    except json.JSONDecodeError as error:
        raise SuiteError(f"{path}: not valid JSON ({error})") from None
    missing = [k for k in ("name", "version", "kind", "size", "n") if k not in meta]
    if missing:
        raise SuiteError(f"{path}: missing key(s) {', '.join(missing)}")
    if meta.get("format") != FORMAT or int(meta.get("format_version", 0)) > FORMAT_VERSION:
        raise SuiteError(
            f"{path}: format {meta.get('format')!r} version {meta.get('format_version')!r} is not "
            f"{FORMAT} <= {FORMAT_VERSION}"
        )
    if meta["kind"] not in KINDS:
        raise SuiteError(f"{path}: kind {meta['kind']!r} is not one of {', '.join(KINDS)}")
    return Suite(
        str(meta["name"]), str(meta["version"]), str(meta["kind"]), folder, int(meta["size"]), int(meta["n"]), meta
    )


def list_suites() -> list[Suite]:
    """Every suite found in `suite_roots()`, by name (a name found twice: the first root wins)."""
    found: dict[str, Suite] = {}
    for root in suite_roots():
        if not root.is_dir():
            continue
        for folder in sorted(p for p in root.iterdir() if (p / SUITE_FILE).is_file()):
            suite = read_suite(folder)
            found.setdefault(suite.name, suite)
    return sorted(found.values(), key=lambda s: s.name)


def parse_reference(text: str) -> tuple[str, str | None]:
    """`name`, `name@version` or `suite:name[@version]` -> (name, version or None)."""
    text = str(text)
    text = text[len("suite:") :] if text.startswith("suite:") else text
    name, _, version = text.partition("@")
    return name, version or None


def find_suite(reference: str | Path) -> Suite:
    """A suite by folder, by name or by `name@version` (the version must then match)."""
    path = Path(reference)
    if (path / SUITE_FILE).is_file():
        return read_suite(path)
    name, version = parse_reference(str(reference))
    suites = {s.name: s for s in list_suites()}
    if name not in suites:
        known = ", ".join(suites) or "none"
        raise SuiteError(f"unknown suite {name!r}; known suites: {known} (`olistvrp suites` lists them)")
    suite = suites[name]
    if version is not None and version != suite.version:
        raise SuiteError(f"suite {name} is at version {suite.version} here, not {version}")
    return suite


def is_suite_reference(reference: str | Path) -> bool:
    """True for a suite folder, or for a name (or name@version) of a known suite that is not an existing path."""
    path = Path(reference)
    if (path / SUITE_FILE).is_file():
        return True
    if path.exists() or os.sep in str(reference):
        return False
    name, _ = parse_reference(str(reference))
    return any(s.name == name for s in list_suites())


# -- loading ---------------------------------------------------------------------------------


def read_sums(folder: Path) -> dict[str, str]:
    """SHA256SUMS as relative path -> sha256."""
    path = folder / SUMS
    if not path.is_file():
        raise SuiteError(f"{path}: missing")
    sums = {}
    for line_no, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        digest, sep, name = line.partition("  ")
        if not sep or len(digest) != 64:
            raise SuiteError(f"{path}: line {line_no} is not '<sha256>  <file>'")
        sums[name] = digest
    return sums


def load_suite(reference: str | Path) -> list[Instance]:
    """The instances of a suite (its test instances, in order), checked against the suite's checksums.

    Every instance's provenance names the suite (`suite`, `suite_version`) and
    results name the dataset `<name>@<version>`.
    """
    suite = find_suite(reference)
    if suite.kind == "pool":
        path = suite.folder / INSTANCES
        if sha256_file(path) != suite.meta.get("instances_sha256"):
            raise SuiteError(
                f"{path}: sha256 differs from {SUITE_FILE}'s instances_sha256 (damaged or edited); "
                "restore it from the repository"
            )
        instances = read_pool_file(path)
    else:
        instances = _load_recipe(suite)
    if len(instances) != suite.n or any(i.size != suite.size for i in instances):
        raise SuiteError(
            f"{suite.folder}: {len(instances)} instances, {SUITE_FILE} says {suite.n} of {suite.size} nodes"
        )
    return [stamp(i, suite) for i in instances]


def stamp(instance: Instance, suite: Suite) -> Instance:
    """The instance with the suite's identity in its provenance (results name it `<name>@<version>`)."""
    prov = dict(instance.provenance)
    source = (prov.get("dataset_id"), prov.get("dataset_version"))
    if source[0] and source[1] and prov.get("suite") != suite.name:
        prov["source_dataset"] = f"{source[0]}@{source[1]}"
    prov.update(
        {
            "suite": suite.name,
            "suite_version": suite.version,
            "dataset_id": suite.name,
            "dataset_version": suite.version,
        }
    )
    return instance.replace(provenance=prov)


# -- the pool file ---------------------------------------------------------------------------


def _zip_info(name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    return info


def write_npz(path: str | Path, arrays: Mapping[str, np.ndarray]) -> Path:
    """A deterministic, compressed `.npz` (fixed entry order, zip date and permissions), written atomically."""
    path = Path(path)
    with (
        atomic_path(path) as tmp,
        zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=9) as archive,
    ):
        for key in sorted(arrays):
            with archive.open(_zip_info(f"{key}.npy"), "w") as handle:
                np.lib.format.write_array(handle, np.asarray(arrays[key]), allow_pickle=False)
    return path


def pool_arrays(instances: Sequence[Instance], pool_cost: np.ndarray, pool_nodes: Any) -> dict[str, np.ndarray]:
    """The arrays of a pool file for instances cut from one pool (`pool_rows` in their provenance).

    `pool_nodes` is the pool's node table (columns id, kind, x, y, lat, lng;
    `nodes-<split>.parquet` of a built dataset) and `pool_cost` its matrix."""
    if not instances:
        raise SuiteError("no instances to pack")
    sizes = {i.size for i in instances}
    if len(sizes) != 1:
        raise SuiteError(f"one suite holds one size, got {sorted(sizes)}")
    for name in ("city", "split", "cost_unit"):
        if len({getattr(i, name) for i in instances}) != 1:
            raise SuiteError(f"the instances of one suite share one {name}")
    m = len(pool_nodes)
    if pool_cost.shape != (m, m) or pool_cost.max() > np.iinfo(np.int32).max:
        raise SuiteError(f"pool matrix of shape {pool_cost.shape} does not fit {m} nodes as int32")
    rows, provenance = [], []
    for inst in instances:
        prov = dict(inst.provenance)
        if "pool_rows" not in prov:
            raise SuiteError(f"{inst.name}: no pool_rows in its provenance; only pool-sampled instances pack")
        nodes = np.asarray(prov["pool_rows"], dtype=np.int64)
        if not np.array_equal(pool_cost[np.ix_(nodes, nodes)], inst.cost):
            raise SuiteError(f"{inst.name}: its cost matrix is not the pool's at its pool rows")
        rows.append(nodes)
        provenance.append(json.dumps({k: v for k, v in prov.items() if k not in _DERIVED}, sort_keys=True))
    first = instances[0]
    ids = pool_nodes["id"].astype(str).to_numpy()
    arrays = {
        "pool_cost": np.ascontiguousarray(pool_cost, dtype=np.int32),
        "pool_x": pool_nodes["x"].to_numpy(np.float64),
        "pool_y": pool_nodes["y"].to_numpy(np.float64),
        "pool_id": np.array(ids, dtype=str),
        "nodes": np.stack(rows).astype(np.int16 if m <= np.iinfo(np.int16).max else np.int32),
        "demand": np.stack([i.demand for i in instances]).astype(np.int32),
        "capacity": np.array([i.capacity for i in instances], dtype=np.int64),
        "fleet": np.array([i.fleet for i in instances], dtype=np.int64),
        "name": np.array([i.name for i in instances], dtype=str),
        "seed": np.array([-1 if i.seed is None else i.seed for i in instances], dtype=np.int64),
        "provenance": np.array(provenance, dtype=str),
        "meta": np.array(
            json.dumps(
                {
                    "format": FORMAT,
                    "format_version": FORMAT_VERSION,
                    "city": first.city,
                    "split": first.split,
                    "cost_unit": first.cost_unit,
                    "has_ids": "customer_ids" in first.provenance,
                },
                sort_keys=True,
            )
        ),
    }
    if first.lat is not None:
        arrays["pool_lat"] = pool_nodes["lat"].to_numpy(np.float64)
        arrays["pool_lng"] = pool_nodes["lng"].to_numpy(np.float64)
    return arrays


def read_pool_file(path: str | Path) -> list[Instance]:
    """The instances of a pool file, full matrices cut from the pool."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except Exception as error:  # BadZipFile, zlib.error, ValueError: all mean a damaged file
        raise SuiteError(f"{path}: not a readable suite file ({type(error).__name__}: {error})") from None
    try:
        meta = json.loads(str(arrays["meta"][()]))
        cost, ids = arrays["pool_cost"], arrays["pool_id"]
        lat, lng = arrays.get("pool_lat"), arrays.get("pool_lng")
        out = []
        for i, name in enumerate(arrays["name"]):
            nodes = arrays["nodes"][i].astype(np.int64)
            prov = json.loads(str(arrays["provenance"][i]))
            if meta.get("has_ids"):
                prov["depot_id"] = str(ids[nodes[0]])
                prov["customer_ids"] = [str(v) for v in ids[nodes[1:]]]
            prov["pool_rows"] = nodes.tolist()
            seed = int(arrays["seed"][i])
            out.append(
                Instance(
                    name=str(name),
                    cost=cost[np.ix_(nodes, nodes)],
                    demand=arrays["demand"][i],
                    capacity=int(arrays["capacity"][i]),
                    fleet=int(arrays["fleet"][i]),
                    x=arrays["pool_x"][nodes],
                    y=arrays["pool_y"][nodes],
                    lat=None if lat is None else lat[nodes],
                    lng=None if lng is None else lng[nodes],
                    city=meta["city"],
                    split=meta["split"],
                    cost_unit=meta["cost_unit"],
                    seed=None if seed < 0 else seed,
                    provenance=prov,
                ).check_fleet()
            )
    except (KeyError, IndexError, ValueError, TypeError) as error:
        raise SuiteError(f"{path}: damaged suite file ({type(error).__name__}: {error})") from None
    return out


# -- recipes ---------------------------------------------------------------------------------


def recipe_dir(suite: Suite) -> Path:
    from olistvrp.core.paths import cache_dir

    return cache_dir() / "suites" / f"{suite.name}-{suite.version}"


def generate_recipe(suite: Suite, out: str | Path | None = None) -> Path:
    """Run the suite's recipe into `out` (default: the cache) and check its output byte for byte.

    Returns the generated instance file; a file that differs from the recorded sha256 is an error."""
    from olistvrp.api import synth

    recipe = suite.meta.get("recipe") or {}
    args, outputs = recipe.get("synth"), recipe.get("outputs") or {}
    if not args or not outputs:
        raise SuiteError(f"{suite.folder / SUITE_FILE}: a recipe suite needs recipe.synth and recipe.outputs")
    folder = Path(out) if out is not None else recipe_dir(suite)
    ((file_name, expected),) = outputs.items()
    target = folder / file_name
    if not (target.is_file() and sha256_file(target) == expected):
        synth(folder, tuple(args["sizes"]), int(args["n"]), int(args["seed"]), split=args.get("split", "test"))
    digest = sha256_file(target)
    if digest != expected:
        raise SuiteError(
            f"{suite.name}: the recipe ({recipe.get('command')}) gave {file_name} with sha256 "
            f"{digest[:12]}..., the suite records {expected[:12]}...: this olistvrp does not "
            "reproduce the suite (numpy or generator changed)"
        )
    return target


def _load_recipe(suite: Suite) -> list[Instance]:
    from olistvrp.formats.native import load_native

    return load_native(generate_recipe(suite))


# -- writing a suite ---------------------------------------------------------------------------


def mean_overlap(instances: Sequence[Instance]) -> float | None:
    """The mean share of customers two instances have in common (over every pair; |A & B| / (N - 1)).

    Customers are matched by `customer_ids` (real-data instances); None where
    instances carry no customer identity (synthetic points are all distinct)."""
    sets = []
    for inst in instances:
        ids = inst.provenance.get("customer_ids")
        if ids is None:
            return None
        sets.append(frozenset(ids))
    if len(sets) < 2:
        return None
    shares = [len(a & b) / max(1, min(len(a), len(b))) for k, a in enumerate(sets) for b in sets[k + 1 :]]
    return float(np.mean(shares))


def write_sums(folder: str | Path) -> Path:
    """SHA256SUMS over every file of the folder but itself (sorted relative POSIX paths)."""
    folder = Path(folder)
    lines = [
        f"{sha256_file(p)}  {p.relative_to(folder).as_posix()}"
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != SUMS and not p.name.endswith(".tmp")
    ]
    write_bytes_atomic(folder / SUMS, ("\n".join(lines) + "\n").encode())
    return folder / SUMS


def write_suite_json(folder: str | Path, meta: Mapping[str, Any]) -> Path:
    payload = {"format": FORMAT, "format_version": FORMAT_VERSION, **meta}
    write_bytes_atomic(Path(folder) / SUITE_FILE, (json.dumps(payload, indent=2, sort_keys=True) + "\n").encode())
    return Path(folder) / SUITE_FILE


def pack_pool_suite(
    out: str | Path,
    instances: Sequence[Instance],
    pool_cost: np.ndarray,
    pool_nodes: Any,
    meta: Mapping[str, Any],
) -> Suite:
    """Write `instances.npz` and `suite.json` of a pool suite and check that it reads back as `instances`.

    `meta` holds at least name, version, title; the size, count, overlap and
    sha256 are added here. The card and checksums are written by `finish`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_npz(out / INSTANCES, pool_arrays(instances, pool_cost, pool_nodes))
    back = read_pool_file(out / INSTANCES)
    from olistvrp.core.instance import instance_differences

    for a, b in zip(back, instances, strict=True):
        if instance_differences(a, b):
            raise SuiteError(f"{a.name}: the packed instance differs in {instance_differences(a, b)}")
    overlap = mean_overlap(instances)
    write_suite_json(
        out,
        {
            **meta,
            "kind": "pool",
            "size": instances[0].size,
            "n": len(instances),
            "instances": INSTANCES,
            "mean_overlap": overlap,
            "instances_sha256": sha256_file(out / INSTANCES),
        },
    )
    return read_suite(out)


def write_recipe_suite(out: str | Path, meta: Mapping[str, Any], synth_args: Mapping[str, Any]) -> Suite:
    """A recipe suite: generate it once here, record the output's sha256 and the command."""
    from olistvrp.formats.native import native_stem

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    size = int(synth_args["sizes"][0])
    command = (
        f"olistvrp synth --sizes {size} --count {int(synth_args['n'])} --seed {int(synth_args['seed'])} "
        f"--split {synth_args.get('split', 'test')} --out DIR"
    )
    file_name = native_stem(synth_args.get("split", "test"), size) + ".npz"
    draft = Suite(
        str(meta["name"]),
        str(meta["version"]),
        "recipe",
        out,
        size,
        int(synth_args["n"]),
        {**meta, "recipe": {"synth": dict(synth_args), "outputs": {file_name: "?"}}},
    )
    import tempfile

    from olistvrp.api import synth

    with tempfile.TemporaryDirectory() as tmp:
        synth(tmp, (size,), int(synth_args["n"]), int(synth_args["seed"]), split=synth_args.get("split", "test"))
        digest = sha256_file(Path(tmp) / file_name)
    recipe = {"command": command, "synth": dict(synth_args), "outputs": {file_name: digest}}
    write_suite_json(
        out, {**meta, "kind": "recipe", "size": size, "n": draft.n, "recipe": recipe, "mean_overlap": None}
    )
    return read_suite(out)


# -- best-known, card and checksums ---------------------------------------------------------------


def best_known_facts(suite: Suite) -> dict[str, Any]:
    """What the best-known runs were (from best-known/runs.csv): solver, seconds per instance, seeds, runs."""
    import csv

    path = suite.best_known_dir / "runs.csv"
    if not path.is_file():
        return {}
    runs = list(csv.DictReader(io.StringIO(path.read_text())))
    groups: dict[tuple[str, float, int], set[str]] = {}
    for r in runs:
        groups.setdefault((r["solver"], float(r["budget_s"]), int(r["seed"])), set()).add(r["name"])
    from olistvrp.instances.best_known import imported_in_use

    studies: dict[tuple[str, str, float], set[str]] = {}
    for r in imported_in_use(suite.best_known_dir):
        studies.setdefault((r["study"], r["solver"], float(r["budget_s"])), set()).add(r["name"])
    return {
        "solvers": sorted({r["solver"] for r in runs}),
        "budget_s": sorted({float(r["budget_s"]) for r in runs}),
        "seeds": sorted({int(r["seed"]) for r in runs}),
        "runs": len(runs),
        "seconds_in_all": round(sum(float(r["budget_s"]) for r in runs), 1),
        "groups": [
            {"solver": k[0], "budget_s": k[1], "seed": k[2], "instances": len(v)} for k, v in sorted(groups.items())
        ],
        **(
            {
                "from_studies": [
                    {"study": k[0], "solver": k[1], "budget_s": k[2], "instances": len(v)}
                    for k, v in sorted(studies.items())
                ]
            }
            if studies
            else {}
        ),
    }


def check_best_known(suite: Suite, instances: Sequence[Instance]) -> tuple[dict[str, int], list[str]]:
    """(instance -> best-known cost, problems): every instance needs a `.sol` whose routes pass
    `check_solution` and whose cost, re-computed from the instance's matrix, is the table's."""
    from olistvrp.formats.cvrplib import read_cvrplib_solution
    from olistvrp.instances import best_known as bk

    table = bk.read_table(suite.best_known_dir / bk.TABLE)
    costs, problems = {}, []
    for inst in instances:
        entry = table.get(inst.name)
        if entry is None or not entry.sol:
            problems.append(f"{BEST_KNOWN}/{bk.TABLE}: no best-known solution for {inst.name}")
            continue
        path = suite.best_known_dir / entry.sol
        try:
            solution, stated = read_cvrplib_solution(path)
        except (FileNotFoundError, ValueError) as error:
            problems.append(f"{BEST_KNOWN}/{entry.sol}: {error}")
            continue
        wrong = bk.check_entry(inst, solution, stated)
        if not wrong and stated != entry.cost:
            wrong = [f"the .sol states {stated}, {bk.TABLE} says {entry.cost}"]
        problems += [f"{BEST_KNOWN}/{entry.sol}: {w}" for w in wrong]
        if not wrong:
            costs[inst.name] = int(stated)
    return costs, problems


@dataclass(frozen=True)
class SuiteVerdict:
    """What `verify_suite` found: files checked, instances, best-known solutions and one line per problem."""

    suite: Suite
    files: int
    instances: int
    solutions: int
    problems: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.problems


def verify_suite(reference: str | Path) -> SuiteVerdict:
    """Every file against SHA256SUMS, the instances against suite.json (a recipe regenerated and compared
    byte for byte), at least MIN_INSTANCES of them, and every best-known `.sol` checked by `check_solution`."""
    suite = find_suite(reference)
    problems = []
    sums = read_sums(suite.folder)
    for name, digest in sorted(sums.items()):
        path = suite.folder / name
        if ".." in Path(name).parts or Path(name).is_absolute():
            problems.append(f"{SUMS}: {name} leaves the suite folder")
        elif not path.is_file():
            problems.append(f"{name}: missing")
        elif sha256_file(path) != digest:
            problems.append(f"{name}: sha256 differs from {SUMS}")
    for path in sorted(p for p in suite.folder.rglob("*") if p.is_file()):
        name = path.relative_to(suite.folder).as_posix()
        if name != SUMS and name not in sums:
            problems.append(f"{name}: not in {SUMS}")
    instances: list[Instance] = []
    try:
        instances = load_suite(suite.folder)
    except (SuiteError, ValueError, FileNotFoundError) as error:
        problems.append(str(error))
    if instances and len(instances) < MIN_INSTANCES:
        problems.append(f"{len(instances)} instances, a released suite has at least {MIN_INSTANCES}")
    costs: dict[str, int] = {}
    if instances:
        costs, found = check_best_known(suite, instances)
        problems += found
    return SuiteVerdict(suite, len(sums), len(instances), len(costs), tuple(problems))


def seal(folder: str | Path) -> Suite:
    """Finish a suite after its best-known runs: record them in suite.json, write the card and SHA256SUMS.

    Refuses a suite whose best-known solutions do not all check."""
    suite = read_suite(folder)
    instances = load_suite(suite.folder)
    costs, problems = check_best_known(suite, instances)
    if problems:
        raise SuiteError(f"{suite.folder}: {len(problems)} best-known problem(s), e.g. {problems[0]}")
    meta = {k: v for k, v in suite.meta.items() if k not in ("format", "format_version")}
    meta["best_known"] = {**best_known_facts(suite), "mean_cost": round(float(np.mean(list(costs.values()))), 1)}
    write_suite_json(suite.folder, meta)
    suite = read_suite(suite.folder)
    write_bytes_atomic(suite.folder / CARD, card_text(suite, instances).encode())
    write_sums(suite.folder)
    return suite


LICENCES = {
    "olist": "Olist e-commerce data (customers' geolocation points, order volumes behind the demands): "
    "CC BY-NC-SA 4.0, "
    'Olist, Kaggle "olistbr/brazilian-ecommerce" (https://creativecommons.org/licenses/by-nc-sa/4.0/); these derived '
    "instances are shared under the same licence, non-commercial use only.",
    "osm": "Driving times: derived from OpenStreetMap, (c) OpenStreetMap contributors, ODbL 1.0 "
    "(https://opendatacommons.org/licenses/odbl/1-0/); the matrices are a produced work under the ODbL.",
    "synthetic": "Synthetic instances generated by olistvrp (MIT): no third-party data.",
}


def _by_study(groups: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The card's view of `from_studies`: one line per study and solver, its longest budget."""
    merged: dict[tuple[str, str], dict[str, Any]] = {}
    for g in groups:
        m = merged.setdefault((g["study"], g["solver"]), {**g, "instances": 0, "budget_s": 0.0})
        m["instances"] += g["instances"]
        m["budget_s"] = max(m["budget_s"], g["budget_s"])
    return list(merged.values())


def card_text(suite: Suite, instances: Sequence[Instance]) -> str:
    """The suite's README.md: what, how built, licences, overlap, best-known runs, files, how to use and cite."""
    meta = suite.meta
    first = instances[0]
    fleets = [i.fleet for i in instances]
    tight = sum(i.fleet == i.fleet_lower_bound for i in instances)
    lines = [
        f"# {suite.name} (version {suite.version})",
        "",
        f"{suite.title}: {suite.n} capacitated VRP test instances of N = {suite.size} nodes (depot included), "
        f"costs in {first.cost_unit}. {meta.get('description', '')}".rstrip(),
        "",
        f"Results name it `{suite.key}`. `olistvrp evaluate --suite {suite.name}` runs a grid on it, "
        f"`olistvrp verify --dataset {suite.name}` checks every file and every best-known solution, "
        f"`olistvrp export --format vrplib --dataset {suite.name} --out DIR` writes VRPLIB files "
        "(`--format pickle`: the EARLI pickle).",
        "",
        "## Instances",
        "",
        f"- kind: {suite.kind} ("
        + (
            "one int32 pool matrix; per instance its pool rows, demands, capacity and fleet; full matrices cut on load"
            if suite.kind == "pool"
            else "a recipe: the command below regenerates the instances, checked "
            "byte for byte against the sha256 in suite.json"
        )
        + ")",
        f"- fleet budget (routes allowed): {min(fleets)}..{max(fleets)}, at the lower bound ceil(sum d / Q) in "
        f"{tight}/{len(instances)} instances; capacity {first.capacity:,}"
        + (" (per instance)" if len({i.capacity for i in instances}) > 1 else ""),
    ]
    overlap = meta.get("mean_overlap")
    if overlap is None:
        lines.append("- overlap: customers are independent random points; two instances share none")
    else:
        lines.append(
            f"- overlap: two test instances have on average {100 * overlap:.1f} % of their customers in "
            f"common (the split's pool holds {meta.get('pool_customers', '?')} customers for "
            f"{suite.size - 1} per instance), so instances are far from independent samples"
        )
    if meta.get("source_dataset"):
        lines.append(f"- source: the test split of dataset `{meta['source_dataset']}` (first {suite.n} instances)")
    lines += ["", "## How it was built", "", "```", *meta.get("build", []), "```", ""]
    bkf = meta.get("best_known") or {}
    if bkf:
        groups = "; ".join(
            f"{g['solver']} at {g['budget_s']:g} s (seed {g['seed']}) on {g['instances']} instances"
            for g in bkf.get("groups", [])
        )
        found = {g["instances"] for g in bkf.get("groups", [])}
        gap = suite.n - max(found) if found else 0
        lines += [
            "## Best-known solutions",
            "",
            "`best-known/best-known.csv` and one `.sol` per instance (VRPLIB solution format, routes checked by "
            "`check_solution`, cost re-computed from the matrix; the lowest over every run is kept). "
            f"Runs: {groups}; {bkf.get('runs')} runs, {bkf.get('seconds_in_all')} s in all (niced, one process at a "
            f"time on a shared 2-core machine); mean best-known cost {bkf.get('mean_cost')}."
            + (
                f" Where a run found no solution within the fleet budget it is not recorded: {gap} instance(s) got "
                "theirs from the other runs."
                if gap
                else ""
            )
            + (
                " Where a checked run of a committed study found a lower cost, its solution replaced the run's "
                "(`olistvrp suites improve`; `best-known/imported.csv` names the run): "
                + "; ".join(
                    f"{g['instances']} from study {g['study']} ({g['solver']} at up to {g['budget_s']:g} s)"
                    for g in _by_study(bkf["from_studies"])
                )
                + "."
                if bkf.get("from_studies")
                else ""
            )
            + " These are short runs: expect better solutions from longer ones (`olistvrp bks` keeps the lower "
            "cost on reruns; `best-known/runs.csv` lists every run).",
            "",
        ]
    lines += ["## Licences", ""]
    lines += [f"- {LICENCES[k]}" for k in meta.get("licences", [])]
    lines += [
        "- Code: MIT (the olistvrp repository's LICENSE).",
        "",
        "## Files",
        "",
        "- `suite.json`: name, version, kind, size, count, build, overlap, best-known runs",
        *(["- `instances.npz`: the pool and the instances (numpy, no pickles)"] if suite.kind == "pool" else []),
        "- `best-known/`: best-known.csv, runs.csv, `<instance>.sol`"
        + (", imported.csv (the study runs behind improved solutions)" if bkf.get("from_studies") else ""),
        "- `SHA256SUMS`: sha256 of every other file (`sha256sum -c SHA256SUMS`)",
        "",
        "## How to cite",
        "",
        f"State the suite as `{suite.key}`, and cite the toolkit (CITATION.cff in the olistvrp repository)"
        + (
            ", Olist (Kaggle olistbr/brazilian-ecommerce, CC BY-NC-SA 4.0) and OpenStreetMap contributors (ODbL)."
            if "olist" in meta.get("licences", [])
            else "."
        ),
        "",
    ]
    return "\n".join(lines)
