"""Argparse types for comma-separated options (`--sizes 100,200`, `--budgets 0.5,1`)."""

from __future__ import annotations

import argparse
from collections.abc import Callable


def comma_list(
    cast: Callable[[str], float], what: str, *, minimum: float | None = None, positive: bool = False
) -> Callable[[str], tuple]:
    """A parser of one or more `cast` values separated by commas, each >= `minimum` (or > 0)."""

    def parse(text: str) -> tuple:
        try:
            values = tuple(cast(v) for v in str(text).replace(" ", "").split(",") if v)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what} separated by commas, got {text!r}") from None
        if not values:
            raise argparse.ArgumentTypeError(f"expected at least one value, got {text!r}")
        if positive and min(values) <= 0:
            raise argparse.ArgumentTypeError(f"{what} must be positive, got {text!r}")
        if minimum is not None and min(values) < minimum:
            raise argparse.ArgumentTypeError(f"{what} must be >= {minimum:g}, got {text!r}")
        return values

    return parse
