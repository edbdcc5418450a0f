"""Evaluation of rules: outcomes for dynamic indices and static settlement checks.

Every evaluation yields an :class:`Outcome` (rule id, value, limit, utilisation, pass/fail, clause,
case, override). A rule whose index needs the spatial model is reported as ``not-evaluated`` with the
reason, never dropped and never faked.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from settlecheck.analysis.beam_end import JointKinks, Span, joint_kinks
from settlecheck.analysis.catalogue import (
    BEAM_END,
    CATALOGUE,
    EMBANKMENT,
    LINE_SURVEY,
    NO_MODEL,
    SETTLEMENT,
    TWIST,
    IndexEntry,
)
from settlecheck.analysis.twist import TwistInput, TwistInputs, critical_twist_scale, max_twist
from settlecheck.config.verification import VerificationRecord
from settlecheck.rules.model import UNIT_TO_SI, Rule
from settlecheck.rules.registry import RuleRegistry
from settlecheck.rules.verification import verified_records

STATUS_PASS = "pass"
STATUS_FAIL = "fail"
STATUS_NOT_EVALUATED = "not-evaluated"
STATUS_NOT_APPLICABLE = "not-applicable"
STATUS_CLASSIFICATION = "classification"
"""A grade of a classification that the project does not require: its value is shown, it never enters d* or the
verdict."""


@dataclass(frozen=True)
class ActiveRule:
    """A rule with the project's override applied.

    Attributes
    ----------
    rule : Rule
    ruleset : str
        Id of the rule set.
    limit_si : float
        Limit in SI after any override.
    override : float or None
        The project's override in the rule's unit, None if none.
    """

    rule: Rule
    ruleset: str
    limit_si: float
    override: float | None
    spatial: bool = False
    """The project runs the spatial model: the rules of its lateral indices are evaluated."""
    required: bool = True
    """False for a grade of a classification other than the one the project requires (``[rules] grades``)."""
    required_grade: str = ""
    """For a rule of a classification: the grade the project requires (its own or another)."""
    verification: VerificationRecord | None = None
    """The record that verifies the limit in force (None: not verified)."""
    entry: IndexEntry | None = None
    """The catalogue entry of the rule's index (None: the shipped catalogue's, see :attr:`index_entry`)."""

    @property
    def index_entry(self) -> IndexEntry | None:
        """The catalogue entry of the rule's index; None for a plugin's own index."""
        return self.entry if self.entry is not None else CATALOGUE.get(self.rule.index)

    @property
    def verified(self) -> bool:
        """Whether a verification record confirms the limit in force."""
        return self.verification is not None

    @property
    def normative(self) -> bool:
        """Whether the limit counts as normative: marked so in its rule set, or verified by a record."""
        return self.rule.normative or self.verified

    @property
    def id(self) -> str:
        """Rule id."""
        return self.rule.id

    @property
    def kind(self) -> str:
        """ "dynamic", "static", "transition" (the embankment-abutment checks of :mod:`settlecheck.rules.transition`,
        outside the pier's admissible settlement), "not-evaluated" or "classification" (a grade the project does not
        require)."""
        e = self.index_entry
        if not self.required:
            return "classification"
        if e is None:  # a plugin's own index: evaluated on the time history
            return "dynamic"
        if e.evaluation == EMBANKMENT:
            return "transition"
        if e.static and (self.spatial or not e.needs_spatial):  # the total twist needs the spatial cross level
            return "static"
        if self.spatial and e.lateral:
            return "dynamic"
        if e.needs_spatial or e.evaluation == LINE_SURVEY:
            return "not-evaluated"
        return "dynamic"

    @property
    def not_evaluated_reason(self) -> str:
        """Why the rule cannot be evaluated by the vertical model."""
        e = self.index_entry
        if e is not None and e.evaluation == LINE_SURVEY:
            return "not evaluated by a study - checked by settlecheck monitor on surveyed settlements"
        if e is not None and e.evaluation in (NO_MODEL, TWIST):
            return f"not evaluated - needs {e.unmodelled}"
        if self.spatial:  # the spatial model evaluates every lateral index: what is left needs girder torsion
            return "not evaluated - needs girder torsion or a settlement that differs across the track"
        return "not evaluated - needs the spatial model"

    def to_unit(self, value_si: float) -> float:
        """Convert an SI value to the rule's unit."""
        return value_si / UNIT_TO_SI[self.rule.unit]


