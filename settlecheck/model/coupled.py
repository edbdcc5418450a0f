"""The assembled coupled vertical train-track-bridge model of one run: the one builder of its arrays.

Everything here is assembly (arrays only; docs/theory.md, sections 'Rail and fasteners', 'Girders',
'Time integration'): the track and structure data, the numerical settings, the rail window and its Newmark
effective matrix, the local columns of its inverse used by the contact, the window's place on the fastener
grid and the static equilibrium the run starts from. Factorising and integrating are done by the kernels,
called from :mod:`settlecheck.analysis.simulate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from settlecheck.config.project import AnalysisSpec
from settlecheck.model import kernel_records as kr
from settlecheck.model import rail as railmod
from settlecheck.model.geometry import LineGeometry
from settlecheck.model.girder import GirderModes, girder_modes, mode_shapes_at
from settlecheck.model.vehicle import VehicleModel

RESPONSE_TOLERANCE = 1e-9
"""Columns of K_eff^-1 are truncated where they fall below this fraction of their peak [-]."""


@dataclass(frozen=True)
class TrackModel:
    """Rail and fastener data of one rail.

    Attributes
    ----------
    ei : float
        Rail bending stiffness E_r I_r [N m^2].
    mass_per_length : float
        Rail mass m_r [kg/m].
    k_p, c_p : float
        Fastener stiffness [N/m] and damping [N s/m].
    spacing : float
        Fastener spacing l_f [m].
    """

    ei: float
    mass_per_length: float
    k_p: float
    c_p: float
    spacing: float


def track_model(rail, fastener) -> TrackModel:
    """Track model of one rail from library rail and fastener data (:mod:`settlecheck.config.library`)."""
    return TrackModel(
        rail.bending_stiffness, rail.mass_per_length, fastener.stiffness, fastener.damping, fastener.spacing
    )


@dataclass(frozen=True)
class Structure:
    """Global fastener grid with the girder under each fastener and the girder modes.

    Attributes
    ----------
    fast_x : ndarray (n_fasteners,)
        Fastener positions [m], uniform.
    fast_girder : ndarray of int64 (n_fasteners,)
        Girder under each fastener (-1 = rigid ground).
    fast_phi : ndarray (n_fasteners, n_modes)
        Mode shapes of that girder at the fastener [-].
    modes : GirderModes
        Modal data per rail.
    """

    fast_x: np.ndarray
    fast_girder: np.ndarray
    fast_phi: np.ndarray
    modes: GirderModes


def structure_on_grid(geom: LineGeometry, girders, fast_x: np.ndarray, ground_only: bool = False) -> Structure:
    """Structure of a line on the fastener positions ``fast_x`` [m]; ``ground_only`` puts every fastener on
    rigid ground (the girders then carry no load)."""
    modes = girder_modes(tuple(girders))
    idx, phi = mode_shapes_at(geom, tuple(girders), modes.n_modes, fast_x)
    idx = -np.ones_like(idx) if ground_only else idx
    return Structure(np.asarray(fast_x, dtype=float), idx.astype(np.int64), np.ascontiguousarray(phi), modes)


def fastener_positions(spacing: float, x_min: float, x_max: float) -> np.ndarray:
    """Fastener positions (j + 1/2) l_f covering [x_min, x_max] [m]."""
    j = np.arange(int(np.floor(x_min / spacing)), int(np.ceil(x_max / spacing)))
    return (j + 0.5) * spacing


_DEFAULTS = AnalysisSpec()
"""The project schema's ``[analysis]`` defaults: the one copy of the numerical defaults."""


