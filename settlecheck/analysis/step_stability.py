"""Time-step stability of the integrated track subsystems, from their linear step maps (docs/theory.md,
'Stability of the time step').

One step of the kernel on the unloaded track is a linear map of the state: the rail's Newmark step (constant
effective matrix), the support masses' Newmark step (implicit in their layers, the rail at its first-order
predictor: the partitioned coupling) and the pad load of the new top mass on the rail. Two amplification
analyses of that map decide whether a step ``dt`` is stable:

* **interior**: the rail on identical supports, unbounded, by Bloch waves over one fastener bay; the spectral
  radius of the one-step map must not exceed 1 for any wavenumber (the partitioned rail-support coupling can
  exceed it, e.g. a light mass on a stiff layer);
* **window**: a rail window of :data:`WINDOW_BAYS` bays with both ends free, shifted by one bay towards the
  rear whenever the train has advanced one bay, the entering bay at rest, as the kernel does; the growth per
  shift of the product of the step and shift maps over :data:`WINDOW_SHIFTS` shifts must stay below
  :data:`WINDOW_GROWTH_LIMIT` (the free front end fed by the shifts is where the moving window went
  unstable; it depends on the number of steps per shift, hence on the speed).

The analysis reproduces the measured limits of the one-layer track (CHN60, 60 MN/m): with the trapezoidal
rule a growth above 1 at 2.5e-4 s (2 elements per bay, 300-350 km/h) and at 5e-4 s (1 element per bay, 350
km/h), below 1 at 2e-4 s, where the kernel diverged and ran (tests/test_step_stability.py). The girders
under the lowest layer are taken at rest (their modes are far inside their own explicit limit); the vehicle
is not part of the map (its explicit wheelsets have their own limit in
:func:`settlecheck.analysis.simulate.check_stability`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from settlecheck.model import rail as railmod
from settlecheck.units import kmh_key, to_kmh

WINDOW_BAYS = 12
"""Fastener bays of the analysed window segment [-] (growths within 2 % of a 24-bay segment on the stacks
tried)."""
WINDOW_SHIFTS = 400
"""Window shifts over which the growth is measured [-] (about 2.5 s of a run at 350 km/h)."""
WINDOW_SEED = 20261222
"""Seed of the random start state of the power iteration [-]."""
WINDOW_GROWTH_LIMIT = 1.0
"""Largest admitted growth per window shift [-]."""
INTERIOR_LIMIT = 1.0 + 1e-9
"""Largest admitted spectral radius of the interior one-step map [-]."""
BLOCH_WAVENUMBERS = 33
"""Wavenumbers over [0, pi] per bay of the interior analysis [-]."""


@dataclass(frozen=True)
class TrackSubsystem:
    """A rail on identical supports: the unit that the step analyses take.

    Attributes
    ----------
    name : str
        For messages, e.g. ``vertical rail on stack 'ballasted_embankment_zhai2004'``.
    ei : float
        Rail bending stiffness [N m^2].
    mass_per_length : float
        Rail mass [kg/m].
    spacing : float
        Rail-seat spacing [m].
    k, c : tuple of float
        Layer stiffnesses [N/m] and dampings [N s/m] from the pad down (one more than the masses).
    masses : tuple of float
        Lumped masses between the layers from the rail down [kg] (empty: the pad on the girder or ground).
    """

    name: str
    ei: float
    mass_per_length: float
    spacing: float
    k: tuple[float, ...]
    c: tuple[float, ...]
    masses: tuple[float, ...] = ()


def _newmark(dt: float, gamma: float, beta: float):
    """Newmark constants a0, a1, a2, a3, c2, c3 of the kernel (``newmark_coefficients``) for step ``dt`` [s]."""
    return (
        1.0 / (beta * dt * dt),
        gamma / (beta * dt),
        1.0 / (beta * dt),
        0.5 / beta - 1.0,
        gamma / beta - 1.0,
        dt * (0.5 * gamma / beta - 1.0),
    )


def _chain(sub: TrackSubsystem):
    """Mass, stiffness and damping matrices of a stack's chain of masses (pad above, lowest layer on rest)."""
    nm = len(sub.masses)
    ks, cs = np.zeros((nm, nm)), np.zeros((nm, nm))
    for i in range(nm):
        ks[i, i] = sub.k[i] + sub.k[i + 1]
        cs[i, i] = sub.c[i] + sub.c[i + 1]
        if i + 1 < nm:
            ks[i, i + 1] = ks[i + 1, i] = -sub.k[i + 1]
            cs[i, i + 1] = cs[i + 1, i] = -sub.c[i + 1]
    return np.diag(np.asarray(sub.masses, dtype=float)), ks, cs


