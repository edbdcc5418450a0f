"""``settlecheck monitor``: static and dynamic screening of a line, verification, speed restrictions, the gate.

:func:`run_monitoring` chains, for a line file and its survey table:

1. the static screening of every survey (:func:`~settlecheck.monitoring.screening.screen_line`: uniform and
   differential settlement, rail deformation, forecasts);
2. when the line file has a ``[[fleet]]``: the dynamic screening of every survey by superposition
   (:mod:`settlecheck.monitoring.dynamic`; one group of full runs per window type, train and speed, cached);
3. for the gate survey (``survey``; default the latest): full-run verification of every (location, train, speed)
   whose screened utilisation is at least ``[monitor] verify_margin``; the full-run values replace the screened
   ones, and their differences are the stated screening error;
4. speed restrictions for every location that fails a dynamic rule at a train's operating speed (the highest
   speed of its ``speeds_kmh``): the highest speed, going down from the operating speed in steps of
   ``restriction_step_kmh`` to ``restriction_min_kmh``, at which every applicable dynamic rule holds, found on
   the superposition and confirmed by a full run (a failing full run continues the search one step lower);
   a location failing a static rule gets none (no speed restores a static settlement limit);
5. the gate: a location fails when a static rule or (after verification) a dynamic rule fails in the gate survey.

Utilisation = index value / limit [-] (every screened rule is an upper limit); a location's dynamic utilisation is
the largest over the applicable dynamic rules, trains, speeds, realizations and the two rails.
"""

from __future__ import annotations

import contextlib
import hashlib
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from settlecheck import MODEL_VERSION, __version__
from settlecheck.analysis.cache import ResultCache, task_key
from settlecheck.analysis.execution import Task, run_tasks, scheduler_session
from settlecheck.analysis.sweep import WORKER_CONTEXTS, context_for
from settlecheck.config._schema import from_dict
from settlecheck.config.textfile import read_user_toml
from settlecheck.errors import InputError
from settlecheck.monitoring import dynamic as dyn
from settlecheck.monitoring import groups as grp
from settlecheck.monitoring.assessment import Assessment, DynamicContext, assess
from settlecheck.monitoring.lines import MonitoredLine, k_chainage, load_line
from settlecheck.monitoring.screening import LineScreening, location_windows, screen_line
from settlecheck.monitoring.static import static_rules
from settlecheck.monitoring.surveys import SurveyTable, load_surveys
from settlecheck.monitoring.window_check import CheckRequest, SmoothRuns, WindowChoice, choose_windows
from settlecheck.rules.evaluate import STATUS_FAIL, STATUS_PASS
from settlecheck.units import to_kmh

MM = 1e-3


@dataclass(frozen=True)
class RuleValues:
    """Screened dynamic values of one (train, speed) for every survey.

    Attributes
    ----------
    train : str
    speed : float
        [m/s].
    utilisation : dict of str to ndarray
        Rule id -> (n_surveys, n_supports) utilisation [-] (worst realization and rail; NaN: not applicable).
    rail : ndarray of int
        (n_surveys, n_supports): governing rail (0 left, 1 right) of the largest utilisation.
    baseline : dict of str to ndarray
        Rule id -> (n_supports,) utilisation of the irregularity alone (no settlement) [-]: the part of the
        utilisation that is not due to the settlement.
    """

    train: str
    speed: float
    utilisation: dict[str, np.ndarray]
    rail: np.ndarray
    baseline: dict[str, np.ndarray] = field(default_factory=dict)

    def max_utilisation(self) -> np.ndarray:
        """(n_surveys, n_supports) largest utilisation over the rules [-]."""
        return np.max(np.stack(list(self.utilisation.values())), axis=0) if self.utilisation else None


@dataclass(frozen=True)
class VerifiedCase:
    """A full-run verification of one location, train and speed in the gate survey (values in SI)."""

    pier: str
    train: str
    speed: float
    rail: str
    rule_id: str
    limit: float
    screened: float
    full: float

    @property
    def error(self) -> float:
        """Screening error relative to the full run [-]."""
        return (self.screened - self.full) / self.full if self.full else 0.0

    def to_json(self) -> dict:
        """Plain dict (speed in km/h)."""
        return {
            "pier": self.pier,
            "train": self.train,
            "speed_kmh": round(to_kmh(self.speed), 6),
            "rail": self.rail,
            "rule_id": self.rule_id,
            "limit_si": self.limit,
            "screened_si": self.screened,
            "full_si": self.full,
            "relative_error": self.error,
            "status": STATUS_PASS if self.full <= self.limit else STATUS_FAIL,
        }


@dataclass(frozen=True)
class SpeedRestriction:
    """Speed restriction of one location for one train (speeds in m/s)."""

    pier: str
    chainage: float
    train: str
    operating_speed: float
    failing_rules: tuple[str, ...]
    status: str
    speed: float | None
    utilisation: float | None
    verified: bool
    steps: int

    def to_json(self) -> dict:
        """Plain dict (speeds in km/h)."""
        return {
            "pier": self.pier,
            "chainage_m": self.chainage,
            "train": self.train,
            "operating_speed_kmh": round(to_kmh(self.operating_speed), 6),
            "failing_rules": list(self.failing_rules),
            "status": self.status,
            "restricted_speed_kmh": None if self.speed is None else round(to_kmh(self.speed), 6),
            "utilisation_at_restricted_speed": self.utilisation,
            "verified_by_full_run": self.verified,
            "speeds_tried": self.steps,
        }


@dataclass(frozen=True)
class LocationVerdict:
    """Gate outcome of one location in the gate survey."""

    pier: str
    chainage: float
    static_utilisation: float
    dynamic_utilisation: float | None
    failures: tuple[str, ...]

    @property
    def status(self) -> str:
        """ "pass" or "fail"."""
        return STATUS_FAIL if self.failures else STATUS_PASS


