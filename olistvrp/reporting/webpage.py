"""`index.html`: the report as one self-contained page (no external file, script or font).

Figures are inline SVG when small, else embedded PNG (maps, whose dense road
layers would make a huge SVG); every table sorts by a click on its column
header (a few lines of inline JS). Every name printed is escaped.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

SVG_INLINE_MAX = 400_000  # bytes; a larger SVG is embedded as its PNG instead
PNG_ONLY = ("fig8_",)  # maps: always PNG (rasterized road layer)

STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:0 auto;max-width:1200px;padding:0 16px 48px;
color:#1a1a1a;line-height:1.45}
h1{font-size:1.6em;margin:24px 0 8px}h2{font-size:1.25em;margin:32px 0 8px;border-bottom:1px solid #ddd}
h3{font-size:1.05em;margin:20px 0 6px}nav a{margin-right:12px}
table{border-collapse:collapse;margin:8px 0 16px;font-size:.85em;display:block;overflow-x:auto;max-width:100%}
th,td{border:1px solid #ddd;padding:3px 8px;text-align:left;white-space:nowrap}
td.long{white-space:normal;min-width:24em}
th{background:#f3f3f3;cursor:pointer;user-select:none}th[aria-sort=ascending]::after{content:" \\25B2"}
th[aria-sort=descending]::after{content:" \\25BC"}
figure{margin:12px 0 24px}figure svg,figure img{max-width:100%;height:auto;display:block}
figcaption{font-size:.9em;color:#444;margin-top:6px}.skipped{color:#777;font-style:italic}
"""

# Click a header: sort its table's body by that column, numbers as numbers ("1.2 [0.9, 1.5]" sorts by 1.2),
# cells without a number ("-") last; a second click reverses.
SCRIPT = """
document.querySelectorAll("table.sortable th").forEach(function (th) {
  th.addEventListener("click", function () {
    var table = th.closest("table"), body = table.tBodies[0], col = th.cellIndex;
    var down = th.getAttribute("aria-sort") === "ascending";
    table.querySelectorAll("th").forEach(function (h) { h.removeAttribute("aria-sort"); });
    th.setAttribute("aria-sort", down ? "descending" : "ascending");
    var key = function (row) {
      var text = row.cells[col].textContent.trim(), num = parseFloat(text);
      return isNaN(num) ? [1, text] : [0, num];
    };
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (a, b) {
      var x = key(a), y = key(b);
      if (x[0] !== y[0]) return x[0] - y[0];
      var c = x[1] < y[1] ? -1 : x[1] > y[1] ? 1 : 0;
      return down ? -c : c;
    });
    rows.forEach(function (row) { body.appendChild(row); });
  });
});
"""


def esc(value) -> str:
    """Text as HTML, quotes included (for attributes too)."""
    return html.escape("" if value is None else str(value), quote=True)


@dataclass(frozen=True)
class Figure:
    """One figure of the page: drawn (`path`: its PNG) or skipped (`why`)."""

    name: str
    title: str
    caption: str = ""
    path: Path | None = None
    why: str = ""


def table(frame: pd.DataFrame, table_id: str = "") -> str:
    """A sortable table of `frame`'s cells as text ("-" for missing)."""
    if frame.empty:
        return '<p class="skipped">(no rows)</p>'
    head = "".join(f'<th scope="col">{esc(c)}</th>' for c in frame.columns)
    rows = "".join("<tr>" + "".join(_td(_text(v)) for v in row) + "</tr>" for row in frame.itertuples(index=False))
    ident = f' id="{esc(table_id)}"' if table_id else ""
    return f'<table class="sortable"{ident}><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>'


def _td(text: str) -> str:
    """A cell; long text (a list of names, a message) wraps instead of widening the table."""
    return f'<td class="long">{esc(text)}</td>' if len(text) > LONG_CELL else f"<td>{esc(text)}</td>"


LONG_CELL = 60


def _text(value) -> str:
    if value is None or (not isinstance(value, str) and pd.isna(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def figure(fig: Figure) -> str:
    """The figure inline (SVG when small, else its PNG as base64), or why it was skipped."""
    head = f'<h3 id="{esc(fig.name)}">{esc(fig.title)}</h3>'
    if fig.path is None:
        return f'{head}<p class="skipped">Skipped: {esc(fig.why)}.</p>'
    svg = fig.path.with_suffix(".svg")
    if not fig.name.startswith(PNG_ONLY) and svg.exists() and svg.stat().st_size <= SVG_INLINE_MAX:
        body = _inline_svg(svg.read_text(), fig.title)
    else:
        data = base64.b64encode(fig.path.read_bytes()).decode()
        body = f'<img alt="{esc(fig.title)}" src="data:image/png;base64,{data}">'
    caption = f"<figcaption>{esc(fig.caption)}</figcaption>"
    return f'{head}<figure class="figure" data-name="{esc(fig.name)}">{body}{caption}</figure>'


def _inline_svg(text: str, title: str) -> str:
    """matplotlib's SVG without its XML prolog, scaled to the page width, labelled for screen readers."""
    text = re.sub(r"^\s*<\?xml[^>]*>\s*", "", text)
    text = re.sub(r"<!DOCTYPE[^>]*>\s*", "", text)
    text = re.sub(r"<metadata>.*?</metadata>\s*", "", text, flags=re.DOTALL)
    return text.replace("<svg ", f'<svg role="img" aria-label="{esc(title)}" ', 1)


def page(title: str, intro_html: str, sections: Sequence[tuple[str, str, str]]) -> str:
    """The whole page: `intro_html` (already HTML) under the title, then `sections` as (anchor, heading, HTML body)."""
    nav = "".join(f'<a href="#{esc(a)}">{esc(h)}</a>' for a, h, _ in sections)
    body = "".join(f'<section id="{esc(a)}"><h2>{esc(h)}</h2>{b}</section>' for a, h, b in sections)
    return (
        f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1"><title>{esc(title)}</title>'
        f'<link rel="icon" href="data:,"><style>{STYLE}</style></head><body><h1>{esc(title)}</h1>'
        f"{intro_html}<nav>{nav}</nav>{body}<script>{SCRIPT}</script></body></html>\n"
    )
