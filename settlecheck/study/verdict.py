"""The check at the design settlement, the static checks, the classifications and the qualified verdict with
the notes page 1 states beside it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from settlecheck.analysis import sweep
from settlecheck.analysis.cases import Case, evaluation_zone
from settlecheck.analysis.catalogue import TWIST
from settlecheck.analysis.results import GroupResult
from settlecheck.analysis.threshold import NOT_REACHED
from settlecheck.analysis.twist import twist_inputs
from settlecheck.config.project import design_settlement_source, profile_peak
from settlecheck.results import (
    ClassificationRow,
    DesignCheck,
    DesignOutcome,
    GoverningCase,
    MeasuringPointRow,
    StaticCheck,
    ValidityFlag,
    Verdict,
    VerdictNote,
    speed_label,
    verdict_statement,
)
from settlecheck.rules.evaluate import (
    ActiveRule,
    achieved_grade,
    outcome,
    static_rule_critical,
    static_rule_value,
)
from settlecheck.rules.registry import STATIC_TWIST
from settlecheck.study.deformation import line_held
from settlecheck.units import to_mm


def static_checks(rp, active: list[ActiveRule], ctx) -> list[StaticCheck]:
    """Static rules per line (settlement limits, beam-end rotation under the settlement and the ZK load): outcome at
    the design settlement and the critical settlement."""
    out = []
    design = rp.project.project.design_settlement
    for name, lc in ctx.lines.items():
        shape = lc.settlement_shape
        girders, gap = lc.line.girders, lc.line.spec.gap
        twist = twist_inputs(lc, evaluation_zone(lc), sweep.realizations(rp))
        for a in active:
            if a.kind != "static" or not static_applies(a, rp):
                continue
            d_crit = static_rule_critical(a, girders, gap, shape, twist)
            row = StaticCheck(name, a.id, a.rule.title, a.limit_si, a.rule.unit, d_crit)
            if design is not None:
                value = static_rule_value(a, girders, gap, shape, design, twist)
                o = outcome(a, value, f"line {name}")
                row = StaticCheck(
                    name, a.id, a.rule.title, a.limit_si, a.rule.unit, d_crit, value, o.status, o.utilisation
                )
            if a.rule.index in STATIC_TWIST:
                row = _with_held_cause(row, a, lc, twist)
            out.append(row)
    return out


def static_applies(a: ActiveRule, rp) -> bool:
    """Whether a static rule applies to the study: its track type, and a speed range (the twist classes of EN 1990)
    that holds one of the study's speeds at least (a study spanning two classes checks both)."""
    track = rp.project.track.track_type
    speeds = [v for t in rp.trains for v in t.spec.speed_list]
    if a.rule.speed_range_kmh is None or not speeds:
        return a.rule.applies_to(1.0, track) if a.rule.speed_range_kmh is None else False
    return any(a.rule.applies_to(v, track) for v in speeds)


def _with_held_cause(row: StaticCheck, a: ActiveRule, lc, twist) -> StaticCheck:
    """A twist check with its base length, and, where the held design deformation alone exceeds the limit (critical
    settlement 0), what is held and whether the settlement moves the twist at all."""
    row = dataclasses.replace(row, base_length=a.rule.base_length_m)
    static_twist = a.entry is not None and a.entry.evaluation == TWIST and not a.entry.needs_spatial
    if row.critical_settlement != 0.0 or not static_twist:
        return row
    held = [(sup, lat, tilt) for ln, sup, lat, tilt in line_held(lc.line) if tilt != 0.0]
    cause = "the held tilt of " + " and ".join(sup for sup, _, _ in held) if held else "the held cross level"
    moved = bool(np.any(twist.deformation().per_unit))
    return dataclasses.replace(row, held_cause=cause, moved_by_settlement=moved)


def classification_rows(active: list[ActiveRule], check: DesignCheck) -> list[ClassificationRow]:
    """The grade every case achieves at the design settlement on each classification, from the value of the rule of
    the required grade (the grades of one classification share their index and practice)."""
    by_id = {a.id: a for a in active}
    out = []
    for o in check.outcomes:
        a = by_id.get(o.rule_id)
        if a is None or not a.rule.classification or o.value is None:
            continue
        grade = achieved_grade(active, a.rule.classification, o.value)
        out.append(
            ClassificationRow(
                o.train, o.speed, o.line, a.rule.classification, a.id, o.value, a.rule.unit, grade, a.required_grade
            )
        )
    return out


