"""Argparse types that check a value's range, so that a bad option is one line naming it."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from olistvrp.core import numbers
from olistvrp.core.errors import InputError

SEED_MAX = 2**63 - 1  # numpy's generators take any non-negative integer; int64 keeps it storable


def seed(text: str) -> int:
    """A non-negative integer seed."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a seed is a non-negative integer, got {text!r}") from None
    if not 0 <= value <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"a seed is a non-negative integer up to 2**63-1, got {text!r}")
    return value


def positive_km(text: str) -> float:
    """A finite length in km above zero (inf or nan would end up in the manifest as invalid JSON)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a length in km, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite length in km above 0, got {text!r}")
    return value


def center(text: str) -> str:
    """`LAT,LNG` with finite latitude in [-90, 90] and longitude in [-180, 180]; kept as given."""
    try:
        lat, lng = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LAT,LNG (e.g. -23.53,-46.62), got {text!r}") from None
    if not (math.isfinite(lat) and math.isfinite(lng) and -90 <= lat <= 90 and -180 <= lng <= 180):
        raise argparse.ArgumentTypeError(f"LAT must be in [-90, 90] and LNG in [-180, 180], got {text!r}")
    return text


def finite(values: tuple[float, ...], what: str, text: str) -> tuple[float, ...]:
    """`values` when every one is finite (no inf, no nan)."""
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{what} must be finite numbers, got {text!r}")
    return values


def whole(low: int | None = None, high: int | None = None) -> Callable[[str], int]:
    """An argparse type: a whole number in [low, high], written as digits (1e3 and 2.0 too, 2.5 never)."""

    def parse(text: str) -> int:
        try:
            return numbers.integer(text, "value", low=low, high=high)
        except InputError:
            raise argparse.ArgumentTypeError(
                f"expected a whole number {numbers.span(low, high)}, got {text!r}"
            ) from None

    parse.__name__ = "whole number"
    return parse


def real(low: float | None = None, high: float | None = None, *, above: float | None = None) -> Callable[[str], float]:
    """An argparse type: a finite number in range (nan and inf would reach the manifest as invalid JSON)."""

    def parse(text: str) -> float:
        try:
            return numbers.number(text, "value", low=low, high=high, above=above)
        except InputError:
            span = numbers.span(low, high, above=above)
            raise argparse.ArgumentTypeError(f"expected a finite number {span}, got {text!r}") from None

    parse.__name__ = "number"
    return parse


def date(text: str) -> str:
    """An argparse type: a calendar date YYYY-MM-DD in the range pandas can hold; kept as given."""
    try:
        return numbers.calendar_date(text, "value")
    except InputError as error:
        raise argparse.ArgumentTypeError(str(error).removeprefix("value: ")) from None


DAYS = whole(1, numbers.DAYS_MAX)
COUNT = whole(0, numbers.COUNT_MAX)
CAPACITY = whole(1, numbers.QUANTITY_MAX)
N_INIT = whole(0, numbers.N_INIT_MAX)
TILE = whole(1, numbers.TILE_MAX)
NODE_LIMIT = whole(1, numbers.NODE_LIMIT_MAX)
SNAP_M = real(above=0, high=numbers.SNAP_MAX_M)
TIME_CAP_S = real(above=0, high=numbers.TIME_CAP_MAX_S)
