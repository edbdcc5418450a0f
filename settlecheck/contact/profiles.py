"""Wheel and rail profiles sampled from their geometric definitions.

A :class:`Profile` is a smooth, single-valued curve z(u) (a cubic spline through the defining points,
or the exact arcs of a rail drawing) in the coordinates of :class:`settlecheck.config.spatial_data.ProfileData`:

* wheel: u [m] from the nominal rolling circle, positive towards the flange; z [m] the radius increase
  over the nominal rolling radius (r = r0 + z);
* rail: u [m] from the head centre line, positive towards the gauge side; z [m] the depth below the
  crown, before the cant is applied.

Rail heads built from arcs follow the drawing construction of tangent circular arcs R1, R2, R3 and a
side straight of slope 1:20 used for the 60E1 (UIC60) rail of EN 13674-1 (construction as published in
the GENSYS manual, "Creation of a rail profile from a drawing", gensys.se/doc_html/kpf/create_UIC60.html).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from settlecheck.config import library
from settlecheck.config.spatial_data import ProfileData
from settlecheck.errors import InputError
from settlecheck.units import to_mm


@dataclass(frozen=True)
class Profile:
    """A sampled profile curve with exact first and second derivatives.

    Attributes
    ----------
    id, name : str
        Library id and name.
    kind : {"wheel", "rail"}
    u : ndarray
        Lateral coordinate, increasing [m].
    z : ndarray
        Profile value at ``u`` [m] (see the module docstring).
    dz, d2z : ndarray
        First [-] and second [1/m] derivative dz/du, d2z/du2 at ``u``.
    rolling_circle_from_back : float
        Wheel back to nominal rolling circle [m] (wheels only).
    """

    id: str
    name: str
    kind: str
    u: np.ndarray
    z: np.ndarray
    dz: np.ndarray
    d2z: np.ndarray
    rolling_circle_from_back: float = 0.070

    def at(self, u):
        """Interpolate z, dz/du, d2z/du2 at ``u`` [m] (linear between the dense samples)."""
        return np.interp(u, self.u, self.z), np.interp(u, self.u, self.dz), np.interp(u, self.u, self.d2z)


def cone(slope: float, half_width: float = 0.060, step: float = 2e-5, *, id: str = "cone", name: str = "") -> Profile:
    """A pure conical wheel tread, r = r0 + slope u (no flange).

    Parameters
    ----------
    slope : float
        tan(gamma), the cone's conicity [-].
    half_width : float
        Extent either side of the rolling circle [m].
    step : float
        Sampling step [m].
    """
    u = np.arange(-half_width, half_width + step / 2, step)
    return Profile(id, name or f"cone 1:{1 / slope:g}", "wheel", u, slope * u, np.full_like(u, slope), np.zeros_like(u))


def arc_rail_head(
    radii, breakpoint_widths, side_slope: float = 0.05, side_depth: float = 0.040, step: float = 2e-5, *, id="", name=""
) -> Profile:
    """A symmetric rail head of tangent circular arcs and a side straight.

    Parameters
    ----------
    radii : sequence of float
        Arc radii from the crown outwards, e.g. (0.300, 0.080, 0.013) [m].
    breakpoint_widths : sequence of float
        Full head widths at which each arc ends [m]; the last arc ends where the side straight starts.
    side_slope : float
        Lateral run per unit depth of the head side (1:20 gives 0.05) [-].
    side_depth : float
        Depth over which the side straight is kept [m].
    step : float
        Sampling step in u [m].

    Returns
    -------
    Profile
        u from -w to +w (w = half width at the end of the side straight), z the depth below the crown.
    """
    # arc centres (xc, zc) with z measured downwards from the crown; arc i spans [x_{i-1}, x_i]
    centres, ends = [], []
    xc, zc = 0.0, radii[0]
    prev_r, phi = radii[0], 0.0
    for i, (r, width) in enumerate(zip(radii, breakpoint_widths, strict=True)):
        if i > 0:
            # tangent to the previous arc at its end angle phi
            xc, zc = xc + (prev_r - r) * math.sin(phi), zc - (prev_r - r) * math.cos(phi)
        x_end = width / 2
        if not -r <= x_end - xc <= r:
            raise InputError(
                "<profile>", "breakpoint_widths_mm", f"width {to_mm(width):g} mm unreachable by arc R{to_mm(r):g}"
            )
        phi = math.asin((x_end - xc) / r)
        centres.append((xc, zc, r))
        ends.append(x_end)
        prev_r = r
    x_s = ends[-1]
    z_s = zc - prev_r * math.cos(phi)
    x_max = x_s + side_slope * side_depth
    x = np.arange(0.0, x_max + step / 2, step)
    z = np.empty_like(x)
    dz = np.empty_like(x)
    d2z = np.empty_like(x)
    lo = 0.0
    for (xc, zc, r), hi in zip(centres, ends, strict=True):
        m = (x >= lo) & (x <= hi)
        s = np.sqrt(r * r - (x[m] - xc) ** 2)
        z[m] = zc - s
        dz[m] = (x[m] - xc) / s
        d2z[m] = r * r / s**3
        lo = hi
    m = x > x_s
    if side_slope > 0:
        z[m] = z_s + (x[m] - x_s) / side_slope
        dz[m] = 1 / side_slope
    else:  # vertical side: not single valued, stop at the arc end
        z, dz, d2z, x = z[~m], dz[~m], d2z[~m], x[~m]
    d2z[m] = 0.0
    u = np.concatenate([-x[:0:-1], x])
    return Profile(
        id,
        name,
        "rail",
        u,
        np.concatenate([z[:0:-1], z]),
        np.concatenate([-dz[:0:-1], dz]),
        np.concatenate([d2z[:0:-1], d2z]),
    )


def from_points(u, z, kind: str, step: float = 2e-5, *, id="", name="", rolling_circle_from_back=0.070) -> Profile:
    """A profile through cited points: a cubic spline (not-a-knot) resampled at ``step``.

    Parameters
    ----------
    u, z : array_like
        Defining points [m]; sorted by u here, duplicates removed.
    """
    u = np.asarray(u, float)
    z = np.asarray(z, float)
    order = np.argsort(u)
    u, z = u[order], z[order]
    keep = np.concatenate([[True], np.diff(u) > 1e-9])
    sp = CubicSpline(u[keep], z[keep])
    uu = np.arange(u[0], u[-1], step)
    return Profile(id, name, kind, uu, sp(uu), sp(uu, 1), sp(uu, 2), rolling_circle_from_back)


def profile(data_or_id: ProfileData | str) -> Profile:
    """Build the :class:`Profile` of a library profile (id or loaded :class:`ProfileData`)."""
    d = library.load("profiles", data_or_id) if isinstance(data_or_id, str) else data_or_id
    if d.definition == "same_as":
        base = profile(d.same_as)
        return Profile(d.id, d.name, base.kind, base.u, base.z, base.dz, base.d2z, base.rolling_circle_from_back)
    if d.definition == "cone":
        return cone(d.cone_slope, d.cone_half_width, id=d.id, name=d.name)
    if d.definition == "arcs":
        return arc_rail_head(d.radii, d.breakpoints, d.side_slope, d.side_depth, id=d.id, name=d.name)
    return from_points(
        d.points_u, d.points_z, d.kind, id=d.id, name=d.name, rolling_circle_from_back=d.rolling_circle_from_back
    )
