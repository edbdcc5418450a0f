"""Typed results of a study: critical settlements, the governing case, the design and static checks.

Frozen dataclasses in SI units (settlements [m], speeds [m/s], index values [SI]). :meth:`StudyResult.to_json`
(with the ``to_json`` of the parts) is the only place where they become the display units of ``results.json``
(mm, km/h, the rule's unit); the format is documented in ``docs/results.md``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace
from typing import Any

from settlecheck.analysis.cases import Case
from settlecheck.analysis.catalogue import CATALOGUE
from settlecheck.analysis.deck import DECK_POINT_SPACING
from settlecheck.analysis.provenance import combined_sha256
from settlecheck.analysis.results import CriticalSettlement, GroupResult, Verification
from settlecheck.analysis.sweep import SUPERPOSITION_MIN_FORCE_RATIO
from settlecheck.analysis.threshold import FAILS_WITHOUT, REACHED
from settlecheck.rules.evaluate import ActiveRule
from settlecheck.rules.model import UNIT_TO_SI
from settlecheck.units import from_kmh, kmh_key, to_kmh, to_kn, to_mm

RESULTS_SCHEMA_VERSION = 1
"""Version of the results.json format (docs/results.md)."""


def _in_unit(value_si: float | None, unit: str) -> float | None:
    """SI value -> the rule's unit (None stays None)."""
    return None if value_si is None else value_si / UNIT_TO_SI[unit]


def _mm(x_m: float | None) -> float | None:
    return None if x_m is None else float(to_mm(x_m))


@dataclass(frozen=True)
class CriticalRow:
    """Critical settlement of one rule for one train, speed, line and realization.

    Attributes
    ----------
    train, line, rule_id : str
        Fleet label, line name, rule id.
    speed : float
        [m/s].
    realization : int or None
        Irregularity realization (None: smooth track).
    critical : CriticalSettlement
        Status and d* [m].
    """

    train: str
    speed: float
    line: str
    rule_id: str
    realization: int | None
    critical: CriticalSettlement

    @property
    def case(self) -> Case | None:
        """The case at d* (None unless reached)."""
        if not self.critical.reached:
            return None
        return Case(self.train, self.speed, self.line, self.critical.settlement, self.realization)

    def to_json(self) -> dict:
        """Display form (results.json ``critical``)."""
        return {
            "train": self.train,
            "speed_kmh": kmh_key(self.speed),
            "girder": self.line,
            "rule_id": self.rule_id,
            "realization": self.realization,
            "critical_settlement_mm": _mm(self.critical.settlement) if self.critical.reached else None,
            "status": self.critical.status,
            "verified_by": self.critical.verified_by,
        }


@dataclass(frozen=True)
class CharacteristicRow:
    """Characteristic critical settlement over the realizations of one (train, speed, line, rule).

    Attributes
    ----------
    train, line, rule_id : str
        Fleet label, line name, rule id.
    speed : float
        [m/s].
    statistic : str
        ``min`` or ``mean``.
    critical : CriticalSettlement
        Status and characteristic d* [m] (0 when failing without settlement).
    realizations : tuple of CriticalRow
        The per-realization rows it summarises.
    """

    train: str
    speed: float
    line: str
    rule_id: str
    statistic: str
    critical: CriticalSettlement
    realizations: tuple[CriticalRow, ...]

    @property
    def settlement(self) -> float | None:
        """Characteristic d* [m]: 0 when failing without settlement, None when not reached."""
        if self.critical.status == REACHED:
            return self.critical.settlement
        return 0.0 if self.critical.status == FAILS_WITHOUT else None

    def to_json(self) -> dict:
        """Display form (results.json ``characteristic``)."""
        return {
            "train": self.train,
            "speed_kmh": kmh_key(self.speed),
            "girder": self.line,
            "rule_id": self.rule_id,
            "realization": "characteristic:" + self.statistic,
            "status": self.critical.status,
            "critical_settlement_mm": _mm(self.settlement),
            "spread": self.spread(),
        }

    def spread(self) -> dict:
        """Spread of d* over the realizations [mm]: count, reached count, min, max, mean, sample std."""
        ds = [float(to_mm(r.critical.settlement)) for r in self.realizations if r.critical.reached]
        out = {"realizations": len(self.realizations), "reached": len(ds)}
        if ds:
            mean = sum(ds) / len(ds)
            std = (sum((d - mean) ** 2 for d in ds) / (len(ds) - 1)) ** 0.5 if len(ds) > 1 else None
            out |= {"min_mm": min(ds), "max_mm": max(ds), "mean_mm": mean, "std_mm": std}
        return out


@dataclass(frozen=True)
class GoverningCase:
    """The governing case: the smallest characteristic critical settlement of the study.

    Attributes
    ----------
    status : str
        ``reached``, ``not-reached`` (no rule fails in the range) or ``fails-without-settlement``.
    settlement : float or None
        Governing threshold d* [m]; 0 when failing without settlement, None when not reached.
    rule_id : str or None
        The governing rule.
    case : Case or None
        Train, speed [m/s], line, realization and settlement (= d*) of the governing case.
    """

    status: str
    settlement: float | None = None
    rule_id: str | None = None
    case: Case | None = None

    def to_json(self) -> dict:
        """Display form (results.json ``governing``)."""
        if self.case is None:
            return {
                "status": self.status,
                "critical_settlement_mm": None,
                "train": None,
                "speed_kmh": None,
                "girder": None,
                "rule_id": None,
                "realization": None,
            }
        return {
            "train": self.case.train,
            "speed_kmh": kmh_key(self.case.speed),
            "girder": self.case.line,
            "rule_id": self.rule_id,
            "realization": self.case.realization,
            "critical_settlement_mm": _mm(self.settlement),
            "status": self.status,
        }


@dataclass(frozen=True)
class ClassificationRow:
    """The grade a case achieves at the design settlement on a classification (e.g. the Sperling scale).

    Attributes
    ----------
    train, line, classification : str
        Fleet label, line name, classification id.
    speed : float
        [m/s].
    rule_id : str
        The rule of the required grade, whose value is shown.
    value : float
        Index value [SI] (worst realization).
    unit : str
        The rule's unit (display).
    achieved : str or None
        The best grade whose limit the value meets (None: none of them).
    required : str
        The grade the project requires.
    """

    train: str
    speed: float
    line: str
    classification: str
    rule_id: str
    value: float
    unit: str
    achieved: str | None
    required: str

    def to_json(self) -> dict:
        """Display form (results.json ``classifications``)."""
        return {
            "train": self.train,
            "speed_kmh": to_kmh(self.speed),
            "girder": self.line,
            "classification": self.classification,
            "rule_id": self.rule_id,
            "value": _in_unit(self.value, self.unit),
            "unit": self.unit,
            "achieved_grade": self.achieved,
            "required_grade": self.required,
            "meets_required": self.achieved is not None and _grade_rank_ok(self.achieved, self.required),
        }


GRADE_ORDER = ("excellent", "very-good", "good", "pass", "acceptable")
"""Grades from the best; a grade meets a requirement when it is at least as good."""


