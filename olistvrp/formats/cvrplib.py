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

from olistvrp.core.instance import Instance, Solution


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


def read_cvrplib(path: str | Path) -> Instance:
    path = Path(path)
    data = read_vrplib_file(path, "VRPLIB/CVRPLIB")
    for key in ("edge_weight", "demand", "capacity"):
        if key not in data:
            raise ValueError(f"{path}: missing {key.upper()} section")
    depots = np.atleast_1d(data.get("depot", [0]))
    if depots.tolist() != [0]:
        raise ValueError(f"{path}: only a single depot at node 1 is supported, got {depots + 1}")
    weights = np.asarray(data["edge_weight"], dtype=np.float64)
    rounded = data.get("edge_weight_type", "EXPLICIT") in {"EUC_2D", "CEIL_2D", "ATT", "GEO"}
    cost = np.rint(weights).astype(np.int64)
    coords = np.asarray(data.get("node_coord", np.zeros((len(cost), 2))), dtype=np.float64)
    name = str(data.get("name", path.stem))
    match = re.search(r"-k(\d+)$", name)
    demand = _checked_demand(path, data["demand"], int(data["capacity"]), len(cost))
    try:
        return _instance(path, data, name, match, cost, demand, coords, rounded)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


def _checked_demand(path: Path, values, capacity: int, n: int) -> np.ndarray:
    """DEMAND_SECTION checked with the file's own 1-based node numbers (Instance's messages are 0-based)."""
    demand = np.asarray(values, dtype=np.int64).reshape(-1)
    if demand.shape != (n,):
        raise ValueError(f"{path}: DEMAND_SECTION has {demand.size} entries, DIMENSION / EDGE_WEIGHT say {n}")
    if demand[0] != 0:
        raise ValueError(f"{path}: DEMAND_SECTION node 1 (the depot) must have demand 0, got {demand[0]}")
    for node in range(1, n):
        if demand[node] <= 0:
            raise ValueError(f"{path}: DEMAND_SECTION node {node + 1}: demand {demand[node]} is not positive")
        if demand[node] > capacity:
            raise ValueError(
                f"{path}: DEMAND_SECTION node {node + 1}: demand {demand[node]} exceeds CAPACITY {capacity}"
            )
    return demand


def _instance(
    path: Path, data: dict, name: str, match, cost: np.ndarray, demand: np.ndarray, coords: np.ndarray, rounded: bool
) -> Instance:
    return Instance(
        name=name,
        cost=cost,
        demand=demand,
        capacity=int(data["capacity"]),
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
    data = read_vrplib_file(path, "CVRPLIB solution", solution=True)
    missing = [key for key in ("routes", "cost") if key not in data]
    if missing:
        raise ValueError(f"{path}: no {' or '.join(k.upper() for k in missing)} in this CVRPLIB solution file")
    try:
        routes = tuple(tuple(int(c) for c in r) for r in data["routes"])
        cost = int(data["cost"])
    except (TypeError, ValueError) as error:
        raise ValueError(f"{path}: routes and cost must be integers ({error})") from None
    return Solution(routes), cost