@dataclass(frozen=True)
class Numerics:
    """Numerical settings of a run (docs/theory.md, 'Time integration').

    Attributes
    ----------
    dt : float
        Time step [s].
    elements_per_bay : int
        Rail elements per fastener bay (1, 2 or 4).
    window_margin : float
        Rail window beyond the first and the last wheel [m]; 15 m changes the indices by less than 5e-4
        relative against 40 m (tested). It must hold the wheels' contact response columns (5.4 m at the
        default step, 9.9 m at dt = 1e-3 s; a shorter window is refused).
    output_rate : float
        Rate of the stored (block-averaged) time histories [Hz].
    divergence_factor : float
        A contact force above this multiple of P0 is divergence [-].
    fixed_domain : bool
        True: one rail domain covering the whole run, never shifted (reference for the moving window).
    rail_gamma, rail_beta : float
        Newmark parameters of the rail [-]; gamma = 1/2, beta = 1/4 is the trapezoidal rule, gamma > 1/2 with
        beta = (gamma + 1/2)^2 / 4 is slightly dissipative at high frequencies (the default, 0.505, with dt =
        2.5e-4 s: every index within 0.5 % of a dt = 2.5e-5 s reference on the benchmark cases).
    contact : {'hertz', 'rigid'}
        Wheel-rail contact: the Hertz spring, or rigid contact (the wheel follows rail + profile while the force
        is compressive, the wheelsets implicit with the rail; docs/theory.md, 'Wheel–rail contact').
    """

    dt: float = _DEFAULTS.dt
    elements_per_bay: int = _DEFAULTS.elements_per_bay
    window_margin: float = _DEFAULTS.window_margin
    output_rate: float = _DEFAULTS.output_rate
    divergence_factor: float = _DEFAULTS.divergence_factor
    fixed_domain: bool = False
    rail_gamma: float = _DEFAULTS.rail_newmark_gamma
    rail_beta: float = _DEFAULTS.rail_newmark_beta
    contact: str = _DEFAULTS.contact


def effective_rail_matrix(win: railmod.RailWindow, dt: float, gamma: float, beta: float) -> np.ndarray:
    """Banded Newmark effective matrix K + M / (beta dt^2) + gamma / (beta dt) C of the rail window."""
    eff = win.stiffness + win.mass / (beta * dt * dt)
    eff[0] += gamma / (beta * dt) * win.damping_diag
    return eff


