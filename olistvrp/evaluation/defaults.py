"""The evaluation grid's defaults, written once: `olistvrp evaluate` (and `demo`, `bench harness`) and
`olistvrp.evaluate` read them from here."""

from __future__ import annotations

BUDGETS: tuple[float, ...] = (0.5, 1.0, 2.0, 5.0, 10.0)  # wall-clock seconds per run
SEEDS: tuple[int, ...] = (1,)
N_INIT = 8  # initial solutions asked of each initializer (the paper's)
WORKERS = 2  # local worker processes, at most one per core
BACKEND = "local"
SPLIT = "test"
SOLVERS = "all"
INITIALIZERS = "all"
