"""Initializers: where a solver's starting population comes from.

An initializer is a callable ``(instance, n_solutions, seed, time_cap_s) ->
InitResult`` (`olistvrp.initializers.result`), registered by name
(`olistvrp.initializers.registry`). The harness calls one only through
`olistvrp.initializers.run.make_starts`, which verifies its solutions, applies
the fleet gating rule (`olistvrp.initializers.gating.gate`) and times it.
"""

from olistvrp.initializers.registry import (
    NO_INIT,
    REGISTRY,
    InitializerFacts,
    available_initializers,
    fits_solver,
    get_initializer,
    initializer_order,
    initializer_status,
    parse_initializer_names,
    register_initializer,
    solver_start,
    unavailable_initializers,
)
from olistvrp.initializers.result import Initializer, InitResult, check_arguments, make_result
from olistvrp.initializers.run import InitializerFailed, Starts, make_starts, verify_result

__all__ = [
    "NO_INIT",
    "REGISTRY",
    "InitResult",
    "Initializer",
    "InitializerFacts",
    "InitializerFailed",
    "Starts",
    "available_initializers",
    "check_arguments",
    "fits_solver",
    "get_initializer",
    "initializer_order",
    "initializer_status",
    "make_result",
    "make_starts",
    "parse_initializer_names",
    "register_initializer",
    "solver_start",
    "unavailable_initializers",
    "verify_result",
]
