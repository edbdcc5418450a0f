"""The typed study result from the groups: critical and characteristic settlements, the governing case,
variants and measuring points, irregularity checks, records and validity flags, assembled by :func:`assemble`.
"""

from __future__ import annotations

import datetime
import math
import os
from dataclasses import replace
from pathlib import Path

from settlecheck import MODEL_VERSION, SPATIAL_MODEL_VERSION, __version__
from settlecheck.analysis import sweep
from settlecheck.analysis.cases import Case, evaluation_zone
from settlecheck.analysis.context import (
    PROFILE_DX,
    StudyContext,
    lateral_spectra_in_use,
)
from settlecheck.analysis.results import CriticalSettlement, GroupResult, RealizationResult, Verification
from settlecheck.analysis.sweep import SUPERPOSITION_MIN_FORCE_RATIO
from settlecheck.analysis.threshold import FAILS_WITHOUT, NOT_REACHED, REACHED
from settlecheck.excitation import irregularity
from settlecheck.results import (
    CONTACT_LOSS_MIN_DURATION,
    MAX_VALIDATED_SPEED,
    CharacteristicRow,
    CriticalRow,
    ExecutionStats,
    GoverningCase,
    IrregularityCheck,
    MeasuringPointRow,
    RecordRow,
    Seeds,
    StudyResult,
    ValidityFlag,
    VariantBandRow,
    VariantInfo,
    speed_label,
)
from settlecheck.rules.evaluate import (
    ActiveRule,
    record_need,
)
from settlecheck.study.load_cases import load_case_notes, train_load_cases
from settlecheck.study.verdict import classification_rows, design_check, static_checks, verdict, verdict_notes
from settlecheck.study.verification import companion_ids, critical_rows
from settlecheck.units import to_mm, to_ms


def timestamp() -> str:
    """UTC timestamp, from SOURCE_DATE_EPOCH when set (reproducible outputs)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    t = datetime.datetime.fromtimestamp(int(epoch), datetime.UTC) if epoch else datetime.datetime.now(datetime.UTC)
    return t.replace(microsecond=0).isoformat()


def characteristic_rows(critical: list[CriticalRow], statistic: str, k: float = 0.0) -> list[CharacteristicRow]:
    """Characteristic d* over realizations per (train, speed, line, rule), in order of first appearance."""
    keyed: dict[tuple, list[CriticalRow]] = {}
    for r in critical:
        keyed.setdefault((r.train, r.speed, r.line, r.rule_id), []).append(r)
    return [
        CharacteristicRow(
            train,
            speed,
            line,
            rid,
            statistic,
            sweep.characteristic([v.critical for v in vals], statistic, k),
            tuple(vals),
        )
        for (train, speed, line, rid), vals in keyed.items()
    ]


def envelope_group(base: GroupResult, others: list[GroupResult]) -> GroupResult:
    """The lowest d* of every rule and realization over the base and the variants, and the largest
    index value at the design settlement; the grid (for plots) stays the base's."""
    if not others:
        return base
    blocks = []
    for i, b in enumerate(base.realizations):
        peers = [o.realizations[i] for o in others]
        crit = {
            rid: min((c, *(p.critical[rid] for p in peers if rid in p.critical)), key=_order_d)
            for rid, c in b.critical.items()
        }
        design = None
        if b.design is not None:
            design = {rid: max(v, *(p.design[rid] for p in peers if p.design)) for rid, v in b.design.items()}
        mfr = min(b.min_force_ratio_at_max, *(p.min_force_ratio_at_max for p in peers))
        blocks.append(RealizationResult(b.realization, crit, b.grid, mfr, design))
    return replace(base, realizations=tuple(blocks), runs=base.runs + sum(o.runs for o in others))


def _order_d(c: CriticalSettlement) -> float:
    """d* for ordering [m]: 0 when failing without settlement, +inf when not reached."""
    if c.status == FAILS_WITHOUT:
        return 0.0
    return c.settlement if c.status == REACHED else math.inf


