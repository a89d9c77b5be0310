"""What an initializer returns (`InitResult`) and the helpers every initializer shares."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from olistvrp.core.budget import seconds
from olistvrp.core.instance import Instance, Solution


@dataclass(frozen=True)
class InitResult:
    """What an initializer produced for one instance.

    `solutions` are capacity-feasible (every customer once, loads within
    capacity); `meets_fleet[i]` says whether solution i also keeps within the
    instance's fleet budget. `fallback` is None when the method itself gave
    the solutions, else what was used instead and why. `wall_s` is the
    initializer's own figure for its wall time: stored beside the time the
    harness measured (`olistvrp.initializers.run`), which is what the
    solver's budget is charged.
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
        seconds(self.wall_s, f"InitResult {self.name!r}: wall_s")  # NaN and inf are no time either

    @property
    def n_solutions(self) -> int:
        return len(self.solutions)

    def feasible_for_fleet(self) -> tuple[Solution, ...]:
        """The solutions that keep within the fleet budget, in the stored order."""
        return tuple(s for s, ok in zip(self.solutions, self.meets_fleet, strict=False) if ok)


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


def check_arguments(name: str, n_solutions: int, time_cap_s: float | None) -> None:
    """Shared argument validation for the initializers."""
    if int(n_solutions) != n_solutions or n_solutions < 0:
        raise ValueError(f"{name}: n_solutions must be a non-negative integer, got {n_solutions!r}")
    if time_cap_s is not None and not time_cap_s > 0:
        raise ValueError(f"{name}: time_cap_s must be positive or None, got {time_cap_s!r}")