@dataclass(frozen=True)
class MonitoringResult:
    """Everything ``settlecheck monitor`` found (see the module docstring); SI inside, ``to_json`` at the edge."""

    line: MonitoredLine
    surveys: SurveyTable
    static: LineScreening
    gate_survey: int
    dynamic: tuple[RuleValues, ...]
    rule_limits: dict[str, tuple[str, float, str]]
    verification: tuple[VerifiedCase, ...]
    restrictions: tuple[SpeedRestriction, ...]
    verdicts: tuple[LocationVerdict, ...]
    inputs: dict
    seeds: dict
    execution: dict = field(default_factory=dict)
    assessment: Assessment | None = None
    monitor: dyn.MonitorSpec = field(default_factory=dyn.MonitorSpec)
    rules: dict = field(default_factory=dict)
    window_choices: tuple[WindowChoice, ...] = ()
    window_spans: np.ndarray | None = None

    @property
    def dynamic_utilisation(self) -> np.ndarray | None:
        """(n_surveys, n_supports) screened dynamic utilisation, largest over trains, speeds and rules [-]
        (gate survey: verified values where verified)."""
        with_rules = [d.max_utilisation() for d in self.dynamic if d.utilisation]
        return np.max(np.stack(with_rules), axis=0) if with_rules else None

    @property
    def passed(self) -> bool:
        """No location fails in the gate survey."""
        return all(v.status == STATUS_PASS for v in self.verdicts)

    @property
    def failing(self) -> tuple[LocationVerdict, ...]:
        """Failing locations of the gate survey."""
        return tuple(v for v in self.verdicts if v.status == STATUS_FAIL)

    def screening_error(self) -> dict:
        """Largest |relative error| of the screening against the full runs, in all and per rule [-]."""
        per_rule: dict[str, float] = {}
        for v in self.verification:
            per_rule[v.rule_id] = max(per_rule.get(v.rule_id, 0.0), abs(v.error))
        return {
            "verified_cases": len({(v.pier, v.train, v.speed) for v in self.verification}),
            "max_abs_relative_error": max(per_rule.values(), default=None),
            "per_rule": per_rule,
        }

    def to_json(self) -> dict:
        """results.json of a monitoring run (format: docs/monitoring.md)."""
        dyn_u = self.dynamic_utilisation
        return {
            "settlecheck_version": __version__,
            "model_version": MODEL_VERSION,
            "kind": "monitoring",
            "line": self.line.info.name,
            "synthetic": self.line.info.synthetic,
            "input_sha256": self.inputs,
            "seeds": self.seeds,
            "gate_survey": self.surveys.surveys[self.gate_survey],
            "passed": self.passed,
            "static": self.static.to_json(),
            "dynamic": {
                "rules": {
                    rid: {"title": t, "limit_si": lim, "unit": u} for rid, (t, lim, u) in self.rule_limits.items()
                },
                "utilisation": None
                if dyn_u is None
                else {s: _round(dyn_u[j]) for j, s in enumerate(self.surveys.surveys)},
                "gate": [
                    {
                        "train": d.train,
                        "speed_kmh": round(to_kmh(d.speed), 6),
                        "utilisation": {rid: _round(u[self.gate_survey]) for rid, u in d.utilisation.items()},
                    }
                    for d in self.dynamic
                ],
            },
            "verification": [v.to_json() for v in self.verification],
            "screening_error": self.screening_error(),
            "speed_restrictions": [r.to_json() for r in self.restrictions],
            "locations": [
                {
                    "pier": v.pier,
                    "chainage_m": v.chainage,
                    "status": v.status,
                    "static_utilisation": round(v.static_utilisation, 6),
                    "dynamic_utilisation": None if v.dynamic_utilisation is None else round(v.dynamic_utilisation, 6),
                    "failures": list(v.failures),
                    "window_spans": None if self.window_spans is None else int(self.window_spans[k]),
                }
                for k, v in enumerate(self.verdicts)
            ],
            "execution": self.execution,
            **self.assessment_json(),
        }

    def dynamic_parts(self) -> list[dict]:
        """Per location at the gate survey: the governing dynamic utilisation (rule, train, speed), the part of the
        irregularity alone (no settlement) and the part due to the settlement (their difference) [-]."""
        j = self.gate_survey
        out = []
        for k, pid in enumerate(self.line.ids):
            best = None
            for d in self.dynamic:
                for rid, u in d.utilisation.items():
                    if np.isfinite(u[j, k]) and (best is None or u[j, k] > best[0]):
                        best = (float(u[j, k]), rid, d)
            if best is None:
                continue
            u, rid, d = best
            u0 = float(d.baseline[rid][k]) if rid in d.baseline else None
            out.append(
                {
                    "pier": pid,
                    "rule_id": rid,
                    "train": d.train,
                    "speed_kmh": round(to_kmh(d.speed), 6),
                    "utilisation": round(u, 6),
                    "irregularity_baseline": None if u0 is None else round(u0, 6),
                    "settlement_part": None if u0 is None else round(u - u0, 6),
                }
            )
        return out

    def caveats(self) -> list[str]:
        """The limits of the gate's statement (report and results.json)."""
        out = []
        rows = self.rules.get("rules", [])
        screened = [r for r in rows if r["gate"].startswith("screened")]
        non_norm = [r["rule_id"] for r in screened if not r["normative"]]
        if non_norm:
            out.append(
                f"{len(non_norm)} of the {len(screened)} screened limits are not confirmed normative values "
                f"(evidence level in the rules table): {', '.join(non_norm)}."
            )
        if self.dynamic:
            irr = self.seeds.get("realizations", 0)
            out += [
                "Vertical model only: lateral indices (derailment coefficient, wheelset lateral force, car-body "
                "lateral acceleration), track twist and the beam-end rotation are not screened.",
                self._window_caveat(),
                f"Irregularity: {irr} seeded realization(s) of the spectrum, not the measured track geometry "
                f"(seed {self.seeds.get('irregularity_seed')}).",
            ]
        else:
            out.append("Static screening only: the line file has no [[fleet]], no dynamic rule is screened.")
        out.append(
            "Forecasts extrapolate curves fitted to the readings (hyperbolic, exponential, Asaoka); a change of the "
            "cause (loading, ground water, works) is not foreseen. Intervals are 95 % bands of the fitted curves."
        )
        not_screened = [r["rule_id"] for r in rows if r["gate"].startswith("not") and "applicable" not in r["gate"]]
        if not_screened:
            out.append(f"Rules of the rule sets not screened: {', '.join(not_screened)} (reasons in the rules table).")
        return out

    def _window_caveat(self) -> str:
        n = self.monitor.window_spans
        text = (
            f"Window truncation: {n} spans each side of a pier, widened where the convergence check asks for it "
            f"(up to {self.monitor.window_max_spans}); settlements and girder dynamics outside the window are not "
            "modelled; trains run in increasing chainage only. "
        )
        if not self.window_choices:
            return text + "No window check was made."
        bad = [c for c in self.window_choices if c.converged is False]
        wide = [c for c in self.window_choices if c.spans > n]
        out = text + f"{len(self.window_choices)} window check(s), {len(wide)} widened"
        if bad:
            names = ", ".join(f"{c.pier} ({c.difference[0]}, {100 * c.difference[1]:.2f} %)" for c in bad)
            return out + f"; NOT CONVERGED at the cap: {names}."
        return out + ", every check converged within 1 %."

    def window_choice_of(self, supports) -> WindowChoice | None:
        """The window check that set the window of any of ``supports`` (None: not checked)."""
        return next((c for c in self.window_choices if set(c.supports) & set(supports)), None)

    def _spot_window(self, spot) -> dict:
        """Window used for a hot spot's supports and the check behind it (results.json)."""
        if self.window_spans is None:
            return {}
        c = self.window_choice_of(spot.supports)
        return {
            "window_spans": int(max(self.window_spans[k] for k in spot.supports)),
            "window_check": None
            if c is None
            else {
                "pier": c.pier,
                "converged": c.converged,
                "worst_rule": None if c.difference is None else c.difference[0],
                "relative_difference": None if c.difference is None else c.difference[1],
            },
        }

    def assessment_json(self) -> dict:
        """The asset engineer's part of results.json: modes, classes, hot spots, adjustment, actions, caveats."""
        a, m = self.assessment, self.monitor
        settings = {
            "plan_horizon_months": m.plan_horizon_months,
            "watch_utilisation": m.watch_utilisation,
            "forecast_horizon_years": m.forecast_horizon_years,
        }
        adj_spec = self.line.adjustment
        base = {
            "monitor_settings": settings,
            "rules": self.rules.get("rules", []),
            "ruleset_sha256": self.rules.get("ruleset_sha256", {}),
            "dynamic_parts": self.dynamic_parts(),
            "caveats": self.caveats(),
            "window_checks": [c.to_json() for c in self.window_choices],
            "sign_off": vars(self.line.signoff).copy(),
        }
        if a is None:
            return base
        h = m.forecast_horizon_years
        ch = self.line.chainages
        return base | {
            "modes": [s.to_json(h) for s in a.states],
            "classes": [
                {
                    "pier": c.pier,
                    "chainage_m": float(ch[c.index]),
                    "chainage": k_chainage(ch[c.index]),
                    "class": c.cls,
                    "utilisation": round(c.utilisation, 6),
                    "reasons": list(c.reasons),
                }
                for c in a.classes
            ],
            "survey_interval_months": round(a.survey_interval, 3),
            "hot_spots": [
                {
                    "hot_spot": s.label,
                    "piers": [self.line.ids[k] for k in s.supports],
                    "chainage": [k_chainage(ch[s.supports[0]]), k_chainage(ch[s.supports[-1]])],
                    "class": s.cls,
                    "utilisation": round(s.utilisation, 6),
                    "modes": [x.mode.kind + " " + x.mode.label for x in s.states],
                    "actions": [{"kind": x.kind, "text": x.text} for x in a.actions[s.label]],
                    **self._spot_window(s),
                }
                for s in a.spots
            ],
            "fastener_adjustment": {
                "assessed": adj_spec is not None,
                "range": None
                if adj_spec is None
                else {"up_mm": adj_spec.up / MM, "down_mm": adj_spec.down / MM, "source": adj_spec.source},
                "hot_spots": [x.to_json() for x in a.adjustments.values()],
            },
        }