def _design_outcomes(groups: list[GroupResult], active: list[ActiveRule], track_type: str) -> list[DesignOutcome]:
    out = []
    for gr in groups:
        for a in active:
            if a.kind != "dynamic":
                continue
            case = f"{gr.train} {speed_label(gr.speed)}, line {gr.line}"
            value = None
            if a.id in gr.not_applicable:
                applies = a.rule.applies_to(gr.speed, track_type)
                o = outcome(a, None, case, applicable=applies, limit_known=a.rule.limit_known_at(gr.speed))
            elif a.id in gr.not_evaluable:
                o = outcome(a, None, case)
            else:
                value = max(b.design[a.id] for b in gr.realizations)
                o = outcome(a, value, case)
            out.append(
                DesignOutcome(
                    gr.train,
                    gr.speed,
                    gr.line,
                    a.id,
                    a.rule.clause,
                    value,
                    a.limit_si,
                    o.unit,
                    o.utilisation,
                    o.status,
                    o.override,
                )
            )
    return out


def design_check(
    rp,
    groups: list[GroupResult],
    active: list[ActiveRule],
    governing: GoverningCase,
    static: list[StaticCheck],
    validity: list[ValidityFlag] = (),
) -> DesignCheck:
    """Pass/fail of every rule at the design settlement, loss of contact, and the margin factor lambda*."""
    design = rp.project.project.design_settlement
    target = rp.project.project.target_threshold
    outcomes = _design_outcomes(groups, active, rp.project.track.track_type) if design is not None else []
    contact_loss = tuple(f.case for f in validity if f.kind == "contact-loss")
    gov = governing.settlement
    lam = None
    if design and gov is not None and governing.status != NOT_REACHED:
        lam = gov / design
    dyn_fail = any(o.status == "fail" for o in outcomes) or bool(contact_loss)
    stat_fail = any(s.status == "fail" for s in static)
    target_ok = None
    if target is not None:
        target_ok = governing.status == NOT_REACHED or (gov is not None and gov >= target)
    return DesignCheck(
        design,
        target,
        tuple(outcomes),
        lam,
        not dyn_fail,
        not stat_fail,
        target_ok,
        (not dyn_fail) and (not stat_fail) and (target_ok is not False),
        tuple(a.id for a in active if a.kind == "not-evaluated"),
        contact_loss,
        design_settlement_source(rp.project),
        tuple((ln.spec.name, settlement_measure(ln.spec)) for ln in rp.lines),
    )


def settlement_measure(line) -> str:
    """What a line's settlement d (design, d*, static critical settlement) measures, in words."""
    if line.settlement_profile is None:
        return f"settlement of support {line.settled_pier}"
    mm = ", ".join(f"{to_mm(v):g}" for v in line.settlement_profile)
    return f"largest |settlement| of settlement_profile_mm = [{mm}] scaled by d / {to_mm(profile_peak(line)):g} mm"


def _caveats(rp, case: Case | None) -> tuple[str, ...]:
    """Proxy vehicle data and estimated girder data under the governing case, in words."""
    if case is None:
        return ()
    out = []
    t = next((t for t in rp.trains if t.spec.name == case.train), None)
    if t is not None and t.vehicle.provenance.proxy:
        pv = t.vehicle.provenance
        why = f": {pv.proxy_reason.rstrip('.')}" if pv.proxy_reason else ""
        out.append(f"proxy vehicle data for {case.train} ({t.vehicle.id}, {t.vehicle.name}){why}")
    ln = next((ln for ln in rp.lines if ln.spec.name == case.line), None)
    if ln is not None:
        for g in {g.id: g for g in ln.girders}.values():
            if getattr(g, "estimated", False):
                out.append(f"estimated girder data on line {case.line} ({g.id}, {g.name}), not published values")
            if g.provenance.proxy:
                out.append(f"proxy girder data on line {case.line} ({g.id}, {g.name})")
    return tuple(out)


