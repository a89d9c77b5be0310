"""Workers ready before the clock matters: what each worker loads before the grid's first job.

Each worker imports only the modules of the solvers and initializers the grid
names (not every registered one), and calls a module's `warm_up` function
where it has one: e.g. the `earli` initializer loads the checkpoints the
grid's instances will use and decodes once, a compiled kernel compiles. So a
job's clock (and the harness's overhead figure) never pays a worker's
start-up. A warm-up that fails is not an error here: the job that needs the
module fails with its own message.
"""

from __future__ import annotations

import importlib
import inspect
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from olistvrp.core.instance import Instance

WARM_MODULE = "olistvrp.evaluation.warm:warm_module"
NO_INIT = "none"


def representatives(instances: Sequence[Instance]) -> tuple[Instance, ...]:
    """The first instance of each (size, city, cost unit): what a warm-up needs to pick models by."""
    seen: dict[tuple, Instance] = {}
    for instance in instances:
        seen.setdefault((instance.size, instance.city, instance.cost_unit), instance)
    return tuple(seen.values())


def _hook_arguments(hook: Any, instances: tuple[Instance, ...], options: Mapping[str, str]) -> dict[str, Any]:
    """The keyword arguments `hook` takes: `instances` and the initializer's options, where it names them."""
    try:
        parameters = inspect.signature(hook).parameters
    except (TypeError, ValueError):
        return {}
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())
    given = {"instances": instances, **options}
    return {k: v for k, v in given.items() if takes_any or k in parameters}


def warm_module(module: str, kwargs: Mapping[str, Any] | None = None) -> None:
    """Import `module` and call its `warm_up(**kwargs)` if it defines one (runs in a worker)."""
    loaded = importlib.import_module(module)
    hook = getattr(loaded, "warm_up", None)
    if callable(hook):
        hook(**dict(kwargs or {}))


def _module_of(target: Any) -> str | None:
    if isinstance(target, str):
        return target.partition(":")[0]
    return getattr(target, "__module__", None)


def plan(
    solvers: Sequence[str],
    initializers: Sequence[str],
    instances: Sequence[Instance],
    *,
    plugins: Sequence[str] = (),
    options_for: Any = None,
) -> tuple[tuple[str, dict[str, Any]], ...]:
    """The warm-up calls for a grid of these solvers and initializers on `instances`.

    Names that are unknown or unavailable are left out (the grid says why);
    `options_for(initializer)` gives an initializer's options (e.g. its
    checkpoint), which its `warm_up` receives where it takes them.

    Returns
    -------
    tuple of ("module:function", kwargs)
        For `olistvrp.evaluation.backends` `prepare`.
    """
    from olistvrp.core.registry import RegistryError
    from olistvrp.initializers import REGISTRY
    from olistvrp.solvers import SOLVERS

    calls: list[tuple[str, dict[str, Any]]] = []
    if plugins:
        calls.append(("olistvrp.core.registry:load_plugins", {"specs": tuple(plugins)}))
    reps = representatives(instances)
    modules: dict[str, Mapping[str, str]] = {}
    for registry, names in ((SOLVERS, solvers), (REGISTRY, initializers)):
        for name in names:
            if name == NO_INIT:
                continue
            try:
                registry.load(name)  # imported here by the grid's name check anyway
                module = _module_of(registry.entry(name).target)
            except RegistryError:
                continue
            if module is not None and module not in modules:
                modules[module] = dict(options_for(name)) if options_for is not None and registry is REGISTRY else {}
    for module, options in modules.items():
        hook = getattr(sys.modules.get(module), "warm_up", None)
        kwargs = _hook_arguments(hook, reps, options) if callable(hook) else {}
        calls.append((WARM_MODULE, {"module": module, "kwargs": kwargs}))
    return tuple(calls)


def max_jobs(solvers: Sequence[str] | str, initializers: Sequence[str] | str, n_instances: int, n_seeds: int) -> int:
    """At most how many jobs of one kind the grid runs (no name is imported to count "all")."""
    from olistvrp.initializers import REGISTRY
    from olistvrp.solvers import SOLVERS

    n_solvers = len(SOLVERS) if solvers == "all" else len(solvers)
    n_inits = len(REGISTRY) + 1 if initializers == "all" else len(initializers)
    return max(1, n_instances * n_seeds * n_solvers * max(1, n_inits))


def start(
    backend: Any, solvers: Sequence[str] | str, initializers: Sequence[str] | str, n_instances: int, n_seeds: int
) -> None:
    """Start `backend`'s workers now (no more than the grid can use), before the driver's own set-up;
    a backend without `prepare` is left as it is."""
    begin = getattr(backend, "prepare", None)
    if begin is not None:
        # The named entries' modules can be imported at once (the registry knows them without importing);
        # `warm_up` adds the warm-up hooks once the grid is known.
        begin(_imports(solvers, initializers), jobs=max_jobs(solvers, initializers, n_instances, n_seeds))


def _imports(solvers: Sequence[str] | str, initializers: Sequence[str] | str) -> tuple[tuple[str, dict], ...]:
    from olistvrp.core.registry import RegistryError
    from olistvrp.initializers import REGISTRY
    from olistvrp.solvers import SOLVERS

    modules: dict[str, None] = {}
    for registry, names in ((SOLVERS, solvers), (REGISTRY, initializers)):
        for name in () if names == "all" else names:
            try:
                module = _module_of(registry.entry(name).target)
            except RegistryError:
                continue  # a plugin's name, or unknown: the grid says which
            if module is not None:
                modules[module] = None
    return tuple(("importlib:import_module", {"name": module}) for module in modules)


def warm_up(backend: Any, config: Any, instances: Sequence[Instance]) -> None:
    """Have `backend`'s workers load what `config`'s grid on `instances` needs (`plan`), before its first job."""
    send = getattr(backend, "prepare", None)
    if send is None:
        return
    solvers = _names(config.solvers, "solver")
    initializers = _names(config.initializers, "initializer")
    send(plan(solvers, initializers, instances, plugins=config.plugins, options_for=config.options_for))


def _names(requested: Sequence[str] | str, kind: str) -> tuple[str, ...]:
    if requested != "all":
        return tuple(requested)
    if kind == "solver":
        from olistvrp.solvers import SOLVERS

        return tuple(SOLVERS)
    from olistvrp.initializers import REGISTRY

    return tuple(REGISTRY)
