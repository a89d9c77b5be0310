"""The Python API: the pipeline as typed functions.

`build` (raw tables -> pools -> road matrices -> instances), `evaluate` (the
solver x initializer x budget x seed grid), `report` (figures and index.md
from a results file), `solve` (one instance, one solver), `load` (any
dataset format) and `train` (an initializer's model, from
olistvrp/models/training.py). The `olistvrp` commands parse their options and call these;
each function takes the command's options as keyword parameters with the
same defaults, and the build stages' options as one frozen dataclass each.

Heavy libraries (pandas, torch, matplotlib, the solvers) are imported inside
the functions, so `import olistvrp` stays quick.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from olistvrp.core import numbers
from olistvrp.core.instance import Instance, Solution
from olistvrp.etl.splits import DEFAULT_DAYS, DEFAULT_FRACTIONS, DEFAULT_START, WITHOUT_ITEMS_POLICIES
from olistvrp.evaluation import defaults as grid_defaults
from olistvrp.instances.fleet import DEFAULT_NODE_LIMIT, DEFAULT_TIME_CAP_S, EXACT_METHODS
from olistvrp.instances.sampling import DEFAULT_CAPACITY

# The model stage's API, re-exported (torch-free until a model trains).
from olistvrp.models.deepaco.options import DeepACOConfig as DeepACOConfig
from olistvrp.models.heatmap.options import HeatmapConfig as HeatmapConfig
from olistvrp.models.training import EarliOptions as EarliOptions
from olistvrp.models.training import TrainResult as TrainResult
from olistvrp.models.training import train as train
from olistvrp.roads import ALGORITHMS, METRICS

if TYPE_CHECKING:  # only for annotations: importing these costs pandas / pyarrow
    import pandas as pd

    from olistvrp.etl.cities import City
    from olistvrp.etl.pools.result import PoolsResult
    from olistvrp.evaluation.grid import GridReport
    from olistvrp.formats.export import ExportedFile
    from olistvrp.instances.card import DatasetIdentity
    from olistvrp.instances.sets import InstanceSetResult
    from olistvrp.roads.matrices import MatricesResult
    from olistvrp.solvers.base import SolveResult

PathLike = str | os.PathLike
STAGES = ("pools", "matrices", "instances")
DEFAULT_BUDGETS = grid_defaults.BUDGETS  # the grid's defaults are written once, in olistvrp/evaluation/defaults.py


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _choice(option: str, value: Any, choices: Sequence[Any]) -> None:
    if value not in choices:
        raise ValueError(f"{option} must be one of {', '.join(map(str, choices))}; got {value!r}")


# -- build ---------------------------------------------------------------------------

LOCATIONS = ("orders", "geolocation")


@dataclass(frozen=True)
class PoolOptions:
    """Stage `pools`: which customers, which dates, how they split (`olistvrp build` group "stage pools").

    `locations="orders"`: one customer per located Olist order; `"geolocation"`:
    every distinct geolocation point of the area (plus the `geolocation`
    tables), demands drawn from the city's order volumes. `orders` and
    `depots` (.csv / .parquet) replace the Olist tables by your own.
    """

    raw_dir: Path | None = None  # None: $OLISTVRP_DATA/olist, else the fetched tables, else the embedded sample
    start: str = DEFAULT_START
    days: int = DEFAULT_DAYS
    split_fractions: tuple[float, float, float] = DEFAULT_FRACTIONS
    split_dates: tuple[str, str] | None = None
    orders_without_items: str = "median"
    locations: str = "orders"
    geolocation: tuple[Path, ...] = ()
    orders: Path | None = None
    depots: Path | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        _choice("orders_without_items", self.orders_without_items, WITHOUT_ITEMS_POLICIES)
        _choice("locations", self.locations, LOCATIONS)
        set_(self, "start", numbers.calendar_date(self.start, "start"))
        set_(self, "days", numbers.integer(self.days, "days", low=1, high=numbers.DAYS_MAX))
        set_(self, "split_fractions", tuple(float(f) for f in self.split_fractions))
        if len(self.split_fractions) != 3:
            raise ValueError(f"split_fractions: three shares (train, val, test), got {self.split_fractions}")
        if self.split_dates is not None:
            set_(self, "split_dates", tuple(str(d) for d in self.split_dates))
            if len(self.split_dates) != 2:
                raise ValueError(f"split_dates: two dates (val start, test start), got {self.split_dates}")
        for name in ("raw_dir", "orders", "depots"):
            if getattr(self, name) is not None:
                set_(self, name, Path(getattr(self, name)))
        set_(self, "geolocation", tuple(Path(p) for p in self.geolocation))
        if self.geolocation and self.locations != "geolocation":
            raise ValueError("--geolocation FILE needs --locations geolocation")
        if (self.orders is None) != (self.depots is None):
            raise ValueError("--orders FILE and --depots FILE go together")
        if self.orders is not None and (self.locations != "orders" or self.raw_dir is not None):
            raise ValueError("--orders replaces the Olist tables: drop --locations geolocation / --raw-dir")


@dataclass(frozen=True)
class MatrixOptions:
    """Stage `matrices`: the cost metric and, for OSRM, the road extract."""

    metric: str = "osrm"
    osm: str | Path | None = None  # an .osm.pbf file or a named extract; None: the city preset's
    max_snap_m: float = 200.0
    osrm_algorithm: str = "mld"  # as `--osrm-algorithm`
    tile_size: int = 500

    def __post_init__(self) -> None:
        _choice("metric", self.metric, METRICS)
        _choice("osrm_algorithm", self.osrm_algorithm, ALGORITHMS)
        set_ = object.__setattr__
        set_(self, "max_snap_m", numbers.number(self.max_snap_m, "max_snap_m", above=0, high=numbers.SNAP_MAX_M))
        set_(self, "tile_size", numbers.integer(self.tile_size, "tile_size", low=1, high=numbers.TILE_MAX))


@dataclass(frozen=True)
class InstanceOptions:
    """Stage `instances`: sizes (nodes including the depot), counts per split, capacity, fleet search."""

    sizes: tuple[int, ...] = (100, 200, 500)
    n_train: int = 1000
    n_val: int = 64
    n_test: int = 256
    capacity: int = DEFAULT_CAPACITY
    fleet_search: str = "bnb"
    fleet_node_limit: int = DEFAULT_NODE_LIMIT
    fleet_time_cap_s: float = DEFAULT_TIME_CAP_S

    def __post_init__(self) -> None:
        object.__setattr__(self, "sizes", tuple(int(s) for s in self.sizes))
        if not self.sizes or min(self.sizes) < 2:
            raise ValueError(f"sizes must be at least 2 nodes (the depot and a customer), got {self.sizes}")
        _choice("fleet_search", self.fleet_search, EXACT_METHODS)
        set_ = object.__setattr__
        for name in ("n_train", "n_val", "n_test"):
            set_(self, name, numbers.integer(getattr(self, name), name, low=0, high=numbers.COUNT_MAX))
        set_(self, "capacity", numbers.integer(self.capacity, "capacity", low=1, high=numbers.QUANTITY_MAX))
        limit = numbers.integer(self.fleet_node_limit, "fleet_node_limit", low=1, high=numbers.NODE_LIMIT_MAX)
        set_(self, "fleet_node_limit", limit)
        cap = numbers.number(self.fleet_time_cap_s, "fleet_time_cap_s", above=0, high=numbers.TIME_CAP_MAX_S)
        set_(self, "fleet_time_cap_s", cap)

    @property
    def counts(self) -> dict[str, int]:
        return {"train": self.n_train, "val": self.n_val, "test": self.n_test}


@dataclass(frozen=True)
class BuildResult:
    """What `build` made: the dataset folder, its area, and each stage's result (None for a stage not run).

    `pools` says what the pools stage wrote, whichever its source (Olist
    orders, geolocation points or your orders: `PoolsResult.source`); `data`
    says where the raw tables came from; `dataset` is the identity written to
    the card once the instances exist.
    """

    out: Path
    city: City | None
    seed: int = 0
    data: str | None = None
    pools: PoolsResult | None = None
    pools_figure: Path | None = None
    matrices: MatricesResult | None = None
    instances: tuple[InstanceSetResult, ...] | None = None
    dataset: DatasetIdentity | None = None


StageHook = Callable[[str, BuildResult], None]


def resolve_pbf(osm: str | Path | None, city: City) -> Path:
    """`osm` as a file, else as a named extract (olistvrp/roads/extracts.json), else the city preset's extract."""
    from olistvrp.roads import extracts

    if osm is not None and (str(osm).endswith(".pbf") or Path(osm).exists()):
        return Path(osm)  # a missing file is reported when the graph is prepared, naming it
    name = str(osm) if osm is not None else getattr(city, "extract", None)
    if name is None:
        raise ValueError(f"city {city.name!r} has no named OSM extract: pass --osm FILE.osm.pbf or --metric haversine")
    return extracts.resolve(name)