def _grade_rank_ok(achieved: str, required: str) -> bool:
    order = {g: i for i, g in enumerate(GRADE_ORDER)}
    return order.get(achieved, len(order)) <= order.get(required, len(order))


@dataclass(frozen=True)
class DesignOutcome:
    """One dynamic rule for one group at the design settlement (worst realization).

    Attributes
    ----------
    train, line, rule_id, clause : str
        Fleet label, line name, rule id and its code clause.
    speed : float
        [m/s].
    value : float or None
        Index value [SI]; None when not applicable.
    limit : float
        Limit after any override [SI].
    unit : str
        The rule's unit (display).
    utilisation : float or None
        value / limit [-].
    status : str
        ``pass``, ``fail`` or ``not-applicable``.
    override : float or None
        The project's override of the limit, in the rule's unit.
    """

    train: str
    speed: float
    line: str
    rule_id: str
    clause: str
    value: float | None
    limit: float
    unit: str
    utilisation: float | None
    status: str
    override: float | None

    def to_json(self) -> dict:
        """Display form (results.json ``design_check.outcomes``)."""
        return {
            "train": self.train,
            "speed_kmh": kmh_key(self.speed),
            "girder": self.line,
            "rule_id": self.rule_id,
            "clause": self.clause,
            "value": _in_unit(self.value, self.unit),
            "limit": _in_unit(self.limit, self.unit),
            "unit": self.unit,
            "utilisation": self.utilisation,
            "status": self.status,
            "override": self.override,
        }


@dataclass(frozen=True)
class StaticCheck:
    """A static settlement rule on one line.

    Attributes
    ----------
    line, rule_id, title, unit : str
        Line name, rule id and title, the rule's unit (display).
    limit : float
        Limit [SI].
    critical_settlement : float or None
        Settlement of the settled pier at which the rule reaches its limit [m].
    value : float or None
        Index at the design settlement [SI]; None without a design settlement.
    status : str or None
        ``pass`` / ``fail`` at the design settlement; None without one.
    utilisation : float or None
        value / limit [-].
    held_cause : str or None
        A twist rule that the held design deformation alone exceeds (critical settlement 0): what is held, e.g.
        "the held tilt of pier 2"; None otherwise.
    moved_by_settlement : bool
        Whether the settlement moves the rule's index (False: a twist of a settlement equal across the track).
    base_length : float or None
        Base length of a twist rule [m].
    """

    line: str
    rule_id: str
    title: str
    limit: float
    unit: str
    critical_settlement: float | None
    value: float | None = None
    status: str | None = None
    utilisation: float | None = None
    held_cause: str | None = None
    moved_by_settlement: bool = True
    base_length: float | None = None

    def to_json(self) -> dict:
        """Display form (results.json ``static_checks``; value and status only with a design settlement)."""
        out = {
            "girder": self.line,
            "rule_id": self.rule_id,
            "title": self.title,
            "limit": _in_unit(self.limit, self.unit),
            "unit": self.unit,
            "critical_settlement_mm": _mm(self.critical_settlement),
        }
        if self.status is not None:
            out.update(
                {"value": _in_unit(self.value, self.unit), "status": self.status, "utilisation": self.utilisation}
            )
        if self.base_length is not None:
            out["base_length_m"] = self.base_length
        if self.held_cause is not None:
            out["held_cause"] = self.held_cause
            out["moved_by_settlement"] = self.moved_by_settlement
        return out


MAX_VALIDATED_SPEED = from_kmh(400.0)
"""Highest speed of the model's stated validity [m/s]: the shipped vehicle data describe trains built for
350-380 km/h, and the validation cases reach 350 km/h; above 400 km/h results are flagged."""

CONTACT_LOSS_MIN_DURATION = 1e-3
"""A wheel without contact force for at least this long in the evaluation zone is a loss of contact [s]: its own
outcome, which fails the running-safety check."""


@dataclass(frozen=True)
class ValidityFlag:
    """A case outside the model's stated validity, or evaluated outside the superposition's.

    Attributes
    ----------
    kind : str
        ``contact-loss`` (a wheel lost contact at the design settlement: fails), ``speed-above-validated``
        (above :data:`MAX_VALIDATED_SPEED`), ``design-from-full-runs`` (the superposition was outside its
        validity at the design settlement; full runs used instead), ``grid-outside-superposition`` (settlement
        grid values of the plots where the superposed wheel forces leave the validity range),
        ``not-evaluable`` (a rule's record, its record zone's length / speed, is shorter than the rule's minimum
        record: the case is no governing value).
    case : str
        Train, speed and line.
    detail : str
        What was found, in words.
    fails : bool
        True when the flag fails the check by itself.
    """

    kind: str
    case: str
    detail: str
    fails: bool = False

    def to_json(self) -> dict:
        """Display form (results.json ``validity``)."""
        return {"kind": self.kind, "case": self.case, "detail": self.detail, "fails": self.fails}


@dataclass(frozen=True)
class RecordRow:
    """The record a rule with a minimum record was evaluated on, per (train, speed, line).

    Attributes
    ----------
    train, line, rule_id : str
    speed : float
        [m/s].
    needed : float
        The rule's minimum record at this speed [s] (a whole Sperling segment, or the rule's ``min_record_s`` /
        ``min_record_m``).
    record : float
        The record each car-body channel or wheel has: its passage of the rule's record zone [s].
    zone : (float, float)
        The record zone [m]: the evaluation zone extended about its centre to the minimum record.
    extended : bool
        Whether the zone was extended beyond the evaluation zone.
    """

    train: str
    speed: float
    line: str
    rule_id: str
    needed: float
    record: float
    zone: tuple[float, float]
    extended: bool

    @property
    def evaluable(self) -> bool:
        """Whether the record holds the rule's minimum (within one output sample)."""
        return self.record >= self.needed - RECORD_TOLERANCE

    def to_json(self) -> dict:
        """Display form (results.json ``records``)."""
        return {
            "train": self.train,
            "speed_kmh": kmh_key(self.speed),
            "girder": self.line,
            "rule_id": self.rule_id,
            "needed_s": self.needed,
            "record_s": self.record,
            "zone_m": list(self.zone),
            "extended": self.extended,
            "evaluable": self.evaluable,
        }


