"""Eigen-analysis of the cars and the girders as the model builds them: the car-body bounce and pitch modes of
every car type (the half car of :func:`settlecheck.model.vehicle.half_car` with the wheelsets fixed) and the
vertical modes of every girder type (:func:`settlecheck.model.girder.girder_modes`), as typed rows for the
report's natural-frequency tables."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from settlecheck.config.library import CarData
from settlecheck.model.girder import girder_modes
from settlecheck.model.vehicle import half_car

CAR_BODY_DOFS = 6
"""Car body (bounce, pitch) and two bogies (bounce, pitch): the DOFs kept free when the wheelsets are fixed."""


@dataclass(frozen=True)
class Mode:
    """One damped mode of a linear system.

    Attributes
    ----------
    frequency_hz : float
        Undamped natural frequency |lambda| / (2 pi) [Hz].
    damped_frequency_hz : float
        Im(lambda) / (2 pi) [Hz].
    damping_ratio : float
        -Re(lambda) / |lambda| [-].
    shape : ndarray
        Displacement part of the eigenvector, normalised to unit largest modulus [-].
    """

    frequency_hz: float
    damped_frequency_hz: float
    damping_ratio: float
    shape: np.ndarray


def damped_modes(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray) -> list[Mode]:
    """Underdamped modes of M x'' + C x' + K x = 0 from the first-order (state-space) eigenproblem.

    Parameters
    ----------
    mass : ndarray, shape (n,)
        Diagonal mass [kg or kg m^2].
    damping, stiffness : ndarray, shape (n, n)
        [N s/m, N/m] (rotational DOFs in the consistent units).

    Returns
    -------
    list of Mode
        One entry per complex-conjugate pair (overdamped real roots are dropped), by increasing frequency.
    """
    n = len(mass)
    minv = 1.0 / np.asarray(mass, dtype=float)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -minv[:, None] * stiffness
    a[n:, n:] = -minv[:, None] * damping
    lam, vec = scipy.linalg.eig(a)
    modes = []
    for i in np.nonzero(lam.imag > 1e-9 * np.abs(lam))[0]:
        w = abs(lam[i])
        shape = vec[:n, i]
        shape = shape / shape[np.argmax(np.abs(shape))]
        modes.append(Mode(float(w / (2 * np.pi)), float(lam[i].imag / (2 * np.pi)), float(-lam[i].real / w), shape))
    return sorted(modes, key=lambda m: m.frequency_hz)


def car_body_modes(car: CarData) -> dict[str, Mode]:
    """Car-body bounce and pitch modes of one car with the wheelsets fixed.

    The 10-DOF half car of the model (one rail, half the car) is reduced to its six car-body and bogie
    DOFs by holding the four wheelsets at rest (rigid track). The bounce mode is the one whose kinetic
    energy is most in the car-body bounce DOF, the pitch mode the one most in the car-body pitch DOF.

    Parameters
    ----------
    car : CarData
        Full physical car data.

    Returns
    -------
    dict
        ``{"bounce": Mode, "pitch": Mode}``.
    """
    m, k, c, _, _ = half_car(car)
    free = slice(0, CAR_BODY_DOFS)
    modes = damped_modes(m[free], c[free, free], k[free, free])
    energy = [np.abs(md.shape) ** 2 * m[free] for md in modes]
    share = [e / e.sum() for e in energy]
    bounce = modes[int(np.argmax([s[0] for s in share]))]
    pitch = modes[int(np.argmax([s[1] for s in share]))]
    return {"bounce": bounce, "pitch": pitch}


@dataclass(frozen=True)
class GirderFrequencies:
    """The vertical modes of one girder type of the project.

    Attributes
    ----------
    id, name : str
        Girder data set.
    lines : tuple of str
        The girder lines that use it.
    span_m : float
        Span [m].
    ei_nm2 : float
        Bending stiffness EI [N m^2].
    mass_kg_m : float
        Mass per length [kg/m].
    damping_ratio : float
        Modal damping ratio [-].
    rayleigh : tuple of float or None
        (alpha [1/s], beta [s]) of Rayleigh damping, None with modal damping.
    frequencies_hz : tuple of float
        The modal frequencies the model uses [Hz].
    stored_f1_hz : float or None
        First frequency of the data sheet [Hz].
    estimated : bool
        Whether the girder data are estimated.
    """

    id: str
    name: str
    lines: tuple[str, ...]
    span_m: float
    ei_nm2: float
    mass_kg_m: float
    damping_ratio: float
    rayleigh: tuple[float, float] | None
    frequencies_hz: tuple[float, ...]
    stored_f1_hz: float | None
    estimated: bool


def girder_frequency_rows(rp) -> tuple[GirderFrequencies, ...]:
    """Vertical modes of every girder type of the project (as the model builds them), in order of first use."""
    rows, seen = [], set()
    for ln in rp.lines:
        for g in ln.girders:
            if g.id in seen:
                continue
            seen.add(g.id)
            f = girder_modes((g,)).frequencies[0]
            rows.append(
                GirderFrequencies(
                    id=g.id,
                    name=g.name,
                    lines=tuple(x.spec.name for x in rp.lines if any(y.id == g.id for y in x.girders)),
                    span_m=g.span,
                    ei_nm2=g.bending_stiffness,
                    mass_kg_m=g.mass_per_length,
                    damping_ratio=g.damping_ratio,
                    rayleigh=(g.rayleigh_alpha, g.rayleigh_beta) if g.rayleigh else None,
                    frequencies_hz=tuple(float(x) for x in f[: g.modes]),
                    stored_f1_hz=g.first_frequency_hz,
                    estimated=g.estimated,
                )
            )
    return tuple(rows)


def car_types(vehicle, n_cars: int) -> list[tuple[str, CarData, list[int]]]:
    """(car id, data, positions 1..n in the train) of the car types a train of ``n_cars`` uses."""
    out: dict[str, list[int]] = {}
    for i in range(n_cars):
        out.setdefault(vehicle.formation[i % len(vehicle.formation)], []).append(i + 1)
    return [(cid, vehicle.cars[cid], pos) for cid, pos in out.items()]


@dataclass(frozen=True)
class CarBodyFrequencies:
    """Car-body bounce and pitch modes of one car type of one train (half car, wheelsets fixed).

    Attributes
    ----------
    train, vehicle, car : str
        Train label, vehicle data set and car type.
    positions : tuple of int
        Positions of the car type in the train (1 = leading car).
    bounce_hz, pitch_hz : float
        Undamped natural frequencies [Hz].
    bounce_zeta, pitch_zeta : float
        Damping ratios [-].
    proxy : bool
        Whether the vehicle data are a proxy.
    """

    train: str
    vehicle: str
    car: str
    positions: tuple[int, ...]
    bounce_hz: float
    bounce_zeta: float
    pitch_hz: float
    pitch_zeta: float
    proxy: bool


def vehicle_frequency_rows(rp) -> tuple[CarBodyFrequencies, ...]:
    """Car-body bounce and pitch frequencies and damping ratios per train and car type (wheelsets fixed)."""
    rows = []
    for t in rp.trains:
        for cid, car, pos in car_types(t.vehicle, t.spec.cars):
            md = car_body_modes(car)
            rows.append(
                CarBodyFrequencies(
                    train=t.spec.name,
                    vehicle=t.vehicle.id,
                    car=cid,
                    positions=tuple(pos),
                    bounce_hz=float(md["bounce"].frequency_hz),
                    bounce_zeta=float(md["bounce"].damping_ratio),
                    pitch_hz=float(md["pitch"].frequency_hz),
                    pitch_zeta=float(md["pitch"].damping_ratio),
                    proxy=t.vehicle.provenance.proxy,
                )
            )
    return tuple(rows)
