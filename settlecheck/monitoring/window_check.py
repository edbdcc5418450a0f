"""The window of a location chosen by a convergence check of the window truncation.

The dynamic screening simulates a location on a window of n girders each side of its pier. The check runs the
location with its measured settlements on the smooth track (the irregularity is sampled on each window's own grid,
so windows of different length see different samples: only the settlement's and the bridge's own effect can be
compared), with its governing train, speed and rail, on the window and on a window one span wider each side, and
compares the utilisation of every screened dynamic rule:

    relative difference = |u(n) - u(n + 1)| / u(n + 1)

The car-body and wheel indices are taken over the location's zone in both runs; the deck acceleration over the
girders of the narrower window in both runs (the wider window's extra girders belong to other locations' zones;
the screening itself takes the deck over every girder of the window). Starting from ``[monitor] window_spans``, the
window is widened while consecutive windows differ by more than :data:`TOLERANCE` (1 %): the window used is the
first n that agrees with n + 1. At the cap (``[monitor] window_max_spans``, at most :data:`MAX_SPANS`) without
agreement the check is *not converged*: the widest window is used and the report names the pier, the index and the
difference reached.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from settlecheck.analysis.context import build_context
from settlecheck.monitoring import dynamic as dyn
from settlecheck.monitoring.lines import MonitoredLine
from settlecheck.monitoring.screening import LocationWindows, location_windows
from settlecheck.units import to_kmh

TOLERANCE = 0.01
"""Largest relative difference of a screened index between consecutive windows [-]."""
MAX_SPANS = 6
"""Widest window of ``[monitor] window_spans`` and ``window_max_spans`` [-]."""


@dataclass(frozen=True)
class WindowStep:
    """One comparison of the check: utilisations [-] on the smooth track on ``spans`` and ``spans + 1``."""

    spans: int
    narrow: dict[str, float]
    wide: dict[str, float]

    @property
    def differences(self) -> dict[str, float]:
        """Rule id -> |u(n) - u(n + 1)| / u(n + 1) [-]."""
        return {r: abs(self.narrow[r] - self.wide[r]) / self.wide[r] if self.wide[r] else 0.0 for r in self.wide}

    @property
    def worst(self) -> tuple[str, float]:
        """Rule and largest relative difference [-]."""
        d = self.differences
        r = max(d, key=d.get)
        return r, d[r]

    @property
    def converged(self) -> bool:
        """Every difference within :data:`TOLERANCE`."""
        return self.worst[1] <= TOLERANCE

    def to_json(self) -> dict:
        """Plain dict."""
        rule, diff = self.worst
        return {
            "window_spans": self.spans,
            "wider_spans": self.spans + 1,
            "utilisation_window": self.narrow,
            "utilisation_wider": self.wide,
            "relative_difference": self.differences,
            "worst_rule": rule,
            "worst_relative_difference": diff,
        }


@dataclass(frozen=True)
class WindowChoice:
    """The window chosen for a hot spot (or the line's governing location) by the convergence check.

    Attributes
    ----------
    scope : str
        Hot-spot label, or ``"line"`` for the governing location outside every hot spot.
    supports : tuple of int
        Supports whose window the choice sets.
    pier, train, rail : str
        The checked location (the scope's largest settlement part of the dynamic utilisation), its governing train
        and rail.
    speed : float
        Governing speed [m/s].
    start : int
        Window the check started from (``[monitor] window_spans``) [-].
    cap : int
        Widest window allowed [-].
    steps : tuple of WindowStep
        The comparisons made (none when ``start`` is already the cap).
    """

    scope: str
    supports: tuple[int, ...]
    pier: str
    train: str
    speed: float
    rail: str
    start: int
    cap: int
    steps: tuple[WindowStep, ...]

    @property
    def converged(self) -> bool | None:
        """The last comparison agreed (None: no comparison, the start is the cap)."""
        return self.steps[-1].converged if self.steps else None

    @property
    def spans(self) -> int:
        """Window used [-]: the first that agrees with one span wider; the cap when none does."""
        if not self.steps:
            return self.start
        last = self.steps[-1]
        return last.spans if last.converged else last.spans + 1

    @property
    def difference(self) -> tuple[str, float] | None:
        """Rule and relative difference of the last comparison [-]."""
        return self.steps[-1].worst if self.steps else None

    def text(self) -> str:
        """One sentence for the report."""
        head = f"{self.scope}: window checked at {self.pier} ({self.train} {to_kmh(self.speed):.0f} km/h, {self.rail}"
        if not self.steps:
            return f"{head} rail): {self.start} spans, the widest allowed; not compared with a wider window."
        rule, diff = self.difference
        last = self.steps[-1]
        if self.converged:
            return (
                f"{head} rail, smooth track): {self.spans} spans used; {last.spans} against {last.spans + 1} spans "
                f"differ by at most {100 * diff:.2f} % ({rule}), within the {100 * TOLERANCE:g} % tolerance."
            )
        return (
            f"{head} rail, smooth track): NOT CONVERGED at the cap of {self.cap} spans: {last.spans} against "
            f"{last.spans + 1} spans still differ by {100 * diff:.2f} % at {self.pier} ({rule}); the {self.spans}-span "
            "window is used, its dynamic values carry this truncation error."
        )

    def to_json(self) -> dict:
        """Plain dict (speed in km/h)."""
        rule, diff = self.difference or (None, None)
        return {
            "scope": self.scope,
            "pier": self.pier,
            "train": self.train,
            "speed_kmh": round(to_kmh(self.speed), 6),
            "rail": self.rail,
            "start_spans": self.start,
            "cap_spans": self.cap,
            "window_spans": self.spans,
            "converged": self.converged,
            "worst_rule": rule,
            "relative_difference": diff,
            "tolerance": TOLERANCE,
            "steps": [s.to_json() for s in self.steps],
        }


class SmoothRuns:
    """Smooth-track runs of single locations on windows of n spans, kept for the process (a plain object owned by
    the caller): a widened check and a second pass of the screening reuse them."""

    def __init__(self, line: MonitoredLine):
        self.line = line
        self._runs: dict = {}
        self._setups: dict = {}

    def setup(self, k: int, n: int) -> tuple[dyn.DynamicSetup, object]:
        """A one-window-type setup of location ``k`` on ``n`` spans each side and its context (kept here, so the
        contexts of the screening in this process stay as they are)."""
        if (k, n) not in self._setups:
            lw = location_windows(self.line, n)
            one = LocationWindows((lw.windows[k],), (lw.types[lw.type_index[k]],), np.zeros(1, dtype=int))
            setup = dyn.load_dynamic(self.line, one)
            self._setups[k, n] = (setup, build_context(setup.rp))
        return self._setups[k, n]

    def run(self, k: int, n: int, train: str, speed: float, settlements: np.ndarray):
        """(setup, context, run) of location ``k`` on ``n`` spans with the line's ``settlements`` [m], smooth track."""
        key = (k, n, train, speed, np.asarray(settlements, dtype=float).tobytes())
        if key not in self._runs:
            setup, ctx = self.setup(k, n)
            name = setup.type_names[0]
            s = np.asarray(settlements, dtype=float)[setup.supports(0)]
            tag = f"{name}, train {train}, {to_kmh(speed):.0f} km/h, window check"
            lc = ctx.lines[name]
            self._runs[key] = dyn.run_window(ctx, name, train, speed, [dyn.window_profile(lc, s, None)], [tag])[0]
        return (*self.setup(k, n), self._runs[key])


def _values(setup: dyn.DynamicSetup, ctx, res, speed: float, girders: slice) -> dict[str, float]:
    """Utilisation of every applicable dynamic rule of a one-type setup's run [-]; deck over ``girders``."""
    name = setup.type_names[0]
    track_type = setup.rp.project.track.track_type
    crit = [c for c in dyn.criteria_of(setup, ctx, name) if c.applies(speed, track_type)]
    zone = dyn.location_zone(ctx.lines[name], setup.pier_position[0])
    out = {}
    for c in crit:
        r = res
        if c.active.index_entry is not None and c.active.index_entry.screening == "deck":
            r = replace(res, girder_acc=res.girder_acc[:, girders], girder_disp=res.girder_disp[:, girders])
        out[c.id] = float(c.value(r, zone)) / c.limit_si
    return out


def compare(runs: SmoothRuns, k: int, n: int, train: str, speed: float, settlements: np.ndarray) -> WindowStep:
    """Location ``k`` on ``n`` against ``n + 1`` spans (module docstring)."""
    narrow_setup, narrow_ctx, narrow = runs.run(k, n, train, speed, settlements)
    wide_setup, wide_ctx, wide = runs.run(k, n + 1, train, speed, settlements)
    g_narrow = narrow.girder_acc.shape[1]
    offset = int(narrow_setup.window_first[0] - wide_setup.window_first[0])
    u_n = _values(narrow_setup, narrow_ctx, narrow, speed, slice(0, g_narrow))
    u_w = _values(wide_setup, wide_ctx, wide, speed, slice(offset, offset + g_narrow))
    common = sorted(set(u_n) & set(u_w))
    return WindowStep(n, {r: u_n[r] for r in common}, {r: u_w[r] for r in common})


def choose_window(
    runs: SmoothRuns,
    scope: str,
    supports: tuple[int, ...],
    k: int,
    train: str,
    speed: float,
    settlements: np.ndarray,
    rail: str,
    start: int,
    cap: int,
) -> WindowChoice:
    """Widen the window of location ``k`` from ``start`` until consecutive windows agree, at most to ``cap``.

    Parameters
    ----------
    settlements : ndarray, shape (n_supports,)
        Settlements of every support of the line on the governing rail at the gate survey [m].
    start, cap : int
        First and widest window [-] (spans each side).
    """
    steps = []
    n = start
    while n < cap:
        step = compare(runs, k, n, train, speed, settlements)
        steps.append(step)
        if step.converged:
            break
        n += 1
    return WindowChoice(scope, tuple(supports), runs.line.ids[k], train, speed, rail, start, cap, tuple(steps))
