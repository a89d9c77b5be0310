"""Every reader and option walked with hostile values: overflowing integers, NaN and infinities, fractions,
booleans, text, None, nested lists and dicts. Whatever the value, the reader returns data that keeps the
contract (exact int64 integers in range, finite floats) or raises an InputError-like one-line ValueError;
never another exception, never a truncated or wrapped number."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import pickle
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from olistvrp.core import numbers
from olistvrp.core.errors import InputError
from olistvrp.etl.pools.user import ORDERS_SPEC, read_user_table
from olistvrp.formats import load_any
from olistvrp.formats.cvrplib import read_cvrplib_solution
from olistvrp.formats.earli_pickle import write_pickle
from olistvrp.formats.native import write_native
from olistvrp.instances.manifest import MANIFEST, update_manifest
from olistvrp.instances.verify import verify_dataset
from tests.conftest import make_random_instance
from tests.reliability.test_input_contract import CVRPLIB

HOSTILE_SETTINGS = settings(
    max_examples=int(os.environ.get("OLISTVRP_FUZZ_EXAMPLES", "60")),
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
ACCEPTED = (ValueError, FileNotFoundError)  # InputError and RawTableError are ValueErrors

SCALARS = st.one_of(
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([2**63, 2**63 - 1, 2**64, -(2**63) - 1, 1e30, 1.5, 206.9, 27591.7, 0, -1, 2**40, 2**40 + 1]),
    st.booleans(),
    st.none(),
    st.text(max_size=6),
)
HOSTILE = st.one_of(
    SCALARS,
    st.lists(SCALARS, max_size=3),
    st.dictionaries(st.text(max_size=3), SCALARS, max_size=2),
    st.lists(st.lists(st.integers(-3, 3), max_size=2), max_size=2),
)
NUMBER_TEXT = st.one_of(
    st.sampled_from(
        [
            "1.5",
            "206.9",
            "1e30",
            "nan",
            "inf",
            "-inf",
            "-3",
            "0",
            "9" * 25,
            "\u0663",
            "1_000",
            "0x10",
            "",
            " ",
            "true",
            "2.0",
            "1e3",
            "+7",
        ]
    ),
    st.integers(-(2**66), 2**66).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(max_size=5),
)


def _one_line(error: BaseException) -> None:
    text = str(error).strip()
    assert text and "\n" not in text, repr(error)


def _check_loaded(instances) -> None:
    for inst in instances:
        assert inst.cost.dtype == np.int64 and inst.demand.dtype == np.int64
        assert inst.cost.min() >= 0 and inst.cost.max() <= numbers.QUANTITY_MAX
        assert 1 <= inst.capacity <= numbers.QUANTITY_MAX and 1 <= inst.fleet <= numbers.QUANTITY_MAX
        assert type(inst.capacity) is int and type(inst.fleet) is int
        assert np.isfinite(inst.x).all() and np.isfinite(inst.y).all()


def _load(path: Path) -> list | None:
    try:
        instances = load_any(path)
    except ACCEPTED as error:
        _one_line(error)
        return None
    _check_loaded(instances)
    return instances


def _same(a, b) -> bool:
    """Equal as numbers, exactly (1 == 1.0, but 160000 != 160000.5 and nothing equals nan)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype.kind not in "iuf" or b.dtype.kind not in "iuf":
        return False
    return all(x == y for x, y in zip(a.reshape(-1).tolist(), b.reshape(-1).tolist(), strict=True))


# -- the helpers themselves ---------------------------------------------------------------------------------------


@HOSTILE_SETTINGS
@given(value=HOSTILE, low=st.one_of(st.none(), st.integers(-5, 5)), high=st.one_of(st.none(), st.integers(0, 2**62)))
def test_integer_returns_the_exact_value_in_range_or_refuses(value, low, high):
    try:
        got = numbers.integer(value, "where", low=low, high=high)
    except InputError as error:
        assert str(error).startswith("where: ")
        _one_line(error)
        return
    assert type(got) is int and not isinstance(value, bool)
    assert got == (int(value) if not isinstance(value, str) else int(float(value.strip())))
    assert (low is None or got >= low) and got <= (numbers.INT64_MAX if high is None else high)


@HOSTILE_SETTINGS
@given(values=st.lists(HOSTILE, max_size=4))
def test_integers_return_an_exact_int64_array_or_refuse(values):
    try:
        got = numbers.integers(values, "section", high=numbers.QUANTITY_MAX)
    except InputError as error:
        _one_line(error)
        return
    assert got.dtype == np.int64 and got.size == len(values) or got.ndim > 1
    flat = [v for v in np.asarray(values, dtype=object).reshape(-1).tolist()]
    assert all(
        not isinstance(v, bool) and float(v) == float(g) for v, g in zip(flat, got.reshape(-1).tolist(), strict=True)
    )


