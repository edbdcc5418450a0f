"""Admissible speed: the highest speed up to which every evaluated rule holds at a given settlement.

An operator whose pier has settled needs a speed restriction: the speed ``v_adm`` such that every speed of
the study up to ``v_adm`` passes every evaluated rule. On the sweep's speed grid that is the last passing
speed before the first failing one; between the two, bisection on speed with full runs narrows it down to a
stated resolution. The bisection assumes a single pass-to-fail transition between the two grid speeds; a
resonance narrower than the grid step below the first failing grid speed can be missed, which a finer
speed grid rules out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from settlecheck.units import from_kmh

ALL_PASS = "all-speeds-pass"
"""Every speed of the grid passes: the admissible speed is at least the highest study speed."""
LIMITED = "limited"
"""A speed of the grid fails: the admissible speed lies between the last passing and the first failing one."""
NONE_PASS = "lowest-speed-fails"
"""The lowest study speed already fails: no admissible speed within the study's range."""


@dataclass(frozen=True)
class AdmissibleSpeed:
    """The admissible speed of one train on one line at one settlement state.

    Attributes
    ----------
    status : str
        :data:`ALL_PASS`, :data:`LIMITED` or :data:`NONE_PASS`.
    speed : float or None
        Highest speed known to pass [m/s] (None for :data:`NONE_PASS`).
    first_failing : float or None
        Lowest speed known to fail above ``speed`` [m/s] (None for :data:`ALL_PASS`).
    governing_rule : str or None
        Rule that fails at ``first_failing``.
    evaluations : int
        Bisection steps run beyond the grid [-].
    """

    status: str
    speed: float | None
    first_failing: float | None
    governing_rule: str | None
    evaluations: int


def admissible_speed(
    grid: Sequence[tuple[float, str | None]],
    evaluate: Callable[[float], str | None] | None = None,
    resolution: float = from_kmh(5.0),
    max_steps: int = 8,
) -> AdmissibleSpeed:
    """Highest speed up to which every rule holds, refined by bisection.

    Parameters
    ----------
    grid : sequence of (float, str or None)
        The study's speeds [m/s] with the id of the first failing rule at that speed (None = all pass).
    evaluate : callable, optional
        ``evaluate(v)`` runs the case at speed v [m/s] and returns the failing rule id or None; without it,
        the grid result is returned unrefined.
    resolution : float
        Stop when the bracket [passing, failing] is narrower than this [m/s].
    max_steps : int
        Most bisection steps [-].

    Returns
    -------
    AdmissibleSpeed
    """
    pts = sorted(grid)
    if not pts:
        raise ValueError("no speeds")
    if pts[0][1] is not None:
        return AdmissibleSpeed(NONE_PASS, None, pts[0][0], pts[0][1], 0)
    lo = pts[0][0]
    for v, failing in pts[1:]:
        if failing is not None:
            hi, rule = v, failing
            break
        lo = v
    else:
        return AdmissibleSpeed(ALL_PASS, lo, None, None, 0)
    steps = 0
    while evaluate is not None and hi - lo > resolution and steps < max_steps:
        mid = 0.5 * (lo + hi)
        failing = evaluate(mid)
        steps += 1
        if failing is None:
            lo = mid
        else:
            hi, rule = mid, failing
    return AdmissibleSpeed(LIMITED, lo, hi, rule, steps)