def response_columns(eff: np.ndarray, epb: int, n_bays: int) -> tuple[np.ndarray, int]:
    """Local columns of K_eff^-1 for unit loads on the 4 DOFs of each element type of a bay.

    The window is uniform, so in its interior the response to a unit load depends only on the element's
    place within its fastener bay. Returns ``cols[t, k, j]`` (response at DOF 2e - half + j to a unit load on
    DOF 2e + k of an element of type t) [m/N, rad/N] and ``half`` [DOFs].
    """
    n = eff.shape[1]
    e_ref = (n_bays // 2) * epb
    rhs = np.zeros((n, 4 * epb))
    for t in range(epb):
        for k in range(4):
            rhs[2 * (e_ref + t) + k, 4 * t + k] = 1.0
    full = railmod.solve_banded_spd(eff, rhs).T.reshape(epb, 4, n)
    peak = np.abs(full).max()
    centre = 2 * e_ref
    far = np.nonzero(np.abs(full).max(axis=(0, 1)) > RESPONSE_TOLERANCE * peak)[0]
    half = int(max(centre - far[0], far[-1] - centre - 4 - 2 * (epb - 1), 2))
    half += half % 2
    if centre - half < 0 or centre + 2 * epb + 4 + half > n:
        raise ValueError("rail window too short for the contact response columns")
    cols = np.zeros((epb, 4, 2 * half + 4))
    for t in range(epb):
        start = 2 * (e_ref + t) - half
        cols[t] = full[t, :, start : start + 2 * half + 4]
    return cols, half


@dataclass(frozen=True)
class WindowLayout:
    """Place of the rail window on the fastener grid and the step counts of a run.

    Attributes
    ----------
    n_bays : int
        Fastener bays in the window.
    x0 : float
        Window rear end at t = 0 [m] (on a fastener).
    fast0 : int
        Index of that fastener in the global grid.
    lead_offset : float
        Leading-wheel distance from the window rear kept by the window shifts [m] (huge: never shifted).
    n_steps, dec, n_out : int
        Time steps, steps per output sample, output samples.
    """

    n_bays: int
    x0: float
    fast0: int
    lead_offset: float
    n_steps: int
    dec: int
    n_out: int


def window_layout(
    veh: VehicleModel, spacing: float, structure: Structure, numerics: Numerics, speed: float, x_lead0: float, duration
) -> WindowLayout:
    """Rail window of a run: train length + 2 margins (+ the whole path for a fixed domain); raises
    ValueError if the fastener grid does not reach the window's rear."""
    extra = speed * duration if numerics.fixed_domain else 0.0
    n_bays = int(math.ceil((veh.length + 2 * numerics.window_margin + extra) / spacing))
    fx = structure.fast_x
    fast0 = int(np.searchsorted(fx, x_lead0 - (veh.length + numerics.window_margin), side="right")) - 1
    if fast0 < 0:
        raise ValueError("the fastener grid does not reach the rear of the rail window")
    x0 = float(fx[fast0])
    lead = 1e12 if numerics.fixed_domain else x_lead0 - x0
    n_steps = int(round(duration / numerics.dt))
    dec = max(1, int(round(1.0 / (numerics.dt * numerics.output_rate))))
    return WindowLayout(n_bays, x0, fast0, lead, n_steps, dec, n_steps // dec)


def static_rail(
    win: railmod.RailWindow,
    win_x0: float,
    x_lead0: float,
    wheel_offset: np.ndarray,
    loads: np.ndarray,
    seat_stiffness: np.ndarray | None = None,
    k_p: float = 0.0,
):
    """Static rail displacement u (n_dof,) [m, rad] on its seats under point loads ``loads`` [N] at the wheels
    (``wheel_offset`` [m] behind the leading wheel at ``x_lead0`` [m]), and the rail displacement under each
    wheel zr [m]: K_r u = sum_i P_i N_i, Eq. (R1) without the inertia terms.

    ``seat_stiffness`` (n_fasteners_window,) [N/m] replaces the window's uniform fastener ``k_p`` [N/m] on every
    seat (the series stiffness of each seat's support stack); None keeps the window's fasteners."""
    n = win.n_dof
    band = win.stiffness
    if seat_stiffness is not None:
        band = band.copy()
        band[0, 0 : n : 2 * win.elements_per_bay] += np.asarray(seat_stiffness, dtype=float) - k_p
    f = np.zeros(n)
    le = win.element_length
    p = (x_lead0 - wheel_offset - win_x0) / le
    e = np.floor(p).astype(int)
    shp = np.stack([railmod.hermite(x, le) for x in p - e])
    idx = 2 * e[:, None] + np.arange(4)[None, :]
    np.add.at(f, idx, shp * np.asarray(loads)[:, None])
    u = railmod.solve_banded_spd(band, f)
    return u, np.einsum("wk,wk->w", shp, u[idx])


def static_vehicle(veh: VehicleModel, zr: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Static vehicle state (n_cars * nd,) [m, rad]: wheels at rail + profile + Hertz compression G P0^(2/3)
    (``zr``, ``r`` at the wheels [m]), the other DOFs in suspension equilibrium."""
    zw = zr + r + veh.hertz_g * veh.static_load ** (2 / 3)
    nd = veh.dof_per_car
    x = np.zeros(veh.n_cars * nd)
    x[veh.wheel_dof] = zw
    for c in range(veh.n_cars):
        local_w = veh.wheel_dof[veh.wheel_car == c] - c * nd
        free = np.setdiff1d(np.arange(nd), local_w)
        k = veh.stiffness[c]
        xc = x[c * nd : (c + 1) * nd]
        rhs = veh.gravity[c][free] - k[np.ix_(free, local_w)] @ xc[local_w]
        xc[free] = np.linalg.solve(k[np.ix_(free, free)], rhs)
    return x


def suspension_pattern(stiffness: np.ndarray, damping: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(row, column) of the non-zero entries of the suspension K and C (n_cars, nd, nd) over all cars (int64)."""
    rows, cols = np.nonzero(np.any((stiffness != 0) | (damping != 0), axis=0))
    return rows.astype(np.int64), cols.astype(np.int64)


@dataclass(frozen=True)
class SupportStacks:
    """Support stacks of a line on the global fastener grid, in the kernel's layout (docs/theory.md,
    'Support stacks').

    Attributes
    ----------
    fast_stack : ndarray of int64 (n_fasteners,)
        Stack index of every global fastener.
    n_masses : ndarray of int64 (n_stacks,)
        Lumped masses per stack (0, 1 or 2) after merging the masses joined by rigid layers [-].
    mass : ndarray (n_stacks, 2)
        Lumped masses from the rail down [kg] (0 where absent).
    k, c : ndarray (n_stacks, 3)
        Layer stiffness [N/m] and damping [N s/m] from the pad down: layer i is above mass i, layer
        ``n_masses`` is the lowest (on the girder or the ground); 0 where absent.
    series_stiffness : ndarray (n_stacks,)
        Static stiffness 1/k = sum 1/k_i [N/m].
    ids : tuple of str
        Stack ids (for messages).
    """

    fast_stack: np.ndarray
    n_masses: np.ndarray
    mass: np.ndarray
    k: np.ndarray
    c: np.ndarray
    series_stiffness: np.ndarray
    ids: tuple[str, ...]

    @property
    def pad(self) -> tuple[np.ndarray, np.ndarray]:
        """Top-layer (rail pad) stiffness [N/m] and damping [N s/m] per stack."""
        return self.k[:, 0], self.c[:, 0]

    @property
    def layered(self) -> bool:
        """True if any stack carries a lumped mass (the layered kernel stages run)."""
        return bool(np.any(self.n_masses > 0))


def _collapse_stack(k, c, m):
    """Merge the masses joined by rigid layers (k = inf) of one stack; masses resting on a rigid lowest layer
    move with the girder or the ground and are dropped (the girder's data carry the track's dead load)."""
    k, c, m = list(k), list(c), list(m)
    if not math.isfinite(k[0]):
        raise ValueError("the rail pad (top layer) of a stack cannot be rigid")
    i = 1
    while i < len(k):
        if math.isfinite(k[i]):
            i += 1
            continue
        if i == len(k) - 1:  # rigid lowest layer: the mass above rides on the support
            k, c, m = k[:i], c[:i], m[: i - 1]
            break
        m[i - 1] += m[i]
        del k[i], c[i], m[i]
    return k, c, m


def support_stacks(stacks, fast_stack: np.ndarray) -> SupportStacks:
    """Kernel arrays of the support stacks (:class:`settlecheck.config.library.StackData`, one per section)
    and the stack index of every global fastener (:func:`settlecheck.config.sections.stack_index`).

    A rigid layer (k = inf) joins the masses on both sides; a rigid lowest layer fixes the masses above it to
    the girder or the ground. So a stack whose lower layers are rigid is the one-layer stack of its pad.
    """
    n = len(stacks)
    n_masses = np.zeros(n, dtype=np.int64)
    mass = np.zeros((n, 2))
    k = np.zeros((n, 3))
    c = np.zeros((n, 3))
    for s, st in enumerate(stacks):
        ks, cs, ms = _collapse_stack(st.stiffnesses, st.dampings, st.masses)
        n_masses[s] = len(ms)
        mass[s, : len(ms)] = ms
        k[s, : len(ks)] = ks
        c[s, : len(cs)] = cs
    ser = np.array([1.0 / sum(1.0 / ki for ki in k[s, : n_masses[s] + 1]) for s in range(n)])
    return SupportStacks(
        np.ascontiguousarray(fast_stack, dtype=np.int64), n_masses, mass, k, c, ser, tuple(st.id for st in stacks)
    )


def one_layer_supports(n_fasteners: int, k_p: float, c_p: float) -> SupportStacks:
    """The one-layer support everywhere (the fastener spring k_p [N/m], c_p [N s/m] on the girder or ground)."""
    return SupportStacks(
        np.zeros(n_fasteners, dtype=np.int64),
        np.zeros(1, dtype=np.int64),
        np.zeros((1, 2)),
        np.array([[k_p, 0.0, 0.0]]),
        np.array([[c_p, 0.0, 0.0]]),
        np.array([k_p]),
        ("fastener",),
    )


def support_newmark_inverse(sup: SupportStacks, dt: float, gamma: float, beta: float) -> np.ndarray:
    """Inverse of each stack's Newmark effective matrix K_s + M_s / (beta dt^2) + gamma / (beta dt) C_s of its
    lumped masses (n_stacks, 2, 2) [m/N] (zero rows where a mass is absent)."""
    a0, a1 = 1.0 / (beta * dt * dt), gamma / (beta * dt)
    out = np.zeros((len(sup.n_masses), 2, 2))
    for s, nms in enumerate(sup.n_masses):
        if nms == 0:
            continue
        kk, cc, mm = sup.k[s], sup.c[s], sup.mass[s]
        d = np.zeros((nms, nms))
        for i in range(nms):
            d[i, i] = kk[i] + kk[i + 1] + a1 * (cc[i] + cc[i + 1]) + a0 * mm[i]
            if i + 1 < nms:
                d[i, i + 1] = d[i + 1, i] = -(kk[i + 1] + a1 * cc[i + 1])
        out[s, :nms, :nms] = np.linalg.inv(d)
    return out


def static_supports(sup: SupportStacks, u_seat: np.ndarray, stack_idx: np.ndarray) -> np.ndarray:
    """Static displacements (n_seats, 2) [m] of the support masses under rail-seat displacements ``u_seat`` [m]
    on rigid ground or girders at rest: the seat force F = k_ser u passes every layer, z_i = z_{i-1} - F/k_i."""
    out = np.zeros((len(u_seat), 2))
    f = sup.series_stiffness[stack_idx] * u_seat
    z = np.asarray(u_seat, dtype=float).copy()
    for i in range(2):
        has = sup.n_masses[stack_idx] > i
        z = z - np.where(has, f / np.where(has, sup.k[stack_idx, i], 1.0), 0.0)
        out[:, i] = np.where(has, z, 0.0)
    return out


def girder_record(structure: Structure) -> kr.Girders:
    """The girders of ``structure`` as the kernels read them (per rail)."""
    m = structure.modes
    return kr.Girders(
        fast_girder=structure.fast_girder,
        fast_phi=structure.fast_phi,
        modal_mass=m.modal_mass,
        modal_stiffness=m.modal_stiffness,
        modal_damping=m.modal_damping,
        midspan_shape=m.midspan_shape,
    )


def motion_record(numerics: Numerics, lay: WindowLayout, speed: float, x_lead0: float) -> kr.Motion:
    """Motion, window place and step counts of a run at ``speed`` [m/s] from ``x_lead0`` [m]."""
    return kr.Motion(
        dt=float(numerics.dt),
        n_steps=lay.n_steps,
        speed=float(speed),
        x_lead0=float(x_lead0),
        x0=lay.x0,
        fast0=lay.fast0,
        lead_offset=float(lay.lead_offset),
        divergence_factor=float(numerics.divergence_factor),
        dec=lay.dec,
    )


def kernel_inputs(
    veh: VehicleModel,
    track: TrackModel,
    win: railmod.RailWindow,
    factor: kr.RailFactor,
    structure: Structure,
    sup: SupportStacks,
    lay: WindowLayout,
    numerics: Numerics,
    motion: tuple[float, float],
    excitation: kr.Excitation,
    start: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> tuple:
    """The records of one call of the vertical kernel (:mod:`settlecheck.model.kernel_records`), for the lanes
    of ``excitation`` (its grid (n_x * L,) [m], the lane innermost).

    Parameters
    ----------
    veh, track, win, factor, structure, sup, lay, numerics
        The train, the rail and its fasteners, the rail window and its factorised effective matrix, the girders,
        the support stacks, the window layout and the numerics of the run.
    motion : (float, float)
        Speed [m/s] and leading-wheel position at t = 0 [m].
    excitation : Excitation
        r(x) of every lane [m].
    start : (ndarray, ndarray, ndarray)
        Static start: vehicle state (n_cars * nd, L) [m, rad], rail (n_dof,) [m, rad], support masses
        (n_fast_window * 2,) [m].

    Returns
    -------
    tuple
        (VerticalVehicle, Rail, Girders, Supports, Excitation, Motion, VerticalState, VerticalOutputs), the
        argument order of the kernel after the lane tuple.
    """
    speed, x_lead0 = motion
    x_veh, u_static, z_sup = start
    n_lanes = x_veh.shape[1]
    nz_row, nz_col = suspension_pattern(veh.stiffness, veh.damping)
    vehicle = kr.VerticalVehicle(
        mass=veh.mass,
        stiffness=veh.stiffness,
        damping=veh.damping,
        gravity=veh.gravity,
        nz_row=nz_row,
        nz_col=nz_col,
        wheel_dof=veh.wheel_dof.astype(np.int64),
        wheel_offset=veh.wheel_offset,
        hertz_g=veh.hertz_g,
        static_load=veh.static_load,
        body_dofs=veh.body_dofs,
        bogie_dofs=veh.bogie_dofs,
    )
    rail = kr.Rail(
        factor=factor,
        elements_per_bay=win.elements_per_bay,
        element_length=win.element_length,
        spacing=track.spacing,
        k_p=track.k_p,
        c_p=track.c_p,
        gamma=numerics.rail_gamma,
        beta=numerics.rail_beta,
    )
    m = structure.modes
    girders = girder_record(structure)
    supports = kr.Supports(
        fast_stack=sup.fast_stack,
        n_masses=sup.n_masses,
        mass=sup.mass,
        k=sup.k,
        c=sup.c,
        newmark_inverse=support_newmark_inverse(sup, numerics.dt, numerics.rail_gamma, numerics.rail_beta),
    )
    kmotion = motion_record(numerics, lay, speed, x_lead0)
    state = kr.VerticalState(
        x_veh=np.ascontiguousarray(x_veh).ravel(),
        v_veh=np.zeros(x_veh.size),
        rail=kr.RailState(
            np.repeat(u_static, n_lanes), np.zeros(u_static.size * n_lanes), np.zeros(u_static.size * n_lanes)
        ),
        q=np.zeros(m.modal_mass.size * n_lanes),
        qd=np.zeros(m.modal_mass.size * n_lanes),
        supports=kr.SupportState(
            np.repeat(z_sup, n_lanes), np.zeros(z_sup.size * n_lanes), np.zeros(z_sup.size * n_lanes)
        ),
    )
    n_out, n_cars, n_w, n_g = lay.n_out, veh.n_cars, len(veh.wheel_dof), m.modal_mass.shape[0]
    outputs = kr.VerticalOutputs(
        carbody=np.zeros((n_out, n_cars, 2, n_lanes)),
        bogie=np.zeros((n_out, n_cars, 2, n_lanes)),
        wheel_force=np.zeros((n_out, n_w, n_lanes)),
        girder=np.zeros((n_out, n_g, 2 + m.modal_mass.shape[1], n_lanes)),  # mid-span disp, acc; modal acc
        rail=np.zeros((n_out, n_lanes)),
    )
    return vehicle, rail, girders, supports, excitation, kmotion, state, outputs