@dataclass(frozen=True)
class Outcome:
    """Result of one rule on one case (values in the rule's unit)."""

    rule_id: str
    ruleset: str
    clause: str
    value: float | None
    limit: float
    unit: str
    utilisation: float | None
    status: str
    case: str
    override: float | None = None
    note: str = ""

    @property
    def passed(self) -> bool | None:
        """True/False, None when not evaluated or not applicable."""
        return {STATUS_PASS: True, STATUS_FAIL: False}.get(self.status)


def active_rules(registry: RuleRegistry, rp) -> list[ActiveRule]:
    """All rules of the project's rule sets with overrides applied (unknown override ids are errors)."""
    from settlecheck.errors import InputError

    out = []
    spec = rp.project.rules
    ver = rp.verification
    catalogue = registry.catalogue
    for i, name in enumerate(spec.sets):
        rs = registry.load(name, rp.base_dir, rp.file, f"rules.sets[{i}]")
        rs_file = str(registry.path_of(name, rp.base_dir))
        records = {} if ver is None else verified_records(rs, rs_file, ver, spec.overrides, rp.file)
        for r in rs.rule:
            ov = (spec.overrides or {}).get(r.id)
            lim = r.limit_si if ov is None else ov * UNIT_TO_SI[r.unit]
            spatial = rp.project.analysis.model == "spatial"
            out.append(
                ActiveRule(
                    r, rs.ruleset.id, lim, ov, spatial, verification=records.get(r.id), entry=catalogue.get(r.index)
                )
            )
    if rp.project.analysis.contact == "rigid":
        wheel_force_indices = [e.key for e in catalogue if e.wheel_forces]
        bad = [a for a in out if a.rule.index in wheel_force_indices]
        if bad:
            raise InputError(
                rp.file,
                "analysis.contact",
                f"value 'rigid' with wheel-force rules ({', '.join(a.id for a in bad)}): rigid contact gives the "
                "car-body and girder response, but its wheel forces carry spurious oscillations at the rail-element "
                "passing frequency (docs/theory.md, 'Wheel–rail contact'); allowed: 'hertz', or rule sets without "
                f"the indices {', '.join(wheel_force_indices)}",
            )
    out = _resolve_grades(out, spec.grades or {}, rp.file)
    ids = {a.id for a in out}
    for rid, val in (spec.overrides or {}).items():
        if rid not in ids:
            raise InputError(
                rp.file, f"rules.overrides.{rid}", f"no rule with this id in the selected sets ({', '.join(spec.sets)})"
            )
        if not val > 0:
            raise InputError(rp.file, f"rules.overrides.{rid}", f"value {val} must be > 0")
    return out


def record_need(rule: Rule, entry: IndexEntry | None = None) -> tuple[float, float]:
    """Minimum record of a rule: (duration [s], length [m]) of track a car must run over in the evaluated record.

    A Sperling rule needs at least one whole segment (``segment_s``); a rule that declares ``min_record_s`` or
    ``min_record_m`` needs that; others (peaks over the evaluation zone) need nothing beyond the zone. ``entry``: the
    catalogue entry of the rule's index (default the shipped catalogue's).
    """
    seconds, metres = rule.min_record_s, rule.min_record_m
    if entry is None:
        entry = CATALOGUE.get(rule.index)
    if entry is not None and entry.segments:
        seconds = max(seconds, rule.segment_s)
    return seconds, metres


