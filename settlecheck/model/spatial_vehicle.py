"""The 35-DOF spatial car: mass, stiffness and damping matrices of the linear suspension.

Topology of Zhai, Wang & Cai (2009), "Fundamentals of vehicle-track coupled dynamics", *Vehicle System
Dynamics* 47(11):1349-1376, DOI 10.1080/00423110802621561, and Zhai (2020), *Vehicle-Track Coupled
Dynamics: Theory and Applications*, Springer, DOI 10.1007/978-981-32-9283-3: a car body, two bogie
frames and four wheelsets, each with five DOFs.

**DOF order** (settlecheck's own): bodies [car body, bogie 1 (front), bogie 2, wheelsets 1-4 (front to
rear)], each as (y, z, phi, beta, psi) = (lateral, vertical, roll, pitch, yaw); 35 DOFs, index
``5 * body + k``. For a wheelset the fourth DOF is the spin perturbation about the axle (J_wy), which no
suspension element sees (the axle boxes do not spin).

**Axes**: x forward, y to the left, z *downwards* for the vertical DOF (as in the vertical model of
:mod:`settlecheck.model.vehicle`); the rotations are right-handed about (x forward, y left, z up), so a
point of a body at offsets (s forward, e left, h up) from its centre of gravity moves

    dx = -e psi + h beta,   dy = y + s psi - h phi,   dz = z + s beta - e phi   (z down),

i.e. pitch is positive nose-down (as in the vertical model), roll positive left side up, yaw positive
nose to the left.

**Elements**: every suspension element is linear, F = k d + c d' along its direction with the relative
displacement d = b . q of its two end points (each at its own height, as in the source). K = sum k b b^T,
C = sum c b b^T. A damper with a series joint (Maxwell element) enters C with its first (small-velocity)
slope, valid below its corner frequency k_j / (2 pi c); it is also returned with its joint so that a
state-space model can carry the series spring (:attr:`SpatialCar.maxwell`).

**Longitudinal DOFs**: the 35-DOF car has none (constant speed). The longitudinal elements (primary x,
axle-box arms, air-spring shear, traction rods) would then act through the pitch lever arms of their
heights only and stiffen the body pitch spuriously; here the longitudinal displacements of the car body
and the two frames are kept as quasi-static (massless) coordinates and condensed out statically
(Guyan reduction of K and, with the same transformation, of C), the wheelsets being held longitudinally.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.config.library import G_ACCEL, CarData
from settlecheck.config.spatial_data import SpatialCarData

N_BODIES = 7
DOF_PER_BODY = 5
N_DOF = N_BODIES * DOF_PER_BODY
BODY_NAMES = ("car body", "bogie 1", "bogie 2", "wheelset 1", "wheelset 2", "wheelset 3", "wheelset 4")
DOF_NAMES = ("y", "z", "phi", "beta", "psi")
Y, Z, PHI, BETA, PSI = range(5)
CAR, BOGIE1, BOGIE2, WS1 = 0, 1, 2, 3
_N_EXT = N_DOF + 3  # + longitudinal x of car body and frames (condensed)


def dof(body: int, k: int) -> int:
    """Index of DOF ``k`` (0..4: y, z, phi, beta, psi) of ``body`` (0 car body, 1-2 bogies, 3-6 wheelsets)."""
    return DOF_PER_BODY * body + k


@dataclass(frozen=True)
class Element:
    """One linear suspension element.

    Attributes
    ----------
    name : str
    direction : {"x", "y", "z", "roll"}
    b : ndarray, shape (35,)
        Relative displacement d = b . q [m or rad per DOF unit] after condensation.
    stiffness, damping : float
        k [N/m or N m/rad] and c (first slope) [N s/m].
    joint : float
        Series joint stiffness of a Maxwell damper [N/m], 0 for none.
    """

    name: str
    direction: str
    b: np.ndarray
    stiffness: float
    damping: float
    joint: float = 0.0


@dataclass(frozen=True)
class SpatialCar:
    """Linear 35-DOF car.

    Attributes
    ----------
    mass : ndarray, shape (35,)
        Diagonal mass [kg, kg m^2].
    stiffness, damping : ndarray, shape (35, 35)
        Suspension K [N/m, N m/rad] and C [N s/m] (Maxwell dampers with their first slope).
    gravity : ndarray, shape (35,)
        Weight on the vertical DOFs (z down) [N].
    elements : tuple of Element
    body_height : ndarray, shape (7,)
        CG heights above the rail top [m].
    body_offset : ndarray, shape (7,)
        Longitudinal CG positions from the car centre, positive forward [m].
    linearisation : str
        How the nonlinear dampers are represented.
    """

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gravity: np.ndarray
    elements: tuple[Element, ...]
    body_height: np.ndarray
    body_offset: np.ndarray
    linearisation: str

    @property
    def maxwell(self) -> tuple[Element, ...]:
        """The dampers with a series joint."""
        return tuple(e for e in self.elements if e.joint > 0)


def _point(n: int, body: int, direction: str, s: float, e: float, h: float, *, wheelset: bool) -> np.ndarray:
    """Displacement of a body point along ``direction`` as a row over the extended coordinates."""
    r = np.zeros(n)
    i = DOF_PER_BODY * body
    if direction == "x":
        r[i + PSI] = -e
        if not wheelset:
            r[i + BETA] = h
            r[N_DOF + body] = 1.0  # quasi-static longitudinal coordinate (car body, frames)
    elif direction == "y":
        r[i + Y] = 1.0
        r[i + PSI] = s
        r[i + PHI] = -h
    elif direction == "z":
        r[i + Z] = 1.0
        r[i + PHI] = -e
        if not wheelset:
            r[i + BETA] = s
    elif direction == "roll":
        r[i + PHI] = 1.0
    return r


def _primary_elements(connect, car: CarData, sp: SpatialCarData, j: int, bogie: int, offsets, r0: float) -> None:
    """The primary suspension and axle-box arms of bogie ``j`` (front and rear axle, both sides), in the order the
    assembly sums them."""
    xb = offsets[bogie]
    for i in range(2):
        ws = WS1 + 2 * j + i
        sa = 1.0 if i == 0 else -1.0  # front / rear axle of the bogie
        xa = offsets[ws]
        for side in (1.0, -1.0):
            e = side * sp.primary_half_span
            tag = f"b{j + 1}a{i + 1}{'L' if side > 0 else 'R'}"
            hp = sp.primary_height
            connect(f"primary x {tag}", "x", bogie, ws, xa, e, hp, r0, sp.primary_stiffness_x, 0.0)
            connect(f"primary y {tag}", "y", bogie, ws, xa, e, hp, r0, sp.primary_stiffness_y, 0.0)
            connect(
                f"primary z {tag}",
                "z",
                bogie,
                ws,
                xa,
                e,
                hp,
                r0,
                car.primary_stiffness,
                sp.primary_damping_z_parallel,
            )
            xn = xb + sa * sp.arm_offset
            connect(f"arm x {tag}", "x", bogie, ws, xn, e, sp.arm_height, sp.arm_height, sp.arm_stiffness_x, 0.0)
            connect(f"arm y {tag}", "y", bogie, ws, xn, e, sp.arm_height, sp.arm_height, sp.arm_stiffness_y, 0.0)
            if sp.primary_damper > 0:
                xd = xb + sa * sp.primary_damper_offset
                connect(
                    f"primary damper {tag}",
                    "z",
                    bogie,
                    ws,
                    xd,
                    e,
                    hp,
                    r0,
                    0.0,
                    sp.primary_damper,
                    sp.primary_damper_joint,
                )


def _secondary_elements(connect, car: CarData, sp: SpatialCarData, j: int, bogie: int, offsets, heights) -> None:
    """The secondary suspension of bogie ``j``: air springs, lateral and anti-yaw dampers, anti-roll bar and
    traction rod, in the order the assembly sums them."""
    xb = offsets[bogie]
    for side in (1.0, -1.0):
        tag = f"b{j + 1}{'L' if side > 0 else 'R'}"
        e2 = side * sp.secondary_half_span
        hu, hl = sp.secondary_height_upper, sp.secondary_height_lower
        connect(f"air spring x {tag}", "x", CAR, bogie, xb, e2, hu, hl, sp.secondary_stiffness_x, 0.0)
        connect(f"air spring y {tag}", "y", CAR, bogie, xb, e2, hu, hl, sp.secondary_stiffness_y, 0.0)
        connect(f"air spring z {tag}", "z", CAR, bogie, xb, e2, hu, hl, car.secondary_stiffness, car.secondary_damping)
        if sp.lateral_damper > 0:
            # two per bogie at +-offset, anti-symmetric between the bogies
            xd = xb + side * (1.0 if j == 0 else -1.0) * sp.lateral_damper_offset
            connect(
                f"lateral damper {tag}",
                "y",
                CAR,
                bogie,
                xd,
                e2,
                sp.lateral_damper_height_body,
                sp.lateral_damper_height_frame,
                0.0,
                sp.lateral_damper,
                sp.lateral_damper_joint,
            )
        if sp.yaw_damper > 0:
            e3 = side * sp.yaw_damper_half_span
            hy = sp.yaw_damper_height
            connect(f"anti-yaw damper {tag}", "x", CAR, bogie, xb, e3, hy, hy, 0.0, sp.yaw_damper, sp.yaw_damper_joint)
    connect(
        f"anti-roll bar b{j + 1}",
        "roll",
        CAR,
        bogie,
        xb,
        0.0,
        heights[CAR],
        heights[bogie],
        sp.anti_roll_stiffness,
        0.0,
    )
    connect(
        f"traction rod b{j + 1}",
        "x",
        CAR,
        bogie,
        xb,
        0.0,
        sp.traction_rod_height_body,
        sp.traction_rod_height_frame,
        sp.traction_rod_stiffness,
        0.0,
    )


def spatial_car(car: CarData, sp: SpatialCarData) -> SpatialCar:
    """Assemble the 35-DOF car from its vertical data ``car`` and spatial data ``sp``.

    Parameters
    ----------
    car : CarData
        Masses, pitch inertias, vertical springs k_pz, k_sz and c_sz, l_c, l_t, R0 (full physical vehicle).
    sp : SpatialCarData
        Roll/yaw inertias, heights, spans and the lateral and longitudinal elements.
    """
    lc, lt, r0 = car.half_bogie_spacing, car.half_wheelbase, car.wheel_radius
    heights = np.array([sp.height_car_body, sp.height_bogie, sp.height_bogie] + [r0] * 4)
    offsets = np.array([0.0, lc, -lc, lc + lt, lc - lt, -lc + lt, -lc - lt])
    raw: list[tuple[str, str, np.ndarray, float, float, float]] = []

    def connect(name, direction, upper, lower, x_abs, e, h_abs_upper, h_abs_lower, k, c, joint=0.0):
        """Element between ``upper`` and ``lower`` at the absolute longitudinal position x_abs (from the car
        centre), lateral offset e, and end heights above the rail top."""
        b = _point(
            _N_EXT, upper, direction, x_abs - offsets[upper], e, h_abs_upper - heights[upper], wheelset=upper >= WS1
        )
        b = b - _point(
            _N_EXT, lower, direction, x_abs - offsets[lower], e, h_abs_lower - heights[lower], wheelset=lower >= WS1
        )
        raw.append((name, direction, b, k, c, joint))

    for j, bogie in enumerate((BOGIE1, BOGIE2)):
        _primary_elements(connect, car, sp, j, bogie, offsets, r0)
        _secondary_elements(connect, car, sp, j, bogie, offsets, heights)

    k_ext = sum(k * np.outer(b, b) for _n, _d, b, k, _c, _j in raw)
    c_ext = sum(c * np.outer(b, b) for _n, _d, b, _k, c, _j in raw)
    # static condensation of the longitudinal coordinates: x = -Kxx^-1 Kxq q, q_ext = T q
    q, x = slice(0, N_DOF), slice(N_DOF, _N_EXT)
    t = np.vstack([np.eye(N_DOF), -np.linalg.solve(k_ext[x, x], k_ext[x, q])])
    stiffness = t.T @ k_ext @ t
    damping = t.T @ c_ext @ t
    stiffness = 0.5 * (stiffness + stiffness.T)
    damping = 0.5 * (damping + damping.T)
    elements = tuple(Element(n, d, t.T @ b, k, c, j) for n, d, b, k, c, j in raw)

    mass = np.zeros(N_DOF)
    inertia = [
        (car.car_body_mass, sp.car_body_roll_inertia, car.car_body_pitch_inertia, sp.car_body_yaw_inertia),
        (car.bogie_mass, sp.bogie_roll_inertia, car.bogie_pitch_inertia, sp.bogie_yaw_inertia),
        (car.bogie_mass, sp.bogie_roll_inertia, car.bogie_pitch_inertia, sp.bogie_yaw_inertia),
    ] + [(car.wheelset_mass, sp.wheelset_roll_inertia, sp.wheelset_spin_inertia, sp.wheelset_yaw_inertia)] * 4
    for body, (m, jx, jy, jz) in enumerate(inertia):
        mass[dof(body, Y)] = mass[dof(body, Z)] = m
        mass[dof(body, PHI)], mass[dof(body, BETA)], mass[dof(body, PSI)] = jx, jy, jz
    gravity = np.zeros(N_DOF)
    gravity[Z::DOF_PER_BODY] = G_ACCEL * mass[Z::DOF_PER_BODY]
    lin = (
        "Dampers with a series joint enter C with their first (small-velocity) slope and are listed with the "
        "joint (Maxwell elements) for state-space use. " + car.damping_linearisation
    )
    return SpatialCar(mass, stiffness, damping, gravity, elements, heights, offsets, lin)


def wheelset_dofs() -> np.ndarray:
    """Indices of all wheelset DOFs (bodies 3-6)."""
    return np.arange(dof(WS1, 0), N_DOF)


def static_wheel_loads(model: SpatialCar, half_gauge: float) -> np.ndarray:
    """Wheel loads (left, right) per wheelset [N], shape (4, 2), with the wheelsets held in place.

    Solves the suspension statics for the car body and frames under gravity; the reaction on each wheelset
    (its weight plus the primary forces) is split between its wheels by the vertical force and roll moment
    balance about the contact points at +-``half_gauge`` [m] (lateral distance of the contacts from the
    track centre).
    """
    ws = wheelset_dofs()
    free = np.setdiff1d(np.arange(N_DOF), ws)
    k = model.stiffness
    # the free-car rigid motions (lateral, yaw) are not loaded by gravity: solve by least squares
    q = np.zeros(N_DOF)
    q[free] = np.linalg.lstsq(k[np.ix_(free, free)], model.gravity[free], rcond=None)[0]
    reaction = model.gravity - k @ q
    out = np.empty((4, 2))
    for w in range(4):
        fz = reaction[dof(WS1 + w, Z)]
        mx = reaction[dof(WS1 + w, PHI)]  # moment about x (roll, left side up positive)
        # z down: a roll moment mx = half_gauge (P_R - P_L) for loads P pushing down at +-half_gauge
        out[w] = 0.5 * fz - mx / (2 * half_gauge), 0.5 * fz + mx / (2 * half_gauge)
    return out


def spatial_train(spatial, n_cars: int | None = None) -> tuple[SpatialCar, ...]:
    """35-DOF cars of a train from a spatial vehicle data set (library id or loaded data).

    Parameters
    ----------
    spatial : str or SpatialVehicleData
        Spatial vehicle (its ``vertical_vehicle`` supplies the vertical car data of every car).
    n_cars : int, optional
        Number of cars [-]; the formation repeated cyclically (default: the formation).
    """
    from settlecheck.config import library

    sp = library.load("spatial_vehicles", spatial) if isinstance(spatial, str) else spatial
    vehicle = library.load("vehicles", sp.vertical_vehicle, key="vertical_vehicle")
    cars = vehicle.car_sequence(len(vehicle.formation) if n_cars is None else n_cars)
    built: dict[int, SpatialCar] = {}
    out = []
    for car in cars:
        if id(car) not in built:
            built[id(car)] = spatial_car(car, sp.car)
        out.append(built[id(car)])
    return tuple(out)