def _round(a, digits: int = 6) -> list:
    return [None if not np.isfinite(v) else round(float(v), digits) for v in a]


def file_sha256(path: str | Path) -> str:
    """sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def surveys_path_of(line: MonitoredLine, surveys: str | Path | None) -> Path:
    """The survey table: ``surveys`` if given, else ``[line] surveys_csv`` relative to the line file."""
    if surveys is not None:
        return Path(surveys)
    if line.info.surveys_csv is None:
        raise InputError(line.line_file or line.file, "line.surveys_csv", "no survey table: set it or give --surveys")
    p = Path(line.info.surveys_csv)
    return p if p.is_absolute() else Path(line.line_file or line.file).parent / p


def gate_index(surveys: SurveyTable, survey: str | None, file: str = "<command line>") -> int:
    """Index of the gate survey: by label or by date (a survey whose readings include that date); default last."""
    if survey is None:
        return surveys.n_surveys - 1
    if survey in surveys.surveys:
        return surveys.surveys.index(survey)
    try:
        d = np.datetime64(survey, "D")
    except ValueError:
        d = None
    if d is not None:
        hits = [j for j in range(surveys.n_surveys) if np.any(surveys.dates[j] == d)]
        if hits:
            return hits[-1]
    raise InputError(
        file,
        "--survey",
        f"{survey!r} is neither a survey label nor a survey date; surveys: {', '.join(surveys.surveys)}",
    )


def _static_rules_of(line: MonitoredLine) -> tuple[tuple[str, ...], dict | None]:
    """Rule sets and overrides of the line file's [rules] (default TB 10621-2014)."""
    if line.line_file is None:
        return ("tb10621-2014",), None
    data = read_user_toml(line.line_file, "line file")
    r = data.get("rules", {})
    from settlecheck.config.project import RulesSpec

    spec = from_dict(RulesSpec, r, line.line_file, "rules")
    if spec.verification is not None:  # accepted by the shared [rules] schema, but shown nowhere in a monitoring
        raise InputError(
            line.line_file,
            "rules.verification",
            f"value {spec.verification!r}: verification records are shown by the study report, not by "
            "settlecheck monitor; allowed: no verification key in a line file",
        )
    return tuple(spec.sets), spec.overrides


