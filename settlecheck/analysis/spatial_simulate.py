"""Simulation driver of the spatial model: assembles a run, calls :func:`settlecheck._kernels.spatial.spatial_kernel`,
unpacks the outputs into a :class:`SpatialResult` (docs/spatial.md, 'Coupled spatial model').

The rails, the moving window, the Newmark factors and the girders are those of the vertical model
(:mod:`settlecheck.analysis.simulate`), once per bending direction; the result carries the vertical channels of
:class:`settlecheck.analysis.simulate.SimulationResult` per wheel (left and right wheels as separate wheels), so every
vertical index and rule applies unchanged, plus the lateral channels.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from settlecheck._kernels import STATUS_OK, slp_vectorize
from settlecheck._kernels.spatial import N_EXCITATION, spatial_kernel
from settlecheck.analysis.simulate import (
    Numerics,
    SimulationResult,
    check_stability,
    lane_chunks,
    rail_factor,
    raise_diverged,
)
from settlecheck.model.coupled import Structure, TrackModel, window_layout
from settlecheck.model.kernel_records import Excitation, Rail, SpatialRails
from settlecheck.model.spatial_coupled import (
    ContactArrays,
    SpatialTrain,
    lane_stack,
    spatial_kernel_inputs,
    static_state,
)

__all__ = ["SPATIAL_LANE_COUNTS", "LateralTrack", "SpatialResult", "run_spatial", "run_spatial_lanes"]

SPATIAL_LANE_COUNTS = (1, 2, 4)
"""Lane counts the spatial kernel is compiled for (a group is split and padded to them). Four lanes, not the
vertical kernel's eight: a spatial run carries four rail lanes (two rails, two bending directions), and at eight
runs the sixteen rail lanes of each rail array (190 kB per array) no longer stay in the cache; per lane-run the
8-lane call took 1.4-1.6 times the 4-lane one (docs/performance.md, 'Spatial lanes')."""


@dataclass(frozen=True)
class LateralTrack:
    """Lateral bending data of one rail on its fasteners.

    Attributes
    ----------
    ei : float
        E I_z [N m^2].
    k_p, c_p : float
        Lateral pad stiffness [N/m] and damping [N s/m] per rail seat.
    """

    ei: float
    k_p: float
    c_p: float


@dataclass(frozen=True)
class SpatialResult(SimulationResult):
    """Time histories of one spatial run (decimated, block-averaged), SI units.

    The vertical channels are those of :class:`SimulationResult` with **every wheel** (left and right of each
    wheelset, left first) as a wheel of its own: ``wheel_force`` is the vertical wheel-rail force Q per wheel
    in track axes [N]. Additional channels:

    Attributes
    ----------
    wheel_lateral_force : ndarray (n_out, n_wheels)
        Lateral force Y of each wheel on its rail in track axes, positive to the left [N].
    carbody_lat_acc : ndarray (n_out, n_cars, 3)
        Car-body lateral acceleration at the CG height at the centre and over the front and rear bogie centre
        [m/s^2] (positive to the left).
    wheelset_shift : ndarray (n_out, n_wheelsets)
        Wheelset lateral position relative to the track centre line [m].
    flange_clearance : float
        Lateral shift at which flange contact starts [m].
    """

    wheel_lateral_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    carbody_lat_acc: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    wheelset_shift: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    flange_clearance: float = float("inf")


def run_spatial(
    train: SpatialTrain,
    contact: ContactArrays,
    track: TrackModel,
    lateral: LateralTrack,
    structure: Structure,
    profile_x0: float,
    profile_dx: float,
    excitation: np.ndarray,
    speed: float,
    x_lead0: float,
    duration: float,
    numerics: Numerics = Numerics(),
    label: str = "",
) -> SpatialResult:
    """Run the coupled spatial model.

    Parameters
    ----------
    train : SpatialTrain
    contact : ContactArrays
    track : TrackModel
        Vertical rail and fastener data of one rail (both rails are equal).
    lateral : LateralTrack
        Lateral bending data of one rail.
    structure : Structure
        Fastener grid and girder modes (per rail, as the vertical model).
    profile_x0, profile_dx : float
        First point and spacing of the excitation grid [m].
    excitation : ndarray (n_x, 4)
        Vertical left, vertical right (positive down), lateral left, lateral right (positive left) rail
        excitation [m] (docs/spatial.md, 'Excitation').
    speed, x_lead0, duration : float
        [m/s], leading-wheelset position at t = 0 [m], simulated time [s].
    numerics : Numerics
    label : str
        Case name for error messages.

    Raises
    ------
    NumericalError
        On divergence or an unstable configuration.
    """
    args = (train, contact, track, lateral, structure, profile_x0, profile_dx)
    return run_spatial_lanes(*args, [excitation], speed, x_lead0, duration, numerics, [label])[0]


def run_spatial_lanes(
    train: SpatialTrain,
    contact: ContactArrays,
    track: TrackModel,
    lateral: LateralTrack,
    structure: Structure,
    profile_x0: float,
    profile_dx: float,
    excitations: Sequence[np.ndarray],
    speed: float,
    x_lead0: float,
    duration: float,
    numerics: Numerics = Numerics(),
    labels: Sequence[str] | None = None,
) -> list[SpatialResult]:
    """Run the coupled spatial model for several excitations at once (lanes of one kernel call: runs that share
    train, speed, line and numerics); same parameters as :func:`run_spatial` but a sequence of excitations
    (each (n_x, 4) on the grid ``profile_x0``, ``profile_dx`` [m]: vertical left, vertical right, lateral left,
    lateral right [m]) and of labels. Every result equals that of :func:`run_spatial` with its excitation (to
    rounding, tested to 1e-12 relative).

    Raises
    ------
    NumericalError
        On divergence (naming the run's label) or an unstable configuration.
    """
    if not excitations:
        return []
    labels = list(labels) if labels is not None else [""] * len(excitations)
    if len(labels) != len(excitations):
        raise ValueError("one label per excitation")
    if any(np.shape(e) != np.shape(excitations[0]) or np.ndim(e) != 2 or np.shape(e)[1] != 4 for e in excitations):
        raise ValueError("every excitation must be an (n_x, 4) array on the same grid")
    # the vertical model's stability limits, with the spatial wheelsets and the profile Hertz constants
    n_w = train.static_load.size
    g_min = float(np.min(contact.table[:, [5, 11]]))  # the Hertz constants of both sides
    probe = SimpleNamespace(
        static_load=train.static_load,
        hertz_g=np.full(n_w, g_min),
        mass=train.mass,
        wheel_dof=train.ws_dof + 1,
    )
    check_stability(numerics, track, probe)
    lf = track.spacing
    try:
        lay = window_layout(train, lf, structure, numerics, speed, x_lead0, duration)
    except ValueError as exc:
        from settlecheck.errors import NumericalError

        raise NumericalError(f"{labels[0]}: {exc}") from None
    epb, dt, gam, bet = numerics.elements_per_bay, numerics.dt, numerics.rail_gamma, numerics.rail_beta
    win_z, factor_z = rail_factor(
        track.ei, track.mass_per_length, track.k_p, track.c_p, lf, epb, lay.n_bays, dt, gam, bet
    )
    win_y, factor_y = rail_factor(
        lateral.ei, track.mass_per_length, lateral.k_p, lateral.c_p, lf, epb, lay.n_bays, dt, gam, bet
    )
    rails = SpatialRails(
        vertical=Rail(factor_z, epb, win_z.element_length, lf, track.k_p, track.c_p, gam, bet),
        lateral=Rail(factor_y, epb, win_y.element_length, lf, lateral.k_p, lateral.c_p, gam, bet),
    )
    grid_x = profile_x0 + profile_dx * np.arange(np.shape(excitations[0])[0])
    results: list[SpatialResult] = []
    for first, n_lanes in lane_chunks(len(excitations), SPATIAL_LANE_COUNTS):
        idx = [min(first + k, len(excitations) - 1) for k in range(n_lanes)]  # padded lanes repeat the last run
        exc = [np.ascontiguousarray(excitations[i], dtype=float) for i in idx]
        starts = [static_state(train, contact, win_z, win_y, lay.x0, x_lead0, e, grid_x) for e in exc]
        kexc = Excitation(lane_stack([e.ravel() for e in exc], N_EXCITATION), float(profile_x0), float(profile_dx))
        records = spatial_kernel_inputs(train, contact, rails, structure, lay, numerics, (speed, x_lead0), kexc, starts)
        fail = np.zeros(3, dtype=np.int64)
        with slp_vectorize(n_lanes):  # the rail lanes of the rail helpers, as in the vertical driver
            status = spatial_kernel((0,) * n_lanes, *records, fail)
        if status != STATUS_OK:
            raise_diverged(status, fail, numerics, labels[idx[int(fail[2])]])
        for k in range(min(n_lanes, len(excitations) - first)):
            results.append(
                _lane_result(train, contact, lay, numerics, (speed, x_lead0), records[-1], k, labels[first + k])
            )
    return results


def _lane_result(train, contact, lay, numerics, motion, outputs, k, label) -> SpatialResult:
    """The :class:`SpatialResult` of lane ``k`` of the kernel's outputs (``motion`` = (speed [m/s], leading
    wheelset at t = 0 [m]))."""
    speed, x_lead0 = motion
    dt = numerics.dt
    n_out, n_ws = lay.n_out, train.ws_dof.size
    t = (np.arange(n_out) * lay.dec + 0.5 * (lay.dec + 1)) * dt
    arm = train.bogie_arm[None, :]
    zc, th = outputs.carbody[:, :, 0, k], outputs.carbody[:, :, 1, k]
    yc, yaw = outputs.carbody_lateral[:, :, 0, k], outputs.carbody_lateral[:, :, 2, k]
    forces = outputs.wheel_forces[..., k].reshape(n_out, n_ws * 2, 2)
    return SpatialResult(
        t,
        x_lead0 + speed * t,
        np.stack([zc, zc + arm * th, zc - arm * th], axis=2),
        np.ascontiguousarray(outputs.bogie[..., k]),
        np.ascontiguousarray(forces[:, :, 0]),
        np.ascontiguousarray(outputs.girder[:, :, 0, k]),
        np.ascontiguousarray(outputs.girder[:, :, 1, k]),
        np.ascontiguousarray(outputs.rail[:, k]),
        train.static_load.copy(),
        train.wheel_offset.copy(),
        train.car_centre_offset.copy(),
        speed,
        label,
        wheel_lateral_force=np.ascontiguousarray(forces[:, :, 1]),
        carbody_lat_acc=np.stack([yc, yc + arm * yaw, yc - arm * yaw], axis=2),
        wheelset_shift=np.ascontiguousarray(outputs.wheelset_shift[..., k]),
        girder_modal_acc=np.ascontiguousarray(outputs.girder[:, :, 2:, k]),
        flange_clearance=contact.flange_clearance,
    )
