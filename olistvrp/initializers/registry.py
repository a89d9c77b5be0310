"""The initializer registry: the names the harness and the CLI accept, imported on first use.

`--initializers random,nn,tnt,qbl,earli` name entries that map to
``"module:callable"`` strings, imported only when asked for, so a missing
optional part (the RL agent, torch) makes just that name unavailable, with the
reason, instead of breaking the others. The same registry style as the
solvers' (`olistvrp.core.registry`): the same errors, the same availability
reporting, plugins from entry points. Each entry carries its `InitializerFacts`.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from olistvrp.core.registry import Entry, Registry
from olistvrp.initializers.result import Initializer

NO_INIT = "none"  # no start injected: the solver (or a complete pipeline) starts on its own


@dataclass(frozen=True)
class InitializerFacts:
    """What the harness needs to know about an initializer.

    `fits_solver`: the initializer takes a `start_use` keyword (the solver's
    `SolverFacts.start_use`) and fits its output to it (e.g. how many starts,
    and whether to polish them), so the harness runs it once per start use
    instead of once for all solvers.
    `solver_start`: the entry stands for the solver's own start (the paper's
    "random" initialization): when it gives no solutions, none are gated in
    (no nearest-neighbour fallback) and the solver starts on its own.
    """

    fits_solver: bool = False
    solver_start: bool = False


# name -> "module:callable"; imported lazily by get_initializer. The order is the results' order.
_BUILT_IN: dict[str, str | Entry] = {
    "random": Entry(
        "random", "olistvrp.initializers.random_start:random_initializer", InitializerFacts(solver_start=True)
    ),
    "nn": "olistvrp.initializers.nearest:nn_initializer",
    "tnt": "olistvrp.initializers.random_keys:tnt_initializer",
    "qbl": "olistvrp.initializers.random_keys:qbl_initializer",
    # Fits its starts to the solver's use of them (olistvrp.models.earli.infer.START_PROFILES).
    "earli": Entry("earli", "olistvrp.models.earli.infer:earli_initializer", InitializerFacts(fits_solver=True)),
    "savings": "olistvrp.initializers.savings:savings_initializer",
    "sweep": "olistvrp.initializers.sweep:sweep_initializer",
    # Savings and EARLI starts together; fitted to the solver through its EARLI half.
    "portfolio": Entry(
        "portfolio", "olistvrp.initializers.portfolio:portfolio_initializer", InitializerFacts(fits_solver=True)
    ),
    # Savings guided by a learned edge heatmap (olistvrp.models.heatmap).
    "heat-savings": "olistvrp.initializers.heat_savings:heat_savings_initializer",
    # One iteration of DeepACO's ants and local search (the complete pipeline is the solver `deepaco`).
    "deepaco": "olistvrp.models.deepaco.start:deepaco_initializer",
}

REGISTRY = Registry("initializer", _BUILT_IN, group="olistvrp.initializers", default_facts=InitializerFacts())


def register_initializer(
    name: str,
    target: str | Initializer,
    *,
    fits_solver: bool = False,
    solver_start: bool = False,
    replace: bool = False,
) -> None:
    """Register an initializer `(instance, n_solutions, seed, time_cap_s) -> InitResult` as `name`.

    Parameters
    ----------
    name
        The name to register (a word without commas; not "all" or "none").
    target
        ``"module:callable"``, or the callable itself (from a plugin module, which worker processes import too).
    fits_solver
        It also takes ``start_use=`` ("best" or "population", see `SolverFacts`) and the harness calls it
        once per start use.
    solver_start
        It stands for the solver's own start (see `InitializerFacts`).
    replace
        Needed to replace a name already taken.
    """
    REGISTRY.register(
        name,
        target,
        InitializerFacts(bool(fits_solver), bool(solver_start)),
        replace=replace,
        source="register_initializer",
    )


def _facts(name: str) -> InitializerFacts:
    facts = REGISTRY.facts(name)
    return facts if isinstance(facts, InitializerFacts) else InitializerFacts()


def fits_solver(name: str) -> bool:
    """Whether initializer `name` fits its starts to the solver (then the harness passes `start_use`)."""
    return _facts(name).fits_solver


def solver_start(name: str) -> bool:
    """Whether initializer `name` stands for the solver's own start (nothing gated in when it gives nothing)."""
    return _facts(name).solver_start


def get_initializer(name: str) -> Initializer:
    """The initializer registered as `name`; UnknownName or Unavailable (ValueErrors, saying why) otherwise."""
    return REGISTRY.load(name)


def initializer_status() -> dict[str, str | None]:
    """Every registered name -> None if importable here, else why not."""
    return REGISTRY.status()


def available_initializers() -> tuple[str, ...]:
    """The registered names that can be used here, in registry order."""
    return REGISTRY.available()


def unavailable_initializers() -> dict[str, str]:
    """Registered names that cannot be imported here -> the import error."""
    return REGISTRY.unavailable()


def parse_initializer_names(text: str) -> tuple[str, ...]:
    """`"random,nn,tnt"` -> ("random", "nn", "tnt"), checked against the registry (for CLI options)."""
    return REGISTRY.parse_names(text)


def initializer_order(names: Iterable[str]) -> list[str]:
    """`names` in the order results and figures show them: registry order, then unregistered names
    alphabetically, then "none" (a complete pipeline's own start) last.

    Parameters
    ----------
    names
        Initializer names, e.g. the `initializer` column of a results table (repeats are dropped).

    Returns
    -------
    list of str
        The distinct names, ordered.
    """
    registered = list(REGISTRY)
    rank = {name: k for k, name in enumerate(registered)}
    return sorted(set(names), key=lambda n: (n == NO_INIT, rank.get(n, len(registered)), n))
