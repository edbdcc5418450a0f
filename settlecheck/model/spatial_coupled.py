"""Assembly of the coupled spatial (vertical + lateral) train-track-bridge model of one run (arrays only).

The 35-DOF cars of :mod:`settlecheck.model.spatial_vehicle` in a train, the wheel-rail contact tables of
:mod:`settlecheck.contact` resampled for the kernel, the lateral track data and the static equilibrium a
run starts from. Time integration: :mod:`settlecheck._kernels.spatial`, driven by
:mod:`settlecheck.analysis.spatial_simulate`. Conventions and equations: docs/spatial.md, 'Coupled spatial
model'.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.config.library import CarData
from settlecheck.config.project import AnalysisSpec
from settlecheck.contact.creep import FRICTION, kalker_coefficients, shear_modulus
from settlecheck.contact.geometry import ContactTable
from settlecheck.contact.hertz import POISSON, YOUNGS_MODULUS, hertz_patch, wheel_curvature_sums
from settlecheck.model import kernel_records as kr
from settlecheck.model import rail as railmod
from settlecheck.model.coupled import (
    Numerics,
    Structure,
    WindowLayout,
    girder_record,
    motion_record,
    static_rail,
    suspension_pattern,
)
from settlecheck.model.spatial_vehicle import DOF_PER_BODY, N_DOF, WS1, SpatialCar, Z, static_wheel_loads

_DEFAULTS = AnalysisSpec()
"""The project schema's ``[analysis]`` defaults: the one copy of the lateral track defaults."""

RAIL_LATERAL_BENDING_STIFFNESS = _DEFAULTS.rail_lateral_bending_stiffness
"""E I_z of the CHN60 rail in lateral bending [N m^2]: E = 2.059e11 Pa, I_z = 5.24e-6 m^4 (Zhai, *Vehicle-Track
Coupled Dynamics*, Springer 2020, DOI 10.1007/978-981-32-9283-3, CHN60 section data; the same I_z in Xu, Zhai
et al., train-bridge model table, *Discrete Dynamics in Nature and Society* 2015, article 436567)."""
FASTENER_LATERAL_STIFFNESS = _DEFAULTS.fastener_lateral_stiffness
"""Lateral pad stiffness per rail seat [N/m] (Zhai 2020, fastener data of the standard track; 3.0e7 N/m also in
*Discrete Dynamics in Nature and Society* 2015, article 436567). Not verified for WJ-7/WJ-8 double-block
fasteners."""
HERTZ_RATIO_LIMIT = 50.0
"""Largest ratio of the Hertz curvature sums B/A (or A/B) used [-]: beyond it (a nearly conformal flange root, or
a sharp edge) the curvature sum is limited, i.e. the patch is taken at this ratio (Kalker's creep table ends
at a/b = 0.1 and 10, reached near a ratio of 30)."""
FASTENER_LATERAL_DAMPING = _DEFAULTS.fastener_lateral_damping
"""Lateral pad damping per rail seat [N s/m] (Zhai 2020, fastener data of the standard track; one source)."""