def build_pools_stage(
    out: Path,
    city: City | None,
    seed: int,
    options: PoolOptions,
    *,
    progress: bool = True,
    say: Callable[[str], None] = _say,
) -> BuildResult:
    """Stage `pools`: the raw tables (or your orders) -> located order pools and depots, and their figure.

    With your orders and no `city`, the area is the points' bounding box (the returned result's `city`)."""
    from olistvrp.core.io import sweep_temporaries
    from olistvrp.core.paths import default_raw_dir, resolve_data
    from olistvrp.etl.pools.orders import plot_pools

    sweep_temporaries(out)  # half-written files of a killed earlier run
    data = None
    if options.orders is not None:
        from olistvrp.etl.pools.user import build_user_pools

        made = build_user_pools(
            options.orders, options.depots, out, seed, city=city, split_fractions=options.split_fractions
        )
        city = made.city  # the later stages work in the area chosen here
    else:
        raw_dir = options.raw_dir if options.raw_dir is not None else default_raw_dir()
        data = resolve_data().describe() if options.raw_dir is None else f"data: --raw-dir {raw_dir}"
        say(data)  # which data was used is said, never silently chosen
        if options.locations == "geolocation":
            from olistvrp.etl.pools.geolocation import build_geolocation_pools

            made = build_geolocation_pools(
                raw_dir,
                out,
                city,
                seed,
                geolocation_files=options.geolocation,
                split_fractions=options.split_fractions,
                progress=progress,
            )
        else:
            from olistvrp.etl.pools.orders import build_pools

            made = build_pools(
                raw_dir,
                out,
                city,
                seed,
                start=options.start,
                days=options.days,
                split_fractions=options.split_fractions,
                split_dates=options.split_dates,
                without_items=options.orders_without_items,
                progress=progress,
            )
    return BuildResult(out=out, city=city, data=data, pools=made, pools_figure=plot_pools(made.out_dir))


