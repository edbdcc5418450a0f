"""Tangential wheel–rail contact: Kalker's linear theory, Shen–Hedrick–Elkins saturation and FASTSIM.

* Linear theory: Kalker, J.J. (1967), *On the rolling contact of two elastic bodies in the presence of dry
  friction*, PhD thesis, TH Delft; coefficients C11, C22, C23, C33 against the semi-axis ratio as tabulated
  in Kalker (1990), *Three-Dimensional Elastic Bodies in Rolling Contact*, Kluwer, for nu = 0.25 and 0.5
  (:data:`KALKER_TABLE`). Creep forces F_x = -G a b C11 xi_x, F_y = -G a b C22 xi_y - G (ab)^(3/2) C23 phi,
  spin moment M_z = G (ab)^(3/2) C23 xi_y - G (ab)^2 C33 phi, with G = E_Y / (2 (1 + nu)) and a the
  semi-axis along the rolling direction.
* Saturation: Shen, Z.Y., Hedrick, J.K. & Elkins, J.A. (1983), "A comparison of alternative creep force
  models for rail vehicle dynamic analysis", Proc. 8th IAVSD Symposium, Cambridge MA, pp. 591-605:
  F' = mu N (beta - beta^2/3 + beta^3/27) for beta = |F| / (mu N) <= 3, else mu N; both tangential forces
  are scaled by F'/|F|. The spin moment is scaled by the same factor here (as in Zhai's TTISIM family;
  an option).
* FASTSIM: Kalker, J.J. (1982), "A fast algorithm for the simplified theory of rolling contact", *Vehicle
  System Dynamics* 11(1):1-13, DOI 10.1080/00423118208968684, with the flexibilities L1 = 8a/(3 C11 G),
  L2 = 8a/(3 C22 G), L3 = pi a sqrt(a/b) / (4 C23 G) so that it reproduces the linear theory at small creep.

Units: forces [N], moments [N m], semi-axes [m], creepages [-], spin [1/m], G [Pa] (docs/spatial.md, "Coupled
spatial model").

References
----------
Kalker, J. J. (1967). *On the rolling contact of two elastic bodies in the presence of dry friction*. PhD thesis,
TH Delft.
Kalker, J. J. (1990). *Three-Dimensional Elastic Bodies in Rolling Contact*. Kluwer, Dordrecht.
Kalker, J. J. (1982). A fast algorithm for the simplified theory of rolling contact. *Vehicle System Dynamics*
11(1), 1-13.
Shen, Z. Y., Hedrick, J. K., Elkins, J. A. (1983). A comparison of alternative creep force models for rail vehicle
dynamic analysis. Proc. 8th IAVSD Symposium, Cambridge MA, 591-605.
"""

from __future__ import annotations

import math

import numpy as np

from settlecheck.contact.hertz import POISSON, YOUNGS_MODULUS
from settlecheck.errors import InputError

FRICTION = 0.3
"""Default wheel–rail friction coefficient mu [-] (a parameter; dry rail)."""

