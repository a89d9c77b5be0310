"""Initializers: where a solver's starting population comes from.

An initializer is a callable ``(instance, n_solutions, seed, time_cap_s) ->
InitResult``. The registry maps the names the harness and the CLI accept
(``--initializers random,nn,tnt,qbl,earli``) to ``"module:callable"`` strings
that are imported only when asked for, so a missing optional part (the RL
agent, torch) makes just that name unavailable, with the reason, instead of
breaking the others.

The vehicle-gating rule shared by all initializers lives in
`olistvrp.initializers.gating.gate`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from olistvrp.core.instance import Instance, Solution, check_solution
from olistvrp.core.registry import Entry, InitializerFacts, Registry, Unavailable


@dataclass(frozen=True)
class InitResult:
    """What an initializer produced for one instance.

    `solutions` are capacity-feasible (every customer once, loads within
    capacity); `meets_fleet[i]` says whether solution i also keeps within the
    instance's fleet budget. `fallback` is None when the method itself gave
    the solutions, else what was used instead and why. `wall_s` is the wall
    time the whole call took (what the solver's budget is charged).
    """

    name: str
    solutions: tuple[Solution, ...]
    wall_s: float
    meets_fleet: tuple[bool, ...]
    fallback: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "solutions", tuple(self.solutions))
        object.__setattr__(self, "meets_fleet", tuple(bool(m) for m in self.meets_fleet))
        object.__setattr__(self, "wall_s", float(self.wall_s))
        if len(self.meets_fleet) != len(self.solutions):
            raise ValueError(
                f"InitResult {self.name!r}: {len(self.solutions)} solutions but "
                f"{len(self.meets_fleet)} meets_fleet flags"
            )
        if self.wall_s < 0:
            raise ValueError(f"InitResult {self.name!r}: negative wall_s {self.wall_s}")

    @property
    def n_solutions(self) -> int:
        return len(self.solutions)

    def feasible_for_fleet(self) -> tuple[Solution, ...]:
        """The solutions that keep within the fleet budget, in the stored order."""
        return tuple(s for s, ok in zip(self.solutions, self.meets_fleet, strict=False) if ok)

    def record(self, instance: Instance) -> dict[str, Any]:
        """A JSON-able summary for stored results (costs re-computed from the matrix)."""
        return {
            "name": self.name,
            "wall_s": self.wall_s,
            "n_solutions": self.n_solutions,
            "costs": [s.cost(instance) for s in self.solutions],
            "n_routes": [s.n_routes for s in self.solutions],
            "meets_fleet": list(self.meets_fleet),
            "fleet": instance.fleet,
            "fallback": self.fallback,
            "extra": self.extra,
        }


def make_result(
    name: str,
    instance: Instance,
    solutions: tuple[Solution, ...] | list[Solution],
    wall_s: float,
    *,
    fallback: str | None = None,
    extra: dict[str, Any] | None = None,
) -> InitResult:
    """An InitResult whose fleet flags are computed from the instance's budget."""
    solutions = tuple(solutions)
    return InitResult(
        name=name,
        solutions=solutions,
        wall_s=wall_s,
        meets_fleet=tuple(s.n_routes <= instance.fleet for s in solutions),
        fallback=fallback,
        extra=dict(extra or {}),
    )


class Initializer(Protocol):
    def __call__(self, instance: Instance, n_solutions: int, seed: int, time_cap_s: float | None) -> InitResult: ...


# name -> "module:callable"; imported lazily by get_initializer.
_BUILT_IN: dict[str, str | Entry] = {
    "random": "olistvrp.initializers.random_start:random_initializer",
    "nn": "olistvrp.initializers.nearest:nn_initializer",
    "tnt": "olistvrp.initializers.random_keys:tnt_initializer",
    "qbl": "olistvrp.initializers.random_keys:qbl_initializer",
    # Fits its starts to the solver's use of them (olistvrp.models.earli.infer.START_PROFILES).
    "earli": Entry("earli", "olistvrp.models.earli.infer:earli_initializer", InitializerFacts(fits_solver=True)),
    "savings": "olistvrp.initializers.savings:savings_initializer",
    "sweep": "olistvrp.initializers.sweep:sweep_initializer",
}


# The same registry style as the solvers' (olistvrp/core/registry.py): the same
# errors, the same availability reporting, plugins from entry points.
REGISTRY = Registry("initializer", _BUILT_IN, group="olistvrp.initializers", default_facts=InitializerFacts())

InitializerUnavailable = Unavailable


def register_initializer(
    name: str, target: str | Initializer, *, fits_solver: bool = False, replace: bool = False
) -> None:
    """Register an initializer `(instance, n_solutions, seed, time_cap_s) -> InitResult` as `name`,
    given as `"module:callable"` or as the callable itself (from a plugin module, which worker
    processes import too). `fits_solver`: it also takes `start_use=` ("best" or "population",
    see `SolverFacts`) and the harness calls it once per start use. A name already taken needs
    `replace=True`."""
    REGISTRY.register(name, target, InitializerFacts(bool(fits_solver)), replace=replace, source="register_initializer")


def fits_solver(name: str) -> bool:
    """Whether initializer `name` fits its starts to the solver (then the harness passes `start_use`)."""
    facts = REGISTRY.facts(name)
    return bool(getattr(facts, "fits_solver", False))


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


def run_initializer(
    name: str, instance: Instance, n_solutions: int, seed: int, time_cap_s: float | None = None
) -> InitResult:
    """Call the initializer and check its promise: capacity-feasible solutions and true fleet flags.

    A broken initializer raises here rather than handing a solver a wrong start.
    """
    result = get_initializer(name)(instance, n_solutions, seed, time_cap_s)
    verify_result(instance, result)
    return result


def verify_result(instance: Instance, result: InitResult) -> None:
    """Raise ValueError if any solution is not capacity-feasible or a fleet flag is wrong."""
    for i, (solution, meets) in enumerate(zip(result.solutions, result.meets_fleet, strict=False)):
        problems = check_solution(instance, solution, respect_fleet=False)
        if problems:
            raise ValueError(
                f"initializer {result.name!r} solution {i} on {instance.name!r} is infeasible: {'; '.join(problems)}"
            )
        if meets != (solution.n_routes <= instance.fleet):
            raise ValueError(
                f"initializer {result.name!r} solution {i} on {instance.name!r}: meets_fleet={meets} but it has "
                f"{solution.n_routes} routes for a fleet budget of {instance.fleet}"
            )


def check_arguments(name: str, n_solutions: int, time_cap_s: float | None) -> None:
    """Shared argument validation for the initializers."""
    if int(n_solutions) != n_solutions or n_solutions < 0:
        raise ValueError(f"{name}: n_solutions must be a non-negative integer, got {n_solutions!r}")
    if time_cap_s is not None and not time_cap_s > 0:
        raise ValueError(f"{name}: time_cap_s must be positive or None, got {time_cap_s!r}")
