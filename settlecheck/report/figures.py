"""Figures as SVG strings, drawn with matplotlib's object API (no pyplot state, no backend switch).

Print conventions: every series differs by line style and marker as well as by colour (readable in
greyscale), legends sit outside the data (right of or below the panels), unit superscripts (m/s²),
fixed margins in inches (no constrained/tight layout passes), text kept as SVG text, and long series
reduced to the pixel resolution by a min/max decimation that keeps every peak.
"""

from __future__ import annotations

import functools
import hashlib
import io
import re

import matplotlib
import matplotlib.ticker
import numpy as np
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.figure import Figure

from settlecheck.excitation.irregularity import psd, welch_psd
from settlecheck.units import to_kn, to_mm, to_mm2

WIDTH_IN = 7.0
"""Figure width [in]: the text width of an A4 page with 14 mm margins (6.9 in)."""
PIXELS_PER_IN = 110
"""Horizontal resolution the decimation keeps [1/in] (above print and screen needs at this width)."""
LEGEND_IN = 1.45
"""Width reserved right of the panels for the legend [in]."""

_RC = {
    "svg.fonttype": "none",  # text as <text>: small, fast and searchable; the viewer supplies DejaVu Sans
    "svg.hashsalt": "settlecheck",  # deterministic clip-path ids
    "font.family": "DejaVu Sans",
    "font.size": 7.5,
    "axes.titlesize": 7.5,
    "axes.labelsize": 7.5,
    "legend.fontsize": 7.0,
    "xtick.labelsize": 7.0,
    "ytick.labelsize": 7.0,
    "axes.linewidth": 0.6,
    "lines.linewidth": 1.1,
    "lines.markersize": 3.5,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.5,
    "path.simplify": True,
}

# (colour, line style, marker): colours differ in lightness too, so the sequence survives greyscale
SERIES = (
    ("#000000", "-", "o"),
    ("#1f5aa6", "--", "s"),
    ("#b8322a", "-.", "^"),
    ("#6a6a6a", ":", "D"),
    ("#2e7d32", (0, (5, 1, 1, 1, 1, 1)), "v"),
    ("#7b3f9e", (0, (1, 1)), "x"),
    ("#a06000", (0, (8, 2)), "+"),
    ("#00838f", (0, (3, 1, 3, 3)), "*"),
)
LIMIT_STYLE = {"color": "#b00000", "linestyle": (0, (6, 2)), "linewidth": 1.0}
ZONE_STYLE = {"color": "0.88", "zorder": 0, "linewidth": 0}

_ID = re.compile(r'id="([^"]+)"')
_REF = re.compile(r'(url\(#|href="#)([^)"]+)')


def series_style(i: int, markevery=None) -> dict:
    """Matplotlib keyword arguments of series ``i`` (colour, line style, marker) [-]."""
    colour, ls, marker = SERIES[i % len(SERIES)]
    out = {"color": colour, "linestyle": ls, "marker": marker, "markerfacecolor": "white", "markeredgewidth": 0.8}
    if markevery is not None:
        out["markevery"] = markevery
    return out


def decimate(x: np.ndarray, y: np.ndarray, n_buckets: int) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation to about ``n_buckets`` buckets along x: every bucket keeps its minimum and maximum
    in their original order, so peaks survive and the drawn line is indistinguishable at that resolution.

    Parameters
    ----------
    x, y : ndarray, shape (n,)
        Abscissa (monotonic) and ordinate [any unit].
    n_buckets : int
        Number of buckets [-], about the pixel width of the plot.
    """
    n = len(x)
    if n <= 2 * n_buckets:
        return x, y
    size = -(-n // n_buckets)  # ceil: the full buckets cover all but a short tail
    full = n // size
    m = full * size
    yb = y[:m].reshape(full, size)
    i_min, i_max = np.argmin(yb, axis=1), np.argmax(yb, axis=1)
    base = np.arange(full) * size
    parts = [np.stack([base + np.minimum(i_min, i_max), base + np.maximum(i_min, i_max)], axis=1).ravel()]
    if m < n:  # the tail bucket
        tail = y[m:]
        parts.append(m + np.sort(np.unique([np.argmin(tail), np.argmax(tail), len(tail) - 1])))
    idx = np.concatenate(parts)
    return x[idx], y[idx]


def styled(fn):
    """Run a figure function inside the print style (fonts and sizes apply to every artist it creates)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context(_RC):
            return fn(*args, **kwargs)

    return wrapper