@HOSTILE_SETTINGS
@given(values=st.lists(HOSTILE, max_size=4))
def test_numbers_return_finite_floats_or_refuse(values):
    try:
        got = numbers.numbers(values, "section", above=0)
    except InputError as error:
        _one_line(error)
        return
    assert got.dtype == np.float64 and np.isfinite(got).all() and (got > 0).all()


# -- native files ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def native(tmp_path_factory) -> Path:
    return write_native(tmp_path_factory.mktemp("native"), [make_random_instance(6, s) for s in range(2)])


ENTRIES = ["capacity", "fleet", "seed", "has_seed", "x", "y", "demand", "cost", "name", "meta", "provenance"]


def _hostile_array(value, like: np.ndarray) -> np.ndarray:
    """`like` with one entry replaced by `value` (or, when no array of `like`'s shape can hold it, `value`'s own
    array: what a hostile writer could store)."""
    try:
        array = like.astype(np.result_type(like, np.asarray(value))) if np.ndim(value) == 0 else np.asarray(value)
        if np.ndim(value) == 0:
            array.reshape(-1)[0] = value
        return array
    except (TypeError, ValueError, OverflowError):
        with contextlib.suppress(Exception):
            return np.asarray(value)
        return np.asarray(str(value))


@HOSTILE_SETTINGS
@given(entry=st.sampled_from(ENTRIES), value=HOSTILE)
def test_native_entries_with_hostile_values_load_or_fail_in_one_line(tmp_path_factory, native, entry, value):
    path = tmp_path_factory.mktemp("n") / native.name
    with np.load(native, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    if entry == "meta":
        meta = json.loads(str(arrays["meta"][()]))
        arrays["meta"] = np.asarray(json.dumps({**meta, "version": value}, default=str))
    else:
        arrays[entry] = _hostile_array(value, arrays[entry])
    with open(path, "wb") as handle:
        np.savez(handle, **arrays)
    loaded = _load(path)
    for i, inst in enumerate(loaded or []):  # what loads is what was stored, never truncated or wrapped
        for key in ("capacity", "fleet", "cost", "demand", "x", "y"):
            assert _same(getattr(inst, key), arrays[key][i]), (key, getattr(inst, key), arrays[key][i])


# -- EARLI pickles -------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def payload(tmp_path_factory) -> dict:
    path = write_pickle(tmp_path_factory.mktemp("p") / "p.pkl", [make_random_instance(5, s) for s in range(2)])
    return pickle.loads(path.read_bytes())


@HOSTILE_SETTINGS
@given(
    key=st.sampled_from(["positions", "distance_matrix", "demands", "capacities"]), value=HOSTILE, whole=st.booleans()
)
def test_pickle_values_load_or_fail_in_one_line(tmp_path_factory, payload, key, value, whole):
    changed = {k: v.copy() for k, v in payload.items()}
    changed[key] = value if whole else _hostile_array(value, changed[key])
    path = tmp_path_factory.mktemp("p") / "p.pkl"
    path.write_bytes(pickle.dumps(changed))
    loaded = _load(path)
    for i, inst in enumerate(loaded or []):
        assert _same(inst.capacity, changed["capacities"][i]) and _same(inst.demand, changed["demands"][i])


# -- VRPLIB / CVRPLIB and .sol -------------------------------------------------------------------------------


@HOSTILE_SETTINGS
@given(field=st.sampled_from(["dimension", "capacity", "demand", "x"]), text=NUMBER_TEXT)
def test_vrplib_values_load_or_fail_in_one_line(tmp_path_factory, field, text):
    values = {"dimension": "4", "capacity": "10", "demand": "1", "x": "10"}
    values[field] = text.replace("\n", " ")
    path = tmp_path_factory.mktemp("v") / "h.vrp"
    path.write_text(CVRPLIB.format(**values))
    loaded = _load(path)
    if loaded:
        (inst,) = loaded
        assert inst.size == 4 and float(values["dimension"]) == 4
        assert inst.capacity == float(values["capacity"]) and inst.demand[1] == float(values["demand"])


@HOSTILE_SETTINGS
@given(cost=NUMBER_TEXT, node=NUMBER_TEXT)
def test_sol_values_read_as_exact_integers_or_fail_in_one_line(tmp_path_factory, cost, node):
    path = tmp_path_factory.mktemp("s") / "h.sol"
    path.write_text(f"Route #1: 1 {node.replace(chr(10), ' ')}\nCost {cost.replace(chr(10), ' ')}\n")
    try:
        solution, stated = read_cvrplib_solution(path)
    except ACCEPTED as error:
        _one_line(error)
        return
    assert type(stated) is int and 0 <= stated <= numbers.INT64_MAX
    assert all(type(c) is int and c >= 1 for route in solution.routes for c in route)


# -- user tables ---------------------------------------------------------------------------------------------


@HOSTILE_SETTINGS
@given(column=st.sampled_from(["demand", "lat", "lng"]), text=NUMBER_TEXT)
def test_user_order_cells_read_in_range_or_fail_in_one_line(tmp_path_factory, column, text):
    rng = np.random.default_rng(0)
    frame = pd.DataFrame(
        {
            "order_id": [f"A{k}" for k in range(6)],
            "lat": -30 + rng.random(6) / 100,
            "lng": -51 + rng.random(6) / 100,
            "demand": rng.integers(1, 999, 6),
        }
    ).astype(object)
    frame.loc[3, column] = text
    path = tmp_path_factory.mktemp("u") / "orders.csv"
    frame.to_csv(path, index=False)
    try:
        read = read_user_table(path, ORDERS_SPEC)
    except ACCEPTED as error:
        _one_line(error)
        return
    assert read["demand"].dtype == np.int64
    assert read["demand"].between(1, numbers.QUANTITY_MAX).all()
    assert np.isfinite(read["lat"]).all() and read["lat"].abs().max() <= 90


# -- manifests -----------------------------------------------------------------------------------------------


JSON = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.floats(allow_nan=False), st.text(max_size=8)),
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=8,
)
NAMES = st.one_of(
    st.text(max_size=10),
    st.sampled_from(["../x", "/etc/passwd", "a\\b", "a\x00b", "./x", "a//b", "instances-test-n6.npz", "", "C:x"]),
)


