"""The window of a location chosen by a convergence check of the window truncation.

The dynamic screening simulates a location on a window of n girders each side of its pier. The check runs the
location on the smooth track (the irregularity is sampled on each window's own grid, so windows of different length
see different samples), with its governing train, speed and rail, on the window and on a window one span wider each
side, each with its measured settlements and without settlement (two lanes of one kernel call), and compares the
*settlement's part* of the utilisation of every screened dynamic rule, p(n) = u(n; s) - u(n; 0):

    |p(n) - p(n + 1)| <= max(TOLERANCE |p(n + 1)|, FLOOR)

Why the part and not u(n; s): a window's run starts on plain track ``run_in`` before its first girder, so the train's
start and its run onto the first girder happen (n - 1) spans before the zone and move with n; on the smooth track
they and the bridge's own response are most of a small index (on the sample at P061, 8-car CRH380A 350 km/h: wheel
unloading rate 0.066 of its limit with the settlement, 0.052 without). They are in both lanes of a window and cancel
in p; what the window changes in p is the settlement's contribution, the quantity the window is chosen for. Why the
floor (:data:`FLOOR`, 1 % of the limit): a small part (a wide uniform trough moves the rail little) can differ by
tens of percent while the utilisation moves by less than its stated precision.

The car-body and wheel indices are taken over the location's zone in both runs; the deck acceleration over the
girders of the narrower window in both runs (the wider window's extra girders belong to other locations' zones;
the screening itself takes the deck over every girder of the window). Starting from ``[monitor] window_spans``, the
window is widened while consecutive windows disagree: the window used is the first n that agrees with n + 1. At the
cap (``[monitor] window_max_spans``, at most :data:`MAX_SPANS`) without agreement the check is *not converged*: the
widest window is used and the report names the pier, the index and the difference reached.

The runs go through the task runner of the groups (:class:`SmoothRuns`: parallel on the workers, cached in the
monitoring cache under a key of their physical inputs), the comparisons of every check at one width together.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from settlecheck.analysis.cache import ResultCache, task_key
from settlecheck.analysis.execution import Task, run_tasks
from settlecheck.analysis.sweep import ContextCache
from settlecheck.config._schema import to_dict
from settlecheck.monitoring import dynamic as dyn
from settlecheck.monitoring.lines import MonitoredLine
from settlecheck.monitoring.screening import LocationWindows, location_windows
from settlecheck.units import to_kmh

TOLERANCE = 0.01
"""Largest relative difference of the settlement's part of a screened index between consecutive windows [-]."""
FLOOR = 0.01
"""Difference of the settlement's part of a utilisation between consecutive windows that counts as agreement
whatever its relative size [-] (1 % of the rule's limit: utilisations are stated to two decimals, and a smaller
truncation error cannot move a location across a class or verification threshold by more than that)."""
MAX_SPANS = 6
"""Widest window of ``[monitor] window_spans`` and ``window_max_spans`` [-]."""


@dataclass(frozen=True)
class WindowStep:
    """One comparison of the check on the smooth track, on ``spans`` and ``spans + 1`` spans each side.

    ``narrow`` and ``wide`` are the settlement's parts of the utilisations, u(s) - u(0) [-]: the utilisation with the
    location's settlements minus that of the same window without settlement (two lanes of one kernel call, so the
    train's start and its run onto the window's first girder, and the bridge's own response, are in both and
    cancel). ``total_narrow`` and ``total_wide`` are u(s) [-].
    """

    spans: int
    narrow: dict[str, float]
    wide: dict[str, float]
    total_narrow: dict[str, float] | None = None
    total_wide: dict[str, float] | None = None

    @property
    def absolute(self) -> dict[str, float]:
        """Rule id -> |p(n) - p(n + 1)| [-] (fraction of the rule's limit)."""
        return {r: abs(self.narrow[r] - self.wide[r]) for r in self.wide}

    @property
    def differences(self) -> dict[str, float]:
        """Rule id -> |p(n) - p(n + 1)| / |p(n + 1)| [-] (0 when p(n + 1) vanishes: the absolute difference and
        :data:`FLOOR` decide then)."""
        return {r: d / abs(self.wide[r]) if self.wide[r] else 0.0 for r, d in self.absolute.items()}

    def _excess(self) -> dict[str, float]:
        """Rule id -> |p(n) - p(n + 1)| / max(TOLERANCE |p(n + 1)|, FLOOR): above 1 the rule disagrees [-]."""
        return {r: d / max(TOLERANCE * abs(self.wide[r]), FLOOR) for r, d in self.absolute.items()}

    @property
    def worst(self) -> tuple[str, float]:
        """Rule furthest from agreement and its relative difference [-]."""
        e = self._excess()
        r = max(e, key=e.get)
        return r, self.differences[r]

    @property
    def converged(self) -> bool:
        """Every rule within :data:`TOLERANCE` relative or :data:`FLOOR` absolute."""
        return max(self._excess().values(), default=0.0) <= 1.0

    def to_json(self) -> dict:
        """Plain dict."""
        rule, diff = self.worst
        return {
            "window_spans": self.spans,
            "wider_spans": self.spans + 1,
            "settlement_part_window": self.narrow,
            "settlement_part_wider": self.wide,
            "utilisation_window": self.total_narrow,
            "utilisation_wider": self.total_wide,
            "relative_difference": self.differences,
            "absolute_difference": self.absolute,
            "worst_rule": rule,
            "worst_relative_difference": diff,
            "worst_absolute_difference": self.absolute[rule],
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
                f"{head} rail, smooth track): {self.spans} spans used; the settlement's part of the utilisation on "
                f"{last.spans} against {last.spans + 1} spans differs by at most {last.absolute[rule]:.4f} of the "
                f"limit ({100 * diff:.2f} % of the part; {rule}), within {100 * TOLERANCE:g} % of the part or "
                f"{FLOOR:g} of the limit."
            )
        return (
            f"{head} rail, smooth track): NOT CONVERGED at the cap of {self.cap} spans: the settlement's part of the "
            f"utilisation on {last.spans} against {last.spans + 1} spans still differs by {100 * diff:.2f} % "
            f"({last.absolute[rule]:.4f} of the limit) at {self.pier} ({rule}); the {self.spans}-span window is used, "
            "its dynamic values carry this truncation error."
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
            "absolute_difference": self.steps[-1].absolute[rule] if self.steps else None,
            "tolerance": TOLERANCE,
            "floor": FLOOR,
            "steps": [s.to_json() for s in self.steps],
        }


