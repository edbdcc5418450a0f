"""Rigid wheel–rail contact geometry of a wheelset on straight track, tabulated against its lateral shift.

Frame (this module only): x along the track, **y lateral positive to the left**, z **upwards**; the left
rail is at +y. The wheelset (zero yaw) is shifted by y to the left and rolled by phi (positive: left wheel
up, a right-hand rotation about x). For each shift the roll and the height of the wheelset centre are found
so that both wheels touch their rails at exactly one point each (single-point contact at the minimum of
the vertical gap, rigid bodies), the classic geometric contact problem of Wickens (Fundamentals of Rail
Vehicle Dynamics, Swets & Zeitlinger, 2003, ch. 2) and Shabana, Zaazaa & Sugiyama (Railroad Vehicle
Dynamics: A Computational Approach, CRC Press, 2008, ch. 4).

Signs: rolling radius difference Delta r = r_L - r_R (positive for a shift to the left on a coned tread);
contact angles delta_L, delta_R are positive for a tread that falls towards the field side (the normal
force pushes the wheel towards the track centre); curvatures are **signed**, positive for a surface that is
convex towards the other body (a concave flange root gives a negative wheel curvature).

The rails carry a cant (inward inclination) and are placed by the track gauge measured a given depth
below the running surface, the wheels by the spacing of their nominal rolling circles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from settlecheck.contact.profiles import Profile
from settlecheck.errors import InputError
from settlecheck.units import to_mm

CANT_1_40 = math.atan(1 / 40)
"""Rail cant 1:40 [rad]."""

FLANGE_ANGLE = math.radians(30.0)
"""Contact angle above which a contact is flagged as a flange contact [rad] (the S1002 tread stays below
about 10 deg and its flange flank is at about 70 deg, so the threshold only separates the two regions)."""


@dataclass(frozen=True)
class ContactTable:
    """Contact geometry against the wheelset lateral shift (arrays of the shape of ``y``).

    Attributes
    ----------
    y : ndarray
        Wheelset lateral shift, positive to the left [m].
    r_left, r_right : ndarray
        Rolling radii [m].
    delta_left, delta_right : ndarray
        Contact angles [rad].
    roll : ndarray
        Wheelset roll angle, positive left wheel up [rad].
    centre_height : ndarray
        Height of the wheelset centre relative to the centred position [m].
    u_wheel_left, u_wheel_right : ndarray
        Contact position on each wheel from its nominal rolling circle, positive towards the flange [m].
    u_rail_left, u_rail_right : ndarray
        Contact position on each rail head from its centre line, positive towards the gauge side [m].
    y_contact_left, y_contact_right : ndarray
        Lateral track coordinate of each contact point [m].
    curvature_wheel_left, curvature_wheel_right, curvature_rail_left, curvature_rail_right : ndarray
        Signed lateral profile curvatures at the contact (positive convex towards the other body) [1/m].
    flange_left, flange_right : ndarray of bool
        Contact angle above :data:`FLANGE_ANGLE`: flange contact, beyond the flange clearance.
    nominal_radius, rolling_circle_spacing, gauge, gauge_depth, cant : float
        The inputs [m, m, m, m, rad].
    wheel, rail : str
        Profile ids.
    """

    y: np.ndarray
    r_left: np.ndarray
    r_right: np.ndarray
    delta_left: np.ndarray
    delta_right: np.ndarray
    roll: np.ndarray
    centre_height: np.ndarray
    u_wheel_left: np.ndarray
    u_wheel_right: np.ndarray
    u_rail_left: np.ndarray
    u_rail_right: np.ndarray
    y_contact_left: np.ndarray
    y_contact_right: np.ndarray
    curvature_wheel_left: np.ndarray
    curvature_wheel_right: np.ndarray
    curvature_rail_left: np.ndarray
    curvature_rail_right: np.ndarray
    flange_left: np.ndarray
    flange_right: np.ndarray
    nominal_radius: float
    rolling_circle_spacing: float
    gauge: float
    gauge_depth: float
    cant: float
    wheel: str
    rail: str

    @property
    def delta_r(self) -> np.ndarray:
        """Rolling radius difference r_L - r_R [m]."""
        return self.r_left - self.r_right

    def flange_clearance(self) -> float:
        """Smallest |y| with a flange contact on either wheel [m] (inf if none in the table)."""
        f = self.flange_left | self.flange_right
        return float(np.min(np.abs(self.y[f]))) if f.any() else math.inf

    def interp(self, name: str, y):
        """Linear interpolation of table column ``name`` at shifts ``y`` [m]."""
        return np.interp(y, self.y, getattr(self, name))


def _rail_surface(rail: Profile, side: int, gauge: float, gauge_depth: float, cant: float):
    """Canted rail head of one side in the track frame: sorted (Y, Z, u_rail, depth'') arrays.

    side = +1 left (at +y), -1 right. The rail is rotated about its crown by the cant towards the track
    centre, then shifted so that its gauge face at ``gauge_depth`` below the highest point is at side*gauge/2.
    """
    u = rail.u
    y0 = -side * u  # gauge side (u > 0) towards the track centre
    z0 = -rail.z
    c = side * cant  # left rail: rotate +c (gauge side down); right rail: -c
    y1 = y0 * math.cos(c) - z0 * math.sin(c)
    z1 = y0 * math.sin(c) + z0 * math.cos(c)
    top = z1.max()
    gauge_side = (u > 0) & (z1 >= top - gauge_depth)
    if not gauge_side.any():
        raise InputError(
            "<contact>", "gauge_depth", f"rail {rail.id!r} has no gauge face {to_mm(gauge_depth):g} mm deep"
        )
    y_face = y1[gauge_side].min() if side > 0 else y1[gauge_side].max()
    y1 = y1 + (side * gauge / 2 - y_face)
    order = np.argsort(y1)
    return y1[order], z1[order], u[order]


def _wheel_points(wheel: Profile, side: int, y: float, roll: float, r0: float, b0: float, u: np.ndarray):
    """Track-frame (Y, Z) of wheel points ``u`` of one side, wheelset centre at (y, 0)."""
    eta = side * (b0 - u)
    r = r0 + np.interp(u, wheel.u, wheel.z)
    cr, sr = math.cos(roll), math.sin(roll)
    return y + eta * cr + r * sr, eta * sr - r * cr


def _min_gap(wheel, rail_s, side, y, roll, r0, b0, u):
    yw, zw = _wheel_points(wheel, side, y, roll, r0, b0, u)
    yr, zr, _ = rail_s
    inside = (yw > yr[0]) & (yw < yr[-1])
    g = np.where(inside, zw - np.interp(yw, yr, zr), np.inf)
    k = int(np.argmin(g))
    # parabolic refinement of the minimum in u
    if 0 < k < len(u) - 1 and np.isfinite(g[k - 1]) and np.isfinite(g[k + 1]):
        den = g[k - 1] - 2 * g[k] + g[k + 1]
        s = 0.5 * (g[k - 1] - g[k + 1]) / den if den > 0 else 0.0
        s = min(max(s, -1.0), 1.0)
        h = u[k + 1] - u[k]
        gmin = g[k] - 0.25 * (g[k - 1] - g[k + 1]) * s
        return gmin, u[k] + s * h
    return g[k], u[k]


def contact_table(
    wheel: Profile,
    rail: Profile,
    *,
    nominal_radius: float,
    rolling_circle_spacing: float = 1.493,
    gauge: float = 1.435,
    gauge_depth: float = 0.016,
    cant: float = CANT_1_40,
    y_max: float = 0.012,
    dy: float = 1e-4,
    wheel_step: float = 2e-5,
) -> ContactTable:
    """Tabulate the contact geometry of a symmetric wheelset (same wheel profile both sides).

    Parameters
    ----------
    wheel, rail : Profile
        Wheel tread and (un-canted) rail head.
    nominal_radius : float
        Nominal rolling radius r0 [m].
    rolling_circle_spacing : float
        Distance between the nominal rolling circles 2 b0 [m] (1.493 m for a 1353 mm back-to-back and
        rolling circles 70 mm from the wheel back; 1.500 m for 1360 mm).
    gauge : float
        Track gauge [m].
    gauge_depth : float
        Depth below the running surface at which the gauge is measured [m] (16 mm in Chinese practice,
        14 mm in EN 13848-1).
    cant : float
        Rail inclination [rad].
    y_max, dy : float
        Table range -y_max .. y_max and step [m].
    wheel_step : float
        Sampling step of the wheel profile in the gap search [m].
    """
    if wheel.kind != "wheel" or rail.kind != "rail":
        raise InputError("<contact>", "profiles", f"need a wheel and a rail profile, got {wheel.kind!r}, {rail.kind!r}")
    r0, b0 = nominal_radius, rolling_circle_spacing / 2
    u_tip = wheel.u[int(np.argmax(wheel.z))]
    u = np.arange(wheel.u[0], u_tip, wheel_step)
    rails = {s: _rail_surface(rail, s, gauge, gauge_depth, cant) for s in (1, -1)}
    n = int(round(y_max / dy))
    ys = np.arange(-n, n + 1) * dy
    out = {
        k: np.empty(len(ys))
        for k in ("rl", "rr", "dl", "dr", "phi", "hc", "ul", "ur", "url", "urr", "yl", "yr", "kwl", "kwr", "krl", "krr")
    }
    for i, y in enumerate(ys):

        def f(phi, y=y):
            return (
                _min_gap(wheel, rails[1], 1, y, phi, r0, b0, u)[0]
                - _min_gap(wheel, rails[-1], -1, y, phi, r0, b0, u)[0]
            )

        phi = brentq(f, -0.05, 0.05, xtol=1e-12)
        for side, tag in ((1, "l"), (-1, "r")):
            g, uc = _min_gap(wheel, rails[side], side, y, phi, r0, b0, u)
            z, dz, d2z = wheel.at(uc)
            yc, _zc = _wheel_points(wheel, side, y, phi, r0, b0, np.array([uc]))
            yr, _zr, ur = rails[side]
            urc = float(np.interp(yc[0], yr, ur))
            _, rdz, rd2z = rail.at(urc)
            out["r" + tag][i] = r0 + z
            out["d" + tag][i] = math.atan(dz) + side * phi
            out["u" + tag][i] = uc
            out["ur" + tag][i] = urc
            out["y" + tag][i] = yc[0]
            out["kw" + tag][i] = -d2z / (1 + dz * dz) ** 1.5
            out["kr" + tag][i] = rd2z / (1 + rdz * rdz) ** 1.5
            if side == 1:
                out["hc"][i] = -g
        out["phi"][i] = phi
    h0 = out["hc"][n]
    return ContactTable(
        ys,
        out["rl"],
        out["rr"],
        out["dl"],
        out["dr"],
        out["phi"],
        out["hc"] - h0,
        out["ul"],
        out["ur"],
        out["url"],
        out["urr"],
        out["yl"],
        out["yr"],
        out["kwl"],
        out["kwr"],
        out["krl"],
        out["krr"],
        out["dl"] > FLANGE_ANGLE,
        out["dr"] > FLANGE_ANGLE,
        r0,
        rolling_circle_spacing,
        gauge,
        gauge_depth,
        cant,
        wheel.id,
        rail.id,
    )


def equivalent_conicity(table: ContactTable, amplitude: float, n: int = 720) -> float:
    """Equivalent conicity tan(gamma_e) [-] by harmonic linearisation of Delta r(y).

    The least-squares fit of Delta r = c + 2 tan(gamma_e) y over one period of y = amplitude sin(theta)
    (the describing function of Delta r): tan(gamma_e) = 1/(2 pi yhat) * integral Delta r(yhat sin t) sin t dt.
    For a pure cone it returns the cone's tan(gamma) at every amplitude.

    Parameters
    ----------
    amplitude : float
        Lateral amplitude yhat [m], within the table range.
    n : int
        Number of points over the period [-].
    """
    if not 0 < amplitude <= table.y[-1]:
        raise InputError("<contact>", "amplitude", f"value {amplitude:g} m outside (0, {table.y[-1]:g}] m")
    t = (np.arange(n) + 0.5) * (2 * math.pi / n)
    dr = np.interp(amplitude * np.sin(t), table.y, table.delta_r)
    return float(np.sum(dr * np.sin(t)) * (2 * math.pi / n) / (2 * math.pi * amplitude))


def kinematic_wavelength(y, delta_r, amplitude: float, r0_b0: float) -> float:
    """Wavelength of the free kinematic oscillation of a wheelset with a rolling-radius difference function [m].

    Klingel's motion d2y/dx2 = -Delta r(y) / (2 r0 b0) (rolling without slip) integrated from its upper
    turning point. The turning points y1 < y2 are found as in EN 15302 (Annex B, integration of the
    nonlinear differential equation): y2 - y1 = 2 amplitude and the first integral
    integral_{y1}^{y2} Delta r dy = 0, so an offset Delta r (unequal wheel radii) moves the oscillation to
    the zero of Delta r. For a cone of slope lambda: 2 pi sqrt(r0 b0 / lambda).

    Parameters
    ----------
    y, delta_r : ndarray
        Lateral shift [m] (increasing) and Delta r = r_L - r_R [m].
    amplitude : float
        Half the peak-to-peak lateral motion [m].
    r0_b0 : float
        Product of the nominal radius and the half contact distance [m^2].
    """
    y = np.asarray(y, float)
    dr = np.asarray(delta_r, float)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (dr[1:] + dr[:-1]) * np.diff(y))])

    def first_integral(y2):
        return np.interp(y2, y, s) - np.interp(y2 - 2 * amplitude, y, s)

    lo, hi = y[0] + 2 * amplitude, y[-1]
    if not lo < hi or first_integral(lo) * first_integral(hi) > 0:
        raise InputError(
            "<contact>", "amplitude", f"no kinematic oscillation of amplitude {amplitude:g} m in the table"
        )
    y2 = brentq(first_integral, lo, hi, xtol=1e-12)

    def rhs(_x, st):
        return [st[1], -np.interp(st[0], y, dr) / (2 * r0_b0)]

    def max_event(_x, st):
        return st[1]

    max_event.direction = -1
    max_event.terminal = True
    # start just past the maximum (y' slightly negative), so that the first event is the next maximum
    acc = rhs(0.0, [y2, 0.0])[1]
    h = 1e-3
    if acc >= 0:
        raise InputError("<contact>", "amplitude", f"no kinematic oscillation at amplitude {amplitude:g} m")
    sol = solve_ivp(
        rhs, (h, 2000.0), [y2 + 0.5 * acc * h * h, acc * h], events=max_event, rtol=1e-9, atol=1e-12, max_step=0.5
    )
    if len(sol.t_events[0]) < 1:
        raise InputError("<contact>", "amplitude", f"no kinematic oscillation at amplitude {amplitude:g} m")
    return float(sol.t_events[0][0])


def kinematic_conicity(y, delta_r, amplitude: float) -> float:
    """Equivalent conicity tan(gamma_e) = r0 b0 (2 pi / L)^2 from the kinematic wavelength L [-] (EN 15302,
    Annex B); independent of r0 b0."""
    r0_b0 = 0.3
    lam = kinematic_wavelength(y, delta_r, amplitude, r0_b0)
    return r0_b0 * (2 * math.pi / lam) ** 2


def klingel_wavelength(table: ContactTable, amplitude: float) -> float:
    """Kinematic (Klingel) wavelength of the tabulated wheelset [m], see :func:`kinematic_wavelength`."""
    r0_b0 = table.nominal_radius * table.rolling_circle_spacing / 2
    return kinematic_wavelength(table.y, table.delta_r, amplitude, r0_b0)


def klingel_conicity(table: ContactTable, amplitude: float) -> float:
    """Equivalent conicity from the Klingel wavelength of the table [-], see :func:`kinematic_conicity`."""
    return kinematic_conicity(table.y, table.delta_r, amplitude)
