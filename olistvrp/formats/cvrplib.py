"""CVRPLIB `.vrp` / `.sol` files (e.g. the X instances of Uchoa et al.).

Convention: EUC_2D costs are Euclidean distances rounded to the nearest
integer (CVRPLIB's rule, which the best-known costs use). CVRPLIB CVRP has no
fleet limit, so the fleet budget is the number of customers; the instance's
name suffix `-kK` (the minimal fleet) is kept in the provenance.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import vrplib

from olistvrp.core.errors import InputError, reading
from olistvrp.core.instance import Instance, Solution
from olistvrp.core.numbers import QUANTITY_MAX, integer, integers, numbers


def read_vrplib_file(path: str | Path, what: str, *, solution: bool = False, compute_edge_weights: bool = True) -> dict:
    """vrplib's dict for a .vrp (or, with `solution`, a .sol) file; errors name the file."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such {what} file")
    try:
        if solution:
            return vrplib.read_solution(path)
        return vrplib.read_instance(path, compute_edge_weights=compute_edge_weights)
    except Exception as error:  # vrplib raises bare exceptions on malformed files
        raise ValueError(f"{path}: not a readable {what} file ({type(error).__name__}: {error})") from None


# The sections whose node count DIMENSION states, with their names in the file.
SECTIONS = {
    "edge_weight": "EDGE_WEIGHT_SECTION",
    "demand": "DEMAND_SECTION",
    "node_coord": "NODE_COORD_SECTION",
    "olistvrp_latlng": "OLISTVRP_LATLNG_SECTION",
}


def dimension(path: Path, data: dict) -> int:
    """DIMENSION, which every section present agrees with (a section of another length is damage, not a hint)."""
    first = next(key for key in SECTIONS if key in data)
    n = len(np.atleast_1d(data[first]))
    if "dimension" in data:
        n = integer(data["dimension"], f"{path}: DIMENSION", low=2, high=QUANTITY_MAX)
    for key, section in SECTIONS.items():
        if key in data:
            shape = np.shape(data[key])
            want = (n, n) if key == "edge_weight" else (n, 2) if key != "demand" else (n,)
            if shape != want:
                raise InputError(f"{path}: {section} has shape {shape}, DIMENSION {n} means {want}")
    return n


def _node(index: tuple[int, ...]) -> str:
    return f"node {index[0] + 1}" if len(index) == 1 else f"nodes {index[0] + 1} -> {index[1] + 1}"


def read_cvrplib(path: str | Path) -> Instance:
    path = Path(path)
    with reading(path, "VRPLIB/CVRPLIB file"):
        data = read_vrplib_file(path, "VRPLIB/CVRPLIB")
        for key in ("edge_weight", "demand", "capacity"):
            if key not in data:
                raise InputError(f"{path}: missing {key.upper()} section")
        depots = np.atleast_1d(data.get("depot", [0]))
        if depots.tolist() != [0]:
            raise InputError(f"{path}: only a single depot at node 1 is supported, got {depots + 1}")
        n = dimension(path, data)
        coords = numbers(data.get("node_coord", np.zeros((n, 2))), f"{path}: NODE_COORD_SECTION", label=_node)
        weights = numbers(data["edge_weight"], f"{path}: EDGE_WEIGHT_SECTION", low=0, label=_node)
        rounded = data.get("edge_weight_type", "EXPLICIT") in {"EUC_2D", "CEIL_2D", "ATT", "GEO"}
        # Computed distances are rounded (CVRPLIB's rule); explicit weights are taken exactly or refused.
        cost = integers(
            np.rint(weights) if rounded else weights, f"{path}: EDGE_WEIGHT_SECTION", high=QUANTITY_MAX, label=_node
        )
        name = str(data.get("name", path.stem))
        match = re.search(r"-k(\d+)$", name)
        capacity = integer(data["capacity"], f"{path}: CAPACITY", low=1, high=QUANTITY_MAX)
        demand = _checked_demand(path, data["demand"], capacity, n)
        try:
            return _instance(path, data, name, match, cost, demand, capacity, coords, rounded)
        except ValueError as error:
            raise InputError(f"{path}: {error}") from None


