"""Named records of the compiled kernels' inputs (the interface between assembly and time integration).

Every record is a :class:`typing.NamedTuple`: numba compiles field access by name to the same code as tuple
indexing, so the kernels read ``girders.modal_mass`` instead of ``girders[2]``. Records whose layout differs
between the vertical and the spatial model are distinct types (:class:`VerticalVehicle`,
:class:`SpatialVehicle`; the state and outputs likewise). Flat per-run arrays of the vertical kernel hold the lane
index innermost (``a[i * L + l]``, docs/theory.md, 'Time integration'); those of the spatial kernel likewise,
with two rail lanes per run (``2 L`` rail lanes, lane ``2 l + s`` = rail s of run l; docs/kernels.md, 'Lanes').
Units: SI (m, s, kg, N, rad).

Built by :func:`settlecheck.model.coupled.kernel_inputs` and
:func:`settlecheck.model.spatial_coupled.spatial_kernel_inputs`; read by :mod:`settlecheck._kernels`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class TwistedFactor(NamedTuple):
    """Two-ended (twisted) factor of the effective rail matrix for the single-lane rail step.

    Attributes
    ----------
    split : int
        First row of the 3-row middle block S [-].
    lower_r, dinv_r : ndarray (4, n), (n,)
        Banded LDL^T factor of the row-reversed matrix [N/m, m/N].
    sigma_inv : ndarray (3, 3)
        Inverse of the middle block's Schur complement [m/N].
    """

    split: int
    lower_r: np.ndarray
    dinv_r: np.ndarray
    sigma_inv: np.ndarray


class RailFactor(NamedTuple):
    """The rail window's Newmark effective matrix K + M/(beta dt^2) + gamma/(beta dt) C, factorised once.

    Attributes
    ----------
    lower : ndarray (4, n)
        Unit lower band of the LDL^T factor (lower[d, i] = L[i, i - d]) [-].
    dinv : ndarray (n,)
        Reciprocal pivots 1/D_i [m/N].
    mass_band : ndarray (4, n)
        Consistent mass matrix in upper band storage [kg, kg m, kg m^2].
    columns : ndarray (elements_per_bay, 4, 2 half + 4) or None
        Local columns of K_eff^-1 for unit loads on the 4 DOFs of each element type of a bay [m/N, rad/N].
    half : int
        Half-width of the columns beyond the element [DOFs].
    twisted : TwistedFactor or None
        Two-ended factor of the single-lane step (None where the kernel does not use it).
    """

    lower: np.ndarray
    dinv: np.ndarray
    mass_band: np.ndarray
    columns: np.ndarray | None
    half: int
    twisted: TwistedFactor | None


class Rail(NamedTuple):
    """One rail bending direction in its moving window.

    Attributes
    ----------
    factor : RailFactor
        The factorised effective matrix and the contact response columns.
    elements_per_bay : int
        Hermite elements per fastener bay [-].
    element_length, spacing : float
        Element length and fastener spacing [m].
    k_p, c_p : float
        Rail pad stiffness [N/m] and damping [N s/m] per rail seat.
    gamma, beta : float
        Newmark parameters of the rail [-].
    """

    factor: RailFactor
    elements_per_bay: int
    element_length: float
    spacing: float
    k_p: float
    c_p: float
    gamma: float
    beta: float


class Girders(NamedTuple):
    """Girders by modal superposition on the global fastener grid (per rail).

    Attributes
    ----------
    fast_girder : ndarray of int64 (n_fasteners,)
        Girder under each fastener (-1 = rigid ground).
    fast_phi : ndarray (n_fasteners, n_modes)
        Mode shapes of that girder at the fastener [-].
    modal_mass, modal_stiffness, modal_damping : ndarray (n_girders, n_modes)
        Modal mass [kg], stiffness [N/m] and damping [N s/m].
    midspan_shape : ndarray (n_girders, n_modes)
        Mode shapes at mid-span (recorded deck response) [-].
    """

    fast_girder: np.ndarray
    fast_phi: np.ndarray
    modal_mass: np.ndarray
    modal_stiffness: np.ndarray
    modal_damping: np.ndarray
    midspan_shape: np.ndarray


class Supports(NamedTuple):
    """Support stacks under the rail seats (docs/theory.md, 'Support stacks').

    Attributes
    ----------
    fast_stack : ndarray of int64 (n_fasteners,)
        Stack index of every global fastener.
    n_masses : ndarray of int64 (n_stacks,)
        Lumped masses per stack (0, 1 or 2) [-].
    mass : ndarray (n_stacks, 2)
        Lumped masses from the rail down [kg].
    k, c : ndarray (n_stacks, 3)
        Layer stiffness [N/m] and damping [N s/m] from the pad down.
    newmark_inverse : ndarray (n_stacks, 2, 2)
        Inverse Newmark effective matrix of each stack's masses [m/N].
    """

    fast_stack: np.ndarray
    n_masses: np.ndarray
    mass: np.ndarray
    k: np.ndarray
    c: np.ndarray
    newmark_inverse: np.ndarray


class Excitation(NamedTuple):
    """Rail excitation r(x) on a uniform grid.

    Attributes
    ----------
    grid : ndarray (n_x * n_components,)
        Values, the component (lane, or the spatial kernel's four components of every run lane: 4 l + c)
        innermost [m].
    x0, dx : float
        First grid point and spacing [m].
    """

    grid: np.ndarray
    x0: float
    dx: float


class Motion(NamedTuple):
    """Train motion, window place and step counts of a run.

    Attributes
    ----------
    dt : float
        Time step [s].
    n_steps : int
        Time steps [-].
    speed : float
        Train speed [m/s].
    x_lead0 : float
        Leading-wheel position at t = 0 [m].
    x0 : float
        Rail window rear end at t = 0 [m].
    fast0 : int
        Global index of the window's first fastener [-].
    lead_offset : float
        Leading-wheel distance from the window rear kept by the window shifts [m].
    divergence_factor : float
        A contact force above this multiple of P0 is divergence [-].
    dec : int
        Steps per output sample [-].
    """

    dt: float
    n_steps: int
    speed: float
    x_lead0: float
    x0: float
    fast0: int
    lead_offset: float
    divergence_factor: float
    dec: int


class VerticalVehicle(NamedTuple):
    """Cars of the vertical model (10 DOFs each, half vehicle per rail).

    Attributes
    ----------
    mass : ndarray (n_cars, nd)
        Diagonal masses [kg, kg m^2].
    stiffness, damping : ndarray (n_cars, nd, nd)
        Suspension K [N/m] and C [N s/m].
    gravity : ndarray (n_cars, nd)
        Weights [N].
    nz_row, nz_col : ndarray of int64
        Non-zero pattern of K and C over all cars.
    wheel_dof : ndarray of int64 (n_wheels,)
        Flat DOF of each wheel, front to rear.
    wheel_offset : ndarray (n_wheels,)
        Distance behind the leading wheel [m], non-decreasing.
    hertz_g : ndarray (n_wheels,)
        Hertz constant G [m/N^(2/3)]; 0 = rigid contact.
    static_load : ndarray (n_wheels,)
        P0 [N].
    body_dofs, bogie_dofs : ndarray of int64 (n_cars, 2)
        Car-body bounce and pitch, and bogie bounce output DOFs (-1 = absent).
    """

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gravity: np.ndarray
    nz_row: np.ndarray
    nz_col: np.ndarray
    wheel_dof: np.ndarray
    wheel_offset: np.ndarray
    hertz_g: np.ndarray
    static_load: np.ndarray
    body_dofs: np.ndarray
    bogie_dofs: np.ndarray


class SpatialVehicle(NamedTuple):
    """Cars of the spatial model (35 DOFs each) with their series-joint (Maxwell) dampers.

    Attributes
    ----------
    mass : ndarray (n_cars, 35)
        Diagonal masses [kg, kg m^2].
    stiffness, damping : ndarray (n_cars, 35, 35)
        Suspension K [N/m] and C without the Maxwell dampers [N s/m].
    gravity : ndarray (n_cars, 35)
        Weights on the vertical DOFs [N].
    nz_row, nz_col : ndarray of int64
        Non-zero pattern of K and C over all cars.
    maxwell_b : ndarray (n_cars, n_mx, 35)
        Relative-displacement rows of the Maxwell dampers [-].
    maxwell_rate, maxwell_joint : ndarray (n_cars, n_mx)
        k_j / c [1/s] and k_j [N/m].
    maxwell_index : ndarray of int64 (n_cars, n_mx, k)
        Non-zero entries of every Maxwell b, -1 padded.
    ws_dof : ndarray of int64 (n_ws,)
        Flat index of each wheelset's lateral DOF (its five DOFs follow).
    ws_offset : ndarray (n_ws,)
        Distance behind the leading wheelset [m].
    static_load : ndarray (n_ws * 2,)
        Static wheel loads, left then right per wheelset [N].
    """

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gravity: np.ndarray
    nz_row: np.ndarray
    nz_col: np.ndarray
    maxwell_b: np.ndarray
    maxwell_rate: np.ndarray
    maxwell_joint: np.ndarray
    maxwell_index: np.ndarray
    ws_dof: np.ndarray
    ws_offset: np.ndarray
    static_load: np.ndarray


class SpatialContact(NamedTuple):
    """Wheel-rail contact tables of the spatial kernel (docs/spatial.md, 'Contact').

    Attributes
    ----------
    table : ndarray (n_y, 14)
        Rigid centre drop [m], rigid roll [rad], then per side rolling radius [m], cos and sin of the contact
        angle [-], Hertz constant [m/N^(2/3)], f11 / N^(2/3) and f22 / N^(2/3) [N^(1/3)].
    y0, dy : float
        First lateral shift and step [m].
    r0, b0 : float
        Nominal rolling radius and half rolling-circle spacing [m].
    friction : float
        mu [-].
    """

    table: np.ndarray
    y0: float
    dy: float
    r0: float
    b0: float
    friction: float


class RailState(NamedTuple):
    """Newmark state of one rail window (flat, lanes innermost), updated in place.

    Attributes
    ----------
    u, ud, udd : ndarray (n_dof * L,)
        Displacement [m, rad], velocity [m/s, rad/s] and acceleration [m/s^2, rad/s^2].
    """

    u: np.ndarray
    ud: np.ndarray
    udd: np.ndarray


class SupportState(NamedTuple):
    """Newmark state of the lumped support masses under the window fasteners, updated in place.

    Attributes
    ----------
    z, zd, zdd : ndarray (n_fast_window * 2 * L,)
        Displacement [m], velocity [m/s] and acceleration [m/s^2] (empty without support masses).
    """

    z: np.ndarray
    zd: np.ndarray
    zdd: np.ndarray


class VerticalState(NamedTuple):
    """State of a vertical run, updated in place (flat, lanes innermost).

    Attributes
    ----------
    x_veh, v_veh : ndarray (n_cars * nd * L,)
        Vehicle displacements [m, rad] and velocities.
    rail : RailState
        The rail window.
    q, qd : ndarray (n_girders * n_modes * L,)
        Girder modal coordinates [m] and velocities [m/s].
    supports : SupportState
        The support masses.
    """

    x_veh: np.ndarray
    v_veh: np.ndarray
    rail: RailState
    q: np.ndarray
    qd: np.ndarray
    supports: SupportState


class SpatialState(NamedTuple):
    """State of ``L`` spatial runs, updated in place (flat, lanes innermost; the rail and girder arrays with two
    rail lanes per run, lane 2 l + s = rail s of run l).

    Attributes
    ----------
    x_veh, v_veh : ndarray (n_cars * 35 * L,)
        Car displacements [m, rad] and velocities.
    maxwell : ndarray (n_cars * n_mx * L,)
        Series-joint damper states [m].
    rail_z, rail_y : RailState
        Vertical and lateral bending of both rails (n_dof * 2 L,).
    q, qd : ndarray (n_girders * n_modes * 2 L,)
        Girder modal coordinates [m] and velocities [m/s].
    """

    x_veh: np.ndarray
    v_veh: np.ndarray
    maxwell: np.ndarray
    rail_z: RailState
    rail_y: RailState
    q: np.ndarray
    qd: np.ndarray


class VerticalOutputs(NamedTuple):
    """Block-averaged output channels of a vertical run (last axis: lanes).

    Attributes
    ----------
    carbody : ndarray (n_out, n_cars, 2, L)
        Car-body bounce [m/s^2] and pitch [rad/s^2] accelerations.
    bogie : ndarray (n_out, n_cars, 2, L)
        Bogie bounce accelerations [m/s^2].
    wheel_force : ndarray (n_out, n_wheels, L)
        Wheel-rail forces [N].
    girder : ndarray (n_out, n_girders, 2 + n_modes, L)
        Mid-span displacement [m] and acceleration [m/s^2], then the modal accelerations [m/s^2 per unit mode
        shape] (or (n_out, n_girders, 2, L) without them).
    rail : ndarray (n_out, L)
        Rail displacement under the leading wheel [m].
    """

    carbody: np.ndarray
    bogie: np.ndarray
    wheel_force: np.ndarray
    girder: np.ndarray
    rail: np.ndarray


class SpatialOutputs(NamedTuple):
    """Block-averaged output channels of ``L`` spatial runs (last axis: lanes).

    Attributes
    ----------
    carbody : ndarray (n_out, n_cars, 2, L)
        Car-body bounce [m/s^2] and pitch [rad/s^2] accelerations.
    carbody_lateral : ndarray (n_out, n_cars, 3, L)
        Car-body lateral [m/s^2], roll and yaw [rad/s^2] accelerations.
    bogie : ndarray (n_out, n_cars, 2, L)
        Bogie bounce accelerations [m/s^2].
    wheel_forces : ndarray (n_out, n_ws * 4, L)
        Q_L, Y_L, Q_R, Y_R per wheelset [N].
    girder : ndarray (n_out, n_girders, 2 + n_modes, L)
        Mid-span displacement [m] and acceleration [m/s^2], then the modal accelerations [m/s^2 per unit mode
        shape] (or (n_out, n_girders, 2, L) without them).
    rail : ndarray (n_out, L)
        Vertical rail displacement under the leading wheel [m].
    wheelset_shift : ndarray (n_out, n_ws, L)
        Wheelset lateral shift relative to the track centre line [m].
    """

    carbody: np.ndarray
    carbody_lateral: np.ndarray
    bogie: np.ndarray
    wheel_forces: np.ndarray
    girder: np.ndarray
    rail: np.ndarray
    wheelset_shift: np.ndarray


class NewmarkCoefficients(NamedTuple):
    """Newmark constants of one step dt (docs/theory.md, 'Time integration', Eq. (T2)).

    Attributes
    ----------
    a0, a1, a2, a3 : float
        1/(beta dt^2) [1/s^2], gamma/(beta dt) [1/s], 1/(beta dt) [1/s], 1/(2 beta) - 1 [-].
    c1, c2, c3 : float
        Factors of u, ud, udd in the damping predictor: gamma/(beta dt) [1/s], gamma/beta - 1 [-],
        dt (gamma/(2 beta) - 1) [s].
    """

    a0: float
    a1: float
    a2: float
    a3: float
    c1: float
    c2: float
    c3: float


class SpatialRails(NamedTuple):
    """The two bending directions of the spatial model's rails (both rails equal, as two lanes per run).

    Attributes
    ----------
    vertical : Rail
        Vertical bending, on the girders.
    lateral : Rail
        Lateral bending, on laterally rigid supports.
    """

    vertical: Rail
    lateral: Rail
