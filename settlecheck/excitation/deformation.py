"""Support deformation vector -> static deformation of both rails, vertical and lateral (docs/pier-deformation.md).

The closed form of :mod:`settlecheck.excitation.mapping` (rail on discrete springs over the rigid girder chain)
applied three times, because the problem is linear and both rails have the same structure:

* the vertical deformation of each rail from its own support settlements, s +- cross / 2 (eq. D2): the settlement
  under the left rail is s + cross / 2, under the right rail s - cross / 2;
* the lateral deformation of each rail (E I_z on the lateral pads k_y) from the lateral displacement of the
  bearings, which moves each laterally rigid girder rigidly in plan (eq. D3), the same for both rails.

The result is the per-rail excitation of the spatial model (:func:`settlecheck.excitation.rails.rail_excitation`):
columns z_left, z_right (positive down) and y_left, y_right (positive left) [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.excitation.mapping import RailDomain, rail_deformation_closed_form
from settlecheck.model.geometry import LineGeometry

RAIL_CENTRE_SPACING = 1.5099
"""Lateral distance between the centre lines of the two rails [m] (CHN60 on 1435 mm gauge: the distance of the
rails' torsion centres, ``RealTrackAlignment.S_val`` of the open VTCM_simulation model; gauge 1.435 m + head width
0.073 m = 1.508 m agrees). A tilt theta about the track axis moves the rails vertically by -+ theta * spacing / 2."""


@dataclass(frozen=True)
class SupportDeformation:
    """The deformation of every support of a line (arrays of n_girders + 1) [m].

    Attributes
    ----------
    vertical : ndarray
        Settlement, the mean of the two rails' (positive down) [m].
    lateral : ndarray
        Lateral displacement of the bearings (positive to the left) [m].
    cross : ndarray
        Settlement under the left rail minus that under the right rail [m] (:func:`cross_from_tilt`).
    """

    vertical: np.ndarray
    lateral: np.ndarray
    cross: np.ndarray


def cross_from_tilt(tilt, spacing: float = RAIL_CENTRE_SPACING) -> np.ndarray:
    """Cross settlement (left minus right rail) of a rotation about the track axis [m] (eq. D1).

    Parameters
    ----------
    tilt : array_like
        Rotation [rad], right-handed about x forward: positive lifts the left rail (z down, so the left rail's
        settlement is -tilt * spacing / 2).
    spacing : float
        Rail centre spacing [m].
    """
    return -np.asarray(tilt, dtype=float) * spacing


def rail_deformations(
    dom: RailDomain,
    geom: LineGeometry,
    deformation: SupportDeformation,
    k_vertical,
    ei_vertical: float,
    k_lateral: float,
    ei_lateral: float,
    x: np.ndarray,
) -> np.ndarray:
    """Static deformation of both rails (n, 4): z_left, z_right, y_left, y_right [m] on ``x`` [m].

    Parameters
    ----------
    dom : RailDomain
        Rail domain of the closed form (the rail seats).
    deformation : SupportDeformation
        Support deformation [m].
    k_vertical : float or ndarray
        Vertical (series) stiffness per rail seat [N/m].
    ei_vertical, ei_lateral : float
        Rail bending stiffness in vertical (E I_y) and lateral (E I_z) bending [N m^2].
    k_lateral : float
        Lateral pad stiffness per rail seat [N/m].
    """
    x = np.asarray(x, dtype=float)
    out = np.zeros((len(x), 4))
    s, c, y = (np.asarray(a, dtype=float) for a in (deformation.vertical, deformation.cross, deformation.lateral))
    if np.any(s) or np.any(c):
        out[:, 0] = rail_deformation_closed_form(dom, geom, s + 0.5 * c, k_vertical, ei_vertical, x)
        out[:, 1] = rail_deformation_closed_form(dom, geom, s - 0.5 * c, k_vertical, ei_vertical, x)
    if np.any(y):
        out[:, 2] = rail_deformation_closed_form(dom, geom, y, k_lateral, ei_lateral, x)
        out[:, 3] = out[:, 2]
    return out


def cross_level(rails: np.ndarray) -> np.ndarray:
    """Cross level z_left - z_right of per-rail deformations (n, 4) [m] (positive: the left rail lower)."""
    r = np.asarray(rails)
    return r[:, 0] - r[:, 1]