def _buckets(frac: float = 1.0) -> int:
    return max(50, int(WIDTH_IN * frac * PIXELS_PER_IN))


def svg_text(fig: Figure) -> str:
    """Inline SVG text: metadata dropped, element ids prefixed so several figures can share one page."""
    buf = io.StringIO()
    with matplotlib.rc_context(_RC):
        FigureCanvasSVG(fig).print_svg(buf, metadata={"Date": None})
    text = buf.getvalue()
    text = text[text.index("<svg") :]
    text = re.sub(r"<metadata>.*?</metadata>", "", text, flags=re.S)
    prefix = "f" + hashlib.sha1(text.encode()).hexdigest()[:10]  # deterministic, distinct per figure
    ids = set(_ID.findall(text))
    text = _ID.sub(lambda m: f'id="{prefix}-{m.group(1)}"', text)
    return _REF.sub(lambda m: f"{m.group(1)}{prefix}-{m.group(2)}" if m.group(2) in ids else m.group(0), text)


def panel_grid(
    nrows: int, ncols: int, panel_h: float, legend: str = "right", top_in: float = 0.3, bottom_in: float = 0.45
):
    """A figure of nrows x ncols panels with fixed margins [in]; legend space on the right or at the bottom."""
    right_in = LEGEND_IN if legend == "right" else 0.15
    extra_bottom = 0.35 if legend == "bottom" else 0.0
    left_in, wspace_in, hspace_in = 0.62, 0.6, 0.8
    h = top_in + bottom_in + extra_bottom + nrows * panel_h + (nrows - 1) * hspace_in
    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=(WIDTH_IN, h))
        pw = (WIDTH_IN - left_in - right_in - (ncols - 1) * wspace_in) / ncols
        fig.subplots_adjust(
            left=left_in / WIDTH_IN,
            right=1 - right_in / WIDTH_IN,
            bottom=(bottom_in + extra_bottom) / h,
            top=1 - top_in / h,
            wspace=wspace_in / pw,
            hspace=hspace_in / panel_h,
        )
        axes = fig.subplots(nrows, ncols, squeeze=False)
    for ax in axes.flat:
        ax.grid(True)
    return fig, axes