def _step(k, m, c, seats, sub: TrackSubsystem, dt: float, gamma: float, beta: float) -> np.ndarray:
    """The one-step map of rail (k, m, c: (n, n), possibly complex) and support masses at ``seats`` (rail DOF
    of every seat): state [u, ud, udd, z, zd, zdd] with z ordered (seat, mass), as the kernel steps it."""
    a0, a1, a2, a3, c2, c3 = _newmark(dt, gamma, beta)
    n, ns, nm = k.shape[0], len(seats), len(sub.masses)
    size = 3 * n + 3 * ns * nm
    eye = np.eye(size, dtype=k.dtype)
    u, ud, udd = eye[:n], eye[n : 2 * n], eye[2 * n : 3 * n]
    z, zd, zdd = (eye[3 * n + i * ns * nm : 3 * n + (i + 1) * ns * nm].reshape(ns, nm, size) for i in range(3))
    ur, udr, uddr = u[seats], ud[seats], udd[seats]
    k0, c0 = sub.k[0], sub.c[0]
    if nm:
        ms, ks, cs = _chain(sub)
        dinv = np.linalg.inv(ks + a0 * ms + a1 * cs)
        load = np.zeros((ns, nm, size), dtype=k.dtype)
        load[:, 0] = k0 * (ur + dt * udr) + c0 * (udr + dt * uddr)  # the rail at its first-order predictor
        rhs = (
            np.einsum("ij,sjc->sic", ms, a0 * z + a2 * zd + a3 * zdd)
            + np.einsum("ij,sjc->sic", cs, a1 * z + c2 * zd + c3 * zdd)
            + load
        )
        zn = np.einsum("ij,sjc->sic", dinv, rhs)
        zddn = a0 * (zn - z) - a2 * zd - a3 * zdd
        zdn = zd + dt * ((1 - gamma) * zdd + gamma * zddn)
        top, topd = zn[:, 0], zdn[:, 0]
    else:
        zn = zdn = zddn = np.zeros((ns, 0, size), dtype=k.dtype)
        top = topd = np.zeros((ns, size), dtype=k.dtype)
    fext = np.zeros((n, size), dtype=k.dtype)
    fext[seats] = k0 * top + c0 * (topd + a1 * ur + c2 * udr + c3 * uddr)
    y = np.linalg.solve(k + a0 * m + a1 * c, fext + m @ (a0 * u + a2 * ud + a3 * udd))
    uddn = a0 * (y - u) - a2 * ud - a3 * udd
    udn = ud + dt * ((1 - gamma) * udd + gamma * uddn)
    return np.concatenate([y, udn, uddn, zn.reshape(-1, size), zdn.reshape(-1, size), zddn.reshape(-1, size)])


def _dense(band: np.ndarray) -> np.ndarray:
    """Symmetric dense matrix of banded upper storage ``band[d, i] = A[i, i + d]``."""
    n = band.shape[1]
    a = np.zeros((n, n))
    for d in range(band.shape[0]):
        i = np.arange(n - d)
        a[i, i + d] = band[d, : n - d]
        a[i + d, i] = band[d, : n - d]
    return a


