"""VRPLIB export / import of olistvrp instances, written and read with the
`vrplib` package: EDGE_WEIGHT_TYPE EXPLICIT, EDGE_WEIGHT_FORMAT FULL_MATRIX
(asymmetric costs survive), VEHICLES = the fleet budget, plus our metadata so
that a round trip gives an equal Instance:

    OLISTVRP_FORMAT: 1            (marks our exports; see is_olistvrp_export)
    OLISTVRP_CITY / _SPLIT / _COST_UNIT / _SEED / _PROVENANCE: JSON values
    NODE_COORD_SECTION            local x, y
    OLISTVRP_LATLNG_SECTION       lat, lng (when the nodes are real places)

Other tools ignore the OLISTVRP_* keys. JSON keeps every string a string
(vrplib would turn "123" into an int); "EOF" and "_SECTION" inside JSON
strings are escaped (\\u0045OF, \\u005fSECTION) because vrplib's parser
treats any line containing them as structure.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import vrplib

from olistvrp.core.errors import InputError, reading
from olistvrp.core.instance import Instance
from olistvrp.core.io import atomic_path, safe_file_name
from olistvrp.core.numbers import QUANTITY_MAX, integer, integers, numbers
from olistvrp.formats.cvrplib import dimension, read_vrplib_file

MARKER = "OLISTVRP_FORMAT"
VERSION = 1


def _json(value: Any) -> str:
    text = json.dumps(value, sort_keys=True, ensure_ascii=True)
    # Only string contents can hold letters in JSON, so these escapes are safe.
    return text.replace("EOF", "\\u0045OF").replace("_SECTION", "\\u005fSECTION")


def _plain(text: str) -> str:
    # Free-text specs are for people; keep vrplib's structure words out of them.
    return text.replace("EOF", "eof").replace("_SECTION", "-section").replace("\n", " ")


def write_vrplib(path: str | Path, instance: Instance) -> Path:
    path = Path(path)
    n = instance.size
    data: dict[str, Any] = {
        "NAME": _plain(instance.name),
        "COMMENT": _plain(f"olistvrp export; cost unit {instance.cost_unit}"),
        "TYPE": "CVRP",
        "DIMENSION": n,
        "CAPACITY": int(instance.capacity),
        "VEHICLES": int(instance.fleet),
        "EDGE_WEIGHT_TYPE": "EXPLICIT",
        "EDGE_WEIGHT_FORMAT": "FULL_MATRIX",
        "NODE_COORD_TYPE": "TWOD_COORDS",
        MARKER: VERSION,
        "OLISTVRP_NAME": _json(instance.name),
        "OLISTVRP_CITY": _json(instance.city),
        "OLISTVRP_SPLIT": _json(instance.split),
        "OLISTVRP_COST_UNIT": _json(instance.cost_unit),
        "OLISTVRP_SEED": _json(instance.seed),
        "OLISTVRP_PROVENANCE": _json(dict(instance.provenance)),
        "EDGE_WEIGHT_SECTION": instance.cost.tolist(),
        # float() gives Python's shortest round-trip repr, so coordinates come back exactly.
        "NODE_COORD_SECTION": [[float(a), float(b)] for a, b in zip(instance.x, instance.y, strict=False)],
        "DEMAND_SECTION": instance.demand.tolist(),
        "DEPOT_SECTION": [1, -1],
    }
    if instance.lat is not None and instance.lng is not None:
        data["OLISTVRP_LATLNG_SECTION"] = [
            [float(a), float(b)] for a, b in zip(instance.lat, instance.lng, strict=False)
        ]
    with atomic_path(path) as tmp:
        vrplib.write_instance(tmp, data)
    return path


def write_vrplib_folder(folder: str | Path, instances: Sequence[Instance]) -> list[Path]:
    """One `<name>.vrp` per instance."""
    folder = Path(folder)
    names = [inst.name for inst in instances]
    if len(set(names)) != len(names):
        raise ValueError("instance names must be unique to export them as <name>.vrp files")
    return [write_vrplib(folder / f"{safe_file_name(inst.name, 'instance name')}.vrp", inst) for inst in instances]


def is_olistvrp_export(path: str | Path) -> bool:
    """True when the file's specification part has our OLISTVRP_FORMAT key."""
    with open(path, errors="replace") as handle:
        for line in handle:
            if "_SECTION" in line:
                return False
            if line.split(":", 1)[0].strip() == MARKER:
                return True
    return False


def _spec_json(data: dict, key: str, path: Path) -> Any:
    if key not in data:
        raise ValueError(f"{path}: missing {key.upper()} (not a complete olistvrp export)")
    try:
        return json.loads(str(data[key]))
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: {key.upper()} is not valid JSON ({error})") from None


def read_vrplib(path: str | Path) -> Instance:
    path = Path(path)
    with reading(path, "VRPLIB file"):
        data = read_vrplib_file(path, "VRPLIB", compute_edge_weights=False)
        if integer(data.get(MARKER.lower(), 0), f"{path}: {MARKER}", low=0) > VERSION:
            raise InputError(f"{path}: written by a newer olistvrp ({MARKER} {data[MARKER.lower()]})")
        for key in ("edge_weight", "demand", "capacity", "vehicles", "node_coord"):
            if key not in data:
                section = "_SECTION" if key in ("edge_weight", "demand", "node_coord") else ""
                raise InputError(f"{path}: missing {key.upper()}{section}")
        dimension(path, data)
        coords = numbers(data["node_coord"], f"{path}: NODE_COORD_SECTION")
        latlng = data.get("olistvrp_latlng")
        latlng = None if latlng is None else numbers(latlng, f"{path}: OLISTVRP_LATLNG_SECTION")
        seed = _spec_json(data, "olistvrp_seed", path)
        try:
            return Instance(
                name=str(_spec_json(data, "olistvrp_name", path)),
                cost=integers(data["edge_weight"], f"{path}: EDGE_WEIGHT_SECTION", low=0, high=QUANTITY_MAX),
                demand=integers(data["demand"], f"{path}: DEMAND_SECTION", high=QUANTITY_MAX),
                capacity=integer(data["capacity"], f"{path}: CAPACITY", low=1, high=QUANTITY_MAX),
                fleet=integer(data["vehicles"], f"{path}: VEHICLES", low=1, high=QUANTITY_MAX),
                x=coords[:, 0],
                y=coords[:, 1],
                lat=None if latlng is None else latlng[:, 0],
                lng=None if latlng is None else latlng[:, 1],
                city=str(_spec_json(data, "olistvrp_city", path)),
                split=str(_spec_json(data, "olistvrp_split", path)),
                cost_unit=str(_spec_json(data, "olistvrp_cost_unit", path)),
                seed=None if seed is None else integer(seed, f"{path}: OLISTVRP_SEED"),
                provenance=_spec_json(data, "olistvrp_provenance", path),
            ).check_fleet()
        except (ValueError, IndexError) as error:
            raise InputError(f"{path}: {error}") from None