def monitor_spec_of(line: MonitoredLine) -> dyn.MonitorSpec:
    """The ``[monitor]`` table of the line file (defaults without one)."""
    if line.line_file is None:
        return dyn.MonitorSpec()
    data = read_user_toml(line.line_file, "line file")
    return from_dict(dyn.MonitorSpec, data.get("monitor", {}), line.line_file, "monitor")


class _Groups:
    """Unit responses of (window type, train, speed) groups: computed through the task runner and cached, each
    stored with what the screening of its zone reads (:mod:`~settlecheck.monitoring.groups`)."""

    def __init__(self, setup, cache, scratch, jobs, scheduler, progress, stats, ctx):
        self.setup, self.cache, self.scratch = setup, cache, scratch
        self.jobs, self.scheduler, self.progress, self.stats = jobs, scheduler, progress, stats
        self.ctx = ctx
        self.known: set[str] = set()
        self.screened: dict = {}

    def rebind(self, setup, ctx) -> None:
        """Serve the groups of another setup of the same line (wider windows); known groups stay known."""
        self.setup, self.ctx = setup, ctx

    def stored(self, t: int, speed: float) -> tuple[tuple[float, float], dict]:
        """Zone [m] and storage plan of window type ``t`` at ``speed`` [m/s]."""
        name = self.setup.type_names[t]
        track_type = self.setup.rp.project.track.track_type
        crit = [c for c in dyn.criteria_of(self.setup, self.ctx, name) if c.applies(speed, track_type)]
        zone = dyn.location_zone(self.ctx.lines[name], self.setup.pier_position[t])
        return zone, grp.storage_plan(crit)

    def key(self, t: int, train: str, speed: float) -> str:
        zone, plan = self.stored(t, speed)
        return task_key(dyn.group_inputs(self.setup, self.setup.type_names[t], train, speed, zone, plan))

    def ensure(self, wanted: list[tuple[int, str, float]]) -> None:
        """Compute the groups of ``wanted`` that are not in the cache (in parallel)."""
        tasks, seen = {}, set()
        for t, train, speed in wanted:
            key = self.key(t, train, speed)
            if key in seen or key in self.known:
                continue
            seen.add(key)
            self.stats["groups"] = self.stats.get("groups", 0) + 1
            path = grp.npz_path(self.cache, self.scratch, key)
            if self.cache.get(key) is not None and path.exists():
                self.stats["groups_from_cache"] = self.stats.get("groups_from_cache", 0) + 1
                self.known.add(key)
                continue
            self.known.add(key)
            label = f"unit responses {self.setup.type_names[t]} {train} {to_kmh(speed):.0f} km/h"
            name = self.setup.type_names[t]
            zone, plan = self.stored(t, speed)
            args = (self.setup.rp, name, train, speed, str(path), zone, plan)
            tasks.setdefault(key, Task(key, label, grp.unit_response_task, args))
        if tasks:
            run_tasks(
                list(tasks.values()),
                _NoReadCache(self.cache),
                self.jobs,
                self.scheduler,
                self.progress,
                stats=self.stats,
            )

    def get(self, t: int, train: str, speed: float) -> dyn.UnitResponses:
        key = self.key(t, train, speed)
        path = grp.npz_path(self.cache, self.scratch, key)
        zone, plan = self.stored(t, speed)
        return grp.load_unit_responses(self.setup.rp, self.setup.type_names[t], train, speed, path, zone, plan)


class _NoReadCache:
    """A cache view that never reports hits (``_Groups.ensure`` checked the npz files itself) but stores entries."""

    def __init__(self, cache: ResultCache):
        self._cache = cache
        self.dir = cache.dir

    def get(self, key):
        return None

    def put(self, key, value):
        return self._cache.put(key, value)


def _window_settlements(setup: dyn.DynamicSetup, surveys: SurveyTable, ks: np.ndarray, n_sup: int) -> np.ndarray:
    """(n_surveys, len(ks), 2, n_sup) window support settlements [m] of locations ``ks`` (left, right rail)."""
    cols = setup.window_first[ks][:, None] + np.arange(n_sup)  # (m, n_sup)
    rails = np.stack([surveys.left, surveys.right], axis=1)  # (n_surveys, 2, n_supports)
    return np.transpose(rails[:, :, cols], (0, 2, 1, 3))


def _screened(setup, surveys, groups: _Groups, ctx, t, train, speed, c, ks, loaded: dict) -> tuple[np.ndarray, float]:
    """Screened utilisation of rule ``c`` of the locations ``ks`` of window type ``t`` [-], shape (n_surveys,
    len(ks), 2 rails), and that of the window type without settlement; kept in ``groups`` under the group's key and
    the locations, so a later pass does not screen again the locations whose window did not change."""
    memo = (groups.key(t, train, speed), c.id, ks.tobytes())
    if memo not in groups.screened:
        name = setup.type_names[t]
        if t not in loaded:  # one load of the group for all its rules
            loaded.clear()
            loaded[t] = groups.get(t, train, speed)
        ur = loaded[t]
        zone = dyn.location_zone(ctx.lines[name], setup.pier_position[t])
        S = _window_settlements(setup, surveys, ks, setup.n_window_supports[t])
        flat = S.reshape(-1, S.shape[-1])
        v = dyn.screen_values(c, ur, zone, flat).max(axis=0).reshape(surveys.n_surveys, len(ks), 2) / c.limit_si
        b = float(dyn.screen_values(c, ur, zone, np.zeros((1, S.shape[-1]))).max() / c.limit_si)
        groups.screened[memo] = (v, b)
    return groups.screened[memo]