@dataclass(frozen=True)
class TrainLoadCases:
    """The load cases of one train: operating speeds, check speed, studied speeds and resonance speeds.

    Attributes
    ----------
    train : str
    cars : int
    operating, speeds : tuple of float
        Speeds of the project file and speeds studied [m/s].
    check_speed : float
        Top of the acceptance sweep [m/s].
    resonances : tuple of Resonance
        Resonance speeds up to the check speed (:mod:`settlecheck.config.load_cases`).
    reasons : tuple of str
        Why these load cases are a demonstration (empty: they support an acceptance).
    """

    train: str
    cars: int
    operating: tuple[float, ...]
    speeds: tuple[float, ...]
    check_speed: float
    resonances: tuple
    reasons: tuple[str, ...]

    def to_json(self) -> dict:
        """Display form (results.json ``load_cases.trains``)."""
        studied = [kmh_key(v) for v in self.speeds]
        return {
            "train": self.train,
            "cars": self.cars,
            "operating_speeds_kmh": [kmh_key(v) for v in self.operating],
            "check_speed_kmh": kmh_key(self.check_speed),
            "speeds_kmh": studied,
            "resonances": [
                {
                    "girder": r.girder,
                    "mode": r.mode,
                    "frequency_hz": r.frequency,
                    "car_length_m": r.car_length,
                    "order": r.order,
                    "speed_kmh": to_kmh(r.speed),
                    "analysed": min(abs(to_kmh(v) - to_kmh(r.speed)) for v in self.speeds) <= 0.5,
                }
                for r in self.resonances
            ],
            "for_acceptance": not self.reasons,
            "reasons": list(self.reasons),
        }


RECORD_TOLERANCE = 1e-3
"""A record shorter than the rule's minimum by less than this is taken as complete [s] (rounding of positions)."""


@dataclass(frozen=True)
class DesignCheck:
    """Pass/fail of every rule at the design settlement and of the threshold against its target.

    Attributes
    ----------
    design_settlement, target_threshold : float or None
        From the project [m].
    outcomes : tuple of DesignOutcome
        Dynamic rules per group.
    margin_factor : float or None
        lambda* = governing threshold / design settlement [-].
    dynamic_pass, static_pass : bool
        No dynamic / static rule fails.
    target_pass : bool or None
        Governing threshold >= target (None without a target).
    passed : bool
        The verdict of ``settlecheck check``.
    not_evaluated : tuple of str
        Rules the vertical model cannot evaluate.
    design_source : str or None
        Where the design settlement comes from (``project.design_settlement_mm`` or a settlement profile).
    settlement_measures : tuple of (str, str)
        Per line, what its settlement (design, d*, static critical settlement) measures: the settled support's
        settlement, or the largest |settlement| of the scaled settlement profile.
    """

    design_settlement: float | None
    target_threshold: float | None
    outcomes: tuple[DesignOutcome, ...]
    margin_factor: float | None
    dynamic_pass: bool
    static_pass: bool
    target_pass: bool | None
    passed: bool
    not_evaluated: tuple[str, ...]
    contact_loss: tuple[str, ...] = ()
    design_source: str | None = None
    settlement_measures: tuple[tuple[str, str], ...] = ()

    def to_json(self) -> dict:
        """Display form (results.json ``design_check``)."""
        return {
            "design_settlement_mm": _mm(self.design_settlement),
            "design_settlement_source": self.design_source,
            "settlement_measure": dict(self.settlement_measures),
            "target_threshold_mm": _mm(self.target_threshold),
            "outcomes": [o.to_json() for o in self.outcomes],
            "margin_factor": self.margin_factor,
            "dynamic_pass": self.dynamic_pass,
            "static_pass": self.static_pass,
            "target_pass": self.target_pass,
            "passed": self.passed,
            "not_evaluated": list(self.not_evaluated),
            "contact_loss": list(self.contact_loss),
        }


@dataclass(frozen=True)
class Seeds:
    """What reproduces the irregularity samples.

    Attributes
    ----------
    base_seed : int
        Base seed of the project.
    realizations : tuple of int or None
        Realizations of the study (None: smooth track).
    spectrum : str or None
        Spectrum id.
    band : tuple of float
        Wavelength band [m].
    """

    base_seed: int
    realizations: tuple[int | None, ...]
    spectrum: str | None
    band: tuple[float, ...]

    def to_json(self) -> dict:
        """Display form (results.json ``seeds``)."""
        return {
            "base_seed": self.base_seed,
            "realizations": [None if r is None else [self.base_seed, r] for r in self.realizations],
            "spectrum": self.spectrum,
            "band_m": list(self.band),
        }


@dataclass(frozen=True)
class ExecutionStats:
    """How the study was executed.

    Attributes
    ----------
    tasks : int
        Tasks (groups and verifications) of the study.
    from_cache : int
        Tasks read from the result cache.
    shared : int
        Groups that shared the run of a group with identical physical inputs.
    """

    tasks: int
    from_cache: int
    shared: int

    def to_json(self) -> dict:
        """Display form (results.json ``execution``)."""
        return {"tasks": self.tasks, "from_cache": self.from_cache, "groups_sharing_identical_inputs": self.shared}


def _crit_json(c: CriticalSettlement | None) -> dict:
    """Status and d* [mm] of a characteristic critical settlement (None: no value)."""
    if c is None:
        return {"status": None, "critical_settlement_mm": None}
    d = c.settlement if c.status == REACHED else (0.0 if c.status == FAILS_WITHOUT else None)
    return {"status": c.status, "critical_settlement_mm": _mm(d)}


def _crit_d(c: CriticalSettlement) -> float:
    """d* for ordering [m]: 0 when failing without settlement, +inf when not reached."""
    if c.status == FAILS_WITHOUT:
        return 0.0
    return c.settlement if c.status == REACHED else float("inf")


@dataclass(frozen=True)
class MeasuringPointRow:
    """Characteristic d* of a car-body rule at its own measuring point and at another one.

    Attributes
    ----------
    train, line, rule_id : str
        Fleet label, line name, rule id.
    speed : float
        [m/s].
    location, other_location : str
        The rule's measuring point and the companion's (``bogie``: over the bogie centres, ``centre``: at the
        car-body centre, ``worst``: the larger of the two).
    critical, other : CriticalSettlement
        Characteristic d* [m] at each.
    """

    train: str
    speed: float
    line: str
    rule_id: str
    location: str
    other_location: str
    critical: CriticalSettlement
    other: CriticalSettlement

    def to_json(self) -> dict:
        """Display form (results.json ``measuring_points``)."""
        own, other = _crit_json(self.critical), _crit_json(self.other)
        return {
            "train": self.train,
            "speed_kmh": kmh_key(self.speed),
            "girder": self.line,
            "rule_id": self.rule_id,
            "location": self.location,
            "critical_settlement_mm": own["critical_settlement_mm"],
            "status": own["status"],
            "other_location": self.other_location,
            "other_critical_settlement_mm": other["critical_settlement_mm"],
            "other_status": other["status"],
        }


@dataclass(frozen=True)
class VariantInfo:
    """A data variant of the study.

    Attributes
    ----------
    name, reason : str
        Label and why it is run.
    trains : tuple of str
        Fleet labels whose results it can change.
    changes : str
        What it changes (data file or factors), in words.
    runs : int
        Full simulations it took beyond the base [-].
    """

    name: str
    reason: str
    trains: tuple[str, ...]
    changes: str
    runs: int

    def to_json(self) -> dict:
        """Display form (results.json ``variants.declared``)."""
        return {
            "name": self.name,
            "reason": self.reason,
            "trains": list(self.trains),
            "changes": self.changes,
            "runs": self.runs,
        }