def _legend(fig: Figure, ax, where: str = "right", ncol: int = 1):
    """Figure legend outside the panels, from the handles of ``ax``."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    with matplotlib.rc_context(_RC):
        if where == "right":
            x = 1 - (LEGEND_IN - 0.08) / WIDTH_IN
            top = ax.get_position().y1
            fig.legend(handles, labels, loc="upper left", bbox_to_anchor=(x, top), frameon=False, ncol=ncol)
        else:
            fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.0), frameon=False, ncol=ncol)


@styled
def deformation_grid(lines: list[dict], settlements_mm, title: str = "") -> str:
    """Rail deformation profiles per settlement, one panel per girder line (the paper's Fig. 6).

    Parameters
    ----------
    lines : list of dict
        ``excitation_data`` lines: ``_x`` [m], ``_unit`` [m/m], ``support_x_m`` [m], ``line``.
    settlements_mm : sequence of float
        Settlements of the settled support [mm].
    """
    n = len(lines)
    ncols = 2 if n > 1 else 1
    nrows = (n + ncols - 1) // ncols
    fig, axes = panel_grid(nrows, ncols, 1.9)
    for k, ln in enumerate(lines):
        ax = axes.flat[k]
        x, unit = ln["_x"], ln["_unit"]
        band = np.abs(unit) > 1e-3 * np.max(np.abs(unit))
        xs = ln["support_x_m"]
        lo = min(x[band][0], xs[0]) - 10 if band.any() else x[0]
        hi = max(x[band][-1], xs[-1]) + 10 if band.any() else x[-1]
        keep = (x >= lo) & (x <= hi)
        for i, d in enumerate(settlements_mm):
            xd, zd = decimate(x[keep], d * unit[keep], _buckets(0.5))
            ax.plot(xd, zd, label=f"d = {d:g} mm", **series_style(i, markevery=max(1, len(xd) // 12)))
        for s in xs:
            ax.axvline(s, color="0.75", linewidth=0.5, zorder=0)
        ax.set_xlim(lo, hi)
        ax.invert_yaxis()
        ax.set_xlabel("x along the line [m]")
        ax.set_ylabel("rail deformation z_r [mm], down")
        ax.set_title(f"girder line {ln['line']}" + (f": {title}" if title else ""))
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    _legend(fig, axes.flat[0])
    return svg_text(fig)


def deformation_profiles(line: dict, settlements_mm, title: str) -> str:
    """Rail deformation profiles of one line per settlement (the paper's Fig. 6)."""
    return deformation_grid([line], settlements_mm, title)


@styled
def irregularity_sample(sample, spectrum, band_m, title: str) -> str:
    """Irregularity sample (top) and its Welch PSD against the target spectrum (bottom) (Fig. 5)."""
    fig, axes = panel_grid(2, 1, 1.9)
    ax1, ax2 = axes[:, 0]
    xd, zd = decimate(sample.x, to_mm(sample.z), _buckets())
    ax1.plot(xd, zd, color="black", linewidth=0.6, label="sample")
    ax1.set_xlabel("x [m]")
    ax1.set_ylabel("vertical profile [mm]")
    ax1.set_title(title)
    f, s = welch_psd(sample)  # 512 m segments
    band = (f >= 1 / band_m[1]) & (f <= 1 / band_m[0])
    fb, sb = f[band], to_mm2(s[band])
    if len(fb) > 2 * _buckets():  # log-spaced buckets: equal width on the log axis
        edges = np.unique(np.searchsorted(fb, np.logspace(np.log10(fb[0]), np.log10(fb[-1]), _buckets() + 1)))
        fb = np.sqrt(fb[edges[:-1]] * fb[np.maximum(edges[1:] - 1, edges[:-1])])
        sb = np.array(
            [to_mm2(np.mean(s[band][a:b])) for a, b in zip(edges[:-1], np.maximum(edges[1:], edges[:-1] + 1))]
        )
    ax2.loglog(fb, sb, color="0.35", linewidth=0.7, label="sample (Welch)")
    # the legend column is narrow: the spectrum's id goes into the caption, the legend says "target spectrum"
    if spectrum is not None:
        ff = np.logspace(np.log10(1 / band_m[1]), np.log10(1 / band_m[0]), 200)
        ax2.loglog(ff, to_mm2(psd(spectrum, ff)), color="black", linestyle="--", linewidth=1.2, label="target spectrum")
    ax2.set_xlabel("spatial frequency f [1/m]")
    ax2.set_ylabel("PSD [mm²/(1/m)]")
    for axis in (ax2.xaxis, ax2.yaxis):  # plain-text powers of ten: no mathtext parsing, no minor labels
        axis.set_major_locator(matplotlib.ticker.LogLocator(base=10.0, numticks=8))
        axis.set_major_formatter(matplotlib.ticker.FuncFormatter(_pow10))
        axis.set_minor_locator(matplotlib.ticker.NullLocator())
    _legend(fig, ax2)
    return svg_text(fig)


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _pow10(v: float, _pos=None) -> str:
    """Tick label of a log axis as unicode text, 10⁻² [-]."""
    if v <= 0:
        return ""
    e = int(round(np.log10(v)))
    return f"10{str(e).translate(_SUPERSCRIPT)}" if abs(np.log10(v) - e) < 1e-9 else ""


@styled
def index_grid(panels: list[dict], nrows: int, ncols: int, title: str = "") -> str:
    """Index against settlement per speed, one panel per (girder line, rule) (the paper's Figs. 7-8).

    Parameters
    ----------
    panels : list of dict, row-major, length <= nrows * ncols
        ``title``; ``series``: {label: (settlement [mm], utilisation value/limit [-])}; ``critical``:
        {label: d* [mm] or None}; ``limit_label`` (limit with its unit).
    """
    fig, axes = panel_grid(nrows, ncols, 1.6, top_in=0.4)
    labelled = None
    for ax, p in zip(axes.flat, panels):
        if p is None:
            ax.set_visible(False)
            continue
        top = 0.0
        for i, (label, (d_mm, u)) in enumerate(p["series"].items()):
            ax.plot(d_mm, u, label=label, **series_style(i, markevery=max(1, len(d_mm) // 10)))
            top = max(top, float(np.max(u)) if len(u) else 0.0)
            dc = p["critical"].get(label)
            if dc is not None:
                ax.axvline(dc, color=SERIES[i % len(SERIES)][0], linestyle=":", linewidth=0.8)
                ax.annotate(
                    f"d* = {dc:.2f} mm",
                    (dc, 1.0),
                    xytext=(-3, 3 + 9 * i),
                    textcoords="offset points",
                    ha="right",
                    fontsize=6.5,
                    color=SERIES[i % len(SERIES)][0],
                )
        if top >= 0.4:
            ax.axhline(1.0, label="limit (utilisation 1)", **LIMIT_STYLE)
            ax.set_ylim(0, max(1.15, 1.05 * top))
        else:  # far below the limit: scale to the data, state where the limit is
            ax.set_ylim(0, 1.2 * top if top > 0 else 1.0)
            ax.text(0.02, 0.93, "limit at 1.0, off scale", transform=ax.transAxes, fontsize=6.5, va="top")
        ax.set_title(p["title"], loc="left")
        ax.set_xlabel("pier settlement d [mm]")
        ax.set_ylabel(f"utilisation [–] (limit {p['limit_label']})")
        if labelled is None or (len(ax.get_legend_handles_labels()[0]) > len(labelled.get_legend_handles_labels()[0])):
            labelled = ax
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    if labelled is not None:
        _legend(fig, labelled)
    return svg_text(fig)


def index_vs_settlement(
    series: dict[str, tuple[np.ndarray, np.ndarray]],
    limit: float,
    ylabel: str,
    title: str,
    critical: dict[str, float] | None = None,
) -> str:
    """One index against settlement per speed, as a one-panel :func:`index_grid` on the utilisation scale."""
    util = {k: (d, np.asarray(v) / limit) for k, (d, v) in series.items()}
    return index_grid([{"title": title, "series": util, "critical": critical or {}, "limit_label": f"{limit:g}"}], 1, 1)


@styled
def governing_history(h) -> str:
    """Time histories of the governing case along the governing car's path.

    Parameters
    ----------
    h : GoverningChannel
        From :func:`settlecheck.study.channels.governing_channel`: positions ``x`` [m], the governing ``signal``
        and the ``other`` location's signal in the printed ``unit``, ``limit``, ``zone`` [m], ``supports_x`` [m],
        ``settled_x`` [m], wheel forces of the governing car ``wheel_force`` [N] against ``wheel_x`` [m], its
        ``static_wheel_load`` [N], girder mid-span displacements ``girder_disp`` [m] against ``x``, labels.
    """
    fig, axes = panel_grid(3, 1, 1.55)
    ax1, ax2, ax3 = axes[:, 0]
    nb = _buckets()
    for ax in (ax1, ax2, ax3):
        ax.axvspan(h.zone[0], h.zone[1], label="evaluation zone", **ZONE_STYLE)
        for s in h.supports_x:
            ax.axvline(s, color="0.7", linewidth=0.4, zorder=0.5)
        if h.settled_x is not None:
            ax.axvline(h.settled_x, color="0.2", linewidth=0.8, linestyle=(0, (2, 2)), zorder=0.6)
    xd, yd = decimate(h.x, h.signal, nb)
    ax1.plot(xd, yd, label=h.signal_label, color="black", linewidth=0.8)
    if h.other is not None:
        xo, yo = decimate(h.x, h.other, nb)
        ax1.plot(xo, yo, label=h.other_label, color="#1f5aa6", linestyle="--", linewidth=0.7)
    for sgn in h.limit_signs:
        ax1.axhline(sgn * h.limit, label="limit" if sgn == h.limit_signs[0] else None, **LIMIT_STYLE)
    ax1.plot(
        [h.peak_x],
        [h.peak],
        linestyle="none",
        marker="o",
        markersize=5,
        markerfacecolor="none",
        markeredgecolor="#b00000",
        label=f"peak {h.peak_abs:.4g} {h.unit}",
    )
    ax1.set_ylabel(h.ylabel)
    ax1.set_title(h.title, loc="left")
    for i, (lab, f) in enumerate(h.wheel_force.items()):
        xw, fw = decimate(h.wheel_x[lab], to_kn(f), nb)
        ax2.plot(xw, fw, label=lab, color=SERIES[i][0], linestyle=SERIES[i][1], linewidth=0.7)
    ax2.axhline(to_kn(h.static_wheel_load), color="0.3", linestyle=":", linewidth=0.8, label="static wheel load P₀")
    ax2.set_ylabel("wheel-rail force [kN]")
    for i, (lab, z) in enumerate(h.girder_disp.items()):
        xg, zg = decimate(h.x, to_mm(z), nb)
        ax3.plot(
            xg, zg, label=lab, color=SERIES[i % len(SERIES)][0], linestyle=SERIES[i % len(SERIES)][1], linewidth=0.7
        )
    ax3.set_ylabel("mid-span disp. [mm], down")
    ax3.set_xlabel(h.xlabel)
    for ax in (ax1, ax2, ax3):
        ax.set_xlim(h.x[0], h.x[-1])
    for ax in (ax1, ax2, ax3):
        _legend_at(fig, ax)
    return svg_text(fig)


def transition_wheel_forces(h: dict) -> str:
    """Wheel-rail forces of one car along the line across the track sections (the abutment transitions).

    Parameters
    ----------
    h : dict
        From :func:`settlecheck.report.transition.trace_figure_data`: ``x_wheel`` [m] and ``wheel_kN`` [kN] per
        wheel, ``p0_kN``, ``zone`` [m], ``boundaries`` [(x [m], stack before, stack after)], ``supports_x`` [m].
    """
    fig, axes = panel_grid(2, 1, 1.7)
    nb = _buckets()
    lo = min(b[0] for b in h["boundaries"]) - 40.0
    hi = max(b[0] for b in h["boundaries"]) + 40.0
    spans = [(lo, hi)]
    if len(h["boundaries"]) > 1:  # one panel per transition: before and after each boundary
        spans = [(b[0] - 30.0, b[0] + 30.0) for b in h["boundaries"][:2]]
    for ax, (a, b) in zip(axes[:, 0], spans + spans[:1] * (2 - len(spans))):
        ax.axvspan(h["zone"][0], h["zone"][1], label="evaluation zone", **ZONE_STYLE)
        for s in h["supports_x"]:
            ax.axvline(s, color="0.7", linewidth=0.4, zorder=0.5)
        for i, (lab, f) in enumerate(h["wheel_kN"].items()):
            x = h["x_wheel"][lab]
            m = (x >= a) & (x <= b)
            xw, fw = decimate(x[m], f[m], nb)
            ax.plot(xw, fw, label=lab, color=SERIES[i][0], linestyle=SERIES[i][1], linewidth=0.7)
        ax.axhline(h["p0_kN"], color="0.3", linestyle=":", linewidth=0.8, label="static wheel load P₀")
        for xb, before, after in h["boundaries"]:
            if a <= xb <= b:
                ax.axvline(xb, color="#b00000", linewidth=0.9, linestyle="--", label="section boundary")
                ax.annotate(
                    f"{before} | {after}",
                    (xb, 1.0),
                    xycoords=("data", "axes fraction"),
                    fontsize=6,
                    ha="center",
                    va="bottom",
                )
        ax.set_xlim(a, b)
        ax.set_ylabel("wheel-rail force [kN]")
        ax.set_xlabel("wheel position along the line [m]")
        _legend_at(fig, ax)
    return svg_text(fig)


def _legend_at(fig: Figure, ax):
    """Legend of one panel in the right margin, level with the panel."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    with matplotlib.rc_context(_RC):
        x = 1 - (LEGEND_IN - 0.08) / WIDTH_IN
        fig.legend(handles, labels, loc="upper left", bbox_to_anchor=(x, ax.get_position().y1), frameon=False)


@styled
def time_histories(res, title: str) -> str:
    """Car-body accelerations of the first car, wheel forces and girder mid-span displacements of a run
    against time (``settlecheck simulate``)."""
    fig, axes = panel_grid(3, 1, 1.55)
    ax1, ax2, ax3 = axes[:, 0]
    nb = _buckets()
    for i, (k, lab) in enumerate(((1, "car 1, over front bogie"), (2, "car 1, over rear bogie"), (0, "car 1, centre"))):
        td, ad = decimate(res.t, res.carbody_acc[:, 0, k], nb)
        ax1.plot(td, ad, label=lab, color=SERIES[i][0], linestyle=SERIES[i][1], linewidth=0.7)
    ax1.set_ylabel("car-body acc. [m/s²]")
    ax1.set_title(title, loc="left")
    for i, (w, lab) in enumerate(((0, "wheel 1"), (-1, "last wheel"))):
        td, fd = decimate(res.t, to_kn(res.wheel_force[:, w]), nb)
        ax2.plot(td, fd, label=lab, color=SERIES[i][0], linestyle=SERIES[i][1], linewidth=0.6)
    ax2.axhline(to_kn(res.static_load[0]), color="0.3", linestyle=":", label="P₀ (wheel 1)")
    ax2.set_ylabel("wheel-rail force [kN]")
    for g in range(res.girder_disp.shape[1]):
        td, zd = decimate(res.t, to_mm(res.girder_disp[:, g]), nb)
        ax3.plot(
            td,
            zd,
            linewidth=0.6,
            label=f"girder {g + 1}",
            color=SERIES[g % len(SERIES)][0],
            linestyle=SERIES[g % len(SERIES)][1],
        )
    ax3.set_ylabel("mid-span disp. [mm]")
    ax3.set_xlabel("time [s]")
    for ax in (ax1, ax2, ax3):
        _legend_at(fig, ax)
    return svg_text(fig)


@styled
def tornado(base_mm: float, bars: list[tuple[str, float | None]], title: str, range_top_mm: float) -> str:
    """Tornado chart of the governing case: one bar per variant, d*(variant) - d*(base) [mm], sorted by
    magnitude (largest on top), each labelled with the variant's d*.

    Parameters
    ----------
    base_mm : float
        Base d* [mm].
    bars : list of (str, float or None)
        Variant name and its d* [mm]; None = not reached within the range (drawn to the range top, hatched).
    title : str
        Panel title.
    range_top_mm : float
        Top of the searched settlement range [mm].
    """
    rows = [(name, (range_top_mm if d is None else d) - base_mm, d) for name, d in bars]
    rows.sort(key=lambda r: abs(r[1]))
    fig, axes = panel_grid(1, 1, max(0.9, 0.28 * len(rows) + 0.3), legend="none", bottom_in=0.5)
    fig.subplots_adjust(left=2.3 / WIDTH_IN, right=1 - 0.9 / WIDTH_IN)
    ax = axes[0, 0]
    y = np.arange(len(rows))
    for i, (_name, delta, d) in enumerate(rows):
        lower = delta < 0
        ax.barh(
            i,
            delta,
            height=0.6,
            color="0.35" if lower else "white",
            edgecolor="black",
            linewidth=0.6,
            hatch="///" if d is None else None,
        )
        text = "> range" if d is None else f"{d:.1f} mm ({delta:+.1f})"
        ax.annotate(
            text,
            (delta, i),
            xytext=(-3 if lower else 3, 0),
            textcoords="offset points",
            ha="right" if lower else "left",
            va="center",
            fontsize=6.5,
        )
    ax.axvline(0.0, color="black", linewidth=0.9)
    ax.set_yticks(y, [r[0] for r in rows])
    lim = max([abs(r[1]) for r in rows] + [1.0]) * 2.2
    ax.set_xlim(-lim, lim)
    ax.set_xlabel(f"d*(variant) − d*(base) [mm]   (base d* = {base_mm:.2f} mm; dark: lower threshold)")
    ax.set_title(title, loc="left")
    ax.grid(True, axis="x")
    ax.grid(False, axis="y")
    return svg_text(fig)


@styled
def critical_vs_speed(panels: list[dict], range_top_mm: float) -> str:
    """Critical settlement against speed, one panel per train, one line style and marker per girder line;
    speeds where no rule is reached are drawn as an upward arrow at the range top.

    Parameters
    ----------
    panels : list of dict
        ``title`` and ``lines``: girder line -> (speeds [km/h], d* [mm] or None).
    range_top_mm : float
        Top of the searched settlement range [mm].
    """
    ncols = 2 if len(panels) > 1 else 1
    nrows = -(-len(panels) // ncols)
    fig, axes = panel_grid(nrows, ncols, 1.7)
    labelled = None
    for ax, p in zip(axes.flat, panels):
        for i, (line, (v, d)) in enumerate(p["lines"].items()):
            v = np.asarray(v, dtype=float)
            dd = np.array([np.nan if x is None else x for x in d], dtype=float)
            ax.plot(v, dd, label=f"line {line}", **series_style(i))
            top = v[np.isnan(dd)]
            if top.size:
                ax.plot(
                    top,
                    np.full(top.size, range_top_mm),
                    linestyle="none",
                    marker=10,  # caret up: not reached within the range
                    markersize=7,
                    color=SERIES[i % len(SERIES)][0],
                    label=f"{line}: > range",
                )
        ax.axhline(range_top_mm, color="0.5", linewidth=0.6, linestyle=":")
        ax.set_ylim(0, range_top_mm * 1.12)
        ax.set_title(p["title"], loc="left")
        ax.set_xlabel("speed [km/h]")
        ax.set_ylabel("critical settlement d* [mm]")
        if labelled is None or len(ax.get_legend_handles_labels()[0]) > len(labelled.get_legend_handles_labels()[0]):
            labelled = ax
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    if labelled is not None:
        _legend(fig, labelled)
    return svg_text(fig)


@styled
def admissible_region(points: list[tuple[float, float, bool]], title: str = "", cap: tuple | None = None) -> str:
    """SVG of the admissible region: the polygon through the origin and the rays' critical points [mm], and
    ``cap`` = (d_z [mm], rule) the static settlement limit as its own line (None: none)."""
    fig = Figure(figsize=(WIDTH_IN, 3.2))
    ax = fig.add_axes((0.09, 0.14, 0.45, 0.78))
    y = [0.0] + [p[0] for p in points] + [0.0]
    z = [0.0] + [p[1] for p in points] + [0.0]
    ax.fill(y, z, color="#c8d8ec", alpha=0.8, label="admissible (every evaluated rule holds)")
    ax.plot(y[1:-1], z[1:-1], color=SERIES[1][0], linestyle=SERIES[1][1], label="boundary (critical points)")
    hit = [p for p in points if p[2]]
    miss = [p for p in points if not p[2]]
    if hit:
        ax.plot([p[0] for p in hit], [p[1] for p in hit], "o", color=SERIES[0][0], label="critical point of a ray")
    if miss:
        ax.plot(
            [p[0] for p in miss], [p[1] for p in miss], "o", mfc="white", color=SERIES[2][0],
            label="not reached (end of the range)",
        )  # fmt: skip
    for p in points:
        ax.plot([0, p[0]], [0, p[1]], color="#888888", linewidth=0.5, linestyle=":")
    if cap is not None:
        ax.axhline(cap[0], color=SERIES[2][0], linewidth=1.0, linestyle="-.", label=f"static limit {cap[1]}")
    ax.set_xlabel("lateral displacement of the bearings d_y [mm]")
    ax.set_ylabel("settlement d_z [mm]")
    top_y, top_z = (max([p[i] for p in points] + [1e-3]) for i in (0, 1))
    ax.set_xlim(-0.04 * top_y, 1.12 * top_y)  # margins: no critical point on the frame
    top_z = max(top_z, cap[0] if cap is not None else 0.0)
    ax.set_ylim(-0.04 * top_z, 1.12 * top_z)
    ax.grid(True)
    if title:
        ax.set_title(title)
    ax.legend(loc="upper left", bbox_to_anchor=(1.03, 1.0), frameon=False)
    return svg_text(fig)
