"""Barrel and pincushion distortions of points in the unit square (EARLI
section 2.2, Figure 6): radial warps about the square's centre that turn the
uniform customer distribution into ring-like (barrel) or centre-dense with
radial arms (pincushion) ones, for domain-shift studies.

With u = 2 p - 1 in [-1, 1]^2 and r^2 = |u|^2 in [0, 2]:

- pincushion: u' = u (1 + alpha r^2) / (1 + 2 alpha)
- barrel:     u' = u (1 + alpha) / (1 + alpha r^2)
- p' = (u' + 1) / 2

Both fix the centre, keep every point in the unit square (the normalising
constants make the corners, resp. the edge midpoints, land on the square's
boundary) and are the identity at alpha = 0. The pincushion map is radially
monotone for every alpha >= 0; the barrel map r / (1 + alpha r^2) only while
alpha r^2 <= 1, so barrel accepts 0 <= alpha <= 0.5.
"""

from __future__ import annotations

import numpy as np

KINDS = ("barrel", "pincushion")
MAX_BARREL_ALPHA = 0.5


def distort(xy: np.ndarray, kind: str, alpha: float) -> np.ndarray:
    """Distorted copy of (..., 2) points in [0, 1]^2."""
    xy = np.asarray(xy, dtype=np.float64)
    if kind not in KINDS:
        raise ValueError(f"unknown distortion {kind!r}: choose one of {KINDS}")
    alpha = float(alpha)
    if not np.isfinite(alpha) or alpha < 0:
        raise ValueError(f"distortion strength alpha must be >= 0, got {alpha}")
    if kind == "barrel" and alpha > MAX_BARREL_ALPHA:
        raise ValueError(f"barrel alpha must be <= {MAX_BARREL_ALPHA} (beyond it the map folds over), got {alpha}")
    if xy.shape[-1] != 2:
        raise ValueError(f"points must have shape (..., 2), got {xy.shape}")
    if np.any(xy < 0) or np.any(xy > 1):
        raise ValueError("distortions apply to points in the unit square [0, 1]^2")
    u = 2.0 * xy - 1.0
    r2 = (u * u).sum(axis=-1, keepdims=True)
    pincushion = kind == "pincushion"
    factor = (1.0 + alpha * r2) / (1.0 + 2.0 * alpha) if pincushion else (1.0 + alpha) / (1.0 + alpha * r2)
    # Clip only the last-ulp overshoot of the boundary points.
    return np.clip((u * factor + 1.0) / 2.0, 0.0, 1.0)