@dataclass(frozen=True)
class VariantBandRow:
    """Characteristic d* of one (train, speed, line, rule) for the base data and every variant.

    Attributes
    ----------
    train, line, rule_id : str
        Fleet label, line name, rule id.
    speed : float
        [m/s].
    base : CriticalSettlement
        With the base data.
    variants : dict of str to CriticalSettlement
        Variant name -> d*, for the variants that apply to the train.
    """

    train: str
    speed: float
    line: str
    rule_id: str
    base: CriticalSettlement
    variants: dict[str, CriticalSettlement]

    @property
    def envelope(self) -> tuple[str, CriticalSettlement]:
        """The lowest d* over the base and the variants, and who gives it (``base`` or a variant name)."""
        cands = [("base", self.base), *self.variants.items()]
        return min(cands, key=lambda kv: _crit_d(kv[1]))

    @property
    def band(self) -> tuple[float, float]:
        """Smallest and largest d* over base and variants [m] (+inf where not reached)."""
        ds = [_crit_d(c) for c in (self.base, *self.variants.values())]
        return min(ds), max(ds)

    def to_json(self) -> dict:
        """Display form (results.json ``variants.band``)."""
        lo, hi = self.band
        who, _ = self.envelope
        return {
            "train": self.train,
            "speed_kmh": kmh_key(self.speed),
            "girder": self.line,
            "rule_id": self.rule_id,
            "base": _crit_json(self.base),
            "variants": {k: _crit_json(v) for k, v in self.variants.items()},
            "band_mm": [_mm(lo) if lo != float("inf") else None, _mm(hi) if hi != float("inf") else None],
            "governing_variant": who,
        }


@dataclass(frozen=True)
class IrregularityCheck:
    """RMS of one irregularity sample over the evaluation zone of a line against the spectrum's target.

    Attributes
    ----------
    line : str
        Line name.
    realization : int
        Realization index.
    rms, target : float
        Sample RMS over the band within the zone and sqrt(int S df) over the band [m].
    zone_length : float
        Length of the evaluation zone [m].
    tolerance : float
        Stated relative tolerance [-]: 1.96 times the relative scatter of the RMS of a Gaussian sample over
        that length and band (two-sided 95 %, :func:`settlecheck.excitation.irregularity.rms_tolerance`).
    component : str
        Irregularity component: ``vertical`` (the vertical profile), or on the spatial model also
        ``alignment``, ``cross_level``, ``gauge`` (each against its own spectrum).
    spectrum : str
        Library id of the spectrum of the target.
    """

    line: str
    realization: int
    rms: float
    target: float
    zone_length: float
    tolerance: float
    component: str = "vertical"
    spectrum: str = ""

    @property
    def ratio(self) -> float:
        """rms / target [-]."""
        return self.rms / self.target

    @property
    def within(self) -> bool:
        """|ratio - 1| <= tolerance."""
        return abs(self.ratio - 1.0) <= self.tolerance

    def to_json(self) -> dict:
        """Display form (results.json ``irregularity_checks``)."""
        return {
            "girder": self.line,
            "realization": self.realization,
            "component": self.component,
            "spectrum": self.spectrum,
            "rms_mm": _mm(self.rms),
            "target_rms_mm": _mm(self.target),
            "ratio": self.ratio,
            "tolerance": self.tolerance,
            "zone_length_m": self.zone_length,
            "within_tolerance": self.within,
        }


@dataclass(frozen=True)
class AdmissibleSpeedRow:
    """Highest speed of a train on a line up to which every evaluated rule holds at a settlement.

    Attributes
    ----------
    train, line : str
        Fleet label and line name.
    settlement : float
        The settlement state [m] (the design settlement of the settled pier or profile).
    status : str
        ``all-speeds-pass``, ``limited`` or ``lowest-speed-fails``.
    speed, first_failing : float or None
        Highest passing and lowest failing speed [m/s].
    governing_rule : str or None
        The rule failing at ``first_failing``.
    evaluations : int
        Bisection steps beyond the speed grid [-].
    """

    train: str
    line: str
    settlement: float
    status: str
    speed: float | None
    first_failing: float | None
    governing_rule: str | None
    evaluations: int

    def to_json(self) -> dict:
        """Display form (results.json ``admissible_speeds``)."""
        return {
            "train": self.train,
            "girder": self.line,
            "settlement_mm": _mm(self.settlement),
            "status": self.status,
            "admissible_speed_kmh": None if self.speed is None else round(float(to_kmh(self.speed)), 1),
            "first_failing_speed_kmh": None
            if self.first_failing is None
            else round(float(to_kmh(self.first_failing)), 1),
            "governing_rule": self.governing_rule,
            "bisection_steps": self.evaluations,
        }


@dataclass(frozen=True)
class VerdictNote:
    """A fact page 1 states beside the verdict (and ``run``, ``report`` and ``check`` print).

    Attributes
    ----------
    kind : str
        ``not-evaluated`` (a criterion of the selected rule sets that is not evaluated, for all or some cases),
        ``non-normative`` (limits not verified in the code's text), ``validity`` (a model validity note), or a kind
        another part of the study adds (e.g. cases not evaluable, load cases not for acceptance).
    text : str
        The note in words.
    blocks_compliance : bool
        True when the verdict cannot be a compliance verdict while the note stands.
    """

    kind: str
    text: str
    blocks_compliance: bool = True

    def to_json(self) -> dict:
        """Display form (results.json ``verdict.notes``)."""
        return {"kind": self.kind, "text": self.text, "blocks_compliance": self.blocks_compliance}


PASS_COMPLETE = "PASS"
PASS_QUALIFIED = "PASS for the evaluated criteria \N{EM DASH} not a compliance verdict"
FAIL_STATEMENT = "FAIL"


