"""Figures: one way to get a headless pyplot and to save figures atomically and
reproducibly (no software/timestamp metadata, fixed SVG ids, so the same data
give the same bytes), as PNG and as vector PDF and SVG."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from olistvrp.core.io import atomic_path

# Per format: the metadata keys matplotlib would otherwise fill with its
# version and the current time.
_NO_STAMP = {
    "png": {"Software": None},
    "pdf": {"Creator": None, "Producer": None, "CreationDate": None},
    "svg": {"Creator": None, "Date": None},
}
VECTOR_FORMATS = ("png", "pdf", "svg")


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (no display needed), imported lazily."""
    import matplotlib

    matplotlib.use("Agg")
    # Fixed element ids in SVG and embedded TrueType fonts in PDF (editable text).
    matplotlib.rcParams["svg.hashsalt"] = "olistvrp"
    matplotlib.rcParams["pdf.fonttype"] = 42
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path, dpi: int = 110, close: bool = True) -> Path:
    """Write `fig` to `path` (format from the suffix) atomically, then close it."""
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi, metadata=_NO_STAMP.get(fmt))
    if close:
        pyplot().close(fig)
    return path


def save_figure_formats(
    fig: Any, stem: str | Path, formats: Sequence[str] = VECTOR_FORMATS, dpi: int = 200
) -> list[Path]:
    """Write `fig` as `stem.<format>` for every format (PNG plus vector PDF and SVG by default), then close it."""
    stem = Path(stem)
    paths = [save_figure(fig, stem.with_name(f"{stem.name}.{fmt}"), dpi=dpi, close=False) for fmt in formats]
    pyplot().close(fig)
    return paths