def _screen_dynamic(setup, surveys, groups: _Groups, ctx) -> tuple[list[RuleValues], dict]:
    """Screened utilisation of every rule, train and speed for every survey and location."""
    n_s, n_k = surveys.n_surveys, len(setup.type_index)
    track_type = setup.rp.project.track.track_type
    limits: dict = {}
    out = []
    wanted = [(t, tr, v) for t in range(len(setup.type_names)) for tr in setup.trains for v in setup.speeds(tr)]
    groups.ensure(wanted)
    for train in setup.trains:
        for speed in setup.speeds(train):
            util: dict[str, np.ndarray] = {}
            base: dict[str, np.ndarray] = {}
            best = np.full((n_s, n_k), -np.inf)
            rail = np.zeros((n_s, n_k), dtype=int)
            loaded: dict = {}
            for t, name in enumerate(setup.type_names):
                ks = np.nonzero(setup.type_index == t)[0]
                crit = [c for c in dyn.criteria_of(setup, ctx, name) if c.applies(speed, track_type)]
                if not crit:
                    continue
                for c in crit:
                    limits[c.id] = (c.active.rule.title, c.limit_si, c.active.rule.unit)
                    v, b = _screened(setup, surveys, groups, ctx, t, train, speed, c, ks, loaded)
                    u = util.setdefault(c.id, np.full((n_s, n_k), np.nan))
                    u[:, ks] = v.max(axis=2)
                    base.setdefault(c.id, np.full(n_k, np.nan))[ks] = b
                    better = v.max(axis=2) > best[:, ks]
                    rail[:, ks] = np.where(better, v.argmax(axis=2), rail[:, ks])
                    best[:, ks] = np.maximum(best[:, ks], v.max(axis=2))
            out.append(RuleValues(train, speed, util, rail, base))
    return out, limits


def _to_verify(dynamic, j: int, margin: float, worst: int) -> list[tuple[int, int]]:
    """(index into ``dynamic``, location) pairs of survey ``j`` to verify: every one at or above ``margin``, and the
    governing (train, speed) of the ``worst`` locations with the largest screened utilisation."""
    u = np.stack([np.nan_to_num(d.max_utilisation()[j], nan=-1.0) for d in dynamic])  # (n_d, n_loc)
    pairs = {(int(i), int(k)) for i, k in zip(*np.nonzero(u >= margin))}
    for k in np.argsort(-u.max(axis=0), kind="stable")[:worst]:
        pairs.add((int(np.argmax(u[:, k])), int(k)))
    return sorted(pairs, key=lambda p: (p[1], p[0]))


def _verify(setup, surveys, j, dynamic, groups, ctx, cache, jobs, scheduler, progress, stats, margin, worst=0):
    """Full runs of the (location, train, speed) of survey ``j`` chosen by :func:`_to_verify`; replaces the values."""
    line_ids = surveys.pier_ids
    tasks, meta = {}, []
    track_type = setup.rp.project.track.track_type
    dynamic_with = [d for d in dynamic if d.utilisation]
    for i, k in _to_verify(dynamic_with, j, margin, worst) if dynamic_with else []:
        d = dynamic_with[i]
        t = setup.type_index[k]
        name = setup.type_names[t]
        crit = [c for c in dyn.criteria_of(setup, ctx, name) if c.applies(d.speed, track_type)]
        rails = []
        for r, table in enumerate((surveys.left, surveys.right)):
            s = table[j, setup.supports(k)]
            key = task_key(dyn.verification_inputs(setup, name, d.train, d.speed, s, crit))
            label = f"verify {line_ids[k]} {d.train} {to_kmh(d.speed):.0f} km/h {('left', 'right')[r]} rail"
            tasks.setdefault(key, Task(key, label, dyn.verification_task, (setup.rp, name, d.train, d.speed, s, crit)))
            rails.append((r, s, key))
        meta.append((d, t, k, crit, rails))
    done = run_tasks(list(tasks.values()), cache, jobs, scheduler, progress, stats=stats) if tasks else {}
    cases = []
    for d, t, k, crit, rails in meta:
        name = setup.type_names[t]
        ur = groups.get(t, d.train, d.speed)
        zone = dyn.location_zone(ctx.lines[name], setup.pier_position[t])
        worst = {c.id: -np.inf for c in crit}
        for r, s, key in rails:
            vals = done[key]["values"]
            for c in crit:
                full = max(vals[c.id])
                screened = float(np.max(dyn.screen_values(c, ur, zone, s[None, :])))
                cases.append(
                    VerifiedCase(line_ids[k], d.train, d.speed, ("left", "right")[r], c.id, c.limit_si, screened, full)
                )
                worst[c.id] = max(worst[c.id], full)
        for c in crit:
            d.utilisation[c.id][j, k] = worst[c.id] / c.limit_si
    return tuple(cases)