@dataclass(frozen=True)
class Verdict:
    """The qualified verdict: what it covers, what governs the admissible settlement, and on which data.

    Attributes
    ----------
    status : str
        ``pass`` or ``fail`` (= :attr:`DesignCheck.passed`; the exit code of ``settlecheck check``).
    statement : str
        ``PASS`` (every criterion of the selected rule sets evaluated, nothing that blocks a compliance verdict),
        ``PASS for the evaluated criteria — not a compliance verdict`` (see :attr:`notes`), or ``FAIL``.
    basis : str
        ``base`` or ``envelope`` (over the variants).
    admissible_settlement : float or None
        min(static critical settlement, dynamic threshold d*) [m]; None when neither is bounded.
    governed_by : str or None
        ``static`` or ``dynamic``: the check that gives the admissible settlement.
    governing_rule, governing_line : str or None
        Rule id and girder line of that check.
    static_settlement : float or None
        Smallest settlement at which a static rule reaches its limit [m].
    static_rule, static_line : str or None
        That static rule and its line.
    dynamic_settlement : float or None
        Governing dynamic threshold d* [m] (0 when failing without settlement; None when not reached).
    dynamic_status : str
        Status of the governing dynamic case.
    static_margin_factor, dynamic_margin_factor : float or None
        lambda* = static / dynamic settlement over the design settlement [-].
    max_utilisation : DesignOutcome or None
        The dynamic outcome with the highest utilisation at the design settlement.
    max_static_utilisation : StaticCheck or None
        The static check with the highest utilisation at the design settlement.
    evaluated : tuple of str
        Ids of the rules evaluated (static and dynamic).
    non_normative : tuple of str
        Ids of the evaluated rules whose limit is not normative (neither marked so in its rule set nor verified
        by a record).
    verified : tuple of str
        Ids of the evaluated rules whose limit a verification record confirms (they count as normative).
    not_evaluated : tuple of (str, str)
        (id, title) of the rules the vertical model cannot evaluate.
    measuring_point : MeasuringPointRow or None
        The governing rule's d* at its measuring point and at the other one (car-body rules only).
    caveats : tuple of str
        Proxy vehicle data or estimated girder data under the governing case, in words.
    identical_inputs : tuple of str
        Trains whose physical inputs are identical to the governing train's (sharing one result).
    notes : tuple of VerdictNote
        What page 1 states beside the verdict: what is missing for a compliance verdict and every validity note.
    pier_status : str or None
        ``pass`` / ``fail`` of the piers alone (without the embankment settlement) when the study has an
        embankment-abutment transition (:func:`with_transition`; :attr:`status` then covers both); None otherwise.
    """

    status: str
    statement: str
    basis: str
    admissible_settlement: float | None
    governed_by: str | None
    governing_rule: str | None
    governing_line: str | None
    static_settlement: float | None
    static_rule: str | None
    static_line: str | None
    dynamic_settlement: float | None
    dynamic_status: str
    static_margin_factor: float | None
    dynamic_margin_factor: float | None
    max_utilisation: DesignOutcome | None
    max_static_utilisation: StaticCheck | None
    evaluated: tuple[str, ...]
    non_normative: tuple[str, ...]
    verified: tuple[str, ...]
    not_evaluated: tuple[tuple[str, str], ...]
    measuring_point: MeasuringPointRow | None
    caveats: tuple[str, ...]
    identical_inputs: tuple[str, ...]
    notes: tuple[VerdictNote, ...] = ()
    pier_status: str | None = None

    @property
    def complete(self) -> bool:
        """No note blocks a compliance verdict."""
        return not any(n.blocks_compliance for n in self.notes)

    @property
    def display(self) -> str:
        """``pass`` (green), ``qualified`` (amber: passes, but not a compliance verdict) or ``fail`` (red)."""
        if self.status != "pass":
            return "fail"
        return "pass" if self.complete else "qualified"

    @property
    def non_normative_share(self) -> float | None:
        """Share of the evaluated rules whose limit is non-normative [-]."""
        return len(self.non_normative) / len(self.evaluated) if self.evaluated else None

    def to_json(self) -> dict:
        """Display form (results.json ``verdict``)."""
        mu, ms = self.max_utilisation, self.max_static_utilisation
        return {
            "status": self.status,
            "statement": self.statement,
            "basis": self.basis,
            "admissible_settlement_mm": _mm(self.admissible_settlement),
            "governed_by": self.governed_by,
            "governing_rule": self.governing_rule,
            "governing_girder": self.governing_line,
            "static": {
                "critical_settlement_mm": _mm(self.static_settlement),
                "rule_id": self.static_rule,
                "girder": self.static_line,
                "margin_factor": self.static_margin_factor,
                "max_utilisation": None if ms is None else ms.utilisation,
                "max_utilisation_rule": None if ms is None else ms.rule_id,
            },
            "dynamic": {
                "critical_settlement_mm": _mm(self.dynamic_settlement),
                "status": self.dynamic_status,
                "margin_factor": self.dynamic_margin_factor,
                "max_utilisation": None if mu is None else mu.utilisation,
                "max_utilisation_case": None if mu is None else mu.to_json(),
            },
            "evaluated": list(self.evaluated),
            "non_normative": list(self.non_normative),
            "non_normative_share": self.non_normative_share,
            "verified": list(self.verified),
            "not_evaluated": [{"rule_id": i, "title": t} for i, t in self.not_evaluated],
            "measuring_point": None if self.measuring_point is None else self.measuring_point.to_json(),
            "caveats": list(self.caveats),
            "identical_inputs": list(self.identical_inputs),
            "complete": self.complete,
            "display": self.display,
            "notes": [n.to_json() for n in self.notes],
            "pier_status": self.pier_status,
        }


def verdict_statement(status: str, complete: bool) -> str:
    """The verdict in words: ``PASS`` only when complete (see :class:`Verdict`)."""
    if status != "pass":
        return FAIL_STATEMENT
    return PASS_COMPLETE if complete else PASS_QUALIFIED


def failure_text(f: dict) -> str:
    """``RULE value unit > limit limit unit (line, case)`` of a failing embankment rule (an item of
    :meth:`settlecheck.rules.transition.TransitionResult.failures`, results.json ``transition.design_failures``)."""
    u = {"m/s2": "m/s²", "1": "", "permille": "‰"}.get(f["unit"], f["unit"])
    where = f"line {f['girder']}" + (f", {f['case']}, dynamic" if f["case"] else ", static")
    if f["value"] is None:
        return f"{f['rule_id']} exceeds its limit ({where})"
    return f"{f['rule_id']} {f['value']:.4g} {u} > limit {f['limit']:.4g} {u} ({where})".replace("  ", " ")


PIER_WITHOUT_EMBANKMENT = "the pier verdict is computed without the embankment settlement"


def transition_notes(tr, pier_passed: bool) -> list[VerdictNote]:
    """What page 1 states about the embankment at the abutments (``tr`` a
    :class:`settlecheck.rules.transition.TransitionResult`): its failing rules with value and limit (kind
    ``embankment-fail``), or its critical settlement and highest utilisation when it passes (``embankment``), or
    its rules as not evaluated without ``[track.embankment]``; each keeps the pier statement apart
    (``pier_passed``: the pier's design check without the embankment)."""
    notes = [
        VerdictNote("not-evaluated", f"{r} ({tr.rules[r].rule.title}): not evaluated - {why}")
        for r, why in tr.not_evaluated
    ]
    emb = tr.embankment
    if emb is None:
        return notes
    pier = f"{PIER_WITHOUT_EMBANKMENT} (the piers {'pass' if pier_passed else 'FAIL'})"
    fails = tr.failures()
    if fails:
        text = (
            f"The embankment at the abutments FAILS at its design settlement {emb['design_settlement_mm']:.2f} mm: "
            f"{'; '.join(failure_text(f) for f in fails)}. The failure is the embankment's; {pier}"
        )
        return [*notes, VerdictNote("embankment-fail", text)]
    c, mu = tr.critical, tr.max_utilisation()
    crit = "not reached within its range"
    if c is not None and c.settlement is not None:
        crit = f"{to_mm(c.settlement):.2f} mm ({c.rule_id}, {c.kind})"
    util = "" if mu is None else f", highest utilisation {mu['utilisation']:.2f} ({mu['rule_id']})"
    text = (
        f"Embankment at the abutments: critical settlement {crit}, design {emb['design_settlement_mm']:.2f} mm"
        f"{util}, PASS; {PIER_WITHOUT_EMBANKMENT}"
    )
    return [*notes, VerdictNote("embankment", text, blocks_compliance=False)]


