"""Simulation driver: assembles a run with :mod:`settlecheck.model.coupled`, calls the kernel, unpacks.

The Python layer validates, allocates and unpacks; the time loop is entirely in
:func:`settlecheck._kernels.vertical.simulate_kernel`. :func:`run_lanes` advances several runs that differ
only in their excitation together (lanes, docs/theory.md, 'Time integration'); :func:`run` is one lane.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from settlecheck.analysis.explicit_stability import (
    describe,
    describe_vehicle,
    unstable_girder_mode,
    unstable_vehicle_mode,
)
from settlecheck.errors import NumericalError
from settlecheck.model import rail as railmod
from settlecheck.model.coupled import (
    Numerics,
    Structure,
    SupportStacks,
    TrackModel,
    effective_rail_matrix,
    kernel_inputs,
    one_layer_supports,
    response_columns,
    static_rail,
    static_supports,
    static_vehicle,
    window_layout,
)
from settlecheck.model.kernel_records import Excitation, RailFactor
from settlecheck.model.vehicle import VehicleModel

__all__ = ["Numerics", "SimulationResult", "Structure", "TrackModel", "check_stability", "run", "run_lanes"]

CONTACT_STABILITY_LIMIT = 1.0
"""Largest accepted dt sqrt(k_H / m_w) [-]: the wheelsets are integrated explicitly (Zhai) on the Hertz
spring linearised at P0; the contact itself is implicit in the rail (see :func:`check_stability`)."""

TRAPEZOIDAL_DT_LIMIT = 2e-4
"""Largest accepted time step [s] with a rail Newmark gamma below :data:`DISSIPATIVE_GAMMA`. The trapezoidal
rule has no numerical damping, and the front end of the moving window (its free end, where bays enter) then
grows unstable: on the 8-car benchmark (10 x 32 m, CRH380A) it diverged at 2.5e-4 s (2 elements per bay,
350 km/h; a 191 kN wheel-force spike at 300 km/h) and at 5e-4 s (1 element per bay, 350 km/h); stable
at 2e-4 s on both meshes, 250-350 km/h (tests/validation/test_time_step_convergence.py)."""
DISSIPATIVE_GAMMA = 0.505
"""Rail Newmark gamma from which the scheme damps the window-front mode enough for larger steps [-]."""
DISSIPATIVE_DT_LIMIT = 5e-4
"""Largest accepted time step [s] with gamma >= :data:`DISSIPATIVE_GAMMA` and beta = (gamma + 1/2)^2 / 4:
measured stable up to 5e-4 s on both meshes at 250-350 km/h; not tested beyond."""

SUPPORT_COUPLING_LIMIT = 1.0
"""Largest accepted dt sqrt(k_pad / m) [-] for the lightest support mass m under the rail pad k_pad: the
support masses are implicit in their own layers, the pad couples them to the rail partitioned (rail at its
first-order predictor; docs/theory.md, 'Support stacks'). 0.36 for the 125.5 kg half sleeper on a 65 MN/m pad
at 5e-4 s."""

LANE_COUNTS = (1, 4, 8)
"""Lane counts the kernel is compiled for; a call with other counts is split and padded to these."""


@dataclass(frozen=True)
class SimulationResult:
    """Time histories of one run (decimated, block-averaged), SI units.

    Attributes
    ----------
    t : ndarray (n_out,)
        Time [s] (block centres).
    x_lead : ndarray (n_out,)
        Leading-wheel position [m].
    carbody_acc : ndarray (n_out, n_cars, 3)
        Car-body floor vertical acceleration [m/s^2] at the centre, over the front and the rear bogie
        centre (positive downward).
    bogie_acc : ndarray (n_out, n_cars, 2)
        Bogie-frame bounce acceleration [m/s^2].
    wheel_force : ndarray (n_out, n_wheels)
        Wheel-rail contact force P [N].
    girder_disp, girder_acc : ndarray (n_out, n_girders)
        Girder mid-span displacement [m] and acceleration [m/s^2] (per-rail model = whole girder).
    rail_disp : ndarray (n_out,)
        Rail displacement under the leading wheel [m].
    static_load : ndarray (n_wheels,)
        P0 per wheel [N].
    wheel_offset, car_centre_offset : ndarray
        Positions behind the leading wheel [m].
    speed : float
        [m/s].
    girder_modal_acc : ndarray (n_out, n_girders, n_modes) or None
        Modal accelerations q''_n of every girder [m/s^2 per unit mode shape]: the deck acceleration anywhere on
        a girder is sum_n phi_n(x) q''_n (:func:`settlecheck.analysis.deck.deck_acceleration_along`).
    """

    t: np.ndarray
    x_lead: np.ndarray
    carbody_acc: np.ndarray
    bogie_acc: np.ndarray
    wheel_force: np.ndarray
    girder_disp: np.ndarray
    girder_acc: np.ndarray
    rail_disp: np.ndarray
    static_load: np.ndarray
    wheel_offset: np.ndarray
    car_centre_offset: np.ndarray
    speed: float
    label: str = ""
    girder_modal_acc: np.ndarray | None = None

    def wheel_x(self) -> np.ndarray:
        """Wheel positions (n_out, n_wheels) [m]."""
        return self.x_lead[:, None] - self.wheel_offset[None, :]

    def car_x(self) -> np.ndarray:
        """Car-centre positions (n_out, n_cars) [m]."""
        return self.x_lead[:, None] - self.car_centre_offset[None, :]


def check_stability(numerics: Numerics, track: TrackModel, veh: VehicleModel) -> None:
    """Refuse configurations known to diverge (docs/theory.md, 'Time integration').

    * elements per bay must be 1, 2 or 4;
    * the rail Newmark scheme must be unconditionally stable for the linear rail: gamma >= 1/2 and
      beta >= (gamma + 1/2)^2 / 4;
    * the moving window: dt <= :data:`TRAPEZOIDAL_DT_LIMIT` for gamma < :data:`DISSIPATIVE_GAMMA`, else
      dt <= :data:`DISSIPATIVE_DT_LIMIT` (measured limits, see there);
    * the wheelsets are explicit (Zhai), so the Hertz spring linearised at the largest P0 on the lightest wheel
      must satisfy dt sqrt(k_H / m_w) <= :data:`CONTACT_STABILITY_LIMIT` (0.12 for a 950 kg wheelset at
      1e-4 s). The contact itself is implicit in the rail, so the rail mass does not limit dt.
    """
    if numerics.elements_per_bay not in (1, 2, 4):
        raise NumericalError(f"elements per bay must be 1, 2 or 4, got {numerics.elements_per_bay}")
    dt, gamma, beta = numerics.dt, numerics.rail_gamma, numerics.rail_beta
    if gamma < 0.5 or beta < (gamma + 0.5) ** 2 / 4 * (1 - 1e-12):
        raise NumericalError(
            f"rail Newmark gamma = {gamma:g}, beta = {beta:g} is not unconditionally stable: it needs gamma >= 0.5 "
            f"and beta >= (gamma + 0.5)^2 / 4 = {(gamma + 0.5) ** 2 / 4:g}"
        )
    dt_max = DISSIPATIVE_DT_LIMIT if gamma >= DISSIPATIVE_GAMMA else TRAPEZOIDAL_DT_LIMIT
    if dt > dt_max * (1 + 1e-9):
        raise NumericalError(
            f"unstable configuration: dt_s = {dt:g} s with rail Newmark gamma = {gamma:g} exceeds {dt_max:g} s, the "
            f"largest step at which the moving rail window is stable for this gamma; use dt_s <= {dt_max:g} s"
            + ("" if gamma >= DISSIPATIVE_GAMMA else f" or rail_newmark_gamma >= {DISSIPATIVE_GAMMA}")
        )
    if numerics.contact not in ("hertz", "rigid"):
        raise NumericalError(f"contact must be 'hertz' or 'rigid', got {numerics.contact!r}")
    if numerics.contact == "rigid":
        return  # the wheelsets are implicit with the rail: no explicit contact limit
    p0 = float(np.max(veh.static_load))
    g = float(np.min(veh.hertz_g))
    k_h = 1.5 * p0 ** (1 / 3) / g
    m_wheel = float(np.min(veh.mass.ravel()[veh.wheel_dof]))
    omega = math.sqrt(k_h / m_wheel)
    if dt * omega > CONTACT_STABILITY_LIMIT:
        raise NumericalError(
            f"unstable configuration: wheel mass {m_wheel:g} kg on the Hertz spring k_H = {k_h:.3g} N/m gives "
            f"dt*sqrt(k_H/m_w) = {dt * omega:.2f} > {CONTACT_STABILITY_LIMIT} for the explicit wheelset; "
            f"use dt_s <= {CONTACT_STABILITY_LIMIT / omega:.2g} s"
        )


def check_supports(numerics: Numerics, track: TrackModel, supports: SupportStacks, structure: Structure) -> None:
    """Refuse support stacks the kernel cannot carry (docs/theory.md, 'Support stacks'): a stack index per
    global fastener, a rail pad equal to the track's k_p, c_p in every stack (the rail matrix is factorised
    with it), and dt sqrt(k_pad / m) <= :data:`SUPPORT_COUPLING_LIMIT` for the mass under the pad."""
    if supports.fast_stack.shape != structure.fast_girder.shape:
        raise ValueError("support stacks: one stack index per global fastener")
    k_pad, c_pad = supports.pad
    bad = np.nonzero(
        (np.abs(k_pad - track.k_p) > 1e-9 * track.k_p) | (np.abs(c_pad - track.c_p) > 1e-9 * max(track.c_p, 1.0))
    )[0]
    if bad.size:
        s = int(bad[0])
        raise NumericalError(
            f"support stack {supports.ids[s]!r}: rail pad k = {k_pad[s]:.6g} N/m, c = {c_pad[s]:.6g} N s/m differs "
            f"from the rail's k_p = {track.k_p:.6g} N/m, c_p = {track.c_p:.6g} N s/m; every stack needs the same pad"
        )
    for s in np.nonzero(supports.n_masses > 0)[0]:
        m0 = float(supports.mass[s, 0])
        om = numerics.dt * math.sqrt(k_pad[s] / m0)
        if om > SUPPORT_COUPLING_LIMIT:
            raise NumericalError(
                f"unstable configuration: support mass {m0:g} kg of stack {supports.ids[s]!r} under the pad "
                f"k = {k_pad[s]:.3g} N/m gives dt*sqrt(k/m) = {om:.2f} > {SUPPORT_COUPLING_LIMIT} for the partitioned "
                f"rail-support step; use dt_s <= {SUPPORT_COUPLING_LIMIT / om * numerics.dt:.2g} s"
            )


@functools.lru_cache(maxsize=16)
def _banded_factor(ei, m, k_p, c_p, spacing, epb, n_bays, dt, gamma, beta):
    """Rail window, its factorised effective matrix (lower, dinv) and the contact response columns (cached:
    the matrices do not change when the window moves, so one factor serves every run of a train)."""
    from settlecheck._kernels.rail import banded_ldl_factor  # the compiled code loads on the first run

    win = railmod.rail_window(ei, m, k_p, c_p, spacing, epb, n_bays)
    eff = effective_rail_matrix(win, dt, gamma, beta)
    lower = np.zeros_like(eff)
    dinv = np.zeros(eff.shape[1])
    if banded_ldl_factor(eff, lower, dinv) != 0:
        raise NumericalError("effective rail matrix is not positive definite")
    try:
        cols, half = response_columns(eff, epb, n_bays)
    except ValueError as exc:
        raise NumericalError(str(exc)) from None
    return win, lower, dinv, cols, half


@functools.lru_cache(maxsize=16)
def rail_factor(ei, m, k_p, c_p, spacing, epb, n_bays, dt, gamma=0.5, beta=0.25, twisted=False):
    """The rail window and its :class:`~settlecheck.model.kernel_records.RailFactor`: the Newmark effective
    matrix K + M/(beta dt^2) + gamma/(beta dt) C of the window, Eq. (T2), factorised (banded LDL^T) and the
    local columns of its inverse for the contact (cached).

    Parameters
    ----------
    ei : float
        Rail bending stiffness [N m^2].
    m : float
        Rail mass per length [kg/m].
    k_p, c_p : float
        Fastener stiffness [N/m] and damping [N s/m] per rail seat.
    spacing : float
        Fastener spacing [m].
    epb, n_bays : int
        Elements per bay and bays of the window [-].
    dt : float
        Time step [s].
    gamma, beta : float
        Newmark parameters [-].
    twisted : bool
        Also the two-ended factor of the single-lane rail step (:func:`settlecheck._kernels.rail.twisted_factor`).

    Raises
    ------
    NumericalError
        If the effective matrix is not positive definite or the window is too short for the columns.
    """
    win, lower, dinv, cols, half = _banded_factor(ei, m, k_p, c_p, spacing, epb, n_bays, dt, gamma, beta)
    tw = None
    if twisted:
        from settlecheck._kernels.rail import twisted_factor  # the compiled code loads on the first run

        try:
            tw = twisted_factor(effective_rail_matrix(win, dt, gamma, beta), lower, dinv)
        except ValueError as exc:
            raise NumericalError(str(exc)) from None
        if tw is None:
            raise NumericalError("rail window too short for the twisted rail solve")
    return win, RailFactor(lower=lower, dinv=dinv, mass_band=win.mass, columns=cols, half=half, twisted=tw)


CONTACT_REACH_BAYS = 200
"""Bays of the window on which :func:`contact_reach` measures the response columns (any window much longer
than the columns gives the same columns) [-]."""


def contact_reach(numerics: Numerics, track: TrackModel) -> float:
    """Length [m] of rail beyond a wheel's element that its contact response columns cover (the columns of
    K_eff^-1 down to 1e-9 of their peak: 5.4 m for CHN60 at the default step, longer for larger steps)."""
    return _contact_reach(
        track.ei,
        track.mass_per_length,
        track.k_p,
        track.c_p,
        track.spacing,
        numerics.elements_per_bay,
        numerics.dt,
        numerics.rail_gamma,
        numerics.rail_beta,
    )


@functools.lru_cache(maxsize=16)
def _contact_reach(ei, m, k_p, c_p, spacing, epb, dt, gamma, beta) -> float:
    """:func:`contact_reach` from the effective matrix alone (no compiled code: ``validate`` calls it)."""
    win = railmod.rail_window(ei, m, k_p, c_p, spacing, epb, CONTACT_REACH_BAYS)
    try:
        _cols, half = response_columns(effective_rail_matrix(win, dt, gamma, beta), epb, CONTACT_REACH_BAYS)
    except ValueError as exc:
        raise NumericalError(str(exc)) from None
    return half / 2 * win.element_length


def check_window_margin(numerics: Numerics, track: TrackModel) -> None:
    """Refuse a window margin that cannot hold the wheels' contact response columns: between two window
    shifts the leading wheel comes up to two bays closer to the window front than the margin, and its element
    plus the columns must stay inside (the kernel would stop at the first step otherwise)."""
    if numerics.fixed_domain:
        return
    reach = contact_reach(numerics, track)
    need = reach + 2 * track.spacing + 2 * track.spacing / numerics.elements_per_bay
    if numerics.window_margin < need:
        raise NumericalError(
            f"window_margin_m = {numerics.window_margin:g} m is too short: the contact response columns of the rail "
            f"reach {reach:.1f} m beyond a wheel at dt = {numerics.dt:g} s with {numerics.elements_per_bay} elements "
            f"per bay, and the leading wheel comes up to two bays closer to the window front; use window_margin_m "
            f">= {math.ceil(need)} m"
        )


def lane_chunks(n: int, counts: tuple[int, ...] = LANE_COUNTS) -> list[tuple[int, int]]:
    """(first, lane count) of the kernel calls that run ``n`` runs: chunks of the largest lane count of
    ``counts`` (the compiled lane counts, ascending), the rest in the smallest that holds it (padded)."""
    big = counts[-1]
    out = [(i, big) for i in range(0, n - n % big, big)]
    rest = n % big
    if rest:
        out.append((n - rest, next(c for c in counts if c >= rest)))
    return out


def run(
    veh: VehicleModel,
    track: TrackModel,
    structure: Structure,
    profile_x0: float,
    profile_dx: float,
    profile: np.ndarray,
    speed: float,
    x_lead0: float,
    duration: float,
    numerics: Numerics = Numerics(),
    label: str = "",
) -> SimulationResult:
    """Run the coupled model.

    Parameters
    ----------
    veh : VehicleModel
        Train (one rail).
    track : TrackModel
        Rail and fastener per rail.
    structure : Structure
        Fastener grid (must cover every window position of the run) and girder modes.
    profile_x0, profile_dx, profile : float, float, ndarray
        Excitation r(x) on a uniform grid [m] (irregularity + settlement-induced rail deformation + defects).
    speed : float
        Train speed [m/s].
    x_lead0 : float
        Leading-wheel position at t = 0 [m].
    duration : float
        Simulated time [s].
    numerics : Numerics
        dt, elements per bay, window margin, output rate, divergence factor, rail Newmark parameters.
    label : str
        Case name used in error messages.

    Raises
    ------
    NumericalError
        On divergence or an unstable configuration, naming the case and the likely cause.
    """
    return run_lanes(
        veh, track, structure, profile_x0, profile_dx, [profile], speed, x_lead0, duration, numerics, [label]
    )[0]


def run_lanes(
    veh: VehicleModel,
    track: TrackModel,
    structure: Structure,
    profile_x0: float,
    profile_dx: float,
    profiles: Sequence[np.ndarray],
    speed: float,
    x_lead0: float,
    duration: float,
    numerics: Numerics = Numerics(),
    labels: Sequence[str] | None = None,
    supports: SupportStacks | None = None,
) -> list[SimulationResult]:
    """Run the coupled model for several excitations at once (lanes); same parameters as :func:`run` but a
    sequence of profiles (each on the grid ``profile_x0``, ``profile_dx`` [m]) and of labels. Every result
    equals that of :func:`run` with its profile (to rounding, tested to 1e-12 relative).

    ``supports`` are the support stacks on the fastener grid of ``structure``
    (:func:`settlecheck.model.coupled.support_stacks`); None is the one-layer fastener ``track`` everywhere."""
    from settlecheck._kernels import STATUS_OK, slp_vectorize  # the compiled code loads on the first run
    from settlecheck._kernels.vertical import simulate_kernel

    labels = list(labels) if labels is not None else [""] * len(profiles)
    if len(labels) != len(profiles):
        raise ValueError("one label per profile")
    check_stability(numerics, track, veh)
    if np.any(np.diff(veh.wheel_offset) < 0.0):  # the kernel meets the wheels front to rear
        raise ValueError("vehicle wheels must be ordered front to rear (non-decreasing wheel_offset)")
    sup = supports if supports is not None else one_layer_supports(len(structure.fast_x), track.k_p, track.c_p)
    check_supports(numerics, track, sup, structure)
    check_window_margin(numerics, track)
    unstable = unstable_girder_mode(numerics.dt, track, structure)
    if unstable is not None:
        raise NumericalError(f"{labels[0]}: unstable configuration: {describe(unstable, numerics.dt)}")
    unstable_car = unstable_vehicle_mode(numerics.dt, veh)
    if unstable_car is not None:
        raise NumericalError(f"{labels[0]}: unstable configuration: {describe_vehicle(unstable_car, numerics.dt)}")
    lf = track.spacing
    try:
        lay = window_layout(veh, lf, structure, numerics, speed, x_lead0, duration)
    except ValueError as exc:
        raise NumericalError(f"{labels[0]}: {exc}") from None
    factor_key = (
        track.ei,
        track.mass_per_length,
        track.k_p,
        track.c_p,
        lf,
        numerics.elements_per_bay,
        lay.n_bays,
        numerics.dt,
        numerics.rail_gamma,
        numerics.rail_beta,
    )
    win, factor = rail_factor(*factor_key, twisted=True)
    if numerics.contact == "rigid":  # G = 0 is the kernel's rigid contact; static start without compression
        veh = dataclasses.replace(veh, hertz_g=np.zeros_like(veh.hertz_g))
    fw = sup.fast_stack[lay.fast0 : lay.fast0 + lay.n_bays + 1]
    if sup.layered:
        k_seat = sup.series_stiffness[fw]
        u_static, zr = static_rail(win, lay.x0, x_lead0, veh.wheel_offset, veh.static_load, k_seat, track.k_p)
        z_sup = static_supports(sup, u_static[:: 2 * win.elements_per_bay], fw).ravel()
    else:
        u_static, zr = static_rail(win, lay.x0, x_lead0, veh.wheel_offset, veh.static_load)
        z_sup = np.zeros(0)
    x_wheels = x_lead0 - veh.wheel_offset
    grid_x = profile_x0 + profile_dx * np.arange(len(profiles[0]))
    results: list[SimulationResult] = []
    for first, n_lanes in lane_chunks(len(profiles)):
        idx = [min(first + k, len(profiles) - 1) for k in range(n_lanes)]  # padded lanes repeat the last run
        prof = np.ascontiguousarray(np.stack([np.asarray(profiles[i], dtype=float) for i in idx], axis=1))
        xv = np.stack([static_vehicle(veh, zr, np.interp(x_wheels, grid_x, prof[:, k])) for k in range(n_lanes)], 1)
        excitation = Excitation(grid=prof.ravel(), x0=float(profile_x0), dx=float(profile_dx))
        records = kernel_inputs(
            veh, track, win, factor, structure, sup, lay, numerics, (speed, x_lead0), excitation, (xv, u_static, z_sup)
        )
        outputs = records[-1]
        fail = np.zeros(3, dtype=np.int64)
        with slp_vectorize(n_lanes):
            status = simulate_kernel((0,) * n_lanes, *records, fail)
        if status != STATUS_OK:
            raise_diverged(status, fail, numerics, labels[idx[int(fail[2])]])
        t = (np.arange(lay.n_out) * lay.dec + 0.5 * (lay.dec + 1)) * numerics.dt
        arm = veh.bogie_arm[None, :]
        for k in range(min(n_lanes, len(profiles) - first)):
            zc, th = outputs.carbody[:, :, 0, k], outputs.carbody[:, :, 1, k]
            results.append(
                SimulationResult(
                    t,
                    x_lead0 + speed * t,
                    np.stack([zc, zc + arm * th, zc - arm * th], axis=2),
                    np.ascontiguousarray(outputs.bogie[..., k]),
                    np.ascontiguousarray(outputs.wheel_force[..., k]),
                    np.ascontiguousarray(outputs.girder[:, :, 0, k]),
                    np.ascontiguousarray(outputs.girder[:, :, 1, k]),
                    np.ascontiguousarray(outputs.rail[:, k]),
                    veh.static_load.copy(),
                    veh.wheel_offset.copy(),
                    veh.car_centre_offset.copy(),
                    speed,
                    labels[first + k],
                    np.ascontiguousarray(outputs.girder[:, :, 2:, k]),
                )
            )
    return results


def raise_diverged(status: int, fail: np.ndarray, numerics: Numerics, label: str) -> None:
    """Raise the :class:`NumericalError` of a kernel status: the case, the time [s], the wheel and the cause."""
    from settlecheck._kernels import STATUS_CONTACT_FORCE, STATUS_NON_FINITE

    t_fail = fail[0] * numerics.dt
    cause = {
        STATUS_NON_FINITE: "the state became non-finite",
        STATUS_CONTACT_FORCE: f"a wheel-rail force exceeded {numerics.divergence_factor:g} x P0",
    }.get(status, "the rail window left the fastener grid, or is too short for the contact (window_margin_m)")
    raise NumericalError(
        f"{label}: simulation diverged at t = {t_fail:.4f} s (wheel {fail[1]}): {cause}. The explicit stability "
        "of every vehicle and girder mode at this time step was checked before the run, so the likely cause is an "
        "excitation far outside the model's range (a step defect, a settlement far beyond the settlement range, "
        f"a profile in the wrong unit) or data far from a railway vehicle's; if not, dt = {numerics.dt:g} s with "
        f"{numerics.elements_per_bay} elements per bay: rerun with dt_s halved to tell"
    )
