"""Property-based fuzzing of what the toolkit reads: raw tables and instance files.

Whatever the bytes, a reader either returns validated data or raises the
one-line error types the command line prints (ValueError, FileNotFoundError);
never another exception, never a half-valid Instance."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import olistvrp
from olistvrp.etl.raw import TABLE_FILES, read_raw
from olistvrp.formats.native import write_native
from olistvrp.formats.vrplib import write_vrplib
from tests.conftest import make_random_instance
from tests.olist_tables import write_raw

FUZZ = settings(
    max_examples=int(__import__("os").environ.get("OLISTVRP_FUZZ_EXAMPLES", "60")),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
    derandomize=True,
)
ACCEPTED = (ValueError, FileNotFoundError)


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("pristine")
    raw = write_raw(folder / "raw")
    insts = [make_random_instance(9, s) for s in range(3)]
    native = write_native(folder / "native", insts)
    vrp = write_vrplib(folder / "one.vrp", insts[0])
    return {"raw": raw, "native": native, "vrp": vrp}


def _mutate(data: bytes, edits: list[tuple[float, int, bytes]], cut: float | None) -> bytes:
    out = bytearray(data)
    for where, kind, payload in edits:
        i = int(where * max(len(out) - 1, 0))
        if kind == 0:
            out[i : i + len(payload)] = payload  # overwrite
        elif kind == 1:
            out[i:i] = payload  # insert
        else:
            del out[i : i + len(payload)]  # delete
    if cut is not None:
        out = out[: int(cut * len(out))]
    return bytes(out)


EDITS = st.lists(st.tuples(st.floats(0, 1), st.integers(0, 2), st.binary(min_size=1, max_size=8)), max_size=4)
CUT = st.one_of(st.none(), st.floats(0, 1))


def _load_checked(path: Path) -> None:
    try:
        loaded = olistvrp.load(path)
    except ACCEPTED as error:
        assert str(error).strip() and "\n" not in str(error).strip(), repr(error)
        return
    for inst in loaded:  # whatever loads is a valid instance (the constructor checks) with a usable fleet
        assert inst.fleet >= inst.fleet_lower_bound and inst.cost.shape == (inst.size, inst.size)


@FUZZ
@given(edits=EDITS, cut=CUT)
def test_mutated_native_files_load_or_fail_in_one_line(tmp_path_factory, pristine, edits, cut):
    path = tmp_path_factory.mktemp("n") / pristine["native"].name
    path.write_bytes(_mutate(pristine["native"].read_bytes(), edits, cut))
    _load_checked(path)


@FUZZ
@given(edits=EDITS, cut=CUT)
def test_mutated_vrplib_files_load_or_fail_in_one_line(tmp_path_factory, pristine, edits, cut):
    path = tmp_path_factory.mktemp("v") / "one.vrp"
    path.write_bytes(_mutate(pristine["vrp"].read_bytes(), edits, cut))
    _load_checked(path)


CELLS = st.one_of(
    st.text(max_size=12),
    st.sampled_from(
        [
            "",
            "nan",
            "inf",
            "-1",
            "1e309",
            "2017-10-02T10:56:33Z",
            "0000-00-00 00:00:00",
            '"',
            "a,b",
            "\r",
            "99999999999",
        ]
    ),
)


@FUZZ
@given(
    table=st.sampled_from(sorted(TABLE_FILES)),
    row=st.integers(0, 15),
    column=st.integers(0, 20),
    value=CELLS,
    edits=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 2), st.binary(min_size=1, max_size=4)), max_size=2),
)
def test_mutated_raw_tables_read_or_fail_in_one_line(tmp_path_factory, pristine, table, row, column, value, edits):
    raw = tmp_path_factory.mktemp("r") / "raw"
    shutil.copytree(pristine["raw"], raw)
    path = raw / TABLE_FILES[table]
    frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    frame.iloc[row % len(frame), column % frame.shape[1]] = value
    path.write_bytes(_mutate(frame.to_csv(index=False).encode(), edits, None))
    try:
        tables = read_raw(raw)
    except ACCEPTED as error:
        assert str(error).strip() and "\n" not in str(error).strip(), repr(error)
        return
    geo = tables.geolocation
    assert np.isfinite(geo["geolocation_lat"]).all() and (geo["geolocation_lat"].abs() <= 90).all()
