"""Settlement of the track bed on the embankments next to the abutments (docs/embankment.md).

x is the line's chainage from the left end of the first girder [m]; the approach abutment is at x = 0, the exit
abutment at the end of the last girder. w is positive downward. The bed on the bridge is the deck: the
embankment's settlement acts on the rail seats off the bridge only, the abutment does not settle with it.

A parametric shape is given by its amplitude e (the settlement far from the abutment) and its length L: with r
the distance from the abutment face, ``linear`` u(r) = min(r / L, 1), ``cosine``
u(r) = (1 - cos(pi min(r / L, 1))) / 2; the settlement is e u(r). A measured profile (CSV ``x_m,z_mm``) gives
the settlement off the bridge, held at its end values beyond the surveyed stretch; its amplitude is its largest
|settlement| and the critical search scales it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from settlecheck.errors import InputError
from settlecheck.excitation.irregularity import read_profile_csv

SLOPE_STEP = 0.05
"""Sampling step of a parametric shape for the static indices [m]; the slopes are analytical at the samples."""


@dataclass(frozen=True)
class BedShape:
    """The unit settlement shape of the embankment bed (largest |settlement| 1) and its design amplitude.

    Attributes
    ----------
    kind : str
        ``linear``, ``cosine`` or ``csv``.
    sides : tuple of str
        Embankments that settle (``approach``, ``exit``).
    design : float
        Design amplitude e_d [m] (the CSV's largest |settlement|).
    length : float or None
        Ramp length L of a parametric shape [m].
    x_csv, u_csv : ndarray or None
        Measured chainage [m] and unit settlement [-] of a CSV profile (off-bridge points only).
    """

    kind: str
    sides: tuple[str, ...]
    design: float
    length: float | None = None
    x_csv: np.ndarray | None = None
    u_csv: np.ndarray | None = None


def bed_shape(spec, base_dir, line_end: float) -> BedShape:
    """The :class:`BedShape` of an ``[track.embankment]`` spec on a line whose last girder ends at ``line_end``.

    Raises
    ------
    InputError
        From the CSV reader (naming the file and line); or a CSV without a point off the bridge or with no
        settlement (naming the file).
    """
    sides = ("approach", "exit") if spec.side in (None, "both") else (spec.side,)
    if spec.shape != "csv":
        return BedShape(spec.shape, sides, spec.settlement, spec.length)
    path = base_dir / spec.path
    x, z = read_profile_csv(path)
    off = (x < 0.0) | (x > line_end)
    peak = float(np.max(np.abs(z[off]), initial=0.0))
    if peak == 0.0:
        raise InputError(
            str(path),
            "z_mm",
            f"no settlement off the bridge (x < 0 or x > {line_end:g} m); allowed: a profile of the embankment bed",
        )
    return BedShape("csv", ("approach", "exit"), peak, None, x[off], z[off] / peak)


def ramp(r: np.ndarray, kind: str, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit ramp u(r) [-] and its slope du/dr [1/m] at distances ``r`` >= 0 from the abutment face [m]."""
    q = np.clip(np.asarray(r, dtype=float) / length, 0.0, 1.0)
    inside = (r > 0.0) & (r < length)
    if kind == "linear":
        return q, np.where(inside, 1.0 / length, 0.0)
    return 0.5 * (1.0 - np.cos(math.pi * q)), np.where(inside, 0.5 * math.pi / length * np.sin(math.pi * q), 0.0)


def bed_settlement(shape: BedShape, x: np.ndarray, line_end: float) -> np.ndarray:
    """Unit settlement of the track bed at chainage ``x`` [m] (0 on the bridge, 0 <= x <= line_end) [-]."""
    x = np.asarray(x, dtype=float)
    out = np.zeros_like(x)
    if shape.kind == "csv":
        off = (x < 0.0) | (x > line_end)
        out[off] = np.interp(x[off], shape.x_csv, shape.u_csv)
        return out
    if "approach" in shape.sides:
        m = x < 0.0
        out[m] = ramp(-x[m], shape.kind, shape.length)[0]
    if "exit" in shape.sides:
        m = x > line_end
        out[m] = ramp(x[m] - line_end, shape.kind, shape.length)[0]
    return out


@dataclass(frozen=True)
class BedSamples:
    """Samples of the unit bed settlement of one embankment for the static transition indices.

    Attributes
    ----------
    side : str
        ``approach`` (abutment at x = 0, support 0) or ``exit`` (abutment at the line end, the last support).
    x : ndarray
        Chainage of the samples [m].
    u : ndarray
        Unit settlement at ``x`` [-].
    slope : ndarray
        dw/dx of the unit settlement, w downward [1/m] (for a CSV: the chord slopes between neighbouring
        points, at their midpoints).
    """

    side: str
    x: np.ndarray
    u: np.ndarray
    slope: np.ndarray


def bed_samples(shape: BedShape, line_end: float) -> list[BedSamples]:
    """The samples of every settling embankment (one :class:`BedSamples` per side)."""
    out = []
    for side in ("approach", "exit"):
        if shape.kind == "csv":
            m = shape.x_csv < 0.0 if side == "approach" else shape.x_csv > line_end
            x, u = shape.x_csv[m], shape.u_csv[m]
            if len(x) == 0:
                continue
            slope = np.diff(u) / np.diff(x) if len(x) > 1 else np.zeros(0)
            out.append(BedSamples(side, x, u, slope))
            continue
        if side not in shape.sides:
            continue
        r = np.arange(0.0, shape.length + SLOPE_STEP / 2, SLOPE_STEP)
        u = ramp(r, shape.kind, shape.length)[0]
        du = ramp(np.clip(r, SLOPE_STEP / 2, shape.length - SLOPE_STEP / 2), shape.kind, shape.length)[1]
        x = -r if side == "approach" else line_end + r
        out.append(BedSamples(side, x, u, -du if side == "approach" else du))
    return out