@dataclass(frozen=True)
class SpatialTrain:
    """A train of 35-DOF cars as kernel arrays.

    Attributes
    ----------
    mass : ndarray (n_cars, 35)
        Diagonal masses [kg, kg m^2].
    stiffness, damping : ndarray (n_cars, 35, 35)
        Suspension K [N/m] and C without the series-joint (Maxwell) dampers [N s/m].
    gravity : ndarray (n_cars, 35)
        Weights on the vertical DOFs (z down) [N].
    maxwell_b : ndarray (n_cars, n_mx, 35)
        Relative-displacement rows of the Maxwell dampers [-].
    maxwell_rate, maxwell_joint : ndarray (n_cars, n_mx)
        k_j / c [1/s] and k_j [N/m].
    ws_dof : ndarray of int64 (n_ws,)
        Flat index of each wheelset's lateral DOF (its five DOFs follow) [-].
    ws_offset : ndarray (n_ws,)
        Distance of each wheelset behind the leading one [m].
    static_load : ndarray (n_ws * 2,)
        Static vertical wheel loads, left then right per wheelset [N].
    car_centre_offset, bogie_arm : ndarray (n_cars,)
        Car centre behind the leading wheelset [m]; half bogie spacing [m].
    wheel_radius : float
        Nominal rolling radius r0 [m] (the same on every car).
    linearisation : str
        How the nonlinear dampers are represented.
    """

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gravity: np.ndarray
    maxwell_b: np.ndarray
    maxwell_rate: np.ndarray
    maxwell_joint: np.ndarray
    ws_dof: np.ndarray
    ws_offset: np.ndarray
    static_load: np.ndarray
    car_centre_offset: np.ndarray
    bogie_arm: np.ndarray
    wheel_radius: float
    linearisation: str

    @property
    def n_cars(self) -> int:
        """Number of cars [-]."""
        return self.mass.shape[0]

    @property
    def length(self) -> float:
        """Leading to trailing wheelset distance [m]."""
        return float(self.ws_offset[-1])

    @property
    def wheel_offset(self) -> np.ndarray:
        """Offset of every wheel (left, right per wheelset) behind the leading wheelset [m]."""
        return np.repeat(self.ws_offset, 2)


def spatial_train_model(
    cars: tuple[SpatialCar, ...],
    car_data: tuple[CarData, ...],
    half_contact_spacing: float,
    *,
    yaw_dampers=True,
    maxwell=True,
) -> SpatialTrain:
    """Kernel arrays of a train of 35-DOF cars (front first; cars not coupled).

    Parameters
    ----------
    cars : tuple of SpatialCar
        The assembled cars.
    car_data : tuple of CarData
        Their vertical data (lengths, overhangs, bogie spacing, wheelbase, wheel radius).
    half_contact_spacing : float
        b0, half the distance of the nominal rolling circles [m] (static split of the wheel loads).
    yaw_dampers : bool
        False removes the anti-yaw dampers (for the hunting check).
    maxwell : bool
        True: the dampers with a series joint are Maxwell elements (joint spring in series with the damper);
        False: plain viscous dampers with their first slope, the linearisation of the vertical model.
    """
    ms, ks, cs, gs, mb, mr, mk, offs, centres, arms, p0 = [], [], [], [], [], [], [], [], [], [], []
    front = 0.0
    for car, cd in zip(cars, car_data, strict=True):
        c = car.damping.copy()
        k = car.stiffness.copy()
        mx = []
        for e in car.elements:
            yaw = e.name.startswith("anti-yaw")
            if yaw and not yaw_dampers:
                c -= e.damping * np.outer(e.b, e.b)
                k -= e.stiffness * np.outer(e.b, e.b)
                continue
            if e.joint > 0 and maxwell:
                c -= e.damping * np.outer(e.b, e.b)
                mx.append(e)
        ms.append(car.mass)
        ks.append(k)
        cs.append(c)
        gs.append(car.gravity)
        mb.append(np.array([e.b for e in mx]).reshape(len(mx), N_DOF))
        mr.append(np.array([e.joint / e.damping for e in mx]))
        mk.append(np.array([e.joint for e in mx]))
        centre = front + cd.overhang_front + cd.half_bogie_spacing
        centres.append(centre)
        offs.extend(centre - car.body_offset[WS1:])
        arms.append(cd.half_bogie_spacing)
        p0.extend(static_wheel_loads(car, half_contact_spacing).ravel())
        front += cd.length
    n_mx = {len(m) for m in mr}
    if len(n_mx) != 1:
        raise ValueError("every car of a spatial train needs the same set of series-joint dampers")
    offs = np.array(offs)
    lead = offs[0]
    n_cars = len(cars)
    ws_dof = np.array([c * N_DOF + DOF_PER_BODY * (WS1 + j) for c in range(n_cars) for j in range(4)], dtype=np.int64)
    return SpatialTrain(
        np.array(ms),
        np.array(ks),
        np.array(cs),
        np.array(gs),
        np.ascontiguousarray(np.array(mb)),
        np.array(mr),
        np.array(mk),
        ws_dof,
        offs - lead,
        np.array(p0),
        np.array(centres) - lead,
        np.array(arms),
        float(car_data[0].wheel_radius),
        cars[0].linearisation,
    )