def _restrictions(
    setup, surveys, j, dynamic, static_fail, chainages, groups, ctx, cache, jobs, scheduler, progress, stats
):
    """Speed restrictions of the locations failing a dynamic rule at a train's operating speed (survey ``j``)."""
    m = setup.monitor
    track_type = setup.rp.project.track.track_type
    chain = surveys.pier_ids
    out = []
    for train in setup.trains:
        v_op = max(setup.speeds(train))
        d_op = next(d for d in dynamic if d.train == train and d.speed == v_op)
        u_op = d_op.max_utilisation()
        if u_op is None:
            continue
        for k in np.nonzero(np.nan_to_num(u_op[j], nan=0.0) > 1.0)[0]:
            failing = tuple(rid for rid, u in d_op.utilisation.items() if np.isfinite(u[j, k]) and u[j, k] > 1.0)
            t = setup.type_index[k]
            name = setup.type_names[t]
            zone = dyn.location_zone(ctx.lines[name], setup.pier_position[t])
            rails = np.stack([surveys.left[j, setup.supports(k)], surveys.right[j, setup.supports(k)]])
            ch = float(chainages[k])
            if static_fail[k]:
                out.append(SpeedRestriction(chain[k], ch, train, v_op, failing, "static", None, None, False, 0))
                continue
            found, steps = None, 0
            v = v_op - m.restriction_step
            while v >= m.restriction_min - 1e-9:
                steps += 1
                crit = [c for c in dyn.criteria_of(setup, ctx, name) if c.applies(v, track_type)]
                groups.ensure([(t, train, v)])
                ur = groups.get(t, train, v)
                u = max((float(np.max(dyn.screen_values(c, ur, zone, rails))) / c.limit_si for c in crit), default=0.0)
                if u <= 1.0:
                    label = f"verify {chain[k]} {train} {to_kmh(v):.0f} km/h"
                    ts = [
                        Task(key, label, dyn.verification_task, (setup.rp, name, train, v, rails[r], crit))
                        for r in range(2)
                        for key in [task_key(dyn.verification_inputs(setup, name, train, v, rails[r], crit))]
                    ]
                    done = run_tasks(
                        list({x.key: x for x in ts}.values()), cache, jobs, scheduler, progress, stats=stats
                    )
                    uf = max((max(done[x.key]["values"][c.id]) / c.limit_si for x in ts for c in crit), default=0.0)
                    if uf <= 1.0:
                        found = (v, uf)
                        break
                v -= m.restriction_step
            if found is None:
                out.append(SpeedRestriction(chain[k], ch, train, v_op, failing, "none", None, None, False, steps))
            else:
                out.append(
                    SpeedRestriction(chain[k], ch, train, v_op, failing, "restricted", found[0], found[1], True, steps)
                )
    return tuple(out)


@dataclass(frozen=True)
class _Gate:
    """What every screening pass of a gate reads: the line, its surveys, the gate survey index, the static screening
    and its rules, the monitoring settings and whether a static limit fails at the gate."""

    line: object
    surveys: object
    j: int
    static: object
    sets: object
    overrides: object
    mon: object
    static_fail: bool


def _dynamic_passes(gate: _Gate, setup, ctx, cache, scratch, jobs, scheduler, progress, stats: dict) -> tuple:
    """Screen, verify, assess and choose the windows until no window widens (the windows only widen, up to
    ``[monitor] window_max_spans``, so the loop ends).

    Returns
    -------
    tuple
        (setup, rule values, limits, verification, restrictions, assessment, window choices, window spans per
        support, screening time [s]) of the last pass.
    """
    line, surveys, j, static, sets, overrides, mon, static_fail = (
        gate.line, gate.surveys, gate.j, gate.static, gate.sets, gate.overrides, gate.mon, gate.static_fail
    )  # fmt: skip
    t_screen = 0.0
    verification: tuple = ()
    spans = np.full(line.n_supports, mon.window_spans)
    runs = SmoothRuns(line, cache, jobs, scheduler, progress, stats)
    chosen: dict[str, WindowChoice] = {}
    groups = _Groups(setup, cache, scratch, jobs, scheduler, progress, stats, ctx)
    while True:  # the windows only widen, up to [monitor] window_max_spans: the loop ends
        t0 = time.perf_counter()
        dyn_values, limits = _screen_dynamic(setup, surveys, groups, ctx)
        t_screen += time.perf_counter() - t0
        if mon.verify:
            verification = _verify(
                setup, surveys, j, dyn_values, groups, ctx, cache, jobs, scheduler, progress, stats,
                mon.verify_margin, mon.verify_worst,
            )  # fmt: skip
        restrictions = _restrictions(
            setup, surveys, j, dyn_values, static_fail, line.chainages, groups, ctx, cache, jobs, scheduler,
            progress, stats,
        )  # fmt: skip
        dctx = DynamicContext(setup, ctx, cache, jobs, scheduler, progress, stats)
        assessment = _assess(line, surveys, static, j, sets, overrides, mon, dyn_values, restrictions, dctx)
        # per scope the check that asked for the widest window so far (a later pass may check another
        # support of a hot spot, whose window is already wider)
        for ch in _window_choices(line, setup, surveys, j, dyn_values, assessment.spots, runs):
            if ch.scope not in chosen or ch.spans > chosen[ch.scope].spans:
                chosen[ch.scope] = ch
        choices = tuple(chosen.values())
        wider = spans.copy()
        for ch in choices:
            idx = list(ch.supports)
            wider[idx] = np.maximum(wider[idx], ch.spans)
        if np.array_equal(wider, spans):
            break
        spans = wider
        stats["window_passes"] = stats.get("window_passes", 1) + 1
        setup = dyn.load_dynamic(line, location_windows(line, spans))
        ctx = context_for(setup.rp)
        WORKER_CONTEXTS.put(ctx)
        groups.rebind(setup, ctx)
    return setup, dyn_values, limits, verification, restrictions, assessment, choices, spans, t_screen


