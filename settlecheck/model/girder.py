"""Simply supported girders by modal superposition, and the per-rail share of a girder.

Mode n of a girder with calculation span L: phi_n(xi) = sin(n pi xi / L) between the bearings (xi from
the left bearing); the overhangs beyond the bearings follow the end rotation, phi_n = phi_n'(0) xi
(left) and phi_n'(L) (xi - L) (right), so a sagging span lifts its overhangs. Modal mass m L / 2 (the
overhang mass, l_b1 / L ~ 2 % of the span, is neglected), omega_n = (n pi / L)^2 sqrt(EI / m).

The girder coupling is Eq. (G1) of docs/theory.md, "Girders"; L [m], EI [N m^2], m [kg/m], omega [rad/s].

References
----------
Fryba, L. (1999). *Vibration of Solids and Structures under Moving Loads*, 3rd ed. Thomas Telford, London.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.config.library import GirderData
from settlecheck.model.geometry import LineGeometry

PER_RAIL_SHARE = 0.5
"""The model runs one rail with half the vehicle, so it takes the share of the girder one rail loads:
one track's two rails load the girder, whose data describe the whole girder => EI/2 and m/2. This keeps
the static mid-span deflection of the per-rail model under the half train equal to that of the whole
girder under the whole train (tested)."""


@dataclass(frozen=True)
class GirderModes:
    """Modal data of every girder of a line, per rail.

    Attributes
    ----------
    modal_mass, modal_stiffness, modal_damping : ndarray, shape (n_girders, n_modes)
        [kg, N/m, N s/m] per rail.
    midspan_shape : ndarray, shape (n_girders, n_modes)
        phi_n at mid-span [-].
    frequencies : ndarray, shape (n_girders, n_modes)
        [Hz].
    """

    modal_mass: np.ndarray
    modal_stiffness: np.ndarray
    modal_damping: np.ndarray
    midspan_shape: np.ndarray
    frequencies: np.ndarray

    @property
    def n_modes(self) -> int:
        """Modes per girder (the maximum over the line) [-]."""
        return self.modal_mass.shape[1]


def per_rail(ei: float, mass_per_length: float) -> tuple[float, float]:
    """(EI, m) of the girder share carried by one rail [N m^2, kg/m]."""
    return PER_RAIL_SHARE * ei, PER_RAIL_SHARE * mass_per_length


def girder_modes(girders: tuple[GirderData, ...]) -> GirderModes:
    """Modal properties of every girder (per rail). Girders with fewer modes get inert padding modes."""
    n_modes = max(g.modes for g in girders)
    shape = (len(girders), n_modes)
    mm, kk, cc, mid, fr = (np.zeros(shape) for _ in range(5))
    for gi, g in enumerate(girders):
        ei, m = per_rail(g.bending_stiffness, g.mass_per_length)
        n = np.arange(1, g.modes + 1)
        omega = (n * np.pi / g.span) ** 2 * np.sqrt(ei / m)
        mm[gi, : g.modes] = m * g.span / 2
        kk[gi, : g.modes] = omega**2 * mm[gi, : g.modes]
        if g.rayleigh:  # C = alpha M + beta K: zeta_n = alpha / (2 omega_n) + beta omega_n / 2
            cc[gi, : g.modes] = g.rayleigh_alpha * mm[gi, : g.modes] + g.rayleigh_beta * kk[gi, : g.modes]
        else:
            cc[gi, : g.modes] = 2 * g.damping_ratio * omega * mm[gi, : g.modes]
        mid[gi, : g.modes] = np.sin(n * np.pi / 2)
        fr[gi, : g.modes] = omega / (2 * np.pi)
        mm[gi, g.modes :] = 1.0  # padding modes: unit mass, no stiffness, never loaded (shape 0)
    return GirderModes(mm, kk, cc, mid, fr)


def mode_shapes_at(
    geom: LineGeometry, girders: tuple[GirderData, ...], n_modes: int, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Girder index (-1 = ground) and mode-shape values (len(x), n_modes) at positions ``x`` [m]."""
    idx, xi_end = geom.girder_at(x)
    phi = np.zeros((len(x), n_modes))
    on = idx >= 0
    g = idx[on]
    span = geom.spans[g]
    xi = xi_end[on] - geom.offsets[g]  # from the left bearing
    nmax = np.array([girders[i].modes for i in g])
    for n in range(1, n_modes + 1):
        kn = n * np.pi / span
        val = np.where(xi < 0, kn * xi, np.where(xi > span, kn * np.cos(n * np.pi) * (xi - span), np.sin(kn * xi)))
        phi[on, n - 1] = np.where(n <= nmax, val, 0.0)
    return idx, phi