def with_transition(v: Verdict, tr) -> Verdict:
    """The verdict with the embankment at the abutments (``tr`` a
    :class:`settlecheck.rules.transition.TransitionResult`, None without track sections): a failing transition rule
    fails it; its notes (:func:`transition_notes`) join page 1; the evaluated transition rules count among the
    evaluated and the non-normative rules. The admissible settlement and the pier figures stay the pier's."""
    if tr is None:
        return v
    evaluated = v.evaluated + tuple(r for r in tr.evaluated if r not in v.evaluated)
    non_normative = v.non_normative + tuple(r for r in tr.non_normative if r not in v.non_normative)
    notes = [n for n in v.notes if n.kind != "non-normative"]
    notes += transition_notes(tr, v.status == "pass")
    if non_normative:
        notes.append(
            VerdictNote(
                "non-normative",
                f"{len(non_normative)} of {len(evaluated)} evaluated rules have a limit not verified as normative "
                "(clause not read in the code's text)",
            )
        )
    not_evaluated = v.not_evaluated + tuple((r, tr.rules[r].rule.title) for r, _ in tr.not_evaluated)
    status = "pass" if v.status == "pass" and tr.passed else "fail"
    complete = not any(n.blocks_compliance for n in notes)
    return replace(
        v,
        status=status,
        statement=verdict_statement(status, complete),
        evaluated=evaluated,
        non_normative=non_normative,
        not_evaluated=not_evaluated,
        notes=tuple(notes),
        pier_status=v.status if tr.embankment is not None else None,
    )


@dataclass(frozen=True)
class RefinementRow:
    """The governing index of the governing case with one set of numerical settings.

    Attributes
    ----------
    label : str
        ``project settings``, ``time step halved`` or ``elements per bay doubled``.
    dt : float
        Time step [s].
    elements_per_bay : int
        Rail elements per fastener bay [-].
    value : float
        Governing index [SI].
    unit : str
        The rule's unit (display).
    relative_difference : float
        (value - value with the project settings) / value with the project settings [-].
    """

    label: str
    dt: float
    elements_per_bay: int
    value: float
    unit: str
    relative_difference: float

    def to_json(self) -> dict:
        """Display form (the report's refinement table)."""
        return {
            "label": self.label,
            "dt_s": self.dt,
            "elements_per_bay": self.elements_per_bay,
            "value": _in_unit(self.value, self.unit),
            "unit": self.unit,
            "relative_difference": self.relative_difference,
        }


def _verification_record_json(rec) -> dict:
    """A verification record (results.json ``rules[].verification``)."""
    return {
        "code": rec.code,
        "edition": rec.edition,
        "amendment": rec.amendment,
        "clause": rec.clause,
        "page_or_table": rec.page_or_table,
        "value": rec.value,
        "unit": rec.unit,
        "axle_load_factor": rec.axle_load_factor,
        "value_text": rec.value_text,
        "verified_by": rec.verified_by,
        "date": rec.date,
        "note": rec.note,
        "example": rec.example,
        "statement": rec.statement,
    }


def _rule_json(a: ActiveRule) -> dict:
    r = a.rule
    return {
        "rule_id": r.id,
        "ruleset": a.ruleset,
        "title": r.title,
        "clause": r.clause,
        "index": r.index,
        "limit": a.to_unit(a.limit_si),
        "unit": r.unit,
        "comparison": r.comparison,
        "override": a.override,
        "evidence": r.evidence,
        "normative": a.normative,
        "normative_in_rule_set": r.normative,
        "disputed": r.disputed,
        "axle_load_limit": None
        if r.limit_constant is None
        else {
            "constant_kN": to_kn(r.limit_constant),
            "axle_load_factor": r.limit_axle_load_factor,
            "form": r.limit_form,
        },
        "verification": None if a.verification is None else _verification_record_json(a.verification),
        "kind": a.kind,
        "definition": r.definition,
        "filter": r.filter.kind,
        "filter_band": _filter_text(r),
        "statistic": r.statistic,
        "evaluation": practice_json(r),
        "practice": "" if r.index in NOT_ON_A_RECORD else practice_text(r),
        "min_record_s": r.min_record_s,
        "min_record_m": r.min_record_m,
        "speed_range_kmh": None if r.speed_range_kmh is None else list(r.speed_range_kmh),
        "limit_known_kmh": None if r.limit_known_kmh is None else list(r.limit_known_kmh),
        "track_type": r.track_type,
        "location": r.location,
        "classification": r.classification or None,
        "grade": r.grade or None,
        "required_grade": a.required_grade or None,
        "note": a.not_evaluated_reason if a.kind == "not-evaluated" else "",
        "notes": r.notes,
    }


NOT_ON_A_RECORD = CATALOGUE.keys(lambda e: not e.dynamic)
"""Indices of static checks: no evaluation practice on a time history."""

LOCATION_TEXT = {
    "bogie": "car-body floor over the bogie centres",
    "centre": "car-body centre",
    "worst": "the worse of the floor over the bogie centres and the car-body centre",
}
LATERAL_LOCATION_TEXT = {
    "bogie": "car body over the bogie centres at its centre-of-gravity height (yaw included, roll not)",
    "centre": "car-body centre of gravity",
    "worst": "the worse of the car body over the bogie centres and its centre of gravity (CG height)",
}
"""The spatial car body's lateral acceleration is known at its centre-of-gravity height only: the floor height is
not in the vehicle data, so the roll term of a floor point is not included."""


def _signal_text(r) -> str:
    """Where the rule's signal is taken, in words (from the catalogue entry of its index)."""
    e = CATALOGUE.get(r.index)
    at = "" if e is None else e.signal_at
    if at == "car body":
        return (LATERAL_LOCATION_TEXT if e.channel == "carbody_lat_acc" else LOCATION_TEXT)[r.location]
    if at == "girder" and r.location == "deck":
        return f"deck along the track over every girder (points every {DECK_POINT_SPACING:g} m), whole passage"
    if at == "girder":
        return "girder mid-span, every girder, whole passage"
    return {"wheel": "every wheel", "wheelset": "every wheelset"}.get(at, "")


def _filter_text(r) -> str:
    """The rule's filter in words (zero-phase Butterworth, forward-backward)."""
    f = r.filter
    if f.kind == "none":
        return "none"
    order = f"order {f.order}, zero-phase (forward-backward)"
    if f.kind == "modal":
        corner = "max(30 Hz, 1.5 n0, n3) of each girder" if f.corner_rule == "en1990" else f"{f.high_hz:g} Hz"
        return f"the girder modes up to {corner} (modal truncation, no frequency filter)"
    if f.corner_rule == "en1990":
        return f"low-pass at max(30 Hz, 1.5 n0, n3) of the girders, {order}"
    band = {
        "lowpass": f"low-pass {f.high_hz:g} Hz",
        "highpass": f"high-pass {f.low_hz:g} Hz",
        "bandpass": f"band-pass {f.low_hz:g}-{f.high_hz:g} Hz",
    }[f.kind]
    return f"Butterworth {band}, {order}"