@dataclass(frozen=True)
class ContactArrays:
    """Contact tables resampled for the kernel (columns: :data:`settlecheck._kernels.spatial.N_TABLE_COLUMNS`).

    Attributes
    ----------
    table : ndarray (n_y, 14)
        Rigid centre drop [m, down], rigid roll [rad]; per side (left, right): rolling radius [m], cos and sin of
        the contact angle [-], Hertz constant [m/N^(2/3)], f11 / N^(2/3), f22 / N^(2/3) [N^(1/3)].
    y0, dy : float
        First lateral shift and step [m].
    r0, b0 : float
        Nominal rolling radius and half rolling-circle spacing [m].
    friction : float
        mu [-].
    flange_clearance : float
        Smallest shift with a flange contact [m].
    """

    table: np.ndarray
    y0: float
    dy: float
    r0: float
    b0: float
    friction: float
    flange_clearance: float

    def kernel_record(self) -> kr.SpatialContact:
        """The contact record of the kernel."""
        return kr.SpatialContact(self.table, self.y0, self.dy, self.r0, self.b0, self.friction)


def contact_arrays(
    table: ContactTable,
    friction: float = FRICTION,
    hertz_constant: float | None = None,
    youngs: float = YOUNGS_MODULUS,
    poisson: float = POISSON,
) -> ContactArrays:
    """Kernel contact arrays from a rigid contact table (uniform in y).

    Parameters
    ----------
    table : ContactTable
    friction : float
        mu [-].
    hertz_constant : float, optional
        Replace the profile Hertz constants by one constant G [m/N^(2/3)] (e.g. the vertical model's Zhai
        constant); the patch semi-axes for the creep coefficients still come from the profiles.
    """
    y = np.asarray(table.y, dtype=float)
    dy = float(y[1] - y[0])
    if not np.allclose(np.diff(y), dy, rtol=1e-6, atol=1e-12):
        raise ValueError("the contact table must be uniform in y")
    g_sh = shear_modulus(youngs, poisson)
    cols = [-np.asarray(table.centre_height), np.asarray(table.roll)]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        a_sum, b_sum = wheel_curvature_sums(
            getattr(table, f"r_{side}"),
            np.tan(getattr(table, f"delta_{side}") - sign * table.roll),
            getattr(table, f"curvature_wheel_{side}"),
            getattr(table, f"curvature_rail_{side}"),
        )
        # near-conformal (flange root) or very sharp contacts: curvature ratio limited to HERTZ_RATIO_LIMIT
        b_sum = np.clip(b_sum, a_sum / HERTZ_RATIO_LIMIT, a_sum * HERTZ_RATIO_LIMIT)
        g, a1, b1, c11, c22 = (np.empty(len(y)) for _ in range(5))
        for i in range(len(y)):
            p = hertz_patch(float(a_sum[i]), float(b_sum[i]), 1.0, youngs, poisson)
            g[i], a1[i], b1[i] = p.hertz_constant, p.a, p.b
            c11[i], c22[i], _c23, _c33, _ = kalker_coefficients(a1[i], b1[i], poisson)
        if hertz_constant is not None:
            g = np.full(len(y), hertz_constant)
        delta = np.asarray(getattr(table, f"delta_{side}"))
        cols += [
            getattr(table, f"r_{side}"),
            np.cos(delta),
            np.sin(delta),
            g,
            g_sh * a1 * b1 * c11,
            g_sh * a1 * b1 * c22,
        ]
    return ContactArrays(
        np.ascontiguousarray(np.stack(cols, axis=1)),
        float(y[0]),
        dy,
        float(table.nominal_radius),
        float(table.rolling_circle_spacing / 2),
        float(friction),
        table.flange_clearance(),
    )