_G = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1])
# columns: C11 (nu=0.25, 0.5), C22 (0.25, 0.5), C23 (0.25, 0.5), C33 (0.25, 0.5); rows 1-10: a/b = 0.1..1,
# rows 11-19: b/a = 0.9..0.1 (Kalker 1990, table of the linear creep coefficients)
KALKER_TABLE = np.array(
    [
        [3.31, 4.85, 2.52, 2.53, 0.473, 0.731, 8.28, 11.7],
        [3.37, 4.81, 2.63, 2.66, 0.603, 0.809, 4.27, 5.66],
        [3.44, 4.80, 2.75, 2.81, 0.715, 0.889, 2.96, 3.72],
        [3.53, 4.82, 2.88, 2.98, 0.823, 0.977, 2.32, 2.77],
        [3.62, 4.83, 3.01, 3.14, 0.929, 1.07, 1.93, 2.22],
        [3.72, 4.91, 3.14, 3.31, 1.03, 1.18, 1.68, 1.86],
        [3.81, 4.97, 3.28, 3.48, 1.14, 1.29, 1.50, 1.60],
        [3.91, 5.05, 3.41, 3.65, 1.25, 1.40, 1.37, 1.42],
        [4.01, 5.12, 3.54, 3.82, 1.36, 1.51, 1.27, 1.27],
        [4.12, 5.20, 3.67, 3.98, 1.47, 1.63, 1.19, 1.16],
        [4.22, 5.30, 3.81, 4.16, 1.59, 1.77, 1.11, 1.06],
        [4.36, 5.42, 3.99, 4.39, 1.75, 1.94, 1.04, 0.954],
        [4.54, 5.58, 4.21, 4.67, 1.95, 2.18, 0.965, 0.852],
        [4.78, 5.80, 4.50, 5.04, 2.23, 2.50, 0.892, 0.751],
        [5.10, 6.11, 4.90, 5.56, 2.62, 2.96, 0.819, 0.650],
        [5.57, 6.57, 5.48, 6.31, 3.24, 3.70, 0.747, 0.549],
        [6.34, 7.34, 6.40, 7.51, 4.32, 5.01, 0.674, 0.446],
        [7.78, 8.82, 8.14, 9.79, 6.63, 7.89, 0.601, 0.341],
        [11.7, 12.9, 12.8, 16.0, 14.6, 18.0, 0.526, 0.228],
    ]
)
"""Kalker's linear creep coefficients C11, C22, C23, C33 [-] at nu = 0.25 and 0.5 (column pairs)."""

# abscissa: s = a/b on rows 0-9 (0.1..1), s = 2 - b/a on rows 10-18 (1.1..1.9): monotonic in a/b
_S = np.concatenate([_G[:10], 2 - _G[10:]])


def shear_modulus(youngs: float = YOUNGS_MODULUS, poisson: float = POISSON) -> float:
    """G = E_Y / (2 (1 + nu)) [Pa]."""
    return youngs / (2 * (1 + poisson))


def kalker_coefficients(a: float, b: float, poisson: float = POISSON) -> tuple[float, float, float, float, bool]:
    """Kalker's C11, C22, C23, C33 [-] for semi-axes a (rolling) and b (lateral) [m].

    Linear interpolation in nu between the 0.25 and 0.5 columns, then linearly in a/b (rows a/b <= 1) or b/a
    (rows b/a <= 1). Ratios beyond 0.1 are clamped to the table's last row and flagged.

    Returns
    -------
    c11, c22, c23, c33 : float
    clamped : bool
        True when the axis ratio lay outside the table (0.1 .. 10).
    """
    if not 0.25 <= poisson <= 0.5:
        raise InputError("<contact>", "poisson", f"value {poisson:g} outside the table range [0.25, 0.5]")
    if not (a > 0 and b > 0):
        raise InputError("<contact>", "semi-axes", f"a = {a:g}, b = {b:g} m; both must be > 0")
    s = a / b if a <= b else 2 - b / a
    clamped = not 0.1 <= s <= 1.9
    s = min(max(s, 0.1), 1.9)
    w = (poisson - 0.25) / 0.25
    cols = (1 - w) * KALKER_TABLE[:, 0::2] + w * KALKER_TABLE[:, 1::2]
    c = [float(np.interp(s, _S, cols[:, j])) for j in range(4)]
    return c[0], c[1], c[2], c[3], clamped


def kalker_linear(a, b, xi_x, xi_y, spin, *, youngs=YOUNGS_MODULUS, poisson=POISSON):
    """Kalker linear creep forces F_x, F_y [N] and spin moment M_z [N m].

    Parameters
    ----------
    a, b : float
        Semi-axes along and across the rolling direction [m].
    xi_x, xi_y : float
        Longitudinal and lateral creepage [-].
    spin : float
        Spin creepage phi [1/m].
    """
    c11, c22, c23, c33, _ = kalker_coefficients(a, b, poisson)
    g = shear_modulus(youngs, poisson)
    ab = a * b
    f11, f22, f23, f33 = g * ab * c11, g * ab * c22, g * ab**1.5 * c23, g * ab * ab * c33
    return -f11 * xi_x, -f22 * xi_y - f23 * spin, f23 * xi_y - f33 * spin