def _shift_counts(speed: float, dt: float, spacing: float, shifts: int) -> list[int]:
    """Steps between consecutive window shifts at ``speed`` [m/s] (the kernel shifts once the train has
    advanced one more bay ``spacing`` [m])."""
    out, x, last = [], 0.0, 0
    for _ in range(shifts):  # the first step after ``last`` with speed * step * dt - x > spacing, found directly
        step = max(last + 1, math.floor((x + spacing) / (speed * dt)))  # a tiny dt has millions of steps a bay
        while step > last + 1 and speed * (step - 1) * dt - x > spacing:
            step -= 1
        while not speed * step * dt - x > spacing:
            step += 1
        x += spacing
        out.append(step - last)
        last = step
    return out


@functools.lru_cache(maxsize=256)
def _window_maps(sub: TrackSubsystem, dt: float, epb: int, gamma: float, beta: float):
    """(step map, shift map) of the :data:`WINDOW_BAYS`-bay window on ``sub`` (cached per step)."""
    win = railmod.rail_window(sub.ei, sub.mass_per_length, sub.k[0], sub.c[0], sub.spacing, epb, WINDOW_BAYS)
    seats = win.fastener_dofs
    g = _step(_dense(win.stiffness), _dense(win.mass), np.diag(win.damping_diag), seats, sub, dt, gamma, beta)
    n, ns, nm, sh = win.n_dof, len(seats), len(sub.masses), 2 * epb
    p = np.zeros_like(g)
    for b in range(3):  # rail: u, ud, udd move by one bay, the entering bay at rest
        i = np.arange(n - sh)
        p[b * n + i, b * n + i + sh] = 1.0
    for b in range(3):  # support masses: one seat
        base = 3 * n + b * ns * nm
        i = np.arange((ns - 1) * nm)
        p[base + i, base + i + nm] = 1.0
    return g, p


