"""Hertz normal contact of two elastic bodies of the same material, from the curvature sums.

Johnson, K.L. (1985), *Contact Mechanics*, Cambridge University Press, section 4.2 (exact solution by the
complete elliptic integrals). With A, B the relative curvature sums in the rolling (x) and lateral (y)
directions [1/m], A' = min(A, B), B' = max(A, B) and e the eccentricity of the contact ellipse:

* B'/A' = [E(e)/(1 - e^2) - K(e)] / [K(e) - E(e)] fixes e;
* c0 = [3 (1 - nu^2) N / (2 E_Y (A + B))]^(1/3); semi-axes m c0 (along the smaller curvature sum) and
  n c0, with m^3 = 2 (1 + B'/A') (K - E) / (pi e^2), n = m sqrt(1 - e^2);
* approach delta = G8 [(3 (1 - nu^2) N / (2 E_Y))^2 (A + B)]^(1/3), G8 = 2 K / (pi m); hence
  N = (delta / G)^(3/2) with the Hertz constant G = G8 [(3 (1 - nu^2) / (2 E_Y))^2 (A + B)]^(1/3).

On a wheel: A = cos(delta_w) / (2 r) (the rail is straight along x; delta_w the contact-normal angle to the
wheel radius), B = (kappa_wheel + kappa_rail) / 2 with the signed lateral profile curvatures of
:mod:`settlecheck.contact.geometry`. Units: curvatures [1/m], forces [N], lengths [m], moduli [Pa]; the spatial
model's use of it is described in docs/spatial.md, "Coupled spatial model".

References
----------
Johnson, K. L. (1985). *Contact Mechanics*. Cambridge University Press, Cambridge, section 4.2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from settlecheck.errors import InputError

YOUNGS_MODULUS = 2.06e11
"""Young's modulus of wheel and rail steel for the contact [Pa] (Zhai, Vehicle-Track Coupled Dynamics, 2020)."""
POISSON = 0.3
"""Poisson's ratio of wheel and rail steel for Hertz, the shear modulus and Kalker's coefficients [-]."""


@dataclass(frozen=True)
class HertzPatch:
    """Contact ellipse of one wheel.

    Attributes
    ----------
    a, b : float
        Semi-axes in the rolling and lateral direction [m] (0 without contact).
    approach : float
        Normal approach delta [m].
    hertz_constant : float
        G of N = (delta / G)^(3/2) [m/N^(2/3)].
    m, n, g8 : float
        Hertz coefficients [-].
    """

    a: float
    b: float
    approach: float
    hertz_constant: float
    m: float
    n: float
    g8: float


def hertz_coefficients(ratio: float) -> tuple[float, float, float, float]:
    """Hertz coefficients m, n, G8 and eccentricity squared e^2 for a curvature ratio B'/A' >= 1 [-]."""
    if not ratio >= 1.0:
        raise InputError("<contact>", "curvature ratio", f"value {ratio!r} must be >= 1 (B'/A')")
    if ratio - 1.0 < 1e-12:
        return 1.0, 1.0, 1.0, 0.0

    def f(e2):
        k, e = ellipk(e2), ellipe(e2)
        return (e / (1 - e2) - k) / (k - e) - ratio

    lo = 1e-8  # below, the ratio of differences of K and E loses its digits (1 + 3 e^2 / 4 + ...)
    if f(lo) >= 0.0:
        return 1.0, 1.0, 1.0, 0.0
    e2 = brentq(f, lo, 1 - 1e-15, xtol=1e-15, rtol=1e-14, maxiter=200)
    k, e = ellipk(e2), ellipe(e2)
    m = (2 * (1 + ratio) * (k - e) / (math.pi * e2)) ** (1 / 3)
    n = m * math.sqrt(1 - e2)
    return m, n, 2 * k / (math.pi * m), e2