def _variant_band(
    characteristic: list[CharacteristicRow], variant_sweeps, statistic: str, k: float
) -> tuple[list[VariantBandRow], list[VariantInfo]]:
    """Per (train, speed, line, rule): the base d* and each applicable variant's."""
    per_variant = {}
    infos = []
    for v, vs in variant_sweeps:
        rows = characteristic_rows(critical_rows(vs.groups), statistic, k)
        per_variant[v.name] = {(r.train, r.speed, r.line, r.rule_id): r.critical for r in rows}
        infos.append(VariantInfo(v.name, v.reason, tuple(sorted({g.train for g in vs.groups})), _changes(v), vs.runs))
    band = []
    for c in characteristic:
        key = (c.train, c.speed, c.line, c.rule_id)
        vals = {name: rows[key] for name, rows in per_variant.items() if key in rows}
        band.append(VariantBandRow(c.train, c.speed, c.line, c.rule_id, c.critical, vals))
    return band, infos


def _changes(v) -> str:
    """What a variant changes, in words."""
    parts = []
    if v.vehicle:
        parts.append(f"vehicle data {v.vehicle}")
    if v.fastener:
        parts.append(f"fastener data {v.fastener}")
    for table in ("vehicle_factors", "fastener_factors", "girder_factors"):
        for key, f in (getattr(v, table) or {}).items():
            parts.append(f"{table.split('_')[0]} {key} x {f:g}")
    return "; ".join(parts)


def split_companions(rows, companions: set[str]):
    """(rows of the rules themselves, rows of their companions at other measuring points)."""
    return [r for r in rows if r.rule_id not in companions], [r for r in rows if r.rule_id in companions]


def measuring_point_rows(characteristic, companion_rows, crit: dict) -> list[MeasuringPointRow]:
    """d* of every car-body rule at its measuring point beside the d* of its companions."""
    by_id = {c.id: c for cs in crit.values() for c in cs}
    comp = {(r.train, r.speed, r.line, r.rule_id): r.critical for r in companion_rows}
    out = []
    for c in characteristic:
        for cid, crit_c in by_id.items():
            if crit_c.companion_of != c.rule_id:
                continue
            other = comp.get((c.train, c.speed, c.line, cid))
            if other is None:
                continue
            own_loc = by_id[c.rule_id].active.rule.location
            out.append(
                MeasuringPointRow(
                    c.train, c.speed, c.line, c.rule_id, own_loc, crit_c.active.rule.location, c.critical, other
                )
            )
    return out


def irregularity_checks(rp, ctx: StudyContext) -> list[IrregularityCheck]:
    """RMS of every realization's sample over each line's evaluation zone against the spectrum's target: the
    vertical profile, and on the spatial model with lateral excitation every lateral component too."""
    if rp.spectrum is None:
        return []
    band = tuple(rp.project.track.irregularity.band)
    spectra = {"vertical": rp.spectrum} | lateral_spectra_in_use(rp)
    out = []
    for name, lc in ctx.lines.items():
        zone = evaluation_zone(lc)
        length = zone[1] - zone[0]
        for component, sp in spectra.items():
            target = irregularity.target_rms(sp, band)
            tol = irregularity.rms_tolerance(sp, band, length)
            for real in sweep.realizations(rp):
                if component == "vertical":
                    sample = lc.irregularity(real)
                else:
                    z = lc.lateral_component(component, real)
                    sample = irregularity.ProfileSample(lc.profile_x[0], PROFILE_DX, z)
                rms = irregularity.band_rms_in_zone(sample, band, zone)
                out.append(IrregularityCheck(name, real, rms, target, length, tol, component, sp.id))
    return out


def governing_case(characteristic: list[CharacteristicRow]) -> GoverningCase:
    """The governing case: the first case failing without settlement, else the smallest reached d*."""
    fails = [c for c in characteristic if c.critical.status == FAILS_WITHOUT]
    reached = [c for c in characteristic if c.critical.status == REACHED]
    if fails:
        c, status = fails[0], FAILS_WITHOUT
    elif reached:
        c, status = min(reached, key=lambda c: c.critical.settlement), REACHED
    else:
        return GoverningCase(NOT_REACHED)
    hit = [v for v in c.realizations if v.critical.reached]
    real = min(hit, key=lambda v: v.critical.settlement).realization if hit else c.realizations[0].realization
    return GoverningCase(status, c.settlement, c.rule_id, Case(c.train, c.speed, c.line, c.settlement, real))


