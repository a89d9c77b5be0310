"""Figures: one way to get a headless pyplot and to save a PNG atomically and
reproducibly (no software/timestamp metadata, so the same data give the same bytes)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from olistvrp.io import atomic_path


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (no display needed), imported lazily."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path, dpi: int = 110) -> Path:
    """Write `fig` to `path` atomically, then close it."""
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi, metadata={"Software": None} if fmt == "png" else None)
    pyplot().close(fig)
    return path