def hertz_patch(
    curv_a: float, curv_b: float, normal_force: float, youngs: float = YOUNGS_MODULUS, poisson: float = POISSON
) -> HertzPatch:
    """Contact ellipse, approach and Hertz constant from the curvature sums.

    Parameters
    ----------
    curv_a, curv_b : float
        Relative curvature sums A (rolling direction) and B (lateral) [1/m], both > 0.
    normal_force : float
        Normal force N [N]; N <= 0 is loss of contact (zero patch).
    youngs, poisson : float
        E_Y [Pa] and nu [-] of both bodies.
    """
    if not (curv_a > 0 and curv_b > 0):
        raise InputError(
            "<contact>", "curvature sums", f"A = {curv_a:g}, B = {curv_b:g} 1/m; both must be > 0 (non-conformal)"
        )
    lo, hi = min(curv_a, curv_b), max(curv_a, curv_b)
    m, n, g8, _e2 = hertz_coefficients(hi / lo)
    s = curv_a + curv_b
    k = 3 * (1 - poisson**2) / (2 * youngs)
    g = g8 * (k * k * s) ** (1 / 3)
    if normal_force <= 0:
        return HertzPatch(0.0, 0.0, 0.0, g, m, n, g8)
    c0 = (k * normal_force / s) ** (1 / 3)
    major, minor = m * c0, n * c0
    # the larger semi-axis lies along the direction of the smaller curvature sum
    a, b = (major, minor) if curv_a <= curv_b else (minor, major)
    return HertzPatch(a, b, g * normal_force ** (2 / 3), g, m, n, g8)


def wheel_curvature_sums(radius: float, wheel_slope: float, kappa_wheel, kappa_rail):
    """Curvature sums A, B [1/m] at a wheel contact.

    Parameters
    ----------
    radius : float or ndarray
        Rolling radius at the contact [m].
    wheel_slope : float or ndarray
        Profile slope dz/du of the wheel at the contact [-] (normal tilt to the wheel radius).
    kappa_wheel, kappa_rail : float or ndarray
        Signed lateral curvatures (convex towards the other body positive) [1/m].
    """
    a = np.cos(np.arctan(wheel_slope)) / (2 * np.asarray(radius))
    b = 0.5 * (np.asarray(kappa_wheel) + np.asarray(kappa_rail))
    return a, b


def normal_force(approach, hertz_constant):
    """Hertz force N = (delta / G)^(3/2) for delta > 0, else 0 (loss of contact) [N]."""
    d = np.maximum(np.asarray(approach, float), 0.0)
    return (d / hertz_constant) ** 1.5


@dataclass(frozen=True)
class HertzTable:
    """Hertz constants and unit-load semi-axes of both wheels against the wheelset lateral shift.

    The patch of a wheel at shift y under normal force N is a = a1(y) N^(1/3), b = b1(y) N^(1/3) and the
    approach delta = G(y) N^(2/3), so a time-stepping kernel interpolates these columns once per step.

    Attributes
    ----------
    y : ndarray
        Wheelset lateral shift [m] (as the contact table).
    g_left, g_right : ndarray
        Hertz constants G [m/N^(2/3)].
    a1_left, b1_left, a1_right, b1_right : ndarray
        Semi-axes along / across the rolling direction at N = 1 N [m/N^(1/3)].
    """

    y: np.ndarray
    g_left: np.ndarray
    g_right: np.ndarray
    a1_left: np.ndarray
    b1_left: np.ndarray
    a1_right: np.ndarray
    b1_right: np.ndarray


def hertz_table(table, youngs: float = YOUNGS_MODULUS, poisson: float = POISSON) -> HertzTable:
    """Tabulate the Hertz contact of both wheels of a :class:`settlecheck.contact.geometry.ContactTable`.

    Curvature sums from the table: A = cos(atan(dz/du)) / (2 r) with the wheel profile slope at the contact
    (contact angle minus / plus the roll), B = (kappa_wheel + kappa_rail) / 2 with the signed curvatures.
    """
    out = {}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        delta = getattr(table, f"delta_{side}")
        slope = np.tan(delta - sign * table.roll)
        a_sum, b_sum = wheel_curvature_sums(
            getattr(table, f"r_{side}"),
            slope,
            getattr(table, f"curvature_wheel_{side}"),
            getattr(table, f"curvature_rail_{side}"),
        )
        g, a1, b1 = (np.empty(len(table.y)) for _ in range(3))
        for i in range(len(table.y)):
            p = hertz_patch(float(a_sum[i]), float(b_sum[i]), 1.0, youngs, poisson)
            g[i], a1[i], b1[i] = p.hertz_constant, p.a, p.b
        out[side] = (g, a1, b1)
    return HertzTable(
        table.y, out["left"][0], out["right"][0], out["left"][1], out["left"][2], out["right"][1], out["right"][2]
    )