def build_matrices_stage(out: Path, city: City, options: MatrixOptions, *, progress: bool = True) -> MatricesResult:
    """Stage `matrices`: per split, the cost matrix over pool plus depots (OSRM or straight line)."""
    from olistvrp.roads.matrices import build_matrices

    pbf = resolve_pbf(options.osm, city) if options.metric == "osrm" else None
    return build_matrices(
        out,
        metric=options.metric,
        pbf=pbf,
        max_snap_m=options.max_snap_m,
        algorithm=options.osrm_algorithm,
        tile_size=int(options.tile_size),
        progress=progress,
    )


def build_instances_stage(
    out: Path, seed: int, options: InstanceOptions, *, progress: bool = True
) -> tuple[InstanceSetResult, ...]:
    """Stage `instances`: pools + matrices -> instance files per split and size (no OSRM call)."""
    from olistvrp.instances.sets import build_instance_sets

    _, results = build_instance_sets(
        out,
        options.sizes,
        options.counts,
        seed,
        options.capacity,
        exact=options.fleet_search,
        node_limit=options.fleet_node_limit,
        time_cap_s=options.fleet_time_cap_s,
        progress=progress,
    )
    return tuple(results)


def _recorded_city(out: Path) -> City:
    """The area a bring-your-own pools stage chose, for its later stages."""
    from olistvrp.etl.cities import City
    from olistvrp.instances.manifest import read_manifest

    city = read_manifest(out).get("pools", {}).get("parameters", {}).get("city")
    if city is None:
        raise ValueError(f"{out}: no pools stage recorded; run `olistvrp build --orders ... --stage pools` first")
    return City(**city)


