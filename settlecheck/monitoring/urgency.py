"""Urgency classes of the locations of a line, hot spots and the recommended actions.

Class of a location at the gate survey (the first that applies), with its reasons:

* ``act-now`` -- a limit is exceeded at the gate survey: a failure mode is over its static limit
  (:mod:`settlecheck.monitoring.modes`), or a dynamic rule fails (after the full-run verification);
* ``plan`` -- a failure mode's forecast crosses its limit within the plan horizon (``[monitor]
  plan_horizon_months``, default 12);
* ``watch`` -- a utilisation (static mode or dynamic) is at least ``[monitor] watch_utilisation`` (default 0.8),
  or the upper 95 % band of a forecast reaches a limit within the plan horizon although the fitted curve does not;
* ``normal`` -- none of these.

A *hot spot* is a run of adjacent supports that are not ``normal``: adjacent supports share a span, so their
differential and angular limits and the rail over them interact (one re-levelling, one geometry check). Hot spots
and every list are ordered worst first (class, then the largest utilisation).

Re-survey interval (this tool's convention, stated in the report): ``normal`` the line's current survey interval
(median interval of the surveys up to the gate survey); ``watch`` half of it; ``plan`` the smaller of half of it and
half the time to the expected crossing; ``act-now`` monthly until the measure is taken; never under one month.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.monitoring.adjustment import HotSpotAdjustment
from settlecheck.monitoring.modes import DAYS_PER_MONTH, ModeState

MM = 1e-3
CLASSES = ("act-now", "plan", "watch", "normal")
"""Urgency classes, most urgent first."""
MODE_NAMES = {"uniform": "uniform settlement", "differential": "differential settlement", "angular": "angular change"}


@dataclass(frozen=True)
class LocationClass:
    """Urgency class of one support with its reasons.

    Attributes
    ----------
    pier : str
    index : int
        Support index.
    cls : str
        One of :data:`CLASSES`.
    reasons : tuple of str
        Why (the reasons of the class itself first).
    utilisation : float
        Largest utilisation at the gate survey over its static modes and the dynamic rules [-].
    """

    pier: str
    index: int
    cls: str
    reasons: tuple[str, ...]
    utilisation: float

    @property
    def rank(self) -> int:
        """0 for act-now ... 3 for normal."""
        return CLASSES.index(self.cls)


def mode_reason(state: ModeState, horizon_years: float) -> str:
    """One line: the mode, its value and limit at the gate survey, and its state."""
    rule = state.mode.rule
    unit = rule.rule.unit
    v = rule.to_unit(state.value)
    lim = rule.to_unit(state.mode.limit)
    what = f"{MODE_NAMES[state.mode.kind]} {state.mode.label}"
    return f"{what} {v:.2f} {unit} / limit {lim:g} {unit}: {state.text(horizon_years)}"


def classify(
    pier_ids: tuple[str, ...],
    states: tuple[ModeState, ...],
    dynamic_failures: dict[int, list[str]],
    dynamic_utilisation: np.ndarray | None,
    *,
    plan_months: float,
    watch_utilisation: float,
    horizon_years: float,
    gate_date: np.datetime64,
) -> tuple[LocationClass, ...]:
    """Class of every support (module docstring).

    Parameters
    ----------
    dynamic_failures : dict
        Support index -> failing dynamic rules at the gate survey (text).
    dynamic_utilisation : ndarray or None
        Dynamic utilisation of every support at the gate survey [-].
    plan_months : float
        Plan horizon [month].
    watch_utilisation : float
        Utilisation from which a location is watched [-].
    horizon_years : float
        Forecast horizon [year] (for the texts).
    gate_date : numpy.datetime64
        Date of the gate survey.
    """
    by_loc: dict[int, list[ModeState]] = {}
    for s in states:
        for k in s.mode.location:
            by_loc.setdefault(k, []).append(s)
    plan_end = gate_date + np.timedelta64(int(round(plan_months * DAYS_PER_MONTH)), "D")
    out = []
    for k, pid in enumerate(pier_ids):
        mine = by_loc.get(k, [])
        act = [mode_reason(s, horizon_years) for s in mine if s.state == "over"]
        act += [f"dynamic: {f}" for f in dynamic_failures.get(k, [])]
        plan = [
            mode_reason(s, horizon_years)
            for s in mine
            if s.state == "expected" and s.months is not None and s.months <= plan_months
        ]
        watch = [
            r
            for s in mine
            if s.state != "over" and s.utilisation >= watch_utilisation
            for r in [mode_reason(s, horizon_years)]
            if r not in plan
        ]
        watch += [
            mode_reason(s, horizon_years) + " (within the plan horizon)"
            for s in mine
            if s.state == "not-expected" and s.crossing is not None and s.crossing.earliest is not None
            and s.crossing.earliest <= plan_end and s.utilisation < watch_utilisation
        ]  # fmt: skip
        u_dyn = None if dynamic_utilisation is None else float(dynamic_utilisation[k])
        if u_dyn is not None and watch_utilisation <= u_dyn <= 1.0:
            watch.append(f"dynamic utilisation {u_dyn:.2f} (watch from {watch_utilisation:g})")
        u = max([s.utilisation for s in mine] + ([u_dyn] if u_dyn is not None else []), default=0.0)
        if act:
            cls, reasons = "act-now", act + plan + watch
        elif plan:
            cls, reasons = "plan", plan + watch
        elif watch:
            cls, reasons = "watch", watch
        else:
            cls = "normal"
            reasons = [
                f"every utilisation below {watch_utilisation:g}, no crossing forecast within {plan_months:g} months"
            ]
        out.append(LocationClass(pid, k, cls, tuple(reasons), u))
    return tuple(out)


@dataclass(frozen=True)
class HotSpot:
    """Adjacent supports that are not ``normal``.

    Attributes
    ----------
    label : str
        "P202-P204" (or one pier id).
    supports : tuple of int
    cls : str
        The most urgent class of its supports.
    utilisation : float
        Largest utilisation of its supports [-].
    states : tuple of ModeState
        The modes of its supports that are over, expected or at least ``watch`` utilisation, worst first.
    """

    label: str
    supports: tuple[int, ...]
    cls: str
    utilisation: float
    states: tuple[ModeState, ...]

    @property
    def rank(self) -> int:
        """0 for act-now ... 3 for normal."""
        return CLASSES.index(self.cls)


def state_order(s: ModeState) -> tuple:
    """Sort key, worst first: over (longest over first), expected (earliest first), then by utilisation."""
    if s.state == "over":
        return (0, str(s.over_since), -s.utilisation)
    if s.state == "expected":
        return (1, str(s.crossing.date), -s.utilisation)
    return (2, "", -s.utilisation)


def hot_spots(
    pier_ids: tuple[str, ...], classes: tuple[LocationClass, ...], states: tuple[ModeState, ...], watch_u: float
) -> tuple[HotSpot, ...]:
    """Group the non-normal supports into hot spots (module docstring), worst first."""
    runs: list[list[int]] = []
    for c in classes:
        if c.cls == "normal":
            continue
        if runs and runs[-1][-1] == c.index - 1:
            runs[-1].append(c.index)
        else:
            runs.append([c.index])
    out = []
    for run in runs:
        members = set(run)
        mine = [
            s
            for s in states
            if members & set(s.mode.location) and (s.state in ("over", "expected") or s.utilisation >= watch_u)
        ]
        mine.sort(key=state_order)
        label = pier_ids[run[0]] if len(run) == 1 else f"{pier_ids[run[0]]}-{pier_ids[run[-1]]}"
        worst = min((classes[k] for k in run), key=lambda c: c.rank)
        u = max(classes[k].utilisation for k in run)
        out.append(HotSpot(label, tuple(run), worst.cls, u, tuple(mine)))
    out.sort(key=lambda h: (h.rank, -h.utilisation))
    return tuple(out)


def survey_interval_months(dates: np.ndarray) -> float:
    """Median interval of consecutive surveys [month] (``dates``: one date per survey, increasing)."""
    d = np.diff(np.asarray(dates, dtype="datetime64[D]")).astype(float)
    return float(np.median(d) / DAYS_PER_MONTH) if len(d) else 12.0


def resurvey_months(cls: str, base: float, months_to_crossing: float | None) -> int:
    """Re-survey interval of a class [month] (module docstring)."""
    if cls == "act-now":
        return 1
    if cls == "plan":
        m = 0.5 * base if months_to_crossing is None else min(0.5 * base, 0.5 * months_to_crossing)
    elif cls == "watch":
        m = 0.5 * base
    else:
        m = base
    # whole months, rounded down, but a line surveyed "every 6 months" by date (181-184 days, 5.95-6.05 months)
    # gets 3 months for watch, not 2: the floor is taken RESURVEY_SLACK_MONTHS above the value
    return max(1, int(np.floor(m + RESURVEY_SLACK_MONTHS)))


RESURVEY_SLACK_MONTHS = 0.1
"""Slack of the rounding down of a re-survey interval to whole months [month] (about 3 days)."""


@dataclass(frozen=True)
class Action:
    """A recommended action for a hot spot.

    Attributes
    ----------
    kind : str
        "re-survey", "track-geometry check", "speed restriction", "fastener adjustment" or "structural measure".
    text : str
    """

    kind: str
    text: str


def recommend(
    spot: HotSpot,
    base_interval: float,
    restrictions: list[str],
    adjustment: HotSpotAdjustment | None,
    adjustment_assessed: bool,
) -> tuple[Action, ...]:
    """The actions for one hot spot (module docstring): re-survey interval, track-geometry check, speed
    restrictions (texts of the confirmed searches), fastener adjustment and, where the adjustment range is
    exhausted or the uniform limit (a limit on the foundation) is exceeded, a structural measure.

    Parameters
    ----------
    base_interval : float
        The line's current survey interval [month].
    restrictions : list of str
        Speed-restriction texts of the hot spot's supports.
    adjustment : HotSpotAdjustment or None
        The computed adjustment (None: not computed).
    adjustment_assessed : bool
        Whether the line file gives the adjustment range.
    """
    expected = [s.months for s in spot.states if s.state == "expected" and s.months is not None]
    months = resurvey_months(spot.cls, base_interval, min(expected) if expected else None)
    until = " until the measure is taken" if spot.cls == "act-now" else ""
    out = [Action("re-survey", f"re-survey every {months} month(s){until} (line interval {base_interval:.1f} months)")]
    if spot.cls in ("act-now", "plan"):
        out.append(
            Action("track-geometry check", f"track-geometry check (longitudinal level of both rails) over {spot.label}")
        )
    out += [Action("speed restriction", r) for r in restrictions]
    if spot.cls in ("act-now", "plan"):
        if not adjustment_assessed:
            out.append(
                Action(
                    "fastener adjustment",
                    "not assessed: the line file gives no [fastener_adjustment] (range left and its source)",
                )
            )
        elif adjustment is not None:
            out.append(Action("fastener adjustment", adjustment_text(adjustment)))
            if adjustment.exhausted:
                out.append(
                    Action(
                        "structural measure",
                        f"the fastener range is exhausted at {adjustment.exhausted} rail seat(s) (needed up to "
                        f"{adjustment.max_needed / MM:.1f} mm): re-levelling by the fasteners alone is not possible, a "
                        "structural measure is needed (lifting the girders at the bearings or foundation works)",
                    )
                )
    if any(s.state == "over" and s.mode.kind == "uniform" for s in spot.states):
        out.append(
            Action(
                "structural measure",
                "the uniform-settlement limit is a limit on the foundation: assess the pier foundation (re-levelling "
                "the rail restores the track, not the pier)",
            )
        )
    return tuple(out)


def adjustment_text(a: HotSpotAdjustment) -> str:
    """One line: seats, largest adjustment, reserve left, residual deformation and its dynamic check."""
    seats = sum(len(r.chainage) for r in a.rails)
    text = (
        f"re-level {seats} rail seats between {a.stretch[0]} and {a.stretch[1]}: largest adjustment "
        f"{a.max_adjustment / MM:.2f} mm, reserve left at least {a.min_reserve_up / MM:.2f} mm up / "
        f"{a.min_reserve_down / MM:.2f} mm down; residual rail deformation {a.residual_peak / MM:.3f} mm"
    )
    if a.dynamic_after is not None:
        text += (
            f"; dynamic utilisation {a.dynamic_before:.2f} before, {a.dynamic_after:.2f} after ({a.dynamic_rule}, "
            "full runs on the residual profile)"
        )
    return text
