"""Flying (straight-line) distance matrices in metres, int32.

These are an explicit `--metric` choice for places without a road extract,
never a fallback for OSRM. Rounding as for road costs: half up.
"""

from __future__ import annotations

import numpy as np

# IUGG mean Earth radius (metres).
EARTH_RADIUS_M = 6_371_008.8
METRICS = ("haversine", "euclidean")


def haversine_m(lat: np.ndarray, lng: np.ndarray) -> np.ndarray:
    """(n, n) great-circle distances in metres (float64)."""
    phi = np.radians(np.asarray(lat, dtype=np.float64))
    lam = np.radians(np.asarray(lng, dtype=np.float64))
    dphi = phi[:, None] - phi[None, :]
    dlam = lam[:, None] - lam[None, :]
    a = np.sin(dphi / 2) ** 2 + np.cos(phi)[:, None] * np.cos(phi)[None, :] * np.sin(dlam / 2) ** 2
    return 2 * EARTH_RADIUS_M * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))


def euclidean_m(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(n, n) Euclidean distances between local coordinates in metres (City.to_local)."""
    xy = np.stack([np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)], axis=1)
    return np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))


def round_half_up(values: np.ndarray) -> np.ndarray:
    return np.floor(np.asarray(values, dtype=np.float64) + 0.5)


def to_int32(values: np.ndarray, what: str) -> np.ndarray:
    """Round half up to int32; refuses NaN (unroutable) and overflow instead of writing junk."""
    values = np.asarray(values, dtype=np.float64)
    if np.isnan(values).any():
        bad = np.argwhere(np.isnan(values))[:5].tolist()
        raise ValueError(f"{what}: unroutable pairs {bad} cannot be written as integers")
    rounded = round_half_up(values)
    if rounded.size and (rounded.max() > np.iinfo(np.int32).max or rounded.min() < 0):
        raise ValueError(f"{what}: values outside 0..2^31-1 (max {rounded.max()})")
    return rounded.astype(np.int32)


def flying_matrix(metric: str, lat: np.ndarray, lng: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """int32 metres, rounded half up."""
    if metric == "haversine":
        metres = haversine_m(lat, lng)
    elif metric == "euclidean":
        metres = euclidean_m(x, y)
    else:
        raise ValueError(f"flying metric must be one of {METRICS}, got {metric!r}")
    return to_int32(metres, f"{metric} distances (m)")
