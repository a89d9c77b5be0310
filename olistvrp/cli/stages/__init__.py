"""The stages of `olistvrp build`, in pipeline order. Each module has
`add_arguments(parser)` and `run(args)`; `args.city_area` is the resolved City
and `args.out` the dataset folder."""

from __future__ import annotations

import importlib
from types import ModuleType

STAGES = ("pools", "matrices", "instances")


def stage_module(name: str) -> ModuleType:
    return importlib.import_module(f"{__name__}.{name}")
