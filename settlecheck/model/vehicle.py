"""Vehicle models as arrays: mass, stiffness and damping blocks per car, wheel DOFs and positions.

The 10-DOF vertical car (car body bounce/pitch, two bogies bounce/pitch, four wheelsets bounce) is
built from the *full physical* data of :class:`settlecheck.config.library.CarData`; the reduction to
the half vehicle carried by one rail happens here, visibly, in :func:`half_car`. Pitch angles are
positive nose-down: a point at longitudinal offset s (positive forward) of a body moves z + s*theta
(z positive downward).

The kernel only sees generic blocks (``n_dof_per_car`` may differ for a later spatial model or the
sprung-mass benchmark vehicle), so nothing downstream is tied to 10 DOF.

The equations of motion of a car are Eq. (V1) of docs/theory.md, "Vehicle model".

References
----------
Zhai, W. (2020). *Vehicle-Track Coupled Dynamics: Theory and Applications*. Springer, Singapore.
DOI 10.1007/978-981-32-9283-3.
Zhai, W., Wang, K., Cai, C. (2009). Fundamentals of vehicle-track coupled dynamics. *Vehicle System Dynamics*
47(11), 1349-1376. DOI 10.1080/00423110802621561.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.config.library import G_ACCEL, CarData

HALF_VEHICLE_SHARE = 0.5
"""One rail carries half of the car: masses and inertias are halved, one axle box per wheelset and one
air spring per bogie act on it (docs/theory.md, "Vehicle model")."""


@dataclass(frozen=True)
class VehicleModel:
    """A train (one rail) as arrays.

    Attributes
    ----------
    mass : ndarray, shape (n_cars, n)
        Diagonal mass per car DOF [kg or kg m^2].
    stiffness, damping : ndarray, shape (n_cars, n, n)
        Suspension matrices per car [N/m, N s/m].
    gravity : ndarray, shape (n_cars, n)
        Gravity load per DOF [N].
    wheel_dof : ndarray of int, shape (n_wheels,)
        Flat DOF index (car * n + local) of each wheel, front to rear.
    wheel_offset : ndarray, shape (n_wheels,)
        Distance of each wheel behind the leading wheel [m].
    wheel_car : ndarray of int
        Car of each wheel.
    hertz_g : ndarray, shape (n_wheels,)
        Hertz constant G [m/N^(2/3)].
    static_load : ndarray, shape (n_wheels,)
        Static wheel load P0 [N] (from the static solution of each car).
    car_centre_offset : ndarray, shape (n_cars,)
        Distance of each car centre behind the leading wheel [m].
    bogie_arm : ndarray, shape (n_cars,)
        Half bogie spacing l_c [m] (car-body floor over the bogie centres), 0 for cars without pitch.
    body_dofs : ndarray of int64, shape (n_cars, 2)
        Flat DOF index of each car body's bounce and pitch (-1: the car has no such DOF); the output channels.
    bogie_dofs : ndarray of int64, shape (n_cars, 2)
        Flat DOF index of the front and rear bogie frame's bounce (-1: none).
    """

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gravity: np.ndarray
    wheel_dof: np.ndarray
    wheel_offset: np.ndarray
    wheel_car: np.ndarray
    hertz_g: np.ndarray
    static_load: np.ndarray
    car_centre_offset: np.ndarray
    bogie_arm: np.ndarray
    body_dofs: np.ndarray
    bogie_dofs: np.ndarray

    @property
    def n_cars(self) -> int:
        """Number of cars [-]."""
        return self.mass.shape[0]

    @property
    def dof_per_car(self) -> int:
        """DOFs per car [-]."""
        return self.mass.shape[1]

    @property
    def length(self) -> float:
        """Leading to trailing wheel distance [m]."""
        return float(self.wheel_offset[-1])


HALF_CAR_BODY_DOFS = (0, 1)
"""Local DOFs of the car body's bounce and pitch in :func:`half_car`."""
HALF_CAR_BOGIE_DOFS = (2, 4)
"""Local DOFs of the front and rear bogie frame's bounce in :func:`half_car`."""
HALF_CAR_WHEEL_DOFS = (6, 7, 8, 9)
"""Local DOFs of the four wheelsets' bounce in :func:`half_car`, front first."""
HALF_CAR_DOFS = 10
"""DOFs of the half car [-]."""


def hertz_constant(radius: float, profile: str) -> float:
    """Hertz constant G [m/N^(2/3)] of Zhai's tread formulas.

    Zhai, Vehicle-Track Coupled Dynamics, Springer 2020; docs/theory.md, "Wheel–rail contact".

    Parameters
    ----------
    radius : float
        Wheel rolling radius R [m].
    profile : {"worn", "conical"}
        LM (worn) tread: G = 3.86 R^-0.115 1e-8; conical: G = 4.57 R^-0.149 1e-8.
    """
    if profile == "worn":
        return 3.86e-8 * radius**-0.115
    return 4.57e-8 * radius**-0.149


def _spring(n: int, pairs: list[tuple[int, float]]) -> np.ndarray:
    """Outer product c c^T of a connection vector (elongation = c . X)."""
    c = np.zeros(n)
    for dof, coef in pairs:
        c[dof] += coef
    return np.outer(c, c)


