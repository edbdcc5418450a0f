"""Physical constants and unit conversions: the one place where they are defined.

Inside settlecheck every quantity is SI (m, s, N, kg). Display units (mm, km/h, kN, g) appear only at the
edges: in the project file (keys carry their unit, converted once by the schema), in the ``to_json``
methods of the result types and in printed or plotted output. Those edges use the helpers below instead
of bare ``* 3.6`` or ``* 1e3`` factors (``scripts/architecture_counts.py`` lists the candidates left; the
report's sections module still converts with bare factors while its computations move to the study).
"""

from __future__ import annotations

G_ACCEL = 9.81
"""Gravitational acceleration [m/s^2]. 9.81 is the value the basis study's 0.13 g car-body limit assumes
(Chen, Zhai, Cai et al., Sci China Tech Sci 58(2), 2015) and the value the vehicle data sheets use for the
static wheel loads."""

MM = 1e-3
"""One millimetre [m]."""
KMH = 1 / 3.6
"""One kilometre per hour [m/s]."""
KN = 1e3
"""One kilonewton [N]."""
MN_PER_M = 1e6
"""One meganewton per metre [N/m]."""
KNS_PER_M = 1e3
"""One kilonewton-second per metre [N s/m]."""


def to_mm(x_m):
    """Length [m] -> [mm]; None stays None (works on floats and numpy arrays)."""
    return None if x_m is None else x_m * 1e3


def from_mm(x_mm):
    """Length [mm] -> [m]; None stays None."""
    return None if x_mm is None else x_mm * 1e-3


def to_kmh(v_ms):
    """Speed [m/s] -> [km/h] (floats and numpy arrays)."""
    return v_ms * 3.6


def from_kmh(v_kmh):
    """Speed [km/h] -> [m/s]."""
    return v_kmh / 3.6


def kmh_key(v_ms: float) -> float:
    """Speed [m/s] -> [km/h] rounded to 1e-6 km/h: the speed as written to results.json and used as a key."""
    return round(float(v_ms) * 3.6, 6)


def to_kn(f_n):
    """Force [N] -> [kN]."""
    return f_n / 1e3


def to_g(a_ms2):
    """Acceleration [m/s^2] -> [g] (with :data:`G_ACCEL`)."""
    return a_ms2 / G_ACCEL


def to_ms(t_s):
    """Time [s] -> [ms]."""
    return t_s * 1e3


def to_km(x_m):
    """Length [m] -> [km] (chainages)."""
    return x_m / 1e3


def to_mn_per_m(k_n_per_m):
    """Stiffness [N/m] -> [MN/m] (also a bending stiffness [N m^2] -> [MN m^2])."""
    return k_n_per_m / 1e6


def to_kns_per_m(c_ns_per_m):
    """Damping [N s/m] -> [kN s/m]."""
    return c_ns_per_m / 1e3


MRAD = 1e-3
"""1 mrad in rad."""


def to_mrad(x_rad):
    """Angle [rad] -> [mrad] (divided by :data:`MRAD`)."""
    return x_rad / MRAD


PERMILLE = 1e-3
"""One per mille [-] (an angle [rad] or a slope in per mille)."""


def to_permille(x):
    """Ratio or small angle [-] or [rad] -> [per mille] (divided by :data:`PERMILLE`)."""
    return x / PERMILLE


def to_mm2(x_m2):
    """Area or PSD numerator [m^2] -> [mm^2] (a PSD [m^2/(1/m)] -> [mm^2/(1/m)])."""
    return x_m2 * 1e6


HOUR = 3600.0
"""One hour [s]."""


def to_hours(t_s):
    """Time [s] -> [h]."""
    return t_s / HOUR


def to_minutes(t_s):
    """Time [s] -> [min]."""
    return t_s / 60


def to_gn(x):
    """Bending stiffness [N m^2] -> [GN m^2]."""
    return x / 1e9


def to_tonne(m_kg):
    """Mass [kg] (or mass per length [kg/m]) -> [t] ([t/m])."""
    return m_kg / 1e3
