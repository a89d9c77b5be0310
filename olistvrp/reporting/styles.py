"""One colour, marker and line style per start and per solver, for every figure.

A style follows the name, never its position in a results file: the built-in
names get theirs in registry order (the initializer and solver registries),
the learned start (earli) is vermilion everywhere and the solver's own start
(initializer "none") is a black dashed reference line. A name the registries
do not know here (a plugin) gets a style picked from its name, so it keeps it
from report to report.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Any

OWN_START = "none"  # the initializer of a run that starts from the solver's own construction
LEARNED = "earli"
VERMILION = "#D55E00"

# Okabe & Ito's colourblind-safe palette without vermilion (the learned start's)
# and black (the own start's), then darker tones that stay apart from them.
START_COLOURS = (
    "#0072B2",
    "#E69F00",
    "#009E73",
    "#CC79A7",
    "#56B4E9",
    "#8C6D1F",
    "#7F7F7F",
    "#332288",
    "#117733",
    "#882255",
)
START_MARKERS = ("s", "^", "D", "v", "P", "X", "<", ">", "h", "*")
# Solvers are series only where there are no starts to show (complete pipelines) but share a legend with
# them: their own colours and markers, none a start's.
SOLVER_COLOURS = ("#1F3A93", "#018571", "#7B3294", "#A6611A", "#5A5A5A", "#B2182B", "#2C7BB6")
SOLVER_MARKERS = ("8", "p", "H", "d", "*", "1", "2")
LINE_STYLES = ("-", "--", ":", "-.")


@dataclass(frozen=True)
class Style:
    """How one method is drawn; `line()` gives matplotlib keyword arguments."""

    color: str
    marker: str
    linestyle: str = "-"

    def line(self) -> dict[str, Any]:
        return {"color": self.color, "marker": self.marker, "linestyle": self.linestyle}


OWN_START_STYLE = Style("#000000", "", "--")
LEARNED_STYLE = Style(VERMILION, "o", "-")


def _registered(kind: str) -> list[str]:
    if kind == "initializer":
        from olistvrp.initializers import REGISTRY

        return list(REGISTRY)
    from olistvrp.solvers import SOLVERS

    return list(SOLVERS)


def _pick(name: str, order: list[str], colours: tuple[str, ...], markers: tuple[str, ...]) -> Style:
    """The k-th registered name takes colour k and marker k (line style per colour cycle);
    an unregistered one a slot chosen by a checksum of its name."""
    k = order.index(name) if name in order else len(order) + zlib.crc32(name.encode()) % (2 * len(colours))
    return Style(
        colours[k % len(colours)], markers[k % len(markers)], LINE_STYLES[(k // len(colours)) % len(LINE_STYLES)]
    )


def start_style(name: str) -> Style:
    """The style of an initializer (a start) in every figure."""
    if name == OWN_START:
        return OWN_START_STYLE
    if name == LEARNED:
        return LEARNED_STYLE
    order = [n for n in _registered("initializer") if n != LEARNED]
    return _pick(name, order, START_COLOURS, START_MARKERS)


def solver_style(name: str) -> Style:
    """The style of a solver (where solvers, not starts, are the series: complete pipelines)."""
    return _pick(name, _registered("solver"), SOLVER_COLOURS, SOLVER_MARKERS)


def start_order(names) -> list[str]:
    """Starts in the order every table and legend shows them (the initializer registry's order)."""
    from olistvrp.initializers import initializer_order

    return initializer_order(names)


def solver_order(names) -> list[str]:
    """Solvers in registry order, then unregistered names alphabetically."""
    rank = {n: i for i, n in enumerate(_registered("solver"))}
    return sorted(set(names), key=lambda n: (rank.get(n, len(rank)), n))


def route_style(k: int) -> dict[str, Any]:
    """Route k of a solution map: ten colours, a new line style per cycle of them (30 apart)."""
    from olistvrp.core.plotting import pyplot

    colours = pyplot().get_cmap("tab10").colors
    return {"color": colours[k % len(colours)], "linestyle": LINE_STYLES[(k // len(colours)) % 3]}