def build(
    out: PathLike | None = None,
    *,
    city: str | None = None,
    center: str | None = None,
    box_km: float | None = None,
    seed: int = 0,
    stage: str = "all",
    pools: PoolOptions = PoolOptions(),
    matrices: MatrixOptions = MatrixOptions(),
    instances: InstanceOptions = InstanceOptions(),
    progress: bool = True,
    on_stage: StageHook | None = None,
    say: Callable[[str], None] = _say,
) -> BuildResult:
    """Build a benchmark dataset into `out`, as `olistvrp build` does; returns what each stage made.

    `city` is a preset (sao-paulo, the default; rio; porto-alegre) or, with
    `center="LAT,LNG"`, a name for a custom area of `box_km` per side; with
    `pools.orders` and none of the three, the area is the orders' bounding
    box. `out` defaults to `datasets/<city>/` (`<city>-geo/` for geolocation
    pools, `<orders file stem>/` for your orders). `stage` runs one stage, or
    `"all"` in order; every random draw follows `seed`. Once the instances
    exist the dataset card (DATASET.md) and identity are written.
    `on_stage(name, result)` is called after each stage (the command prints
    its summary there).
    """
    from olistvrp.core.paths import default_dataset_dir
    from olistvrp.etl.cities import resolve_city

    _choice("stage", stage, (*STAGES, "all"))
    user = pools.orders is not None
    if user and city is None and center is None and box_km is None:
        area, name = None, pools.orders.stem.removesuffix(".csv")
    else:
        area = resolve_city(city or "sao-paulo", center, box_km)
        name = area.name
    geo = pools.locations == "geolocation" and not user
    folder = Path(out) if out is not None else default_dataset_dir(name + ("-geo" if geo else ""))
    stages = STAGES if stage == "all" else (stage,)
    if "pools" not in stages:  # the pools stage creates the folder only once its inputs validate
        folder.mkdir(parents=True, exist_ok=True)
        if area is None:
            area = _recorded_city(folder)
    result = BuildResult(out=folder, city=area, seed=seed)
    for name in stages:
        if name == "pools":
            made = build_pools_stage(folder, area, seed, pools, progress=progress, say=say)
            result = replace(result, city=made.city, data=made.data, pools=made.pools, pools_figure=made.pools_figure)
        elif name == "matrices":
            result = replace(result, matrices=build_matrices_stage(folder, result.city, matrices, progress=progress))
        else:
            result = replace(result, instances=build_instances_stage(folder, seed, instances, progress=progress))
        if on_stage is not None:
            on_stage(name, result)
    if "instances" in stages:
        from olistvrp.instances.card import write_card

        result = replace(result, dataset=write_card(folder))
    return result


# -- evaluate ------------------------------------------------------------------------


def evaluate(
    dataset: PathLike,
    results: PathLike = "results.parquet",
    *,
    solvers: Sequence[str] | str = grid_defaults.SOLVERS,
    initializers: Sequence[str] | str = grid_defaults.INITIALIZERS,
    budgets: Sequence[float] = grid_defaults.BUDGETS,
    seeds: Sequence[int] = grid_defaults.SEEDS,
    workers: int = grid_defaults.WORKERS,
    backend: str = grid_defaults.BACKEND,
    scheduler: str | None = None,
    n_init: int = grid_defaults.N_INIT,
    init_options: Mapping[str, Mapping[str, Any]] | None = None,
    split: str = grid_defaults.SPLIT,
    limit: int | None = None,
    best_known: PathLike | None = None,
    tags: Mapping[str, Any] | None = None,
    plugins: Sequence[str] = (),
    progress: bool = True,
    instances: Sequence[Instance] | None = None,
    extra_meta: Mapping[str, Any] | None = None,
    command: str | None = None,
    say: Callable[[str], None] = _say,
) -> GridReport:
    """Run solvers x initializers x budgets x seeds on `dataset`, appending rows to the file `results`, as
    `olistvrp evaluate` does.

    Names are registry names, "all", or one comma-separated string. Rows
    already stored in `results` are skipped, so a rerun resumes. `plugins`
    (module names or .py files) are imported first, here and in every
    worker, so the initializers and solvers they register can be named.
    `init_options` are keyword options per initializer, e.g.
    `{"earli": {"checkpoint": "model.pt"}}` (checkpoint files are checked
    now). `best_known` (CSV name,cost or CVRPLIB .sol file/folder; default:
    the dataset's own reference results, when it has them) is checked now
    and stored for `report`. `instances` replaces loading `dataset` (which
    then only names the rows). `command` is what every row records as the
    command that ran it (default: this process's command line).
    """
    from olistvrp.core.registry import load_plugins, names_or_all
    from olistvrp.evaluation import warm
    from olistvrp.evaluation.backends import make_backend, usable_cores
    from olistvrp.evaluation.grid import GridConfig, load_instances, run_grid
    from olistvrp.evaluation.rows import command_line

    if workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    if Path(results).is_dir():
        raise ValueError(
            f"--results {results}: is a folder; give the results file, e.g. {Path(results) / 'results.parquet'}"
        )
    _refuse_writing_over_an_input(results, dataset, best_known, plugins, init_options)
    if backend == "local" and workers > usable_cores():
        say(
            f"warning: --workers {workers} exceeds the {usable_cores()} usable cores; solver timings will be "
            "unfair (more than one solver process per core)"
        )
    # The dataset string keys the rows: `./d` and `d` must resume each other.
    name = os.path.normpath(str(dataset))
    with make_backend(backend, workers, scheduler) as runner:
        if instances is None:
            instances = load_instances(name, limit, split)
        # The workers start now: they import while the driver reads the rest (pandas for the results alone
        # takes half a second), and warm up once the grid's names are known (olistvrp/evaluation/warm.py).
        warm.start(runner, names_or_all(solvers, "solver"), names_or_all(initializers, "initializer"),
                   len(instances), len(seeds))  # fmt: skip
        from olistvrp.evaluation.store import canonical_tags

        options = _init_options(init_options or {})
        plugins = load_plugins(tuple(str(p) for p in plugins))
        meta = dict(extra_meta or {})
        known = _best_known_file(name, best_known, say)
        if known is not None:
            from olistvrp.evaluation.stats import read_best_known_checked

            # Read now (fail before hours of runs, not after); a .sol is checked against its instance.
            meta["best_known"] = read_best_known_checked(known, [name])
        config = GridConfig(
            dataset=name,
            solvers=names_or_all(solvers, "solver"),
            initializers=names_or_all(initializers, "initializer"),
            budgets=tuple(float(b) for b in budgets),
            seeds=tuple(int(s) for s in seeds),
            n_init_solutions=int(n_init),
            tags=canonical_tags(tags),
            limit=limit,
            split=split,
            init_options=options,
            plugins=plugins,
            command=command_line() if command is None else str(command),
        )
        warm.warm_up(runner, config, instances)
        return run_grid(config, Path(results), runner, instances=instances, progress=progress, say=say, extra_meta=meta)


