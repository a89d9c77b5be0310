"""The published EARLI pickle format: one dict per file with

    positions       (P, N, 2)  node coordinates, depot at index 0
    distance_matrix (P, N, N)  travel costs
    demands         (P, N)     depot demand 0
    capacities      (P,)

What the format cannot hold is rebuilt on read, and the provenance says so:
the fleet budget (olistvrp.instances.fleet rule), names (`<file stem>-<index>`), city,
split, cost unit, seed and lat/lng (unknown). We write `positions` as the
local x, y and the costs as int64; float costs in published files are rounded
to the nearest integer on read (stated in the provenance when any changed).

Reading uses a restricted unpickler that admits only numpy arrays and plain
containers, so a pickle from elsewhere cannot run code.
"""

from __future__ import annotations

import io
import pickle
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from olistvrp.core.errors import InputError, reading
from olistvrp.core.instance import Instance
from olistvrp.core.io import write_bytes_atomic
from olistvrp.core.numbers import QUANTITY_MAX, integers, numbers
from olistvrp.instances.fleet import fleet_budget

KEYS = ("positions", "distance_matrix", "demands", "capacities")
_ALLOWED = {
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy.core.numeric", "_frombuffer"),
    ("numpy._core.numeric", "_frombuffer"),
    ("builtins", "dict"),
    ("builtins", "list"),
    ("builtins", "tuple"),
    ("collections", "OrderedDict"),
    ("_codecs", "encode"),
}


class _SafeUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) not in _ALLOWED:
            raise pickle.UnpicklingError(f"refusing to load {module}.{name}: only numpy arrays are allowed")
        return super().find_class(module, name)


def write_pickle(path: str | Path, instances: Sequence[Instance]) -> Path:
    instances = list(instances)
    if not instances:
        raise ValueError("no instances to write")
    sizes = {inst.size for inst in instances}
    if len(sizes) != 1:
        raise ValueError(f"the pickle format stacks instances of one size; got sizes {sorted(sizes)}")
    payload = {
        "positions": np.stack([inst.coords for inst in instances]).astype(np.float64),
        "distance_matrix": np.stack([inst.cost for inst in instances]).astype(np.int64),
        "demands": np.stack([inst.demand for inst in instances]).astype(np.int64),
        "capacities": np.array([inst.capacity for inst in instances], dtype=np.int64),
    }
    path = Path(path)
    write_bytes_atomic(path, pickle.dumps(payload, protocol=4))
    return path


def read_pickle(path: str | Path, *, exact_fleet: bool | str = "bnb") -> list[Instance]:
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such pickle file")
    with reading(path, "instance pickle"):
        return _instances(_payload(path), path, exact_fleet)


def _payload(path: Path) -> dict[str, Any]:
    try:
        payload = _SafeUnpickler(io.BytesIO(path.read_bytes())).load()
    except (pickle.UnpicklingError, EOFError, AttributeError, ValueError) as error:
        raise InputError(f"{path}: not a readable instance pickle ({error})") from None
    if not isinstance(payload, dict):
        raise InputError(f"{path}: expected a dict with keys {KEYS}, got {type(payload).__name__}")
    missing = [k for k in KEYS if k not in payload]
    if missing:
        raise InputError(f"{path}: missing key(s) {missing}")
    return payload


def _instances(payload: dict[str, Any], path: Path, exact_fleet: bool | str) -> list[Instance]:
    pos = numbers(payload["positions"], f"{path}: positions")
    dist = np.asarray(payload["distance_matrix"])
    float_cost = dist.dtype.kind == "f"
    dist = numbers(dist, f"{path}: distance_matrix", low=0) if float_cost else dist
    dem = integers(payload["demands"], f"{path}: demands", high=QUANTITY_MAX)
    cap = integers(payload["capacities"], f"{path}: capacities", low=1, high=QUANTITY_MAX).reshape(-1)
    p = cap.shape[0]
    if pos.ndim != 3 or pos.shape[0] != p or pos.shape[2] != 2:
        raise InputError(f"{path}: positions has shape {pos.shape}, expected ({p}, N, 2)")
    n = pos.shape[1]
    for key, arr, shape in (("distance_matrix", dist, (p, n, n)), ("demands", dem, (p, n))):
        if arr.shape != shape:
            raise InputError(f"{path}: {key} has shape {arr.shape}, expected {shape}")
    rounded_cost = float_cost and not np.array_equal(dist, np.rint(dist))
    if float_cost:
        dist = np.rint(dist)
    out = []
    for i in range(p):
        try:
            # Checked as an instance first (demands within capacity), then given the rule's fleet budget.
            inst = Instance(
                name=f"{path.stem}-{i:04d}",
                cost=dist[i],
                demand=dem[i],
                capacity=int(cap[i]),
                fleet=max(n - 1, 1),
                x=pos[i, :, 0],
                y=pos[i, :, 1],
            )
        except ValueError as error:
            raise InputError(f"{path}: instance {i}: {error}") from None
        fb = fleet_budget(inst.demand, inst.capacity, exact=exact_fleet)
        prov = {
            "format": "earli-pickle",
            "source": path.name,
            "index": i,
            "rebuilt_on_read": "name, fleet (olistvrp.instances.fleet rule), city, split, cost_unit, seed, "
            "lat/lng unknown",
            **fb.provenance(),
        }
        if rounded_cost:
            prov["cost_rounding"] = "float distance_matrix rounded to the nearest integer"
        out.append(inst.replace(fleet=fb.fleet, provenance=prov))
    return out
