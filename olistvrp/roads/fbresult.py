"""Reading OSRM's FlatBuffers answer of the Table service (`/table/v1/...flatbuffers`).

Only what the Table client needs: the error, and the table's `rows`, `cols`,
`durations` and `distances`. Field slots of OSRM 26's schema
(`osrm.engine.api.fbresult`): FBResult {error, code, data_version, waypoints,
routes, table}; TableResult {durations, rows, cols, distances, destinations,
fallback_speed_cells}; Error {code, message}.

The answer is less exact than the JSON one, and says less: durations and
distances are float32, an unroutable pair is 0 (JSON: null), and a waypoint's
snap distance is float32 (JSON prints 10 digits of a double). The client
(`olistvrp.roads.table`) rounds the first back to OSRM's 0.1 steps, falls back
to JSON where a 0 could be either, and takes snap distances from JSON.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from flatbuffers import encode
from flatbuffers import number_types as N
from flatbuffers.table import Table

from olistvrp.roads import RoadsError

# Slots (field index) in the tables of the schema.
_ROOT_ERROR, _ROOT_CODE, _ROOT_TABLE = 0, 1, 5
_TABLE_DURATIONS, _TABLE_ROWS, _TABLE_COLS, _TABLE_DISTANCES = 0, 1, 2, 3
_ERROR_CODE, _ERROR_MESSAGE = 0, 1


class FlatBuffersError(RoadsError):
    """The answer is not an OSRM FlatBuffers table (or says it is an error)."""


@dataclass(frozen=True)
class FbTable:
    """The table of one answer, as sent: (rows, cols) float32, 0 where OSRM has no route."""

    durations: np.ndarray
    distances: np.ndarray
    error_code: str | None = None
    error_message: str = ""


def _slot(table: Table, index: int) -> int:
    return table.Offset(4 + 2 * index)


def _child(table: Table, index: int) -> Table | None:
    offset = _slot(table, index)
    return Table(table.Bytes, table.Indirect(offset + table.Pos)) if offset else None


def _string(table: Table, index: int) -> str:
    offset = _slot(table, index)
    return table.String(offset + table.Pos).decode("utf-8", "replace") if offset else ""


def _floats(table: Table, index: int) -> np.ndarray | None:
    offset = _slot(table, index)
    return np.array(table.GetVectorAsNumpy(N.Float32Flags, offset), dtype=np.float32) if offset else None


def parse_table(content: bytes) -> FbTable:
    """The durations and distances of a Table answer (or its error code and message)."""
    buf = bytearray(content)
    try:
        root = Table(buf, encode.Get(N.UOffsetTFlags.packer_type, buf, 0))
        error = bool(root.Get(N.BoolFlags, _slot(root, _ROOT_ERROR) + root.Pos)) if _slot(root, _ROOT_ERROR) else False
        if error:
            code = _child(root, _ROOT_CODE)
            if code is None:
                return FbTable(np.empty((0, 0), np.float32), np.empty((0, 0), np.float32), "Error")
            return FbTable(
                np.empty((0, 0), np.float32),
                np.empty((0, 0), np.float32),
                _string(code, _ERROR_CODE) or "Error",
                _string(code, _ERROR_MESSAGE),
            )
        table = _child(root, _ROOT_TABLE)
        if table is None:
            raise FlatBuffersError("the FlatBuffers answer has no table")
        rows = int(table.Get(N.Uint16Flags, _slot(table, _TABLE_ROWS) + table.Pos)) if _slot(table, _TABLE_ROWS) else 0
        cols = int(table.Get(N.Uint16Flags, _slot(table, _TABLE_COLS) + table.Pos)) if _slot(table, _TABLE_COLS) else 0
        durations = _floats(table, _TABLE_DURATIONS)
        distances = _floats(table, _TABLE_DISTANCES)
    except (IndexError, ValueError, TypeError, OverflowError, struct.error) as error:  # truncated or foreign
        raise FlatBuffersError(f"not an OSRM FlatBuffers table answer ({type(error).__name__}: {error})") from None
    if durations is None or distances is None:
        raise FlatBuffersError("the FlatBuffers table lacks durations or distances (annotations=duration,distance)")
    if durations.size != rows * cols or distances.size != rows * cols:
        raise FlatBuffersError(
            f"the FlatBuffers table says {rows} x {cols} but holds {durations.size} durations and "
            f"{distances.size} distances"
        )
    return FbTable(durations.reshape(rows, cols), distances.reshape(rows, cols))
