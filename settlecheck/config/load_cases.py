"""Load cases for acceptance: the check speed, the resonance speeds of girders and cars, the speed sweep, and whether a
study's load cases can support an acceptance (docs/load-cases.md).

A train of cars of length d passes a girder at the frequency v / d; its k-th harmonic meets the girder's mode i of
frequency f_i at the resonance speed v = f_i d / k. Acceptance practice (EN 1991-2 6.4.6.2, the check speeds of
the Chinese dynamic analyses; recalled, R) sweeps the speeds up to 1.2 times the highest operating speed in small
steps; a resonance between two swept speeds would be missed, so the resonance speeds are swept too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.units import from_kmh, to_kmh

CHECK_SPEED_FACTOR = 1.2
"""Default check speed as a multiple of the train's highest operating speed [-]."""
ACCEPTANCE_MIN_CARS = 8
"""Fewest cars of a train whose load cases support an acceptance [-]: a full-length CRH unit (8 cars); a shorter
train under-represents the build-up of a resonance over the passing cars."""
ACCEPTANCE_STEP = from_kmh(10.0)
"""Largest speed step of an acceptance sweep [m/s] (10 km/h): below the half-power width 2 zeta v of a girder
resonance for zeta >= 2.5 % above 200 km/h, and the resonance speeds themselves are swept."""
RESONANCE_MODES = 3
"""Girder modes whose resonance speeds are computed (the first three vertical modes)."""
RESONANCE_ORDERS = 4
"""Harmonics k = 1 .. 4 of the car passing frequency (EN 1991-2 practice: lambda = d / k)."""
SPEED_MATCH = from_kmh(0.5)
"""A studied speed within this of a resonance speed counts as including it [m/s]."""


@dataclass(frozen=True)
class Resonance:
    """One resonance speed of a train on a girder.

    Attributes
    ----------
    girder : str
        Girder library id.
    mode : int
        Mode number i [-].
    frequency : float
        f_i [Hz].
    car_length : float
        Characteristic length d (a car length of the train) [m].
    order : int
        k [-].
    speed : float
        v = f_i d / k [m/s].
    """

    girder: str
    mode: int
    frequency: float
    car_length: float
    order: int
    speed: float


def girder_frequencies(girder, modes: int = RESONANCE_MODES) -> np.ndarray:
    """Vertical natural frequencies of a simply supported girder [Hz]: f_n = (n pi / L)^2 sqrt(EI / m) / (2 pi),
    the modes of the dynamic model."""
    n = np.arange(1, min(modes, girder.modes) + 1)
    return (n * np.pi / girder.span) ** 2 * np.sqrt(girder.bending_stiffness / girder.mass_per_length) / (2 * np.pi)


def car_lengths(vehicle, cars: int) -> tuple[float, ...]:
    """The distinct car lengths of a train of ``cars`` cars [m] (to 1 cm)."""
    return tuple(sorted({round(c.length, 2) for c in vehicle.car_sequence(cars)}))


def resonance_speeds(girders, lengths, v_lo: float, v_hi: float) -> tuple[Resonance, ...]:
    """Every resonance speed f_i d / k within [v_lo, v_hi] [m/s] of the girders (GirderData) and car lengths [m],
    ordered by speed."""
    out = []
    for g in {g.id: g for g in girders}.values():
        for i, f in enumerate(girder_frequencies(g), start=1):
            for d in lengths:
                for k in range(1, RESONANCE_ORDERS + 1):
                    v = f * d / k
                    if v_lo - 1e-9 <= v <= v_hi + 1e-9:
                        out.append(Resonance(g.id, i, float(f), float(d), k, float(v)))
    return tuple(sorted(out, key=lambda r: r.speed))


def check_speed(operating: tuple[float, ...], given: float | None) -> float:
    """The check speed [m/s]: ``given``, else :data:`CHECK_SPEED_FACTOR` times the highest operating speed."""
    return given if given is not None else CHECK_SPEED_FACTOR * max(operating)


def acceptance_sweep(operating: tuple[float, ...], v_check: float, step: float, resonances) -> tuple[float, ...]:
    """The speeds of an acceptance sweep [m/s]: the operating speeds, a grid of ``step`` from the lowest operating
    speed to the check speed (its end included), and the resonance speeds in between (rounded to 0.1 km/h)."""
    v_lo = min(operating)
    n = max(1, int(np.ceil((v_check - v_lo) / step - 1e-9)))
    grid = v_lo + (v_check - v_lo) * np.arange(n + 1) / n
    speeds = [*operating, *grid, *(r.speed for r in resonances)]
    return tuple(sorted({round(v * 36.0) / 36.0 for v in speeds}))  # 0.1 km/h


def demonstration_reasons(
    cars: int, speeds: tuple[float, ...], operating: tuple[float, ...], v_check: float, resonances
) -> list[str]:
    """Why a train's load cases are a demonstration, not an acceptance (empty when they support one)."""
    why = []
    if cars < ACCEPTANCE_MIN_CARS:
        why.append(f"{cars} car(s), fewer than a full-length train ({ACCEPTANCE_MIN_CARS})")
    s = np.asarray(sorted(speeds))
    if s[-1] < v_check - SPEED_MATCH:
        why.append(f"speeds end at {to_kmh(s[-1]):.0f} km/h, below the check speed {to_kmh(v_check):.0f} km/h")
    inside = s[(s >= min(operating) - 1e-9) & (s <= v_check + SPEED_MATCH)]
    widest = float(np.max(np.diff(inside), initial=0.0))
    if len(inside) < 2:
        why.append("one speed, no speed sweep")
    elif widest > ACCEPTANCE_STEP + 1e-9:
        why.append(f"speed step {to_kmh(widest):.0f} km/h, coarser than {to_kmh(ACCEPTANCE_STEP):.0f} km/h")
    missed = [r for r in resonances if np.min(np.abs(s - r.speed)) > SPEED_MATCH]
    if missed:
        why.append(f"{len(missed)} resonance speed(s) not analysed (first {to_kmh(missed[0].speed):.1f} km/h)")
    return why