def failed_rows(
    results: PathLike,
    dataset: PathLike,
    *,
    solvers: Sequence[str] | str = grid_defaults.SOLVERS,
    initializers: Sequence[str] | str = grid_defaults.INITIALIZERS,
    budgets: Sequence[float] = grid_defaults.BUDGETS,
    seeds: Sequence[int] = grid_defaults.SEEDS,
    tags: Mapping[str, Any] | None = None,
) -> pd.DataFrame:
    """The stored rows of one grid that failed (a run raised, died or hung); rerunning `evaluate` with the
    same grid retries them. Rows of other grids in the same file are left out.

    Parameters
    ----------
    results
        The results file `evaluate` appends to.
    dataset
        What the rows call the dataset (`GridReport.dataset`, or the path as given to `evaluate`).
    solvers, initializers, budgets, seeds, tags
        The grid, as given to `evaluate`.

    Returns
    -------
    pandas.DataFrame
        The failed rows, with their `errors`.
    """
    from olistvrp.core.registry import names_or_all
    from olistvrp.evaluation.store import ResultStore, canonical_tags

    failed = ResultStore(Path(results)).failed_rows(str(dataset))
    failed = failed[
        failed["budget_s"].isin([float(b) for b in budgets])
        & failed["seed"].isin([int(s) for s in seeds])
        & (failed["tags"] == canonical_tags(dict(tags or {})))
    ]
    for column, names in (("solver", solvers), ("initializer", initializers)):
        chosen = names_or_all(names, column)
        if chosen != "all":
            failed = failed[failed[column].isin(list(chosen))]
    return failed


def _refuse_writing_over_an_input(
    out: PathLike, dataset: PathLike, best_known: PathLike | None, plugins: Sequence[str], init_options: Any
) -> None:
    """The results file must not be a file the grid reads (the dataset, best-known, a plugin, a checkpoint)."""
    from olistvrp.core.io import files_of, overwritten_input

    given = [dataset, best_known, *plugins]
    given += [value for options in (init_options or {}).values() for value in dict(options).values()]
    inputs = [f for path in given if isinstance(path, (str, os.PathLike)) and path for f in files_of(path)]
    if overwritten_input([out], inputs) is not None:
        raise ValueError(
            f"{out}: the results file would be written over a file this grid reads (the dataset, best-known "
            "costs, a plugin or a checkpoint); give another results file"
        )


def _init_options(given: Mapping[str, Mapping[str, Any]]) -> tuple[tuple[str, str, Any], ...]:
    """{initializer: {key: value}} as the grid's sorted triples, values as typed (booleans, numbers, text);
    checkpoint paths made absolute and checked."""
    triples = []
    for name, options in given.items():
        for key, value in options.items():
            if key == "checkpoint":
                path = Path(str(value)).expanduser()
                if not path.is_file():
                    raise FileNotFoundError(f"{value}: {name} checkpoint not found")
                value = str(path.resolve())
            triples.append((str(name), str(key), value))
    return tuple(sorted(triples, key=lambda t: (t[0], t[1])))


def _best_known_file(dataset: str, given: PathLike | None, say: Callable[[str], None]) -> Path | None:
    if given is not None:
        return Path(given)
    from olistvrp.instances.best_known import dataset_best_known_file

    found = dataset_best_known_file(dataset)
    if found is not None:
        say(f"best-known costs from {found} (written by `olistvrp bks`)")
    return found