def verdict(
    rp,
    active: list[ActiveRule],
    governing: GoverningCase,
    static: list[StaticCheck],
    check: DesignCheck,
    measuring_points: list[MeasuringPointRow],
    identical: tuple = (),
    dynamic_ids: set | None = None,
    notes: list[VerdictNote] = (),
) -> Verdict:
    """The qualified verdict: admissible settlement = min(static critical settlement, dynamic d*), the check
    that governs it, lambda* of each, the highest utilisation at the design settlement, what is not evaluated
    and the data caveats of the governing case.

    ``dynamic_ids`` are the dynamic rules that apply to some case (all dynamic rules when None); the static
    rules counted are those checked on some line. ``notes`` (:func:`verdict_notes`) qualify it: the statement is
    ``PASS`` only when none of them blocks a compliance verdict, and the non-normative limits are added to them.
    """
    design = rp.project.project.design_settlement
    st = [s for s in static if s.critical_settlement is not None]
    s_min = min(st, key=lambda s: s.critical_settlement) if st else None
    d_dyn = governing.settlement if governing.status != NOT_REACHED else None
    cands = []
    if s_min is not None:
        cands.append((s_min.critical_settlement, "static", s_min.rule_id, s_min.line))
    if d_dyn is not None and governing.case is not None:
        cands.append((d_dyn, "dynamic", governing.rule_id, governing.case.line))
    adm, by, rule, line = min(cands, key=lambda c: c[0]) if cands else (None, None, None, None)
    outs = [o for o in check.outcomes if o.utilisation is not None]
    stat_u = [s for s in static if s.utilisation is not None]
    checked = {s.rule_id for s in static}
    ev = [
        a
        for a in active
        if (a.kind == "dynamic" and (dynamic_ids is None or a.id in dynamic_ids))
        or (a.kind == "static" and a.id in checked)
    ]
    evaluated = tuple(a.id for a in ev)
    non_normative = tuple(a.id for a in ev if not a.normative)
    mp = None
    if governing.case is not None:
        c = governing.case
        mp = next(
            (
                m
                for m in measuring_points
                if (m.train, m.speed, m.line, m.rule_id) == (c.train, c.speed, c.line, governing.rule_id)
            ),
            None,
        )
    same: tuple[str, ...] = ()
    if governing.case is not None:
        same = next(
            (tuple(t for t in ts if t != governing.case.train) for ts in identical if governing.case.train in ts), ()
        )
    status = "pass" if check.passed else "fail"
    notes = list(notes)
    if non_normative:
        notes.append(
            VerdictNote(
                "non-normative",
                f"{len(non_normative)} of {len(evaluated)} evaluated rules have a limit not verified as normative "
                "(clause not read in the code's text)",
            )
        )
    complete = not any(n.blocks_compliance for n in notes)
    return Verdict(
        status=status,
        statement=verdict_statement(status, complete),
        basis=rp.project.project.verdict_basis,
        admissible_settlement=adm,
        governed_by=by,
        governing_rule=rule,
        governing_line=line,
        static_settlement=None if s_min is None else s_min.critical_settlement,
        static_rule=None if s_min is None else s_min.rule_id,
        static_line=None if s_min is None else s_min.line,
        dynamic_settlement=d_dyn,
        dynamic_status=governing.status,
        static_margin_factor=None if (s_min is None or not design) else s_min.critical_settlement / design,
        dynamic_margin_factor=check.margin_factor,
        max_utilisation=max(outs, key=lambda o: o.utilisation) if outs else None,
        max_static_utilisation=max(stat_u, key=lambda s: s.utilisation) if stat_u else None,
        evaluated=evaluated,
        non_normative=non_normative,
        verified=tuple(a.id for a in ev if a.verified),
        not_evaluated=tuple((a.id, a.rule.title) for a in active if a.kind == "not-evaluated"),
        measuring_point=mp,
        caveats=_caveats(rp, governing.case),
        identical_inputs=same,
        notes=tuple(notes),
    )


BLOCKING_VALIDITY = ("not-evaluable", "contact-loss")
"""Validity kinds under which the verdict is not a compliance verdict: a case whose record is shorter than its rule
needs (not evaluable: the code's statistic cannot be computed there), and a loss of contact (a failing outcome)."""


def verdict_notes(rp, active: list[ActiveRule], groups: list[GroupResult], validity) -> list[VerdictNote]:
    """The facts page 1 states beside the verdict: every criterion of the selected rule sets that is not evaluated
    (for all cases: a capability the model lacks; for some: a limit unknown at their speed), then every validity
    note. Other parts of the study append their own (e.g. cases not evaluable, load cases not for acceptance)."""
    notes = [
        VerdictNote("not-evaluated", f"{a.id} ({a.rule.title}): {a.not_evaluated_reason}")
        for a in active
        if a.kind == "not-evaluated"
    ]
    track_type = rp.project.track.track_type
    for a in active:
        if a.kind != "dynamic":
            continue
        speeds = sorted(
            {g.speed for g in groups if a.rule.applies_to(g.speed, track_type) and not a.rule.limit_known_at(g.speed)}
        )
        if speeds:
            lo, hi = a.rule.limit_known_kmh
            notes.append(
                VerdictNote(
                    "not-evaluated",
                    f"{a.id} ({a.rule.title}): not evaluated at {', '.join(speed_label(v) for v in speeds)} - the "
                    f"code's limit is known only for {lo:g}-{hi:g} km/h",
                )
            )
    notes += [
        VerdictNote("validity", f"{v.case}: {v.detail}", blocks_compliance=v.kind in BLOCKING_VALIDITY)
        for v in validity
    ]
    return notes