CHECK_CONTEXTS = ContextCache(max_size=8)
"""Contexts of the one-window setups of the check in this process (apart from the screening's: a check run in the
coordinating process leaves the screening's context in place)."""


def check_inputs(setup: dyn.DynamicSetup, train: str, speed: float, s: np.ndarray, crit, girders) -> dict:
    """Cache-key inputs of one smooth-track run pair of the check (a one-window setup): the group's physical
    inputs, the window's settlements [m], the zone, the rules and the girders of the deck index."""
    name = setup.type_names[0]
    return dyn.group_inputs(setup, name, train, speed) | {
        "kind": "monitor-window-check",
        "settlements": [float(v) for v in s],
        "zone_position": name.rsplit("@", 1)[1],
        "criteria": [[c.id, to_dict(c.active.rule), c.limit_si] for c in crit],
        "deck_girders": [int(g) for g in girders],
    }


def window_check_task(rp, type_name: str, train: str, speed: float, s, crit, girders) -> dict:
    """Worker function: utilisations [-] of the window ``type_name`` on the smooth track with its support
    settlements ``s`` [m] (``settled``) and without (``smooth``), two lanes of one kernel call; the deck index over
    the girders ``girders[0]:girders[1]``, the others over the location's zone."""
    ctx = CHECK_CONTEXTS.get(rp)
    lc = ctx.lines[type_name]
    s = np.asarray(s, dtype=float)
    tag = f"{type_name}, train {train}, {to_kmh(speed):.0f} km/h, window check"
    profiles = [dyn.window_profile(lc, s, None), dyn.window_profile(lc, np.zeros_like(s), None)]
    settled, smooth = dyn.run_window(ctx, type_name, train, speed, profiles, [tag, f"{tag}, no settlement"])
    zone = dyn.location_zone(lc, int(type_name.rsplit("@", 1)[1]))
    sl = slice(int(girders[0]), int(girders[1]))
    out = {}
    for label, res in (("settled", settled), ("smooth", smooth)):
        vals = {}
        for c in crit:
            r = res
            if c.active.index_entry is not None and c.active.index_entry.screening == "deck":
                r = replace(res, girder_acc=res.girder_acc[:, sl], girder_disp=res.girder_disp[:, sl])
            vals[c.id] = float(c.value(r, zone)) / c.limit_si
        out[label] = vals
    return out