# -- report --------------------------------------------------------------------------


@dataclass(frozen=True)
class ReportResult:
    """What `report` wrote: index.md, the figures drawn (name -> PNG) and those skipped (name -> why)."""

    index: Path
    figures: Mapping[str, Path] = field(default_factory=dict)
    skipped: Mapping[str, str] = field(default_factory=dict)


def report(
    results: PathLike,
    out: PathLike = "reports",
    *,
    best_known: PathLike | None = None,
    instances: Sequence[PathLike] = (),
    osrm_url: str | None = None,
    focus: str = "earli",
    say: Callable[[str], None] = _say,
) -> ReportResult:
    """Figures, CSV tables and index.md from a results file alone, as `olistvrp report` does.

    `best_known` adds external best-known costs (CSV name,cost or CVRPLIB
    .sol); `instances` are the datasets whose instances check those .sol
    routes (default: the datasets named in the results); `osrm_url` draws
    the solution map along road geometry; `focus` is the initializer set
    against every other start, paired per instance.
    """
    from olistvrp.reporting.index import write_report

    out = Path(out)
    made = write_report(
        Path(results),
        out,
        best_known_file=Path(best_known) if best_known is not None else None,
        instances=[Path(p) for p in instances],
        osrm_url=osrm_url,
        focus=focus,
        say=say,
    )
    return ReportResult(
        index=out / "index.md",
        figures={k: v for k, v in made.items() if isinstance(v, Path)},
        skipped={k: str(v) for k, v in made.items() if not isinstance(v, Path)},
    )


# -- synth ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SynthSet:
    """One file written by `synth`: its path, instances, and how many have the fleet at its lower bound."""

    path: Path
    n: int
    size: int
    fleet_at_lower_bound: int
    capacity_rule: str


def synth(
    out: PathLike,
    sizes: Sequence[int],
    count: int,
    seed: int,
    *,
    split: str = "test",
    distortion: str | None = None,
    alpha: float | None = None,
    capacity: int | None = None,
) -> tuple[SynthSet, ...]:
    """The paper's synthetic set (optionally distorted) as native files in `out`, as `olistvrp synth` does.

    `count` instances per size. Same seed, same bytes. `distortion` (barrel or pincushion) and `alpha` go
    together; `capacity` replaces the paper's rule (50 up to 150 nodes, else
    uniform 40..80)."""
    from olistvrp.core.io import sha256_file
    from olistvrp.formats.native import write_native
    from olistvrp.instances import synthetic
    from olistvrp.instances.manifest import read_manifest, update_manifest

    if count < 1:
        raise ValueError(f"--count must be at least 1, got {count}")
    if (alpha is None) != (distortion is None):
        raise ValueError("--distortion and --alpha go together")
    alpha = float(alpha or 0.0)
    out = Path(out)
    files = dict(read_manifest(out).get("instances", {}).get("files", {}))
    made = []
    for size in sizes:
        params = {
            "generator": "olistvrp.instances.synthetic",
            "size": size,
            "n": count,
            "seed": seed,
            "split": split,
            "distortion": distortion,
            "alpha": alpha,
            "capacity": capacity,
            "capacity_rule": synthetic.capacity_rule(size) if capacity is None else f"fixed {capacity}",
            "cost_scale": synthetic.COST_SCALE,
            "cost_unit": synthetic.COST_UNIT,
        }
        insts = synthetic.generate(
            size, count, seed, split=split, distortion=distortion, alpha=alpha, capacity=capacity
        )
        path = write_native(out, insts, meta={"stage": "synth", "parameters": params})
        tight = sum(i.fleet == i.fleet_lower_bound for i in insts)
        files[path.name] = {
            **params,
            "sha256": sha256_file(path),
            "index": path.with_suffix(".parquet").name,
            "fleet_at_lower_bound": tight,
        }
        made.append(SynthSet(path, len(insts), size, tight, str(params["capacity_rule"])))
    update_manifest(out, "instances", {"generator": "synthetic", "files": files})
    return tuple(made)


# -- solve and load ------------------------------------------------------------------