def half_car(car: CarData) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """10-DOF half-car matrices for one rail from full physical data.

    DOFs: [z_c, theta_c, z_t1, theta_t1, z_t2, theta_t2, z_w1, z_w2, z_w3, z_w4] (:data:`HALF_CAR_BODY_DOFS`,
    :data:`HALF_CAR_BOGIE_DOFS`, :data:`HALF_CAR_WHEEL_DOFS`); bogie 1 and wheel 1 in front. Returns mass
    (10,), stiffness (10, 10), damping (10, 10), gravity (10,) and wheel longitudinal positions relative to the
    car centre s_w (4,) [m].
    """
    h = HALF_VEHICLE_SHARE
    lc, lt = car.half_bogie_spacing, car.half_wheelbase
    mass = np.array(
        [
            h * car.car_body_mass,
            h * car.car_body_pitch_inertia,
            h * car.bogie_mass,
            h * car.bogie_pitch_inertia,
            h * car.bogie_mass,
            h * car.bogie_pitch_inertia,
        ]
        + [h * car.wheelset_mass] * 4
    )
    k = np.zeros((10, 10))
    c = np.zeros((10, 10))
    # secondary: one air spring per bogie on this side, between body at s = +-lc and the bogie centre
    for j, s in enumerate((lc, -lc)):
        conn = _spring(10, [(0, 1.0), (1, s), (2 + 2 * j, -1.0)])
        k += car.secondary_stiffness * conn
        c += car.secondary_damping * conn
    # primary: one axle box per wheelset on this side, between bogie at +-lt and the wheelset
    for j in range(2):
        for i, s in enumerate((lt, -lt)):
            conn = _spring(10, [(2 + 2 * j, 1.0), (3 + 2 * j, s), (6 + 2 * j + i, -1.0)])
            k += car.primary_stiffness * conn
            c += car.primary_damping * conn
    gravity = G_ACCEL * mass * np.array([1, 0, 1, 0, 1, 0, 1, 1, 1, 1])
    s_w = np.array([lc + lt, lc - lt, -lc + lt, -lc - lt])
    return mass, k, c, gravity, s_w


def static_wheel_loads(mass, k, gravity, wheel_local) -> np.ndarray:
    """Wheel loads [N] of one car in static equilibrium with the wheels held at z = 0.

    Solves the suspension statics for the non-wheel DOFs, then P = gravity_w - (K X)_w.
    """
    n = len(mass)
    free = np.setdiff1d(np.arange(n), wheel_local)
    x = np.zeros(n)
    x[free] = np.linalg.solve(k[np.ix_(free, free)], gravity[free])
    return gravity[wheel_local] - (k @ x)[wheel_local]


def train_model(cars: tuple[CarData, ...], wheel_profile: str) -> VehicleModel:
    """Half-vehicle model of a train of ``cars`` (front first); cars are not coupled vertically."""
    ms, ks, cs, gs, offs, wcar, hg, p0, centres, arms = [], [], [], [], [], [], [], [], [], []
    front = 0.0  # distance of the car's front end behind the train's front end [m]
    wheel_local = np.array(HALF_CAR_WHEEL_DOFS)
    for ci, car in enumerate(cars):
        m, k, c, g, s_w = half_car(car)
        ms.append(m)
        ks.append(k)
        cs.append(c)
        gs.append(g)
        centre = front + car.overhang_front + car.half_bogie_spacing
        centres.append(centre)
        offs.extend(centre - s_w)
        wcar.extend([ci] * 4)
        hg.extend([hertz_constant(car.wheel_radius, wheel_profile)] * 4)
        p0.extend(static_wheel_loads(m, k, g, wheel_local))
        arms.append(car.half_bogie_spacing)
        front += car.length
    offs = np.array(offs)
    lead = offs[0]
    return VehicleModel(
        np.array(ms),
        np.array(ks),
        np.array(cs),
        np.array(gs),
        np.array([ci * HALF_CAR_DOFS + j for ci in range(len(cars)) for j in HALF_CAR_WHEEL_DOFS]),
        offs - lead,
        np.array(wcar),
        np.array(hg),
        np.array(p0),
        np.array(centres) - lead,
        np.array(arms),
        np.array([[ci * HALF_CAR_DOFS + j for j in HALF_CAR_BODY_DOFS] for ci in range(len(cars))], dtype=np.int64),
        np.array([[ci * HALF_CAR_DOFS + j for j in HALF_CAR_BOGIE_DOFS] for ci in range(len(cars))], dtype=np.int64),
    )


def sprung_mass_model(
    mass: float, stiffness: float, damping: float, wheel_mass: float, hertz_g: float = 4.25e-8
) -> VehicleModel:
    """A single sprung mass on a spring-damper over one wheel (VBI benchmark vehicle, no halving).

    DOFs: [z_sprung, z_wheel]. Used for the Yang & Wu and moving-force benchmarks.
    """
    m = np.array([[mass, wheel_mass]])
    k = stiffness * np.array([[[1.0, -1.0], [-1.0, 1.0]]])
    c = damping * np.array([[[1.0, -1.0], [-1.0, 1.0]]])
    g = G_ACCEL * m
    p0 = static_wheel_loads(m[0], k[0], g[0], np.array([1]))
    return VehicleModel(
        m,
        k,
        c,
        g,
        np.array([1]),
        np.zeros(1),
        np.zeros(1, dtype=int),
        np.array([hertz_g]),
        p0,
        np.zeros(1),
        np.zeros(1),
        np.array([[0, -1]], dtype=np.int64),
        -np.ones((1, 2), dtype=np.int64),
    )