class SmoothRuns:
    """The smooth-track runs of the check: through the task runner (``jobs`` local workers or Dask, the groups'
    runner), cached in ``cache`` (the monitoring cache) under a key of their physical inputs
    (:func:`check_inputs`), so a re-run reads them; kept for the process too (a widened check and a later pass
    reuse them). Without ``cache`` nothing is stored on disk; ``jobs`` 1 runs in this process."""

    def __init__(self, line: MonitoredLine, cache=None, jobs=1, scheduler=None, progress=None, stats=None):
        self.line = line
        self.cache = cache if cache is not None else ResultCache(None)
        self.jobs, self.scheduler, self.progress = jobs, scheduler, progress
        self.stats = {} if stats is None else stats
        self._values: dict[str, dict] = {}
        self._setups: dict = {}

    def setup(self, k: int, n: int) -> tuple[dyn.DynamicSetup, object]:
        """A one-window-type setup of location ``k`` on ``n`` spans each side and its context."""
        if (k, n) not in self._setups:
            lw = location_windows(self.line, n)
            one = LocationWindows((lw.windows[k],), (lw.types[lw.type_index[k]],), np.zeros(1, dtype=int))
            setup = dyn.load_dynamic(self.line, one)
            self._setups[k, n] = (setup, CHECK_CONTEXTS.get(setup.rp))
        return self._setups[k, n]

    def task(self, k: int, n: int, train: str, speed: float, settlements: np.ndarray, girders) -> Task:
        """The run pair of location ``k`` on ``n`` spans with the line's ``settlements`` [m] (one rail)."""
        setup, ctx = self.setup(k, n)
        name = setup.type_names[0]
        track_type = setup.rp.project.track.track_type
        crit = [c for c in dyn.criteria_of(setup, ctx, name) if c.applies(speed, track_type)]
        s = np.asarray(settlements, dtype=float)[setup.supports(0)]
        key = task_key(check_inputs(setup, train, speed, s, crit, girders))
        label = f"window check {self.line.ids[k]} {n} spans {train} {to_kmh(speed):.0f} km/h"
        return Task(key, label, window_check_task, (setup.rp, name, train, speed, s, crit, tuple(girders)))

    def values(self, tasks: list[Task]) -> list[dict]:
        """Results of ``tasks`` (:func:`window_check_task`), the missing ones run together."""
        todo = list({t.key: t for t in tasks if t.key not in self._values}.values())
        if todo:
            counts: dict = {}
            self._values |= run_tasks(todo, self.cache, self.jobs, self.scheduler, self.progress, stats=counts)
            for k, v in counts.items():
                self.stats[k] = self.stats.get(k, 0) + v
            self.stats["window_check_runs"] = self.stats.get("window_check_runs", 0) + counts["tasks"]
            self.stats["window_check_runs_from_cache"] = (
                self.stats.get("window_check_runs_from_cache", 0) + counts["from_cache"]
            )
        return [self._values[t.key] for t in tasks]


def _pair(runs: SmoothRuns, k: int, n: int, train: str, speed: float, settlements: np.ndarray) -> list[Task]:
    """The tasks of location ``k`` on ``n`` and ``n + 1`` spans; the deck over the narrower window's girders."""
    narrow_setup, _ = runs.setup(k, n)
    wide_setup, _ = runs.setup(k, n + 1)
    g_narrow = int(narrow_setup.n_window_supports[0]) - 1
    offset = int(narrow_setup.window_first[0] - wide_setup.window_first[0])
    return [
        runs.task(k, n, train, speed, settlements, (0, g_narrow)),
        runs.task(k, n + 1, train, speed, settlements, (offset, offset + g_narrow)),
    ]


def _step(n: int, narrow: dict, wide: dict) -> WindowStep:
    common = sorted(set(narrow["settled"]) & set(wide["settled"]))

    def part(v, r):
        return v["settled"][r] - v["smooth"][r]

    return WindowStep(
        n,
        {r: part(narrow, r) for r in common},
        {r: part(wide, r) for r in common},
        {r: narrow["settled"][r] for r in common},
        {r: wide["settled"][r] for r in common},
    )


def compare(runs: SmoothRuns, k: int, n: int, train: str, speed: float, settlements: np.ndarray) -> WindowStep:
    """Location ``k`` on ``n`` against ``n + 1`` spans (module docstring)."""
    narrow, wide = runs.values(_pair(runs, k, n, train, speed, settlements))
    return _step(n, narrow, wide)


@dataclass(frozen=True)
class CheckRequest:
    """One window check: ``scope`` (hot-spot label or ``"line"``) setting the window of ``supports``, made at
    location ``k`` with its governing ``train``, ``speed`` [m/s] and ``rail``, the line's ``settlements`` on that
    rail [m], from ``start`` up to ``cap`` spans."""

    scope: str
    supports: tuple[int, ...]
    k: int
    train: str
    speed: float
    settlements: np.ndarray
    rail: str
    start: int
    cap: int


def choose_windows(runs: SmoothRuns, requests: list[CheckRequest]) -> tuple[WindowChoice, ...]:
    """Widen every request's window from its start until consecutive windows agree, at most to its cap; the
    comparisons of one width of every open check run together (in parallel on the runner's workers)."""
    steps: list[list[WindowStep]] = [[] for _ in requests]
    n = [q.start for q in requests]
    open_ = [i for i, q in enumerate(requests) if q.start < q.cap]
    while open_:
        pairs = {i: _pair(runs, q.k, n[i], q.train, q.speed, q.settlements) for i in open_ for q in [requests[i]]}
        done = runs.values([t for p in pairs.values() for t in p])
        nxt = []
        for a, i in enumerate(open_):
            step = _step(n[i], done[2 * a], done[2 * a + 1])
            steps[i].append(step)
            n[i] += 1
            if not step.converged and n[i] < requests[i].cap:
                nxt.append(i)
        open_ = nxt
    line = runs.line
    return tuple(
        WindowChoice(q.scope, tuple(q.supports), line.ids[q.k], q.train, q.speed, q.rail, q.start, q.cap, tuple(st))
        for q, st in zip(requests, steps)
    )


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
    req = CheckRequest(scope, tuple(supports), k, train, speed, np.asarray(settlements, dtype=float), rail, start, cap)
    return choose_windows(runs, [req])[0]