def with_record_need(rp, active: list[ActiveRule]):
    """``rp`` with :attr:`~settlecheck.config.project.ResolvedProject.record_need` set to the longest minimum
    record of its dynamic rules (:func:`record_need`), so that every run carries it."""
    import dataclasses

    needs = [record_need(a.rule, a.index_entry) for a in active if a.kind == "dynamic"]
    need = (max((n[0] for n in needs), default=0.0), max((n[1] for n in needs), default=0.0))
    return rp if need == rp.record_need else dataclasses.replace(rp, record_need=need)


def dynamic_value(registry: RuleRegistry, ar: ActiveRule, res, zone, ctx: dict) -> float:
    """Index value of a dynamic rule on a result [SI]."""
    return float(registry.indices[ar.rule.index](res, zone, ar.rule, ctx))


def limit_unknown_note(rule: Rule) -> str:
    """Why a rule is not evaluated at a speed where its limit is not known."""
    lo, hi = rule.limit_known_kmh
    return f"not evaluated - the code's limit is known only for {lo:g}-{hi:g} km/h"


def outcome(
    ar: ActiveRule, value_si: float | None, case: str, applicable: bool = True, limit_known: bool = True
) -> Outcome:
    """Outcome of a rule given its SI value (None = not evaluated); ``limit_known`` False: the rule applies, but
    its limit is unknown at the case's speed (not evaluated)."""
    r = ar.rule
    lim = ar.to_unit(ar.limit_si)
    if not applicable:
        status, note = STATUS_NOT_APPLICABLE, "outside the rule's speed range or track type"
    elif not limit_known:
        status, note = STATUS_NOT_EVALUATED, limit_unknown_note(r)
    elif value_si is None:
        status, note = STATUS_NOT_EVALUATED, ar.not_evaluated_reason
    else:
        status = note = None
    if status is not None:  # no value: the limit is shown, the status says why
        return Outcome(r.id, ar.ruleset, r.clause, None, lim, r.unit, None, status, case, ar.override, note)
    val = ar.to_unit(value_si)
    ok = r.passes(value_si, ar.limit_si)
    return Outcome(
        r.id, ar.ruleset, r.clause, val, lim, r.unit, val / lim, STATUS_PASS if ok else STATUS_FAIL, case, ar.override
    )


def static_settlement_value(ar: ActiveRule, settlements: np.ndarray) -> float:
    """Static settlement index of a support settlement vector [m]: the function of the rule's catalogue entry, e.g.
    ``pier_differential_settlement``: max |s_(k+1) - s_k| over adjacent supports; ``pier_uniform_settlement``:
    max |s_k| (TB 10621-2014 post-construction limits; docs/theory.md, "Indices").
    """
    entry = ar.index_entry
    if entry is None or entry.evaluation != SETTLEMENT:
        raise ValueError(f"{ar.id}: index {ar.rule.index!r} is not a static settlement check")
    return entry.function(settlements)


def _resolve_grades(active: list[ActiveRule], grades: dict[str, str], file: str) -> list[ActiveRule]:
    """Mark the grades of every classification that the project does not require (``[rules] grades``: classification
    id -> grade; default the grade the rule set marks ``acceptance_grade``)."""
    from settlecheck.errors import InputError

    scales: dict[str, list[ActiveRule]] = {}
    for a in active:
        if a.rule.classification:
            scales.setdefault(a.rule.classification, []).append(a)
    for cid in grades:
        if cid not in scales:
            allowed = ", ".join(sorted(scales)) or "none in the selected sets"
            raise InputError(file, f"rules.grades.{cid}", f"no classification with this id; allowed: {allowed}")
    required = {}
    for cid, members in scales.items():
        names = [a.rule.grade for a in members]
        if cid in grades:
            if grades[cid] not in names:
                raise InputError(
                    file,
                    f"rules.grades.{cid}",
                    f"value {grades[cid]!r} is not a grade of {cid}; allowed: {', '.join(names)}",
                )
            required[cid] = grades[cid]
        else:
            default = [a.rule.grade for a in members if a.rule.acceptance_grade]
            if len(default) != 1:
                raise InputError(
                    file,
                    f"rules.grades.{cid}",
                    f"missing: the rule sets mark {len(default)} acceptance grades of {cid} (need one); "
                    f"allowed: {', '.join(names)}",
                )
            required[cid] = default[0]
    return [
        dataclasses.replace(
            a, required=a.rule.grade == required[a.rule.classification], required_grade=required[a.rule.classification]
        )
        if a.rule.classification
        else a
        for a in active
    ]


