"""Static screening of a monitored line: utilisation along the chainage per survey, worst locations, forecasts.

:func:`screen_line` evaluates, for every survey and every support, the static settlement rules of the line's track
type (uniform and differential settlement, :mod:`settlecheck.monitoring.static`) on each rail, the peak rail
deformation of the closed-form mapping on the spans adjacent to the pier, and, per pier, the settlement forecast
(:mod:`settlecheck.monitoring.forecast`) to the admissible settlement of the location (by default the uniform
settlement limit of the rules). Results are frozen dataclasses with ``to_json()``.

Boundary for the dynamic screening. :func:`location_windows` gives every location's window and its window type
(:func:`~settlecheck.monitoring.static.window_type`); :meth:`SurveyTable.left` / ``right`` rows restricted to
``Window.supports`` are the settlement vectors of the windows. A dynamic screening by superposition takes, per
window type, train and speed, the response of the indices' signals to a unit settlement of each window support
and to the irregularity, and combines them with these vectors; it plugs in beside :func:`screen_line` without
changing it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.monitoring.forecast import Crossing, Forecast, ForecastRefused, difference_crossing, forecast_pier
from settlecheck.monitoring.lines import MonitoredLine
from settlecheck.monitoring.static import (
    DEFAULT_WINDOW_SPANS,
    MappingCache,
    Window,
    joint_angles,
    static_rules,
    support_spacing,
    window,
    window_type,
)
from settlecheck.monitoring.surveys import SurveyTable
from settlecheck.rules.evaluate import STATUS_FAIL, ActiveRule
from settlecheck.units import to_permille

MM = 1e-3
DEFAULT_MARGIN = 0.8
"""Utilisation from which a location counts as near a limit [-]."""
DEFAULT_WORST = 20
"""Rows of the worst-locations table (all failing locations are listed in any case) [-]."""


@dataclass(frozen=True)
class LocationWindows:
    """The window of every support and its type (used by both the static and the dynamic screening).

    Attributes
    ----------
    windows : tuple of Window
        One per support, in line order.
    types : tuple
        Distinct window types (girder ids of the window spans, position of the pier).
    type_index : ndarray of int
        Index into ``types`` of every support's window.
    """

    windows: tuple[Window, ...]
    types: tuple[tuple[tuple[str, ...], int], ...]
    type_index: np.ndarray


def location_windows(line: MonitoredLine, spans=DEFAULT_WINDOW_SPANS) -> LocationWindows:
    """Windows of ``spans`` girders each side of every support (one number, or one per support), grouped by type."""
    per = np.broadcast_to(np.asarray(spans, dtype=int), (line.n_supports,))
    wins = tuple(window(line, k, int(per[k])) for k in range(line.n_supports))
    keys: dict = {}
    idx = np.array([keys.setdefault(window_type(line, w), len(keys)) for w in wins], dtype=int)
    return LocationWindows(wins, tuple(keys), idx)


@dataclass(frozen=True)
class RuleInfo:
    """A static rule as screened (limit in the rule's unit)."""

    rule_id: str
    title: str
    index: str
    limit: float
    unit: str


@dataclass(frozen=True)
class SurveyScreening:
    """Static state of every support in one survey.

    Attributes
    ----------
    survey : str
        Survey label.
    first_date, last_date : numpy.datetime64
        Date range of the survey's readings.
    utilisation : dict of str to ndarray
        Utilisation of every support per rule id [-] (worst rail).
    uniform, differential, rail_peak : ndarray
        Worst-rail uniform and differential settlement and peak rail deformation per support [m].
    angle : ndarray
        Worst-rail angular change across every support [rad].
    """

    survey: str
    first_date: np.datetime64
    last_date: np.datetime64
    utilisation: dict[str, np.ndarray]
    uniform: np.ndarray
    differential: np.ndarray
    rail_peak: np.ndarray
    angle: np.ndarray

    @property
    def max_utilisation(self) -> np.ndarray:
        """Largest utilisation over the rules per support [-]."""
        return np.max(np.vstack(list(self.utilisation.values())), axis=0)

    def counts(self, margin: float) -> dict[str, int]:
        """Supports failing (utilisation > 1) and near a limit (margin <= u <= 1)."""
        u = self.max_utilisation
        return {"fail": int(np.sum(u > 1.0)), "near": int(np.sum((u >= margin) & (u <= 1.0)))}


@dataclass(frozen=True)
class WorstLocation:
    """A row of the worst-locations table (latest survey)."""

    pier: str
    chainage: float
    survey: str
    rule_id: str
    value: float
    limit: float
    unit: str
    utilisation: float
    status: str


@dataclass(frozen=True)
class LineScreening:
    """Static screening of a line (see the module docstring).

    Attributes
    ----------
    line_name : str
    synthetic : bool
        The line file declares its data synthetic.
    pier_ids : tuple of str
    chainage : ndarray
        Chainage of every support [m].
    window_spans : int
    margin : float
    rules : tuple of RuleInfo
    surveys : tuple of SurveyScreening
        In chronological order.
    worst : tuple of WorstLocation
        Latest survey, by decreasing utilisation.
    admissible : ndarray
        Admissible settlement per support used by the forecasts [m].
    forecast_rails : tuple of str
        Rail whose history is forecast per support: the one with the larger latest reading ("left" or "right"),
        the rail that governs the uniform-settlement check.
    forecasts : tuple of Forecast
        One per support.
    differential_limit : float or None
        Smallest differential-settlement limit of the screened rules [m] (None without such a rule).
    differential_crossings : tuple of Crossing or None
        Per support, when the differential settlement to a neighbour reaches ``differential_limit``: "reached" at
        the first survey whose worst-rail differential is at or above it, else the earlier forecast of its two spans
        (:func:`~settlecheck.monitoring.forecast.difference_crossing` of the two piers' forecasts after the last
        survey); None without a forecast of the piers involved.
    n_window_types : int
        Distinct window types solved for the rail deformation [-].
    """

    line_name: str
    synthetic: bool
    pier_ids: tuple[str, ...]
    chainage: np.ndarray
    window_spans: int
    margin: float
    rules: tuple[RuleInfo, ...]
    surveys: tuple[SurveyScreening, ...]
    worst: tuple[WorstLocation, ...]
    admissible: np.ndarray
    forecast_rails: tuple[str, ...]
    forecasts: tuple[Forecast, ...]
    differential_limit: float | None
    differential_crossings: tuple[Crossing | None, ...]
    n_window_types: int

    def to_json(self) -> dict:
        """Plain dict (settlements in mm, chainages in m, dates ISO), ready for ``json.dumps``."""
        return {
            "line": self.line_name,
            "synthetic": self.synthetic,
            "window_spans": self.window_spans,
            "margin": self.margin,
            "rules": [vars(r).copy() for r in self.rules],
            "piers": [{"pier": p, "chainage_m": float(c)} for p, c in zip(self.pier_ids, self.chainage)],
            "surveys": [
                {
                    "survey": s.survey,
                    "first_date": str(s.first_date),
                    "last_date": str(s.last_date),
                    **s.counts(self.margin),
                    "utilisation": {rid: _round(u) for rid, u in s.utilisation.items()},
                    "uniform_mm": _round(s.uniform / MM),
                    "differential_mm": _round(s.differential / MM),
                    "rail_peak_mm": _round(s.rail_peak / MM),
                    "angle_permille": _round(to_permille(s.angle)),
                }
                for s in self.surveys
            ],
            "worst": [vars(w).copy() for w in self.worst],
            "forecasts": [
                {
                    "admissible_mm": float(a / MM),
                    "rail": r,
                    **f.to_json(),
                    "differential_crossing": None if d is None else d.to_json(),
                }
                for a, r, f, d in zip(self.admissible, self.forecast_rails, self.forecasts, self.differential_crossings)
            ],
        }


def _round(a: np.ndarray, digits: int = 6) -> list[float]:
    return [round(float(v), digits) for v in a]


def screen_line(
    line: MonitoredLine,
    surveys: SurveyTable,
    *,
    rule_sets: tuple[str, ...] = ("tb10621-2014",),
    overrides: dict[str, float] | None = None,
    window_spans: int = DEFAULT_WINDOW_SPANS,
    margin: float = DEFAULT_MARGIN,
    n_worst: int = DEFAULT_WORST,
    admissible: float | dict[str, float] | None = None,
    forecast_interval: str = "delta",
    seed: int = 20260101,
) -> LineScreening:
    """Static screening of ``line`` over all ``surveys``.

    Parameters
    ----------
    rule_sets, overrides
        Rule sets and limit overrides (rule id -> limit in the rule's unit); the static settlement rules of the
        line's track type are screened.
    window_spans : int
        Girders each side of a pier in its window [-].
    margin : float
        Utilisation from which a location counts as near a limit [-].
    n_worst : int
        Rows of the worst-locations table beyond the failing ones [-].
    admissible : float or dict, optional
        Admissible settlement for the forecasts [m]: one value, or per pier id (missing ids: the default). Default:
        the smallest uniform-settlement limit of the screened rules.
    forecast_interval : str
        "delta" or "bootstrap" (seeded by ``seed``).

    Raises
    ------
    ValueError
        If ``surveys`` does not belong to ``line`` or no static rule applies.
    """
    if surveys.pier_ids != line.ids:
        raise ValueError("the survey table was read against another line")
    rules = static_rules(line.info.track_type, rule_sets, overrides)
    if not rules:
        raise ValueError(f"no static settlement rule of {', '.join(rule_sets)} applies to {line.info.track_type}")
    wins = location_windows(line, window_spans)
    cache = MappingCache(line)
    screened = tuple(_screen_survey(line, surveys, j, wins, cache, rules) for j in range(surveys.n_surveys))
    worst = _worst(line, screened[-1], rules, margin, n_worst)
    adm = _admissible(line, rules, admissible)
    rails = tuple("left" if surveys.left[-1, k] >= surveys.right[-1, k] else "right" for k in range(line.n_supports))
    forecasts = tuple(
        forecast_pier(
            pid,
            surveys.dates[:, k],
            (surveys.left if rails[k] == "left" else surveys.right)[:, k],
            float(adm[k]),
            interval=forecast_interval,
            seed=seed,
        )
        for k, pid in enumerate(line.ids)
    )
    diff_limit, diff_cross = _differential_crossings(line, screened, rules, forecasts)
    infos = tuple(RuleInfo(a.id, a.rule.title, a.rule.index, a.to_unit(a.limit_si), a.rule.unit) for a in rules)
    return LineScreening(
        line.info.name,
        line.info.synthetic,
        line.ids,
        line.chainages,
        window_spans,
        margin,
        infos,
        screened,
        worst,
        adm,
        rails,
        forecasts,
        diff_limit,
        diff_cross,
        cache.n_types,
    )


def _screen_survey(line, surveys, j, wins: LocationWindows, cache, rules) -> SurveyScreening:
    """All supports of survey ``j`` at once (the vectorised form of :func:`~.static.pier_static`)."""
    rails = np.vstack([surveys.left[j], surveys.right[j]])  # (2, n)
    n = line.n_supports
    uni = np.max(np.abs(rails), axis=0)
    step = np.abs(np.diff(rails, axis=1))  # (2, n - 1): |s_(k+1) - s_k|
    back = np.concatenate([np.zeros((2, 1)), step], axis=1)
    ahead = np.concatenate([step, np.zeros((2, 1))], axis=1)
    diff = np.max(np.maximum(back, ahead), axis=0)
    peak = np.empty(n)
    for t in range(len(wins.types)):
        ks = np.nonzero(wins.type_index == t)[0]
        w0 = wins.windows[ks[0]]
        m = cache.get(w0)
        cols = np.array([wins.windows[k].first for k in ks])[:, None] + np.arange(w0.last - w0.first + 1)
        z = np.einsum("rkj,mj->rkm", rails[:, cols], m.unit)
        peak[ks] = np.max(np.abs(z), axis=(0, 2))
    angle = np.max(joint_angles(rails, support_spacing(line)), axis=0)
    value_of = {"pier_uniform_settlement": uni, "pier_differential_settlement": diff, "joint_angular_change": angle}
    util = {a.id: value_of[a.rule.index] / a.limit_si for a in rules}
    d = surveys.dates[j]
    return SurveyScreening(surveys.surveys[j], d.min(), d.max(), util, uni, diff, peak, angle)


def _worst(line, s: SurveyScreening, rules: tuple[ActiveRule, ...], margin, n_worst) -> tuple[WorstLocation, ...]:
    by_id = {a.id: a for a in rules}
    value_of = {
        "pier_uniform_settlement": s.uniform,
        "pier_differential_settlement": s.differential,
        "joint_angular_change": s.angle,
    }
    u = s.max_utilisation
    order = np.argsort(-u, kind="stable")
    n_rows = max(n_worst, int(np.sum(u > 1.0)))
    rows = []
    for k in order[:n_rows]:
        rid = max(s.utilisation, key=lambda r: s.utilisation[r][k])
        a = by_id[rid]
        uk = float(s.utilisation[rid][k])
        rows.append(
            WorstLocation(
                line.ids[k],
                float(line.chainages[k]),
                s.survey,
                rid,
                float(a.to_unit(value_of[a.rule.index][k])),
                float(a.to_unit(a.limit_si)),
                a.rule.unit,
                uk,
                STATUS_FAIL if uk > 1.0 else ("near" if uk >= margin else "pass"),
            )
        )
    return tuple(rows)


def _differential_crossings(line, screened, rules, forecasts):
    limits = [a.limit_si for a in rules if a.rule.index == "pier_differential_settlement"]
    if not limits:
        return None, (None,) * line.n_supports
    limit = min(limits)
    start = screened[-1].last_date
    spans = []
    for k in range(line.n_supports - 1):
        try:
            spans.append(difference_crossing(forecasts[k], forecasts[k + 1], limit, start))
        except ForecastRefused:
            spans.append(None)
    out = []
    for k in range(line.n_supports):
        hit = next((s for s in screened if s.differential[k] >= limit), None)
        if hit is not None:
            out.append(Crossing("reached", limit, hit.first_date, hit.first_date, hit.first_date))
            continue
        near = [spans[j] for j in (k - 1, k) if 0 <= j < len(spans) and spans[j] is not None]
        predicted = [c for c in near if c.status == "predicted"]
        out.append(min(predicted, key=lambda c: c.date) if predicted else (near[0] if near else None))
    return limit, tuple(out)


def _admissible(line, rules, admissible) -> np.ndarray:
    limits = [a.limit_si for a in rules if a.rule.index == "pier_uniform_settlement"]
    if isinstance(admissible, (int, float)):
        return np.full(line.n_supports, float(admissible))
    if not limits:
        raise ValueError("no uniform-settlement rule to take the admissible settlement from; give admissible")
    adm = np.full(line.n_supports, min(limits))
    for pid, v in (admissible or {}).items():
        adm[line.index(pid)] = v
    return adm