@HOSTILE_SETTINGS
@given(files=st.one_of(JSON, st.dictionaries(NAMES, JSON, max_size=3)), top=st.booleans())
def test_verify_of_a_hostile_manifest_is_a_verdict_or_one_line(tmp_path_factory, native, files, top):
    folder = tmp_path_factory.mktemp("m")
    (folder / native.name).write_bytes(native.read_bytes())
    manifest = files if top else {"dataset": {"key": "h@1", "files": files}}
    (folder / MANIFEST).write_text(json.dumps(manifest))
    try:
        verdict = verify_dataset(folder)
    except ACCEPTED as error:
        _one_line(error)
        return
    assert all("\n" not in p for p in verdict.problems)
    assert not verdict.ok or set(files) == {native.name}


@HOSTILE_SETTINGS
@given(payload=st.dictionaries(st.text(max_size=4), st.one_of(JSON, st.floats()), max_size=3))
def test_a_manifest_is_written_as_strict_json_or_refused(tmp_path_factory, payload):
    folder = tmp_path_factory.mktemp("w")
    try:
        update_manifest(folder, "stage", payload)
    except InputError as error:
        _one_line(error)
        assert not (folder / MANIFEST).exists()
        return

    def refuse(constant: str) -> None:
        raise AssertionError(f"{constant} in a manifest")

    json.loads((folder / MANIFEST).read_text(), parse_constant=refuse)


# -- command-line options -------------------------------------------------------------------------------------


OPTIONS = {  # option -> (command, the range its value must be in)
    "--capacity": ("build", lambda v: type(v) is int and 1 <= v <= numbers.QUANTITY_MAX),
    "--days": ("build", lambda v: type(v) is int and 1 <= v <= numbers.DAYS_MAX),
    "--n-test": ("build", lambda v: type(v) is int and 0 <= v <= numbers.COUNT_MAX),
    "--fleet-node-limit": ("build", lambda v: type(v) is int and v >= 1),
    "--tile-size": ("build", lambda v: type(v) is int and 1 <= v <= numbers.TILE_MAX),
    "--max-snap-m": ("build", lambda v: math.isfinite(v) and 0 < v <= numbers.SNAP_MAX_M),
    "--fleet-time-cap": ("build", lambda v: math.isfinite(v) and 0 < v <= numbers.TIME_CAP_MAX_S),
    "--start": ("build", lambda v: numbers.FIRST_DATE <= v <= numbers.LAST_DATE),
    "--n-init": ("evaluate", lambda v: type(v) is int and 0 <= v <= numbers.N_INIT_MAX),
}
DESTS = {"--fleet-time-cap": "fleet_time_cap", "--n-test": "n_test"}


@HOSTILE_SETTINGS
@given(
    option=st.sampled_from(sorted(OPTIONS)),
    text=st.one_of(NUMBER_TEXT, st.sampled_from(["2017-02-30", "1899-12-31", "99999-01-01"])),
)
def test_options_are_parsed_in_range_or_refused_naming_the_option(option, text):
    from olistvrp.cli import build_parser

    command, ok = OPTIONS[option]
    parser = build_parser(only=command)
    argv = [command, f"{option}={text}", "--dataset", "x"] if command == "evaluate" else [command, f"{option}={text}"]
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            args, _ = parser.parse_known_args(argv)
    except SystemExit as stop:
        assert stop.code == 2 and f"argument {option}" in err.getvalue(), err.getvalue()
        return
    value = getattr(args, DESTS.get(option, option.lstrip("-").replace("-", "_")))
    assert ok(value), (option, text, value)
    assert not isinstance(value, argparse.Namespace)