def window_growth(
    sub: TrackSubsystem, dt: float, speed: float, elements_per_bay: int, gamma: float, beta: float
) -> float:
    """Growth per window shift [-] of the unloaded moving rail window on ``sub`` at ``speed`` [m/s] and step
    ``dt`` [s]: the largest Lyapunov multiplier of the sequence of shift-and-step maps the kernel applies
    (power iteration from a seeded random state over :data:`WINDOW_SHIFTS` shifts, the growth taken over the
    second half; the first half lets the fastest-growing mode take over)."""
    g, p = _window_maps(sub, float(dt), int(elements_per_bay), float(gamma), float(beta))
    maps: dict[int, np.ndarray] = {}
    x = np.random.default_rng(WINDOW_SEED).standard_normal(g.shape[0])
    x /= np.linalg.norm(x)
    log_growth = 0.0
    counts = _shift_counts(speed, dt, sub.spacing, WINDOW_SHIFTS)
    for i, n_steps in enumerate(counts):
        if n_steps not in maps:
            maps[n_steps] = p @ np.linalg.matrix_power(g, n_steps)
        x = maps[n_steps] @ x
        norm = float(np.linalg.norm(x))
        if norm == 0.0:
            return 0.0
        x /= norm
        if i >= len(counts) // 2:
            log_growth += np.log(norm)
    return float(np.exp(log_growth / (len(counts) - len(counts) // 2)))


def _bloch_cell(sub: TrackSubsystem, epb: int, theta: float):
    """Complex stiffness, mass and damping of one bay with Bloch phase ``theta`` [rad] to the next bay."""
    le = sub.spacing / epb
    n = 2 * epb
    ke, me = railmod.element_stiffness(sub.ei, le), railmod.element_mass(sub.mass_per_length, le)
    k, m = np.zeros((n, n), complex), np.zeros((n, n), complex)
    phase = np.exp(1j * theta)
    for e in range(epb):
        idx = np.array([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3]) % n
        f = np.ones(4, complex)
        if e == epb - 1:
            f[2:] = phase
        w = np.conj(f)[:, None] * f[None, :]
        np.add.at(k, (idx[:, None], idx[None, :]), w * ke)
        np.add.at(m, (idx[:, None], idx[None, :]), w * me)
    k[0, 0] += sub.k[0]
    c = np.zeros((n, n), complex)
    c[0, 0] = sub.c[0]
    return k, m, c


@functools.lru_cache(maxsize=256)
def interior_radius(sub: TrackSubsystem, dt: float, elements_per_bay: int, gamma: float, beta: float) -> float:
    """Largest spectral radius [-] of the one-step map of the unbounded rail on ``sub`` over the Bloch
    wavenumbers of one bay (:data:`BLOCH_WAVENUMBERS` in [0, pi]) at step ``dt`` [s]."""
    out = 0.0
    for theta in np.linspace(0.0, np.pi, BLOCH_WAVENUMBERS):
        k, m, c = _bloch_cell(sub, elements_per_bay, theta)
        g = _step(k, m, c, np.array([0]), sub, dt, gamma, beta)
        out = max(out, float(np.max(np.abs(np.linalg.eigvals(g)))))
    return out


DEFAULT_STEP = 2.5e-4
"""The validated default step [s] (docs/theory.md, 'Time integration'); a project without ``dt_s`` never
runs at a larger one."""
STEP_LADDER = (2.5e-4, 2.25e-4, 2e-4, 1.75e-4, 1.5e-4, 1.25e-4, 1e-4, 7.5e-5, 5e-5, 2.5e-5)
"""Steps [s] tried, largest first, for a project without ``dt_s``."""
SPEED_FILL_KMH = 10.0
"""Between the lowest and the highest study speed of a train, the window is also checked every this many
km/h (the admissible-speed bisection runs between grid speeds) [km/h]."""


@dataclass(frozen=True)
class StepRefusal:
    """Why a step is refused: the subsystem, the measure and its limit.

    Attributes
    ----------
    subsystem : str
        E.g. ``moving rail window on stack 'x'``.
    detail : str
        The measure, e.g. ``growth 1.21 per window shift at 350 km/h (limit 1)``.
    """

    subsystem: str
    detail: str


@dataclass(frozen=True)
class TimeStep:
    """The time step a study runs at and how it was chosen.

    Attributes
    ----------
    dt : float
        Step of every run [s].
    given : bool
        True if the project gives ``dt_s``.
    admitted : float
        Largest step of :data:`STEP_LADDER` the check admits (at most :data:`DEFAULT_STEP`) [s].
    limited_by : StepRefusal or None
        What refuses the next larger ladder step (None: the default is admitted).
    speeds : tuple of float
        Speeds the window was checked at [m/s].
    """

    dt: float
    given: bool
    admitted: float
    limited_by: StepRefusal | None
    speeds: tuple[float, ...]

    @property
    def note(self) -> str:
        """One line for the command line when the step is below the default ('' otherwise)."""
        if self.given or self.limited_by is None:
            return ""
        return (
            f"note: dt_s not given; the study runs at dt = {self.dt:g} s, the largest step the stability check "
            f"admits for this project (the default {DEFAULT_STEP:g} s is refused: {self.limited_by.subsystem}, "
            f"{self.limited_by.detail})"
        )

    def to_json(self) -> dict:
        """results.json ``time_step``."""
        return {
            "dt_s": self.dt,
            "given": self.given,
            "largest_admitted_dt_s": self.admitted,
            "limited_by": None
            if self.limited_by is None
            else {"subsystem": self.limited_by.subsystem, "detail": self.limited_by.detail},
            "checked_speeds_kmh": [kmh_key(v) for v in self.speeds],
        }


def subsystems(rp) -> tuple[TrackSubsystem, ...]:
    """The integrated track subsystems of a project: the vertical rail on every distinct support stack (the
    fastener without track sections) and, on the spatial model, the lateral rail on its lateral pads."""
    from settlecheck.config.sections import stacks_of
    from settlecheck.model.coupled import support_stacks

    r, lf, a = rp.rail, rp.fastener.spacing, rp.project.analysis
    stacks = stacks_of(rp)
    sup = support_stacks(stacks, np.zeros(1, dtype=np.int64))
    out: dict[tuple, TrackSubsystem] = {}
    for s, st in enumerate(stacks):
        nm = int(sup.n_masses[s])
        key = (tuple(sup.k[s, : nm + 1]), tuple(sup.c[s, : nm + 1]), tuple(sup.mass[s, :nm]))
        name = f"vertical rail on stack {st.id!r}" if rp.project.track.sections else f"vertical rail on {st.id!r}"
        out.setdefault(
            key, TrackSubsystem(name, r.bending_stiffness, r.mass_per_length, lf, *(tuple(map(float, x)) for x in key))
        )
    if a.model == "spatial":
        lat = (a.fastener_lateral_stiffness,), (a.fastener_lateral_damping,), ()
        out.setdefault(
            ("lateral", *lat),
            TrackSubsystem("lateral rail on its pads", a.rail_lateral_bending_stiffness, r.mass_per_length, lf, *lat),
        )
    return tuple(out.values())


MAX_GRID_SPEEDS = 100
"""A train with more study speeds than this is checked on the :data:`SPEED_FILL_KMH` grid over its range only [-]."""


def checked_speeds(rp, extra: tuple[float, ...] = ()) -> tuple[float, ...]:
    """Speeds [m/s] at which the window is checked: every study speed (up to :data:`MAX_GRID_SPEEDS` per train),
    the speeds between a train's lowest and highest every :data:`SPEED_FILL_KMH` at most, and ``extra`` [m/s]."""
    speeds = set(extra)
    for t in rp.project.fleet:
        grid = t.speed_list
        if len(grid) <= MAX_GRID_SPEEDS:
            speeds.update(grid)
        lo, hi = min(grid), max(grid)
        n = int(np.ceil(to_kmh(hi - lo) / SPEED_FILL_KMH - 1e-9))
        speeds.update(np.linspace(lo, hi, n + 1).tolist() if n > 0 else [])
    return tuple(sorted(round(v, 9) for v in speeds))


def step_refusal(
    subs: tuple[TrackSubsystem, ...], speeds: tuple[float, ...], dt: float, epb: int, gamma: float, beta: float
) -> StepRefusal | None:
    """The first reason to refuse step ``dt`` [s] on ``subs`` at ``speeds`` [m/s], None if it is admitted."""
    for sub in subs:
        if sub.masses:  # the partitioned rail-support coupling (the limit of check_supports)
            om = dt * np.sqrt(sub.k[0] / sub.masses[0])
            if om > 1.0:
                return StepRefusal(
                    f"support mass {sub.masses[0]:g} kg under the pad ({sub.name})", f"dt*sqrt(k/m) = {om:.2f} > 1"
                )
        rho = interior_radius(sub, dt, epb, gamma, beta)
        if rho > INTERIOR_LIMIT:
            return StepRefusal(
                f"{sub.name} (interior)", f"spectral radius {rho:.4f} of the step on the unbounded track (limit 1)"
            )
    for sub in subs:
        for v in speeds:
            g = window_growth(sub, dt, v, epb, gamma, beta)
            if g > WINDOW_GROWTH_LIMIT:
                return StepRefusal(
                    f"moving {sub.name.replace('rail on', 'rail window on')}",
                    f"growth {g:.3f} per window shift at {to_kmh(v):.0f} km/h (limit {WINDOW_GROWTH_LIMIT:g})",
                )
    return None


@functools.lru_cache(maxsize=64)
def largest_admitted_step(
    subs: tuple[TrackSubsystem, ...], speeds: tuple[float, ...], epb: int, gamma: float, beta: float, cap: float
) -> tuple[float, StepRefusal | None]:
    """The largest of ``cap`` [s] and the :data:`STEP_LADDER` steps below it that :func:`step_refusal` admits,
    and the refusal of the next larger step tried (None if ``cap`` itself is admitted); (0, refusal of
    ``cap``) if none is."""
    refused = None
    for dt in (cap, *(s for s in STEP_LADDER if s < cap * (1 - 1e-9))):
        why = step_refusal(subs, speeds, dt, epb, gamma, beta)
        if why is None:
            return dt, refused
        refused = refused or why
    return 0.0, refused


@functools.lru_cache(maxsize=64)
def _refusal_at(subs, speeds, dt, epb, gamma, beta) -> StepRefusal | None:
    return step_refusal(subs, speeds, dt, epb, gamma, beta)


def resolve_time_step(rp, extra_speeds: tuple[float, ...] = ()):
    """The project with the step it runs at, and how that step was chosen.

    Without ``dt_s`` the step is the largest of :data:`STEP_LADDER` up to ``[analysis] dt_s``'s default that
    :func:`step_refusal` admits for every subsystem and checked speed; a given ``dt_s`` that it refuses is an
    input error naming the subsystem and the largest admitted step.

    Parameters
    ----------
    rp : ResolvedProject
    extra_speeds : tuple of float
        Speeds [m/s] to check besides the study's (e.g. of a single simulation).

    Returns
    -------
    (ResolvedProject, TimeStep)

    Raises
    ------
    InputError
        ``analysis.dt_s`` refused, or no step of the ladder is stable for the project's track.
    """

    from settlecheck.analysis.threads import one_blas_thread

    with one_blas_thread():  # small dense products: threads only add their start-up and spinning
        return _resolve(rp, tuple(extra_speeds))


def _resolve(rp, extra_speeds: tuple[float, ...]):
    """:func:`resolve_time_step` on the loaded BLAS as it is."""
    from dataclasses import replace

    from settlecheck.errors import InputError

    a = rp.project.analysis
    subs, speeds = subsystems(rp), checked_speeds(rp, tuple(extra_speeds))
    num = (int(a.elements_per_bay), float(a.rail_newmark_gamma), float(a.rail_newmark_beta))
    from settlecheck.analysis.simulate import DISSIPATIVE_DT_LIMIT, DISSIPATIVE_GAMMA, TRAPEZOIDAL_DT_LIMIT

    measured = DISSIPATIVE_DT_LIMIT if a.rail_newmark_gamma >= DISSIPATIVE_GAMMA else TRAPEZOIDAL_DT_LIMIT
    if a.elements_per_bay not in (1, 2, 4) or a.rail_newmark_gamma < 0.5 or a.dt > measured * (1 + 1e-9):
        return rp, TimeStep(a.dt, a.dt_given, a.dt, None, speeds)  # refused by check_stability, with its message
    if a.dt_given:
        why = _refusal_at(subs, speeds, float(a.dt), *num)
        if why is None:
            return rp, TimeStep(a.dt, True, a.dt, None, speeds)
        adm, _ = largest_admitted_step(subs, speeds, *num, float(a.dt))
        largest = f"{adm:g} s" if adm else f"none down to {STEP_LADDER[-1]:g} s"
        raise InputError(
            rp.file,
            "analysis.dt_s",
            f"value {a.dt:g} s refused: {why.subsystem} is unstable at this step ({why.detail}); largest "
            f"admitted step for this project: {largest}",
        )
    adm, why = largest_admitted_step(subs, speeds, *num, float(a.dt))
    if adm == 0.0:
        raise InputError(
            rp.file,
            "track.section" if rp.project.track.sections else "track.fastener",
            f"no time step down to {STEP_LADDER[-1]:g} s is stable: {why.subsystem} ({why.detail}); the support "
            "data lie outside the range the time integration can carry",
        )
    if adm < a.dt:
        rp = replace(rp, project=replace(rp.project, analysis=replace(a, dt=adm)))
    return rp, TimeStep(adm, False, adm, why, speeds)