def static_state(
    train: SpatialTrain,
    contact: ContactArrays,
    win_z: railmod.RailWindow,
    win_y: railmod.RailWindow,
    win_x0: float,
    x_lead0: float,
    excitation: np.ndarray,
    grid_x: np.ndarray,
):
    """Static rails (vertical, lateral; 2 lanes each, flat (n_dof * 2,)) and cars (n_cars * 35,) at t = 0.

    The rails deflect under the static wheel loads (vertical P0, lateral the normal-force components
    +-N0 sin delta0 pushing the rails outwards); each wheelset sits on its rails with the static Hertz
    compression, centred on the track centre line of the excitation; the rest of each car is in suspension
    equilibrium with its wheelsets held.
    """
    tab = contact.table
    j0 = int(round(-contact.y0 / contact.dy))
    x_ws = x_lead0 - train.ws_offset
    uz = np.zeros((win_z.n_dof, 2))
    uy = np.zeros((win_y.n_dof, 2))
    zr = np.zeros((len(x_ws), 2))
    p0 = train.static_load.reshape(-1, 2)
    d_stat = np.zeros_like(p0)
    for s in range(2):
        c0 = 2 + 6 * s
        cos0, sin0, g0 = tab[j0, c0 + 1], tab[j0, c0 + 2], tab[j0, c0 + 3]
        n0 = p0[:, s] / cos0
        d_stat[:, s] = g0 * n0 ** (2 / 3) / cos0
        sign = 1.0 if s == 0 else -1.0
        uz[:, s], zr[:, s] = static_rail(win_z, win_x0, x_lead0, train.ws_offset, p0[:, s])
        uy[:, s], _ = static_rail(win_y, win_x0, x_lead0, train.ws_offset, sign * n0 * sin0)
    irr = np.stack([np.interp(x_ws, grid_x, excitation[:, k]) for k in range(4)], axis=1)
    nd = N_DOF
    x = np.zeros(train.n_cars * nd)
    for i, w in enumerate(train.ws_dof):
        t_left = zr[i, 0] + irr[i, 0] + d_stat[i, 0]
        t_right = zr[i, 1] + irr[i, 1] + d_stat[i, 1]
        x[w] = 0.5 * (irr[i, 2] + irr[i, 3])
        x[w + 1] = 0.5 * (t_left + t_right)
        x[w + 2] = (t_right - t_left) / (2 * contact.b0)
    for c in range(train.n_cars):
        held = np.arange(WS1 * DOF_PER_BODY, nd)
        free = np.arange(WS1 * DOF_PER_BODY)
        k = train.stiffness[c]  # the Maxwell dampers carry no static load
        xc = x[c * nd : (c + 1) * nd]
        rhs = train.gravity[c][free] - k[np.ix_(free, held)] @ xc[held]
        xc[free] = np.linalg.lstsq(k[np.ix_(free, free)], rhs, rcond=None)[0]
    return np.ascontiguousarray(uz).ravel(), np.ascontiguousarray(uy).ravel(), x


def wheelset_vertical_dofs(train: SpatialTrain) -> np.ndarray:
    """Flat index of every wheelset's vertical DOF [-]."""
    return train.ws_dof + Z


def _nonzero_index(b: np.ndarray) -> np.ndarray:
    """Indices of the non-zero entries of every row b[car, m, :] (n_cars, n_mx, k), padded with -1 [-]."""
    nz = b != 0
    k = max(1, int(nz.sum(axis=2).max(initial=0)))
    out = -np.ones(b.shape[:2] + (k,), dtype=np.int64)
    for c in range(b.shape[0]):
        for m in range(b.shape[1]):
            idx = np.flatnonzero(nz[c, m])
            out[c, m, : len(idx)] = idx
    return out