def practice_json(r) -> dict:
    """The rule's evaluation practice (results.json ``rules[].evaluation``)."""
    e = r.evaluation
    out = {"statistic": e.statistic, "sampling": e.sampling, "evidence": e.evidence or r.evidence, "source": e.source}
    if e.sampling == "distance":
        out["spacing_m"] = e.spacing_m
    if e.sampling in ("sliding-mean", "window-peaks"):
        out["window_m"] = e.window_m
    if e.sampling == "sliding-mean":
        out["step_m"] = e.step_m
    if e.sampling == "segments":
        out |= {"segment_s": r.segment_s, "overlap": r.overlap, "window": r.window, "aggregate": "max"}
    if e.statistic == "percentile":
        out["percentile"] = e.percentile
    if e.statistic == "mean-k-sigma":
        out["k_sigma"] = e.k_sigma
    return out


def practice_text(r) -> str:
    """The rule's whole evaluation practice in words (the criteria table prints exactly this): signal and location,
    filter, sampling, statistic, aggregation, minimum record, evidence of the practice."""
    e = r.evaluation
    sampling = {
        "time": "every output sample (block-averaged) over the evaluation zone",
        "distance": f"point samples every {e.spacing_m:g} m along the track over the evaluation zone",
        "sliding-mean": f"means over {e.window_m:g} m of track moved by {e.step_m:g} m",
        "window-peaks": f"the peak |value| of consecutive {e.window_m:g} m windows along the track",
        "segments": f"{r.segment_s:g} s segments, {r.overlap * 100:g} % overlap, {r.window} window, "
        "0.5-40 Hz harmonics",
    }[e.sampling]
    stat = {
        "peak": "peak",
        "percentile": f"{e.percentile:g}th percentile",
        "mean-k-sigma": f"mean + {e.k_sigma:g} sigma (sample sigma)",
        "rms": "rms",
        "sperling": "Sperling W per segment",
    }[e.statistic]
    agg = "the largest over segments and channels" if e.sampling == "segments" else "the largest over channels"
    parts = [p for p in (_signal_text(r), f"filter {_filter_text(r)}", f"{stat} of {sampling}", agg) if p]
    rec = []
    if r.min_record_s:
        rec.append(f"{r.min_record_s:g} s")
    if r.min_record_m:
        rec.append(f"{r.min_record_m:g} m")
    if rec:
        parts.append("minimum record " + " and ".join(rec))
    ev = e.evidence or r.evidence
    parts.append(f"practice evidence {ev}" + (f" ({e.source})" if e.source else ""))
    return "; ".join(parts)