def solve(
    instance: Instance,
    solver: str = "pyvrp",
    budget_s: float = 1.0,
    *,
    initializer: str | None = None,
    n_init: int = 8,
    initial_solutions: Sequence[Solution] = (),
    seed: int = 0,
    plugins: Sequence[str] = (),
    **options: Any,
) -> SolveResult:
    """Solve one instance within a wall-clock `budget_s`; the cost is recomputed and the routes verified.

    With `initializer` (a registered name), its starts are computed first
    under the harness's rules (`olistvrp.initializers.run.make_starts`:
    checked, fleet-gated and timed, as in `evaluate`) and the measured time
    is charged to the budget; else `initial_solutions`, if any, are the
    starts. `options` go to the solver's adapter.
    """
    from olistvrp.core import budget
    from olistvrp.core.registry import load_plugins
    from olistvrp.initializers.run import make_starts
    from olistvrp.solvers import solve as solve_with

    budget_s = budget.seconds(budget_s, "budget_s", positive=True)  # before an initializer runs on it
    load_plugins(tuple(str(p) for p in plugins))
    init_s = 0.0
    extra: dict[str, Any] = {}
    if initializer is not None:
        if initial_solutions:
            raise ValueError("pass initializer or initial_solutions, not both")
        made = make_starts(instance, initializer, int(n_init), int(seed), budget_s)
        initial_solutions, init_s = made.solutions, made.init_s
        extra = {"initializer": initializer, "init_fallback": made.fallback, "init_reported_s": made.reported_s}
    result = solve_with(
        instance, solver, budget_s, initial_solutions=tuple(initial_solutions), seed=seed, init_time_s=init_s, **options
    )
    return replace(result, extra={**dict(result.extra), **extra}) if extra else result


def export(dataset: PathLike, format: str, out: PathLike) -> tuple[ExportedFile, ...]:
    """Write a dataset as VRPLIB files, the published EARLI pickle format or native files, as `olistvrp export` does.

    Parameters
    ----------
    dataset
        Anything `load` reads: a native file or folder, a .vrp file, a .pkl file, a suite name.
    format
        "vrplib" (one <name>.vrp per instance, EXPLICIT FULL_MATRIX), "pickle" (the published EARLI dict,
        one file per split and size) or "native" (instances-<split>-n<size>.npz).
    out
        Output folder (for pickle with a single size also a .pkl file). A file of `dataset` is never
        written over: the export is refused before anything is written.

    Returns
    -------
    tuple[ExportedFile, ...]
        The files written, with their instance counts.
    """
    from olistvrp.core.io import files_of
    from olistvrp.formats.export import export_instances

    return export_instances(load(dataset), format, Path(out), read_from=files_of(dataset), source=str(dataset))


def load(path: PathLike) -> list[Instance]:
    """Read a dataset (native file or folder, VRPLIB / CVRPLIB files, or the published pickle) as Instances."""
    from olistvrp.formats import load_any

    return load_any(Path(path))


# -- info and bks --------------------------------------------------------------------


@dataclass(frozen=True)
class DatasetInfo:
    """What `info` found: statistics per (split, size) group, keyed `split/n<size>`, and the figure if drawn."""

    stats: Mapping[str, Mapping[str, Any]]
    figure: Path | None = None


def info(dataset: PathLike, *, plot: PathLike | None = None) -> DatasetInfo:
    """Statistics of a dataset per split and size, as `olistvrp info` prints them.

    Parameters
    ----------
    dataset
        Anything `load` reads.
    plot
        Also draw each group's demand histogram and first instance into this image file.

    Returns
    -------
    DatasetInfo
        Sizes, capacity, demands, fleet bound tightness, costs and asymmetry per group
        (olistvrp/instances/statistics.py), and the figure's path.
    """
    from olistvrp.instances.statistics import dataset_stats, plot_dataset

    instances = load(dataset)
    if not instances:
        raise ValueError(f"{dataset}: no instances")
    figure = plot_dataset(instances, Path(plot)) if plot is not None else None
    return DatasetInfo(stats=dataset_stats(instances), figure=figure)


@dataclass(frozen=True)
class SuiteImprovement:
    """What `improve_suite` did: per study, its instances whose best-known solution it lowered."""

    suite: str  # the suite key
    entered: Mapping[str, int]  # study name -> instances it improved
    mean_before: float
    mean_after: float