def lane_stack(per_run: list[np.ndarray], width: int) -> np.ndarray:
    """Flat kernel array of several runs, the lanes innermost: rows of ``width`` values per run, (n_rows, L,
    width) raveled; ``per_run`` holds each run's flat array of n_rows * width values (any unit)."""
    return np.ascontiguousarray(
        np.stack([np.asarray(a, dtype=float).reshape(-1, width) for a in per_run], axis=1)
    ).ravel()


def spatial_kernel_inputs(
    train: SpatialTrain,
    contact: ContactArrays,
    rails: kr.SpatialRails,
    structure: Structure,
    lay: WindowLayout,
    numerics: Numerics,
    motion: tuple[float, float],
    excitation: kr.Excitation,
    starts: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> tuple:
    """The records of one call of the spatial kernel for ``L = len(starts)`` runs (lanes)
    (:mod:`settlecheck.model.kernel_records`).

    Parameters
    ----------
    train, contact, rails, structure, lay, numerics
        The cars, the contact tables, the vertical and lateral rails, the girders (per rail), the window layout
        and the numerics of the runs.
    motion : (float, float)
        Speed [m/s] and leading-wheelset position at t = 0 [m].
    excitation : Excitation
        The four rail excitation components of every run [m] (:func:`lane_stack` of the (n_x, 4) grids).
    starts : list of (ndarray, ndarray, ndarray)
        Static start of every run (:func:`static_state`): vertical and lateral rails (n_dof * 2,) [m, rad], cars
        (n_cars * 35,) [m, rad].

    Returns
    -------
    tuple
        (SpatialVehicle, SpatialContact, SpatialRails, Girders, Excitation, Motion, SpatialState,
        SpatialOutputs), the argument order of the kernel after its lanes tuple.
    """
    n_lanes = len(starts)
    uz = lane_stack([st[0] for st in starts], 2)
    uy = lane_stack([st[1] for st in starts], 2)
    xv = lane_stack([st[2] for st in starts], 1)
    nz_row, nz_col = suspension_pattern(train.stiffness, train.damping)
    vehicle = kr.SpatialVehicle(
        mass=train.mass,
        stiffness=train.stiffness,
        damping=train.damping,
        gravity=train.gravity,
        nz_row=nz_row,
        nz_col=nz_col,
        maxwell_b=train.maxwell_b,
        maxwell_rate=train.maxwell_rate,
        maxwell_joint=train.maxwell_joint,
        maxwell_index=_nonzero_index(train.maxwell_b),
        ws_dof=train.ws_dof,
        ws_offset=train.ws_offset,
        static_load=train.static_load,
    )
    m = structure.modes
    n_q = m.modal_mass.size * 2 * n_lanes
    state = kr.SpatialState(
        x_veh=xv,
        v_veh=np.zeros(xv.size),
        maxwell=np.zeros(train.maxwell_rate.size * n_lanes),
        rail_z=kr.RailState(uz, np.zeros(uz.size), np.zeros(uz.size)),
        rail_y=kr.RailState(uy, np.zeros(uy.size), np.zeros(uy.size)),
        q=np.zeros(n_q),
        qd=np.zeros(n_q),
    )
    n_out, n_cars, n_ws, n_g = lay.n_out, train.n_cars, train.ws_dof.size, m.modal_mass.shape[0]
    outputs = kr.SpatialOutputs(
        carbody=np.zeros((n_out, n_cars, 2, n_lanes)),
        carbody_lateral=np.zeros((n_out, n_cars, 3, n_lanes)),
        bogie=np.zeros((n_out, n_cars, 2, n_lanes)),
        wheel_forces=np.zeros((n_out, n_ws * 4, n_lanes)),
        girder=np.zeros((n_out, n_g, 2 + m.modal_mass.shape[1], n_lanes)),  # mid-span disp, acc; modal accelerations
        rail=np.zeros((n_out, n_lanes)),
        wheelset_shift=np.zeros((n_out, n_ws, n_lanes)),
    )
    kmotion = motion_record(numerics, lay, *motion)
    return vehicle, contact.kernel_record(), rails, girder_record(structure), excitation, kmotion, state, outputs
