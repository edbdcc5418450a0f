"""Track twist over a base length from the cross level of the deformed track (docs/pier-deformation.md, "Twist").

The twist over the base length b is t(x) = c(x + b) - c(x), c the cross level z_left - z_right [m] along the
track (eq. D4). The cross level of a study is affine in its settlement variable d: c = d c_u + c_h, with c_u the
cross level per unit of d (the tilt of a component search, zero for a settlement equal across the track) and c_h
the cross level held in every run (a given tilt, and for the total twist the random cross level of a
realization). max_x |t| is then convex in d, so its crossing of a limit is unique for d >= 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TwistInput:
    """Cross level of a line over its evaluation zone, on a uniform grid.

    Attributes
    ----------
    dx : float
        Grid spacing [m].
    per_unit : ndarray
        Cross level per unit of the settlement variable [m/unit].
    held : tuple of ndarray
        Cross level held in every run [m], one array per realization (the worst one governs).
    """

    dx: float
    per_unit: np.ndarray
    held: tuple[np.ndarray, ...]


def twist_along(cross: np.ndarray, dx: float, base: float) -> np.ndarray:
    """Twist t(x) = c(x + base) - c(x) of a cross level sampled every ``dx`` [m] (eq. D4) [m].

    Parameters
    ----------
    cross : ndarray
        Cross level [m].
    dx, base : float
        Grid spacing and base length [m]; ``base`` must be a whole number of steps (to 1e-6).
    """
    k = int(round(base / dx))
    if k < 1 or abs(k * dx - base) > 1e-6 * base:
        raise ValueError(f"base length {base} m is not a whole number of grid steps {dx} m")
    c = np.asarray(cross, dtype=float)
    if len(c) <= k:
        raise ValueError(f"a cross-level record of {len(c) * dx:g} m is shorter than the base length {base:g} m")
    return c[k:] - c[:-k]


def max_twist(inp: TwistInput, d: float, base: float) -> float:
    """Largest |twist| over the zone and the realizations at settlement variable ``d`` [m]."""
    return max(float(np.max(np.abs(twist_along(d * inp.per_unit + h, inp.dx, base)))) for h in inp.held)


def critical_twist_scale(inp: TwistInput, base: float, limit: float, d_max: float = 1.0) -> float | None:
    """Smallest d >= 0 at which the largest |twist| reaches ``limit`` [m] (0: the held cross level alone does;
    None: d does not move the twist, or not before ``d_max``)."""
    if max_twist(inp, 0.0, base) >= limit:
        return 0.0
    if not np.any(inp.per_unit) or max_twist(inp, d_max, base) < limit:
        return None
    import scipy.optimize  # here: validate and simulate import this module and must not load scipy (start-up)

    return float(scipy.optimize.brentq(lambda d: max_twist(inp, d, base) - limit, 0.0, d_max, xtol=1e-12))


def twist_input(lc, zone: tuple[float, float], realizations) -> TwistInput:
    """Cross level of a line context's runs over ``zone`` [m] (:class:`TwistInput`).

    ``realizations`` None: the static deformation only (settlement, tilt; the deck twist of the codes' static
    checks); else the track the spatial model's wheels run on in each realization -- deformation, defects and the
    random cross level (the total twist).
    """
    from settlecheck.excitation.deformation import cross_level

    x = lc.profile_x
    inside = (x >= zone[0]) & (x <= zone[1])
    extra = lc.extra_rail_deformation
    per_unit = np.zeros(int(inside.sum())) if extra is None else cross_level(extra[0])[inside]
    if realizations is None:
        held = (np.zeros_like(per_unit) if extra is None else cross_level(extra[1])[inside],)
    else:
        held = tuple(cross_level(lc.rail_excitation(0.0, r))[inside] for r in realizations)
    return TwistInput(float(x[1] - x[0]), per_unit, held)


def twist_inputs(lc, zone: tuple[float, float], realizations) -> TwistInputs:
    """The twist inputs of a line (:class:`TwistInputs`), built on first use."""
    return TwistInputs(lc, zone, tuple(realizations))


class TwistInputs:
    """The cross level of a line for its twist checks, computed on first use: :meth:`deformation` (the support
    deformation only) and :meth:`total` (the deformed and irregular track of every realization, which draws the
    realizations' cross level: a project without a total-twist rule does not need it)."""

    def __init__(self, lc, zone: tuple[float, float], realizations: tuple):
        self._args = (lc, zone, realizations)
        self._made: dict[bool, TwistInput] = {}

    def of(self, total: bool) -> TwistInput:
        """The total twist's input (``total``) or the deformation's."""
        if total not in self._made:
            lc, zone, realizations = self._args
            self._made[total] = twist_input(lc, zone, realizations if total else None)
        return self._made[total]

    def deformation(self) -> TwistInput:
        """The static deformation's cross level (settlements, tilts)."""
        return self.of(False)

    def total(self) -> TwistInput:
        """The cross level of the track the wheels run on: deformation, defects and the random cross level."""
        return self.of(True)