def run_monitoring(
    line_path: str | Path,
    surveys_path: str | Path | None = None,
    *,
    survey: str | None = None,
    jobs: int | None = None,
    scheduler=None,
    use_cache: bool = True,
    progress: bool | None = None,
    dynamic: bool = True,
) -> MonitoringResult:
    """Run the monitoring of a line (see the module docstring).

    Parameters
    ----------
    line_path : str or Path
        The line file (TOML; its ``[line] surveys_csv`` names the survey table unless ``surveys_path`` is given).
    surveys_path : str or Path, optional
        The survey table.
    survey : str, optional
        Gate survey: label or date (default: the latest).
    jobs : int, optional
        Worker processes (default ``[compute] jobs``; 0 = all cores, 1 = this process).
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler for the unit-response groups and the verification runs.
    use_cache : bool
        Read and write the result cache (``[compute] cache_dir``, relative to the line file).
    dynamic : bool
        Run the dynamic screening when the line file has a ``[[fleet]]``.

    Raises
    ------
    InputError
        For any problem with the files or arguments.
    """
    t_start = time.perf_counter()
    line = load_line(line_path)
    sp = surveys_path_of(line, surveys_path)
    surveys = load_surveys(sp, line)
    j = gate_index(surveys, survey)
    mon = monitor_spec_of(line)
    sets, overrides = _static_rules_of(line)
    static = screen_line(
        line, surveys, rule_sets=sets, overrides=overrides, window_spans=mon.window_spans, margin=mon.verify_margin
    )
    static_u = static.surveys[j].max_utilisation
    static_fail = static_u > 1.0
    inputs = {
        "line": file_sha256(line.line_file or line.file),
        "piers": file_sha256(line.file),
        "surveys": file_sha256(sp),
    }
    seeds = {"forecast_bootstrap": 20260101}
    stats: dict = {}
    setup = dyn.load_dynamic(line, location_windows(line, mon.window_spans)) if dynamic else None
    dyn_values: list[RuleValues] = []
    limits: dict = {}
    verification: tuple = ()
    restrictions: tuple = ()
    choices: tuple = ()
    spans = None
    t_screen = 0.0
    if setup is not None:
        irr = setup.rp.project.track.irregularity
        seeds |= {"irregularity_seed": irr.seed, "realizations": irr.realizations if setup.rp.spectrum else 0}
        c = setup.rp.project.compute
        jobs = c.jobs if jobs is None else jobs
        cdir = None if not use_cache else Path(c.cache_dir)
        if cdir is not None and not cdir.is_absolute():
            cdir = Path(line.line_file).parent / cdir
        cache = ResultCache(cdir, owner=line.line_file)
        scratch = Path(tempfile.mkdtemp(prefix="settlecheck-monitor-"))
        ctx = context_for(setup.rp)
        WORKER_CONTEXTS.put(ctx)
        address = scheduler if scheduler is None or isinstance(scheduler, str) else None
        with contextlib.ExitStack() as stack:
            stack.callback(shutil.rmtree, scratch, ignore_errors=True)
            if address is not None or (scheduler is None and c.scheduler is not None):
                scheduler = stack.enter_context(scheduler_session(setup.rp, address))
            gate = _Gate(line, surveys, j, static, sets, overrides, mon, static_fail)
            passes = _dynamic_passes(gate, setup, ctx, cache, scratch, jobs, scheduler, progress, stats)
            setup, dyn_values, limits, verification, restrictions, assessment, choices, spans, t_screen = passes
    else:
        assessment = _assess(line, surveys, static, j, sets, overrides, mon, dyn_values, restrictions, None)
    verdicts = _verdicts(line, static, j, dyn_values)
    execution = {
        "elapsed_s": round(time.perf_counter() - t_start, 3),
        "dynamic_screening_s": round(t_screen, 3),
        "tasks": stats.get("tasks", 0),
        "from_cache": stats.get("from_cache", 0),
        "groups": stats.get("groups", 0),
        "groups_from_cache": stats.get("groups_from_cache", 0),
        "window_passes": stats.get("window_passes", 1 if setup is not None else 0),
        "window_check_runs": stats.get("window_check_runs", 0),
        "window_check_runs_from_cache": stats.get("window_check_runs_from_cache", 0),
    }
    return MonitoringResult(
        line, surveys, static, j, tuple(dyn_values), limits, verification, restrictions, verdicts, inputs, seeds,
        execution, assessment, mon, _rule_records(line, sets, overrides, setup), choices, spans,
    )  # fmt: skip


def _settlement_part(dyn_values: list[RuleValues], j: int, ks) -> tuple[float, int, RuleValues] | None:
    """Among supports ``ks``: the largest part of a dynamic utilisation due to the settlement at survey ``j`` (the
    utilisation minus that of the irregularity alone), its support and its (train, speed) [-]."""
    best = None
    for d in dyn_values:
        for rid, u in d.utilisation.items():
            base = d.baseline.get(rid)
            for k in ks:
                if not np.isfinite(u[j, k]):
                    continue
                part = float(u[j, k] - (base[k] if base is not None and np.isfinite(base[k]) else 0.0))
                if best is None or part > best[0]:
                    best = (part, int(k), d)
    return best


def _window_choices(line, setup, surveys, j, dyn_values, spots, runs: SmoothRuns) -> tuple[WindowChoice, ...]:
    """The window of every hot spot, and of the line's location of largest dynamic utilisation when it is in no
    hot spot, chosen by the convergence check (:mod:`~settlecheck.monitoring.window_check`) at the support with the
    largest settlement part of its dynamic utilisation, with its governing train, speed and rail."""
    scopes = [(s.label, tuple(s.supports)) for s in spots]
    u = [d.max_utilisation() for d in dyn_values if d.utilisation]
    if u:
        k_max = int(np.nanargmax(np.nanmax(np.stack(u), axis=0)[j]))
        if not any(k_max in ks for _, ks in scopes):
            scopes.append(("line", (k_max,)))
    mon = setup.monitor
    requests = []
    for label, ks in scopes:
        best = _settlement_part(dyn_values, j, ks)
        if best is None:
            continue
        _part, k, d = best
        rail = ("left", "right")[int(d.rail[j, k])]
        table = surveys.left if rail == "left" else surveys.right
        requests.append(
            CheckRequest(label, ks, k, d.train, d.speed, table[j], rail, mon.window_spans, mon.window_max_spans)
        )
    return choose_windows(runs, requests)