def achieved_grade(active: list[ActiveRule], classification: str, value_si: float) -> str | None:
    """The best grade of ``classification`` whose limit ``value_si`` [SI] satisfies (None: none)."""
    members = sorted((a for a in active if a.rule.classification == classification), key=lambda a: a.limit_si)
    return next((a.rule.grade for a in members if a.rule.passes(value_si, a.limit_si)), None)


def beam_end_kinks(girders, gap: float, settlement_shape: np.ndarray, tracks: int) -> JointKinks:
    """Deck kinks at every support of a line of girders (``GirderData``, in order) with ``gap`` [m] between girder
    ends: the ZK load of ``tracks`` tracks and the settlement pattern ``settlement_shape`` per 1 m [rad, rad/m]
    (:func:`settlecheck.analysis.beam_end.joint_kinks`)."""
    spans = [Span(g.span, g.bending_stiffness) for g in girders]
    bearing_gaps = {round(a.bearing_offset + gap + b.bearing_offset, 9) for a, b in zip(girders, girders[1:])}
    between = max(bearing_gaps) if bearing_gaps else gap  # one value for the line (equal overhangs in practice)
    return joint_kinks(spans, between, settlement_shape, tracks)


def _rotation_kind(ar: ActiveRule) -> str:
    return ar.index_entry.beam_end


def static_rule_value(
    ar: ActiveRule, girders, gap: float, shape: np.ndarray, settlement: float, twist: TwistInputs | None = None
) -> float:
    """Index of a static rule at ``settlement`` [m] of the line's settlement pattern ``shape`` [SI]: the settlement
    index (:func:`static_settlement_value`), the largest beam-end kink of the rule's kind [rad], or the largest
    twist over the rule's base length [m] (``twist``: the line's :class:`~settlecheck.analysis.twist.TwistInputs`)."""
    if ar.index_entry.evaluation == TWIST:
        return max_twist(_twist_of(ar, twist), settlement, ar.rule.base_length_m)
    if ar.index_entry.evaluation == BEAM_END:
        kinks = beam_end_kinks(girders, gap, shape, ar.rule.live_load_tracks)
        return float(np.max(kinks.values(settlement, _rotation_kind(ar)), initial=0.0))
    return static_settlement_value(ar, settlement * np.asarray(shape, dtype=float))


def _twist_of(ar: ActiveRule, twist) -> TwistInput:
    """The cross level a twist rule takes: the total twist (the index that needs the spatial model's random cross
    level) or the support deformation's."""
    if twist is None:
        raise ValueError(f"{ar.id}: the twist check needs the cross level of the line ({ar.rule.index})")
    return twist.of(ar.index_entry.needs_spatial)


def static_rule_critical(
    ar: ActiveRule, girders, gap: float, shape: np.ndarray, twist: TwistInputs | None = None
) -> float | None:
    """Settlement of the line's pattern at which a static rule reaches its limit [m] (0: the live load, or the held
    cross level of a twist rule, alone does; None: the settlement does not move the index)."""
    if ar.index_entry.evaluation == TWIST:
        return critical_twist_scale(_twist_of(ar, twist), ar.rule.base_length_m, ar.limit_si)
    if ar.index_entry.evaluation == BEAM_END:
        kinks = beam_end_kinks(girders, gap, shape, ar.rule.live_load_tracks)
        return kinks.critical_settlement(ar.limit_si, _rotation_kind(ar))
    unit_val = static_settlement_value(ar, shape)
    return ar.limit_si / unit_val if unit_val > 0 else None