def _checked_demand(path: Path, values, capacity: int, n: int) -> np.ndarray:
    """DEMAND_SECTION checked with the file's own 1-based node numbers (Instance's messages are 0-based)."""
    demand = integers(values, f"{path}: DEMAND_SECTION", high=QUANTITY_MAX, label=_node).reshape(-1)
    if demand.shape != (n,):
        raise InputError(f"{path}: DEMAND_SECTION has {demand.size} entries, DIMENSION / EDGE_WEIGHT say {n}")
    if demand[0] != 0:
        raise InputError(f"{path}: DEMAND_SECTION node 1 (the depot) must have demand 0, got {demand[0]}")
    for node in range(1, n):
        if demand[node] <= 0:
            raise InputError(f"{path}: DEMAND_SECTION node {node + 1}: demand {demand[node]} is not positive")
        if demand[node] > capacity:
            raise InputError(
                f"{path}: DEMAND_SECTION node {node + 1}: demand {demand[node]} exceeds CAPACITY {capacity}"
            )
    return demand


def _instance(
    path: Path,
    data: dict,
    name: str,
    match,
    cost: np.ndarray,
    demand: np.ndarray,
    capacity: int,
    coords: np.ndarray,
    rounded: bool,
) -> Instance:
    return Instance(
        name=name,
        cost=cost,
        demand=demand,
        capacity=capacity,
        fleet=len(cost) - 1,
        x=coords[:, 0],
        y=coords[:, 1],
        city="cvrplib",
        split="test",
        cost_unit="rounded euclidean" if rounded else "explicit",
        provenance={
            "source": str(path.name),
            "format": "cvrplib",
            "edge_weight_type": str(data.get("edge_weight_type", "")),
            "min_vehicles_in_name": int(match.group(1)) if match else None,
            "fleet_method": "unbounded (CVRPLIB sets no fleet limit)",
        },
    )


def read_cvrplib_solution(path: str | Path) -> tuple[Solution, int]:
    """The routes and the stated cost of a `.sol` file (node indices match read_cvrplib)."""
    path = Path(path)
    with reading(path, "CVRPLIB solution file"):
        data = read_vrplib_file(path, "CVRPLIB solution", solution=True)
        missing = [key for key in ("routes", "cost") if key not in data]
        if missing:
            raise InputError(f"{path}: no {' or '.join(k.upper() for k in missing)} in this CVRPLIB solution file")
        routes = tuple(
            tuple(integers(r, f"{path}: Route #{k + 1}", low=1, high=QUANTITY_MAX).reshape(-1).tolist())
            for k, r in enumerate(data["routes"])
        )
        return Solution(routes), integer(data["cost"], f"{path}: Cost", low=0)


def cvrplib_solution_text(solution: Solution, cost: int) -> str:
    """A `.sol` file's text: `Route #k: ...` lines (node indices as read_cvrplib numbers them) and `Cost C`."""
    lines = [f"Route #{k + 1}: {' '.join(str(c) for c in route)}" for k, route in enumerate(solution.routes) if route]
    return "\n".join([*lines, f"Cost {int(cost)}", ""])


def write_cvrplib_solution(path: str | Path, solution: Solution, cost: int) -> Path:
    """Write `solution` and its `cost` as a CVRPLIB `.sol` file, atomically; `read_cvrplib_solution` reads it back.

    Parameters
    ----------
    path
        The file to write.
    solution, cost
        The routes and the cost stated with them (the caller has checked it, e.g. `best_known.check_entry`).

    Returns
    -------
    Path
        The file written.
    """
    from olistvrp.core.io import write_bytes_atomic

    path = Path(path)
    write_bytes_atomic(path, cvrplib_solution_text(solution, cost).encode())
    return path