@dataclass(frozen=True)
class StudyResult:
    """A finished study.

    Attributes
    ----------
    project_name, project_file, description : str
        From the project file (file name without directory).
    input_sha256 : str
        SHA-256 of the project file (results.json ``inputs.sha256`` covers it and every other input file,
        :attr:`inputs`).
    method : str
        ``superposition`` or ``brute-force``.
    generated : str
        UTC time stamp (ISO 8601).
    settlecheck_version, model_version : str
        Versions that produced the numbers.
    rules : tuple of ActiveRule
        The project's rules with overrides.
    groups : tuple of GroupResult
        Every (train, speed, line) group.
    critical : tuple of CriticalRow
        Every critical settlement per realization.
    characteristic : tuple of CharacteristicRow
        Characteristic d* per (train, speed, line, rule).
    governing : GoverningCase
        The smallest characteristic d*: the **dynamic threshold**, not the admissible settlement (which is also
        bounded by the static limits); read it as :attr:`dynamic_threshold`.
    verification : tuple of Verification
        Full runs at surrogate d*.
    seeds : Seeds
        Irregularity seeds.
    static_checks : tuple of StaticCheck
        Static settlement rules.
    design_check : DesignCheck
        Verdict at the design settlement.
    runs : int
        Full simulations run (not counting cached groups twice).
    execution : ExecutionStats
        Task counts.
    context : StudyContext
        The study context (for time histories and the report; not serialised).
    criteria : dict
        Line name -> dynamic criteria (not serialised).
    verdict : Verdict or None
        The qualified verdict (results.json ``verdict``).
    identical_inputs : tuple of tuple of str
        Sets of trains with identical physical inputs.
    """

    project_name: str
    project_file: str
    description: str
    input_sha256: str
    method: str
    generated: str
    settlecheck_version: str
    model_version: str
    rules: tuple[ActiveRule, ...]
    groups: tuple[GroupResult, ...]
    critical: tuple[CriticalRow, ...]
    characteristic: tuple[CharacteristicRow, ...]
    governing: GoverningCase
    verification: tuple[Verification, ...]
    seeds: Seeds
    static_checks: tuple[StaticCheck, ...]
    design_check: DesignCheck
    runs: int
    execution: ExecutionStats
    context: Any = field(default=None, compare=False, repr=False)
    criteria: dict = field(default_factory=dict, compare=False, repr=False)
    companion_rules: tuple[ActiveRule, ...] = ()
    measuring_points: tuple[MeasuringPointRow, ...] = ()
    verdict_basis: str = "base"
    variants: tuple[VariantInfo, ...] = ()
    variant_band: tuple[VariantBandRow, ...] = ()
    irregularity_checks: tuple[IrregularityCheck, ...] = ()
    characteristic_k: float | None = None
    admissible_speeds: tuple[AdmissibleSpeedRow, ...] = ()
    validity: tuple[ValidityFlag, ...] = ()
    verdict: Verdict | None = None
    identical_inputs: tuple[tuple[str, ...], ...] = ()
    """Sets of trains whose physical inputs are identical (one simulated result shared by all)."""
    classifications: tuple[ClassificationRow, ...] = ()
    """The grade every case achieves on each classification at the design settlement."""
    records: tuple[RecordRow, ...] = ()
    """The record of every rule with a minimum record, per (train, speed, line)."""
    load_cases: tuple[TrainLoadCases, ...] = ()
    """Load cases per train: check speed, resonance speeds and whether they support an acceptance."""
    cache_dir: Any = field(default=None, compare=False, repr=False)
    """The result-cache folder the study used (None: no cache); reused by the report's extra runs."""
    time_step: Any = None
    """:class:`settlecheck.analysis.step_stability.TimeStep`: the step of every run and how it was chosen."""
    inputs: tuple = ()
    """Every input file read, as :class:`settlecheck.analysis.provenance.InputFile` (project first)."""
    environment: dict = field(default_factory=dict)
    """Software and platform that computed the numbers (see ``software_environment`` in
    :mod:`settlecheck.analysis.provenance`)."""
    limit_verification: dict | None = None
    """The verification file of the limits in display form (None: no limit verified by a record)."""
    transition: Any = None
    """:class:`settlecheck.rules.transition.TransitionResult`: the runs across the track-section boundaries, the
    static transition rules and the critical embankment settlement (None without track sections)."""
    governing_runs: Any = field(default=None, compare=False, repr=False)
    """Tuple of :class:`settlecheck.study.histories.GoverningRun`: the full run of every train's governing case
    (None until :func:`settlecheck.study.report_data.with_governing_runs`; not serialised)."""
    report: Any = field(default=None, compare=False, repr=False)
    """:class:`settlecheck.study.report_data.ReportData`: what the report shows beyond results.json (None until
    :func:`settlecheck.study.report_data.with_report_data`; not serialised)."""
    deformation: Any = None
    """:class:`settlecheck.study.deformation.DeformationResult`: the thresholds per deformation component of
    ``[deformation]`` (None without the table)."""

    @property
    def dynamic_threshold(self) -> GoverningCase:
        """The governing dynamic case: the smallest characteristic critical settlement d* of the dynamic rules
        (its ``settlement`` [m]); the same object as :attr:`governing`."""
        return self.governing

    @property
    def admissible_settlement(self) -> float | None:
        """The admissible settlement [m] = min(static settlement limits, dynamic threshold), the headline of the
        command line and the report's cover; None when neither bounds it within the settlement range."""
        return None if self.verdict is None else self.verdict.admissible_settlement

    @property
    def passed(self) -> bool:
        """The verdict of ``settlecheck check`` (every rule passes, threshold meets the target)."""
        return self.design_check.passed

    @functools.cached_property
    def results(self) -> dict:
        """The results.json dictionary (:meth:`to_json`), built once per result object and shared: read it, do not
        modify it (:meth:`to_json` gives a fresh copy)."""
        return self.to_json()

    def rule(self, rule_id: str) -> ActiveRule:
        """The active rule (or companion at another measuring point) with id ``rule_id``."""
        return next(a for a in (*self.rules, *self.companion_rules) if a.id == rule_id)

    def governing_of(self, train: str) -> CriticalRow | None:
        """The reached critical row of ``train`` with the smallest d* (None if no rule is reached)."""
        rows = [c for c in self.critical if c.train == train and c.critical.reached]
        return min(rows, key=lambda c: c.critical.settlement) if rows else None

    def _cases_json(self) -> list[dict]:
        out = []
        for gr in self.groups:
            for block in gr.realizations:
                for row in block.grid:
                    out.append(
                        {
                            "train": gr.train,
                            "speed_kmh": kmh_key(gr.speed),
                            "girder": gr.line,
                            "realization": block.realization,
                            "settlement_mm": _mm(row.settlement),
                            "indices": dict(row.indices),
                            "rules": {rid: self.rule(rid).to_unit(v) for rid, v in row.rules.items()},
                            "min_force_ratio": row.min_force_ratio,
                            "within_superposition_validity": row.within_validity(SUPERPOSITION_MIN_FORCE_RATIO),
                        }
                    )
        return out

    def _verification_json(self, v: Verification) -> dict:
        rule = self.rule(v.rule_id)
        fb = None
        if v.fallback is not None:
            fb = {**v.fallback.to_json(), "settlement_mm": _mm(v.fallback.settlement)}
        return {
            "train": v.train,
            "speed_kmh": kmh_key(v.speed),
            "girder": v.line,
            "rule_id": v.rule_id,
            "realization": v.realization,
            "settlement_mm": _mm(v.settlement),
            "surrogate_value": rule.to_unit(v.surrogate_value),
            "full_value": rule.to_unit(v.full_value),
            "relative_error": v.relative_error,
            "contact_lost": v.contact_lost,
            "fallback": fb,
        }

    def _limit_unknown(self, rule_id: str, speed: float) -> bool:
        """The rule applies at ``speed`` [m/s] but its limit is unknown there (not evaluated, not 'not applicable')."""
        r = self.rule(rule_id).rule
        return r.applies_to(speed, self.context.rp.project.track.track_type if self.context else "any") and not (
            r.limit_known_at(speed)
        )

    def to_json(self) -> dict:
        """The results.json dictionary: display units in the key names (docs/results.md)."""
        return {
            "schema_version": RESULTS_SCHEMA_VERSION,
            "settlecheck_version": self.settlecheck_version,
            "model_version": self.model_version,
            "generated": self.generated,
            "project": {"name": self.project_name, "file": self.project_file, "description": self.description},
            "input_sha256": self.input_sha256,
            "inputs": {
                "sha256": combined_sha256(self.inputs) if self.inputs else None,
                "files": [f.to_json() for f in self.inputs],
            },
            "environment": self.environment,
            "limit_verification": self.limit_verification,
            "method": self.method,
            "governing": self.governing.to_json(),
            "critical": [c.to_json() for c in self.critical],
            "characteristic": [c.to_json() for c in self.characteristic],
            "cases": self._cases_json(),
            "verification": [self._verification_json(v) for v in self.verification],
            "seeds": self.seeds.to_json(),
            "rules": [_rule_json(a) for a in self.rules],
            "not_applicable": sorted(
                {rid for gr in self.groups for rid in gr.not_applicable if not self._limit_unknown(rid, gr.speed)}
            ),
            "not_evaluated_cases": [
                {"rule_id": rid, "train": gr.train, "speed_kmh": to_kmh(gr.speed), "girder": gr.line}
                for gr in self.groups
                for rid in gr.not_applicable
                if self._limit_unknown(rid, gr.speed)
            ],
            "runs": self.runs,
            "static_checks": [s.to_json() for s in self.static_checks],
            "design_check": self.design_check.to_json(),
            "execution": self.execution.to_json(),
            "measuring_points": [m.to_json() for m in self.measuring_points],
            "variants": {
                "verdict_basis": self.verdict_basis,
                "declared": [v.to_json() for v in self.variants],
                "band": [b.to_json() for b in self.variant_band],
            },
            "irregularity_checks": [c.to_json() for c in self.irregularity_checks],
            "admissible_speeds": [a.to_json() for a in self.admissible_speeds],
            "validity": [v.to_json() for v in self.validity],
            "verdict": None if self.verdict is None else self.verdict.to_json(),
            "identical_inputs": [list(t) for t in self.identical_inputs],
            "classifications": [c.to_json() for c in self.classifications],
            "time_step": None if self.time_step is None else self.time_step.to_json(),
            "records": [r.to_json() for r in self.records],
            "load_cases": {
                "for_acceptance": bool(self.load_cases) and all(not t.reasons for t in self.load_cases),
                "trains": [t.to_json() for t in self.load_cases],
            },
            "not_evaluable": [r.to_json() for r in self.records if not r.evaluable],
            "transition": None if self.transition is None else self.transition.to_json(),
        } | ({} if self.deformation is None else {"deformation": self.deformation.to_json()})

    @property
    def not_evaluable(self) -> tuple[RecordRow, ...]:
        """The (train, speed, line, rule) cases whose record is shorter than the rule's minimum: never governing."""
        return tuple(r for r in self.records if not r.evaluable)


def speed_label(speed: float) -> str:
    """Speed [m/s] as shown in tables and case names, e.g. ``350 km/h``."""
    return f"{to_kmh(speed):.0f} km/h"