def _dynamic_failures(dyn_values: list[RuleValues], j: int) -> dict[int, list[str]]:
    """Support index -> the dynamic rules failing at survey ``j`` (texts)."""
    out: dict[int, list[str]] = {}
    for d in dyn_values:
        for rid, u in d.utilisation.items():
            for k in np.nonzero(np.nan_to_num(u[j], nan=0.0) > 1.0)[0]:
                out.setdefault(int(k), []).append(
                    f"{rid} ({d.train} {to_kmh(d.speed):g} km/h, utilisation {u[j, k]:.2f})"
                )
    return out


def _operating_utilisation(setup, dyn_values: list[RuleValues], j: int) -> np.ndarray | None:
    """Largest dynamic utilisation per support at the trains' operating speeds at survey ``j`` [-]."""
    ops = [
        d.max_utilisation()[j]
        for d in dyn_values
        if d.utilisation and setup is not None and d.speed == max(setup.speeds(d.train))
    ]
    return np.nanmax(np.stack(ops), axis=0) if ops else None


def _restriction_texts(restrictions) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for r in restrictions:
        if r.status == "restricted":
            text = (
                f"{r.pier}: restrict {r.train} to {to_kmh(r.speed):.0f} km/h (operating {to_kmh(r.operating_speed):.0f}"
                f" km/h; {', '.join(r.failing_rules)}; screened and confirmed by a full run, utilisation "
                f"{r.utilisation:.2f})"
            )
        elif r.status == "static":
            text = f"{r.pier}: {r.train} fails {', '.join(r.failing_rules)}; no speed restores the static limit"
        else:
            text = (
                f"{r.pier}: {r.train} fails {', '.join(r.failing_rules)} down to the lowest speed searched: "
                "close the track to it until repaired"
            )
        out.setdefault(r.pier, []).append(text)
    return out


def _assess(line, surveys, static, j, sets, overrides, mon, dyn_values, restrictions, dctx) -> Assessment:
    with_rules = [d.max_utilisation()[j] for d in dyn_values if d.utilisation]
    return assess(
        line,
        surveys,
        static,
        j,
        static_rules(line.info.track_type, sets, overrides),
        mon,
        dynamic_failures=_dynamic_failures(dyn_values, j),
        dynamic_utilisation=np.nanmax(np.stack(with_rules), axis=0) if with_rules else None,
        operating_utilisation=_operating_utilisation(None if dctx is None else dctx.setup, dyn_values, j),
        restrictions=_restriction_texts(restrictions),
        dynamic=dctx,
    )


def _rule_records(line, sets, overrides, setup) -> dict:
    """Every rule of the line's rule sets: how the gate treats it (screened static or dynamic, or not screened
    with the reason), its normative status and evidence, and the sha256 of each rule-set file."""
    from settlecheck.rules.evaluate import active_rules
    from settlecheck.rules.registry import STATIC_ROTATION, STATIC_TWIST, RuleRegistry

    registry = RuleRegistry.discover()
    static_ids = {a.id for a in static_rules(line.info.track_type, sets, overrides)}
    hashes, rows = {}, []
    base = Path(line.line_file or line.file).parent
    for name in sets:
        rs = registry.load(name, base)
        path = (Path(name) if Path(name).is_absolute() else base / name) if name.endswith(".toml") else None
        path = path or registry.rulesets.get(name)
        if path is not None:
            hashes[rs.ruleset.id] = file_sha256(path)
    active = active_rules(registry, setup.rp) if setup is not None else []
    kinds = {a.id: a for a in active}
    for name in sets:
        rs = registry.load(name, base)
        for r in rs.rule:
            if r.id in static_ids:
                how = "screened (static)"
            elif r.track_type not in ("any", line.info.track_type):
                how = f"not applicable ({r.track_type} track)"
            elif r.index in STATIC_ROTATION:
                how = (
                    "not screened: a static check with the code's live load (evaluated by settlecheck report); "
                    "not yet a failure mode of the monitor"
                )
            elif r.index in STATIC_TWIST:
                how = (
                    "not screened: a static check on the cross level of the deformed track (evaluated by "
                    "settlecheck report); a survey gives one settlement per pier, equal across the track"
                )
            elif r.id in kinds and kinds[r.id].kind == "dynamic":
                how = "screened (dynamic)"
            elif setup is None:
                how = "not screened: the line file has no [[fleet]]"
            elif r.id in kinds:
                how = kinds[r.id].not_evaluated_reason
            else:
                how = "not screened"
            rows.append(
                {
                    "rule_id": r.id,
                    "ruleset": rs.ruleset.id,
                    "title": r.title,
                    "limit": r.limit,
                    "unit": r.unit,
                    "normative": r.normative,
                    "evidence": r.evidence,
                    "source": r.source,
                    "gate": how,
                }
            )
    return {"rules": rows, "ruleset_sha256": hashes}


def _verdicts(line, static: LineScreening, j: int, dynamic: list[RuleValues]) -> tuple[LocationVerdict, ...]:
    s = static.surveys[j]
    out = []
    with_rules = [d.max_utilisation()[j] for d in dynamic if d.utilisation]
    dyn_u = np.max(np.stack(with_rules), axis=0) if with_rules else None
    for k, pid in enumerate(line.ids):
        fails = [f"{rid} (static, utilisation {u[k]:.2f})" for rid, u in s.utilisation.items() if u[k] > 1.0]
        for d in dynamic:
            for rid, u in d.utilisation.items():
                if np.isfinite(u[j, k]) and u[j, k] > 1.0:
                    fails.append(f"{rid} ({d.train} {to_kmh(d.speed):g} km/h, utilisation {u[j, k]:.2f})")
        out.append(
            LocationVerdict(
                pid,
                float(line.chainages[k]),
                float(s.max_utilisation[k]),
                None if dyn_u is None else float(dyn_u[k]),
                tuple(fails),
            )
        )
    return tuple(out)