def assemble(
    rp,
    groups: list[GroupResult],
    active: list[ActiveRule],
    method: str,
    verification: list[Verification],
    ctx: StudyContext,
    runs: int,
    execution: ExecutionStats,
    criteria: dict | None = None,
    variant_sweeps: list | None = None,
    admissible: tuple = (),
    identical: tuple = (),
) -> StudyResult:
    """The typed study result (SI).

    With ``verdict_basis = "envelope"`` the critical settlements, the governing case and the design check
    use, per rule and realization, the lowest d* (and the highest design value) over the base and the
    variants; with ``"base"`` (default) they use the base data and the variants are reported beside it.
    """
    p = rp.project
    criteria = criteria or {}
    variant_sweeps = variant_sweeps or []
    statistic, k = p.analysis.characteristic, p.analysis.characteristic_k
    companions = companion_ids(criteria)
    records = record_rows(groups, criteria, ctx)
    load_cases = train_load_cases(rp)
    groups = without_not_evaluable(groups, records)
    variant_sweeps = [(v, replace(vs, groups=without_not_evaluable(vs.groups, records))) for v, vs in variant_sweeps]
    base_characteristic, _ = split_companions(characteristic_rows(critical_rows(groups), statistic, k), companions)
    band, infos = _variant_band(base_characteristic, variant_sweeps, statistic, k)
    if p.project.verdict_basis == "envelope" and variant_sweeps:
        by_key: dict[tuple, list[GroupResult]] = {}
        for _, vs in variant_sweeps:
            for g in vs.groups:
                by_key.setdefault((g.train, g.speed, g.line), []).append(g)
        groups = [envelope_group(g, by_key.get((g.train, g.speed, g.line), [])) for g in groups]
    critical, companion_critical = split_companions(critical_rows(groups), companions)
    characteristic = characteristic_rows(critical, statistic, k)
    companion_characteristic = characteristic_rows(companion_critical, statistic, k)
    governing = governing_case(characteristic)
    irr = p.track.irregularity
    seeds = Seeds(irr.seed, tuple(sweep.realizations(rp)), rp.spectrum.id if rp.spectrum else None, tuple(irr.band))
    static = static_checks(rp, active, ctx)
    validity = validity_flags(rp, groups) + not_evaluable_flags(records)
    check = design_check(rp, groups, active, governing, static, validity)
    mp = measuring_point_rows(characteristic, companion_characteristic, criteria)
    return StudyResult(
        project_name=p.project.name,
        project_file=Path(rp.file).name,
        description=p.project.description,
        input_sha256=rp.input_sha256,
        method=method,
        generated=timestamp(),
        settlecheck_version=__version__,
        model_version=MODEL_VERSION + (f"+{SPATIAL_MODEL_VERSION}" if rp.project.analysis.model == "spatial" else ""),
        rules=tuple(active),
        groups=tuple(groups),
        critical=tuple(critical),
        characteristic=tuple(characteristic),
        governing=governing,
        verification=tuple(verification),
        seeds=seeds,
        static_checks=tuple(static),
        design_check=check,
        runs=runs,
        execution=execution,
        context=ctx,
        time_step=ctx.time_step,
        criteria=criteria,
        companion_rules=tuple(
            {c.id: c.active for cs in criteria.values() for c in cs if c.companion_of is not None}.values()
        ),
        measuring_points=tuple(mp),
        verdict_basis=p.project.verdict_basis,
        variants=tuple(infos),
        variant_band=tuple(band),
        irregularity_checks=tuple(irregularity_checks(rp, ctx)),
        characteristic_k=k if statistic == "mean-k-sigma" else None,
        admissible_speeds=tuple(admissible),
        validity=tuple(validity),
        verdict=verdict(
            rp,
            active,
            governing,
            static,
            check,
            mp,
            identical,
            {c.rule_id for c in characteristic},
            notes=verdict_notes(rp, active, groups, validity) + load_case_notes(load_cases),
        ),
        identical_inputs=tuple(identical),
        classifications=tuple(classification_rows(active, check)),
        records=tuple(records),
        load_cases=tuple(load_cases),
    )