def improve_suite(
    suite: PathLike, studies: Sequence[PathLike], *, say: Callable[[str], None] = _say
) -> SuiteImprovement:
    """Lower a released suite's best-known solutions from the rows of study runs on it, then seal it again.

    Each study folder's `results.parquet` is checked against its `study.toml` as a submission is (routes
    re-verified on the suite's own instances, costs re-computed, the suite version matched); the lowest
    checked solution per instance replaces the shipped one where it is lower. `imported.csv` in the
    best-known folder records the run that found each; the card and SHA256SUMS are rewritten. The
    instances, and so the suite version, are unchanged (as CVRPLIB updates a best-known solution).
    """
    import numpy as np

    from olistvrp.evaluation.studies import RESULTS, read_study, study_copy
    from olistvrp.evaluation.submissions import study_solutions
    from olistvrp.instances import best_known as bk
    from olistvrp.instances.suites import find_suite, load_suite, seal

    found_suite = find_suite(suite if isinstance(suite, str) else Path(suite))
    instances = load_suite(found_suite.folder)
    folder = found_suite.best_known_dir

    def mean_cost() -> float:
        table = bk.read_table(folder / bk.TABLE)
        return float(np.mean([table[i.name].cost for i in instances if i.name in table]))

    before = mean_cost()
    entered: dict[str, int] = {}
    for study_dir in map(Path, studies):
        study_file = study_copy(study_dir)
        study = read_study(study_file)
        if study.suite_key != found_suite.key:
            raise ValueError(f"{study_file}: the study is on {study.suite_key}, not {found_suite.key}")
        found, verdict = study_solutions(study_dir / RESULTS, study_file)
        if verdict.problems:
            say(f"improve: {study_dir}: {len(verdict.problems)} row problem(s), left out:")
            for problem in verdict.problems:
                say(f"  {problem}")
        made = bk.import_found(instances, folder, found, say=say)
        entered[study.name] = len(made)
        say(
            f"improve: {study.name}: {len(found)} instances with a checked solution, "
            f"{len(made)} lower than the best-known one"
        )
    seal(found_suite.folder)
    after = mean_cost()
    say(f"improve: {found_suite.key}: mean best-known cost {before:,.1f} -> {after:,.1f} ({after / before - 1:+.2%})")
    return SuiteImprovement(found_suite.key, entered, before, after)


@dataclass(frozen=True)
class BksResult:
    """What `bks` made: the reference folder, its cost table, and how many of the instances it covers."""

    folder: Path
    table: Path
    instances: int
    solved: int  # instances with a checked .sol solved here
    known: int  # instances with a best-known cost (solved here or published)
    published: int = 0  # published costs merged before solving


def bks(
    dataset: PathLike,
    *,
    budget_s: float = 60.0,
    solver: str = "hgs",
    seed: int = 0,
    split: str = "test",
    limit: int | None = None,
    out: PathLike | None = None,
    published: PathLike | None = None,
    progress: bool = True,
    say: Callable[[str], None] = _say,
) -> BksResult:
    """Reference results, as `olistvrp bks` makes them: solve every instance long, keep the best checked solution.

    Parameters
    ----------
    dataset
        A built dataset folder, or any file `load` reads (e.g. the published EARLI pickle).
    budget_s
        Seconds per instance.
    solver, seed
        The registered solver and its seed.
    split, limit
        The split of a built dataset (`all` for every one) and only its first `limit` instances.
    out
        The reference folder (default `DATASET/best-known/`, or `<file stem>-best-known/` beside a file).
    published
        A CSV of published best-known costs for these instances (a name or index column and a cost column),
        merged before solving.
    progress, say
        Progress bar, and where messages go.

    Returns
    -------
    BksResult
        The folder, its table, and the counts. A built dataset's manifest lists the folder's files, so
        that `olistvrp verify` vouches for them too.
    """
    from olistvrp.evaluation.grid import load_instances
    from olistvrp.instances import best_known as bk
    from olistvrp.instances.manifest import file_table, read_manifest, update_manifest

    if not budget_s > 0:
        raise ValueError(f"--budget must be positive, got {budget_s:g}")
    instances = load_instances(Path(dataset), limit, split)
    folder = Path(out) if out is not None else bk.reference_dir(Path(dataset))
    merged = 0
    if published is not None:
        costs = bk.read_published(Path(published), [i.name for i in instances])
        bk.merge_published(folder, costs)
        merged = len(costs)
        say(f"bks: {merged} published costs from {published} merged into {folder / bk.TABLE}")
    table = bk.improve(instances, folder, solver, budget_s, seed, progress=progress)
    names = {i.name for i in instances}
    solved = sum(e.name in names and e.has_routes for e in table.values())
    known = sum(e.name in names for e in table.values())
    root = Path(dataset)
    if root.is_dir() and read_manifest(root).get("dataset") and folder.parent.resolve() == root.resolve():
        files = {f"{folder.name}/{name}": entry for name, entry in file_table(folder).items()}
        update_manifest(root, "best_known", {"folder": folder.name, "files": files})
    return BksResult(
        folder=folder, table=folder / bk.TABLE, instances=len(instances), solved=solved, known=known, published=merged
    )
