"""The numeric contract of everything olistvrp reads: integers are exact, values finite, ranges stated.

A whole number is taken as given or refused, never truncated (1.5, 206.9) and never wrapped around (1e30,
2**63); booleans are not numbers; NaN and infinities are refused. A refusal is an `InputError` naming where
the value came from (a file and its column or section, a line or node, an option) and the value:

    integer(data["capacity"], f"{path}: CAPACITY", low=1, high=QUANTITY_MAX)
    integers(data["demand"], f"{path}: DEMAND_SECTION", low=0, label=lambda i: f"node {i[0] + 1}")
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

import numpy as np

from olistvrp.core.errors import InputError

INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1
# Demands, capacities, fleets and arc costs stay below 2**40 (a trillion mL, 35,000 years of driving), so that
# any sum over an instance (a route's cost, the total demand) fits an int64.
QUANTITY_MAX = 2**40

Label = Callable[[tuple[int, ...]], str]

_INTEGER_TEXT = re.compile(r"[+-]?[0-9]+")  # ASCII digits only: int() would also take other scripts' digits
_NUMBER_TEXT = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?|[+-]?(inf|infinity|nan)", re.I)


def _entry(index: tuple[int, ...]) -> str:
    return "the value" if not index else f"entry {index[0]}" if len(index) == 1 else f"entry {index}"


def _shown(value: Any) -> str:
    return repr(value.item() if isinstance(value, np.generic) else value)


def _bound(value: float) -> str:
    names = {INT64_MAX: "2**63-1", INT64_MIN: "-2**63", QUANTITY_MAX: "2**40"}
    if isinstance(value, int) or float(value).is_integer():
        return names.get(int(value), str(int(value)))
    return f"{value:g}"


def span(low: float | None, high: float | None, *, above: float | None = None) -> str:
    """The range in words: "in [1, 100]", "above 0", "at least 1"."""
    lower = f"above {_bound(above)}" if above is not None else None if low is None else f"at least {_bound(low)}"
    if high is None:
        return lower or "of any size"
    if above is None and low is not None:
        return f"in [{_bound(low)}, {_bound(high)}]"
    return f"{lower} and at most {_bound(high)}" if lower else f"at most {_bound(high)}"


def _exact(value: Any) -> int | None:
    """`value` as the int it exactly is, or None (booleans, fractions, NaN, infinities, other types)."""
    if isinstance(value, (bool, np.bool_)):
        return None
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return int(value) if math.isfinite(value) and float(value).is_integer() else None
    if isinstance(value, (str, bytes)):
        text = value.decode("ascii", "replace") if isinstance(value, bytes) else value
        text = text.strip()
        if _INTEGER_TEXT.fullmatch(text):
            return int(text)
        return _exact(float(text)) if _NUMBER_TEXT.fullmatch(text) else None
    return None


def _finite(value: Any) -> float | None:
    """`value` as a finite float, or None."""
    if isinstance(value, (bool, np.bool_)):
        return None
    if isinstance(value, (int, np.integer)):
        return float(value) if abs(int(value)) < 2**1023 else None
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, (str, bytes)):
        text = (value.decode("ascii", "replace") if isinstance(value, bytes) else value).strip()
        return _finite(float(text)) if _NUMBER_TEXT.fullmatch(text) else None
    return None


def integer(value: Any, where: str, *, low: int | None = None, high: int | None = None) -> int:
    """`value` as an exact int in [low, high] (and within int64), else an InputError naming `where`.

    Parameters
    ----------
    value
        An int, a numpy integer, an integral finite float, or text of one in ASCII digits ("12", "1e3").
        Booleans, fractions, NaN, infinities and other types are refused.
    where
        Where the value came from, for the message: "file.vrp: CAPACITY", "--days", ...
    low, high
        The inclusive range (None: int64's own bound).

    Returns
    -------
    int
        The value, exactly.
    """
    low = INT64_MIN if low is None else max(int(low), INT64_MIN)
    high = INT64_MAX if high is None else min(int(high), INT64_MAX)
    exact = _exact(value)
    if exact is None or not low <= exact <= high:
        raise InputError(f"{where}: {_shown(value)} is not a whole number {span(low, high)}")
    return exact


def number(
    value: Any, where: str, *, low: float | None = None, high: float | None = None, above: float | None = None
) -> float:
    """`value` as a finite float in [low, high] (or above `above`), else an InputError naming `where`.

    Parameters
    ----------
    value
        A number or its text; booleans, NaN, infinities and other types are refused.
    where
        Where the value came from, for the message.
    low, high, above
        Inclusive bounds, and an exclusive lower one (None: no bound).

    Returns
    -------
    float
    """
    found = _finite(value)
    ok = (
        found is not None
        and (low is None or found >= low)
        and (high is None or found <= high)
        and (above is None or found > above)
    )
    if not ok:
        raise InputError(f"{where}: {_shown(value)} is not a finite number {span(low, high, above=above)}")
    return float(found)  # type: ignore[arg-type]


def bad_integers(values: np.ndarray, low: int | None = None, high: int | None = None) -> np.ndarray:
    """Mask of the entries of a numeric array that are not exact integers in [low, high] (nor int64)."""
    low = INT64_MIN if low is None else max(int(low), INT64_MIN)
    high = INT64_MAX if high is None else min(int(high), INT64_MAX)
    values = np.asarray(values)
    if values.dtype.kind in "iu":
        if values.dtype == np.uint64:  # above int64 for some values: those are out of range whatever the bounds
            over = values > np.uint64(INT64_MAX)
            ints = np.where(over, 0, values).astype(np.int64)
            return over | (ints < low) | (ints > high)
        ints = values.astype(np.int64)
        return (ints < low) | (ints > high)
    if values.dtype.kind == "f":
        with np.errstate(invalid="ignore"):
            # float(2**63) rounds to 2**63 itself, so `>=` on the float bound is exact for int64's limits.
            return (
                ~np.isfinite(values)
                | (values != np.floor(values))
                | (values < float(low))
                | (values > float(high))
                | (values >= 2.0**63)
            )
    raise TypeError(f"bad_integers: a numeric array, got dtype {values.dtype}")


def _has_bool(values: Any) -> bool:
    """True when a (nested) list holds a bool: np.asarray would make it 1 or 0 without a trace."""
    if isinstance(values, (bool, np.bool_)):
        return True
    return isinstance(values, (list, tuple)) and any(_has_bool(v) for v in values)


def _array(values: Any, where: str) -> np.ndarray:
    if _has_bool(values):
        raise InputError(f"{where}: true/false values where numbers are expected")
    try:
        array = np.asarray(values)
    except (ValueError, TypeError) as error:  # ragged nesting
        raise InputError(f"{where}: not an array of numbers ({' '.join(str(error).split())})") from None
    if array.dtype.kind == "b":
        raise InputError(f"{where}: true/false values where numbers are expected")
    if array.dtype.kind in "US":
        raise InputError(
            f"{where}: text where numbers are expected, e.g. {_shown(array.flat[0]) if array.size else ''}"
        )
    return array


def _each(array: np.ndarray, where: str, label: Label, check: Callable[[Any, str], Any], dtype: Any) -> np.ndarray:
    """The slow path for object arrays: every entry on its own (nested lists, text, None inside)."""
    out = np.empty(array.shape, dtype=dtype)
    for index in np.ndindex(array.shape):
        value = array[index]
        if isinstance(value, (str, bytes)):
            raise InputError(f"{where}: {label(index)}: text {value!r} where a number is expected")
        out[index] = check(value, f"{where}: {label(index)}")
    return out


def _refuse(array: np.ndarray, bad: np.ndarray, where: str, label: Label, what: str) -> InputError:
    index = tuple(int(i) for i in np.unravel_index(int(np.flatnonzero(bad)[0]), array.shape))
    more = f" ({int(bad.sum())} such entries)" if bad.sum() > 1 else ""
    return InputError(f"{where}: {label(index)}: {_shown(array[index])} is not {what}{more}")


def integers(
    values: Any, where: str, *, low: int | None = None, high: int | None = None, label: Label = _entry
) -> np.ndarray:
    """`values` as an int64 array of exact integers in [low, high]; the first bad entry named by `label`.

    Parameters
    ----------
    values
        An array or (nested) list. Booleans anywhere in it, text, ragged nesting, fractions, NaN,
        infinities and values outside the range are refused.
    where
        The file and section or entry, for the message: "x.vrp: DEMAND_SECTION".
    low, high
        The inclusive range (None: int64's own bound).
    label
        Names an entry from its index, e.g. ``lambda i: f"node {i[0] + 1}"`` (default "entry i").

    Returns
    -------
    numpy.ndarray
        int64, of the input's shape.
    """
    array = _array(values, where)
    if array.dtype.kind == "O":
        return _each(array, where, label, lambda v, w: integer(v, w, low=low, high=high), np.int64)
    if array.dtype.kind not in "iuf":
        raise InputError(f"{where}: expected whole numbers, got values of type {array.dtype}")
    bad = bad_integers(array, low, high)
    if bad.any():
        lo = INT64_MIN if low is None else low
        raise _refuse(array, bad, where, label, f"a whole number {span(lo, INT64_MAX if high is None else high)}")
    return array.astype(np.int64)


def numbers(
    values: Any,
    where: str,
    *,
    low: float | None = None,
    high: float | None = None,
    above: float | None = None,
    label: Label = _entry,
) -> np.ndarray:
    """`values` as a float64 array of finite numbers in range; the first bad entry named by `label`.

    Parameters
    ----------
    values, where, label
        As for `integers`.
    low, high, above
        Inclusive bounds, and an exclusive lower one (None: no bound).

    Returns
    -------
    numpy.ndarray
        float64, of the input's shape.
    """
    array = _array(values, where)
    if array.dtype.kind == "O":
        return _each(array, where, label, lambda v, w: number(v, w, low=low, high=high, above=above), np.float64)
    if array.dtype.kind not in "iuf":
        raise InputError(f"{where}: expected numbers, got values of type {array.dtype}")
    floats = array.astype(np.float64)
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(floats)
        if low is not None:
            bad |= floats < low
        if high is not None:
            bad |= floats > high
        if above is not None:
            bad |= floats <= above
    if bad.any():
        raise _refuse(array, bad, where, label, f"a finite number {span(low, high, above=above)}")
    return floats


# The ranges of the build's and the grid's options, for the command line and the API alike: past these a run
# would not finish, or its numbers would overflow.
DAYS_MAX = 36_500  # a date window of a century
COUNT_MAX = 10_000_000  # instances per split and size
N_INIT_MAX = 10_000  # initial solutions asked of an initializer
TILE_MAX = 100_000  # sources x destinations of one OSRM Table request
NODE_LIMIT_MAX = 10**9  # nodes of one exact fleet search
SNAP_MAX_M = 1_000_000.0  # metres from the road network
TIME_CAP_MAX_S = 7 * 86_400.0  # seconds of one MILP fleet search
FIRST_DATE, LAST_DATE = "1900-01-01", "2200-12-31"  # within pandas' nanosecond timestamps, with room for a window


def calendar_date(text: Any, where: str) -> str:
    """`text` when it is a date YYYY-MM-DD between FIRST_DATE and LAST_DATE, else an InputError naming `where`."""
    import datetime

    try:
        day = datetime.date.fromisoformat(str(text).strip())
    except ValueError:
        raise InputError(f"{where}: expected a date YYYY-MM-DD, got {text!r}") from None
    if not FIRST_DATE <= day.isoformat() <= LAST_DATE:
        raise InputError(f"{where}: expected a date between {FIRST_DATE} and {LAST_DATE}, got {text!r}")
    return str(text).strip()
