"""Render the report: one jinja2 render of ``templates/report.html`` (autoescape on), then the PDF of the
same HTML with WeasyPrint (print CSS in the template)."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import jinja2
import markupsafe

from settlecheck import units
from settlecheck._resources import data_dir
from settlecheck.report.document import limit_text, print_unit
from settlecheck.report.outputs import atomic_path


def _num(x, digits=2):
    if x is None:
        return "—"
    return f"{x:.{digits}f}"


def _mm(x):
    return "—" if x is None else f"{x:.2f}"


def _kmh(v):
    """A speed for print: 350 -> "350 km/h"."""
    return "—" if v is None else f"{v:g} km/h"


def _status(s):
    return {
        "reached": "reached",
        "not-reached": "not reached (> range)",
        "fails-without-settlement": "fails without settlement",
        "pass": "PASS",
        "fail": "FAIL",
        "not-evaluated": "not evaluated",
        "not-applicable": "not applicable",
    }.get(s, s)


def _ident(s, separators="."):
    """An identifier for print with a line-break opportunity (``<wbr>``) after each separator character: a
    narrow column breaks "CN.TB10621.DECK_AZ_SLAB" between its tokens, never inside one."""
    if s is None:
        return "—"
    out = markupsafe.escape(str(s))
    for sep in separators:
        out = markupsafe.Markup(sep + "<wbr>").join(out.split(sep))
    return out


def _prose(s):
    """Rule-file text for a report reader: ``permille`` -> ‰, ``<=`` / ``>=`` -> ≤ / ≥, and no pointer into the
    repository's documentation (``(docs/....md)``), which a report reader does not have."""
    if s is None:
        return s
    out = re.sub(r"\s*\(docs/[\w./-]+\.md\)", "", str(s))
    out = re.sub(r"(?<=\d) ?permille\b", " ‰", out).replace("permille", "‰")
    return out.replace("<=", "≤").replace(">=", "≥")


def environment() -> jinja2.Environment:
    """The jinja2 environment: templates from the package data, autoescape, formatting filters."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(data_dir("templates"))),
        autoescape=jinja2.select_autoescape(["html"], default=True),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters.update(
        num=_num,
        ident=_ident,
        prose=_prose,
        mm=_mm,
        status=_status,
        kmh=_kmh,
        limit=limit_text,
        unit=print_unit,
        train=train_marker([]),
    )
    # SI -> display units for the templates, the conversions of settlecheck.units (no bare factors in templates)
    env.filters.update({f.__name__: f for f in (units.to_mm, units.to_kmh, units.to_kn, units.to_g, units.to_mn_per_m)})
    env.filters.update({f.__name__: f for f in (units.to_kns_per_m, units.to_gn, units.to_tonne, units.to_ms)})
    return env


def train_marker(identical: list[list[str]]):
    """Filter: a train label, marked "≡ other" when its physical inputs are identical to another train's."""
    same = {t: [o for o in ts if o != t] for ts in identical for t in ts}

    def mark(train):
        if train in same:
            return f"{train} (≡ {', '.join(same[train])})"
        return train

    return mark


def render_html(context: dict) -> str:
    """The self-contained HTML report."""
    env = environment()
    env.filters["train"] = train_marker(context.get("identical_inputs") or [])
    return env.get_template("report.html").render(**context)


def write_pdf(html: str, path: Path) -> str | None:
    """Write the PDF; returns None on success or a message saying why it could not be written."""
    try:
        import weasyprint
    except (ImportError, OSError) as exc:  # OSError: a missing system library (pango, cairo)
        return (
            f"PDF not written: WeasyPrint could not be loaded ({exc}). Install WeasyPrint and its system "
            "libraries (Debian: libpango-1.0-0 libpangoft2-1.0-0); the HTML report is complete."
        )
    with atomic_path(path) as tmp:
        weasyprint.HTML(string=svg_as_images(html)).write_pdf(str(tmp))
    return None


_INLINE_SVG = re.compile(r"<svg\b.*?</svg>", re.S)
_SIZE = re.compile(r'\b(width|height)="([^"]+)"')


def svg_as_images(html: str) -> str:
    """The HTML with every inline ``<svg>`` as an ``<img>`` of the same SVG (a data URI) and size, for the PDF:
    WeasyPrint then draws the same figure without running the CSS cascade over its thousands of elements (0.4 s
    of the 3.8 s of the quick sample's PDF; the PDF is otherwise the same)."""

    def image(m: re.Match) -> str:
        svg = m.group(0)
        head = svg[: svg.index(">")]
        size = dict(_SIZE.findall(head))
        if "xmlns=" not in head:
            svg = svg.replace("<svg", '<svg xmlns="http://www.w3.org/2000/svg"', 1)
        style = f' style="width:{size["width"]}"' if "width" in size else ""  # height: auto, as the svg
        return f'<img alt="" src="data:image/svg+xml;base64,{base64.b64encode(svg.encode()).decode()}"{style}>'

    return _INLINE_SVG.sub(image, html)