def validity_flags(rp, groups: list[GroupResult]) -> list[ValidityFlag]:
    """Cases outside the model's stated validity or evaluated outside the superposition's (docs/theory.md,
    "Superposition and threshold search")."""
    out = []
    for gr in groups:
        case = f"{gr.train} {speed_label(gr.speed)}, line {gr.line}"
        if gr.speed > MAX_VALIDATED_SPEED + 1e-9:
            out.append(
                ValidityFlag(
                    "speed-above-validated",
                    case,
                    f"{speed_label(gr.speed)} is above the model's validated {speed_label(MAX_VALIDATED_SPEED)}",
                )
            )
        loss = max((b.design_contact_loss for b in gr.realizations), default=0.0)
        if loss >= CONTACT_LOSS_MIN_DURATION:
            out.append(
                ValidityFlag(
                    "contact-loss",
                    case,
                    f"a wheel lost contact for {to_ms(loss):.1f} ms at the design settlement "
                    f"(>= {to_ms(CONTACT_LOSS_MIN_DURATION):g} ms): fails the running-safety check",
                    fails=True,
                )
            )
        if any(b.design_from_full_run for b in gr.realizations):
            out.append(
                ValidityFlag(
                    "design-from-full-runs",
                    case,
                    "superposed wheel forces below "
                    f"{SUPERPOSITION_MIN_FORCE_RATIO:g} P0 at the design settlement: values from full runs",
                )
            )
        outside = [
            r.settlement
            for b in gr.realizations
            for r in b.grid
            if not r.within_validity(SUPERPOSITION_MIN_FORCE_RATIO)
        ]
        if outside:
            out.append(
                ValidityFlag(
                    "grid-outside-superposition",
                    case,
                    f"{len(outside)} grid values from {to_mm(min(outside)):g} mm on lie outside the superposition's "
                    "validity (plotted as such; no threshold is taken from them)",
                )
            )
    return out


def record_rows(groups: list[GroupResult], criteria: dict, ctx: StudyContext) -> list[RecordRow]:
    """The record of every rule with a minimum record (:func:`settlecheck.rules.evaluate.record_need`) per group:
    its record zone at the group's speed (:meth:`settlecheck.rules.criteria.Criterion.record_zone`) and how much of
    it the runs carry (the line's record zone, :attr:`settlecheck.analysis.context.LineContext.record_zone`)."""
    out = []
    for gr in groups:
        lc = ctx.lines[gr.line]
        zone = evaluation_zone(lc)
        path = lc.record_zone
        for c in criteria.get(gr.line, ()):
            if c.companion_of is not None:
                continue
            if record_need(c.active.rule) == (0.0, 0.0):
                continue
            need = c.active.rule.min_record(gr.speed)
            lo, hi = c.record_zone(zone, gr.speed)
            carried = max(0.0, min(hi, path[1]) - max(lo, path[0]))
            extended = lo < zone[0] - 1e-9 or hi > zone[1] + 1e-9
            out.append(
                RecordRow(gr.train, gr.speed, gr.line, c.id, need / gr.speed, carried / gr.speed, (lo, hi), extended)
            )
    return out


def not_evaluable_flags(records: list[RecordRow]) -> list[ValidityFlag]:
    """A validity flag per case whose record is shorter than its rule's minimum (never a governing value)."""
    return [
        ValidityFlag(
            "not-evaluable",
            f"{r.train} {speed_label(r.speed)}, line {r.line}",
            f"{r.rule_id}: record {r.record:.2f} s, shorter than the rule's minimum {r.needed:.2f} s (the record "
            "cannot be extended over track of the same kind): not evaluable, no governing value",
        )
        for r in records
        if not r.evaluable
    ]


def without_not_evaluable(groups: list[GroupResult], records: list[RecordRow]) -> list[GroupResult]:
    """``groups`` with every not-evaluable rule (and its companions at other measuring points) left out of the
    critical settlements and the design values and named in ``not_evaluable``, so that it never governs."""
    bad = {(r.train, r.speed, r.line, r.rule_id) for r in records if not r.evaluable}
    if not bad:
        return groups
    out = []
    for gr in groups:
        drop = {rid for (t, v, ln, rid) in bad if (t, v, ln) == (gr.train, gr.speed, gr.line)}
        if not drop:
            out.append(gr)
            continue

        def keep(rid, drop=drop):
            return rid.split("@")[0] not in drop

        blocks = tuple(
            replace(
                b,
                critical={k: v for k, v in b.critical.items() if keep(k)},
                design={k: v for k, v in b.design.items() if keep(k)},
            )
            for b in gr.realizations
        )
        out.append(replace(gr, realizations=blocks, not_evaluable=tuple(sorted(drop))))
    return out