def she_saturation(fx, fy, mz, normal_force, friction=FRICTION, *, scale_spin=True):
    """Shen–Hedrick–Elkins saturation of linear creep forces.

    Parameters
    ----------
    fx, fy, mz : float
        Linear creep forces [N] and spin moment [N m].
    normal_force : float
        N [N]; N <= 0 gives zero forces.
    friction : float
        mu [-].
    scale_spin : bool
        Scale M_z by the same factor (default) or leave it linear.

    Returns
    -------
    fx, fy, mz : float
        Saturated values, |(F_x, F_y)| <= mu N.
    """
    f0 = math.hypot(fx, fy)
    if normal_force <= 0:
        return 0.0, 0.0, 0.0
    if f0 == 0.0:
        return 0.0, 0.0, mz
    limit = friction * normal_force
    beta = f0 / limit
    fs = limit * (beta - beta * beta / 3 + beta**3 / 27) if beta <= 3 else limit
    eps = fs / f0
    return fx * eps, fy * eps, mz * eps if scale_spin else mz


def fastsim(
    a,
    b,
    normal_force,
    xi_x,
    xi_y,
    spin,
    friction=FRICTION,
    *,
    nx=40,
    ny=40,
    youngs=YOUNGS_MODULUS,
    poisson=POISSON,
):
    """Kalker's FASTSIM on an elliptic patch: tangential forces F_x, F_y [N] and spin moment M_z [N m].

    The patch |x| <= a_y = a sqrt(1 - (y/b)^2) is cut into ``ny`` strips of equal width; on each strip the
    traction is integrated from the leading edge (x = a_y) over ``nx`` equal steps with the rigid slip of the
    creepages (xi_x - phi y, xi_y + phi x) / L and limited to mu p_z, with the parabolic pressure
    p_z = 2N/(pi a b) (1 - (x/a)^2 - (y/b)^2) of the simplified theory. Sign convention as in
    :func:`kalker_linear`.
    """
    if normal_force <= 0:
        return 0.0, 0.0, 0.0
    c11, c22, c23, _c33, _ = kalker_coefficients(a, b, poisson)
    g = shear_modulus(youngs, poisson)
    l1, l2 = 8 * a / (3 * c11 * g), 8 * a / (3 * c22 * g)
    l3 = math.pi * a * math.sqrt(a / b) / (4 * c23 * g)
    dy = 2 * b / ny
    y = -b + (np.arange(ny) + 0.5) * dy
    ay = a * np.sqrt(1 - (y / b) ** 2)
    dx = 2 * ay / nx
    p0 = 2 * normal_force / (math.pi * a * b)
    px = np.zeros(ny)
    py = np.zeros(ny)
    fx = fy = mz = 0.0
    da = dx * dy
    for i in range(nx):
        x_mid = ay - (i + 0.5) * dx
        x_new = ay - (i + 1) * dx
        # rigid-slip step from the leading edge, traction bounded by mu p_z
        qx = px - (xi_x / l1 - spin * y / l3) * dx
        qy = py - (xi_y / l2 + spin * x_mid / l3) * dx
        pmax = friction * p0 * np.maximum(1 - (x_new / a) ** 2 - (y / b) ** 2, 0.0)
        pa = np.hypot(qx, qy)
        scale = np.where(pa > pmax, pmax / np.where(pa > 0, pa, 1.0), 1.0)
        qx, qy = qx * scale, qy * scale
        # trapezoidal rule over the cell (exact for the linear traction of the adhesion zone)
        tx, ty = 0.5 * (px + qx), 0.5 * (py + qy)
        fx += float(np.sum(tx * da))
        fy += float(np.sum(ty * da))
        mz += float(np.sum((x_mid * ty - y * tx) * da))
        px, py = qx, qy
    return fx, fy, mz
