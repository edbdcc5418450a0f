"""The study: from a resolved project to every critical settlement, the governing threshold, the check at
the design settlement and the static settlement checks, as a typed :class:`~settlecheck.results.StudyResult`.

Sits between the rules layer (it builds the criteria) and the report layer (which only reads its output).
"""

from __future__ import annotations

import datetime
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

from settlecheck import MODEL_VERSION, SPATIAL_MODEL_VERSION, __version__
from settlecheck.analysis import sweep
from settlecheck.analysis.admissible import admissible_speed
from settlecheck.analysis.cache import ResultCache, task_key
from settlecheck.analysis.cases import Case, evaluation_zone, run_case
from settlecheck.analysis.context import (
    PROFILE_DX,
    StudyContext,
    build_context,
    lateral_spectra_in_use,
)
from settlecheck.analysis.deck import deck_points
from settlecheck.analysis.execution import Task, run_tasks
from settlecheck.analysis.provenance import input_files, software_environment
from settlecheck.analysis.results import CriticalSettlement, GroupResult, RealizationResult, Verification
from settlecheck.analysis.simulate import SimulationResult
from settlecheck.analysis.sweep import SUPERPOSITION_MIN_FORCE_RATIO
from settlecheck.analysis.threshold import FAILS_WITHOUT, NOT_REACHED, REACHED
from settlecheck.analysis.twist import twist_inputs
from settlecheck.config.load_cases import demonstration_reasons
from settlecheck.config.project import design_settlement_source, profile_peak
from settlecheck.config.variants import affected_trains, apply_variant
from settlecheck.deformation_study import run_deformation_study
from settlecheck.excitation import irregularity
from settlecheck.results import (
    CONTACT_LOSS_MIN_DURATION,
    MAX_VALIDATED_SPEED,
    AdmissibleSpeedRow,
    CharacteristicRow,
    ClassificationRow,
    CriticalRow,
    DesignCheck,
    DesignOutcome,
    ExecutionStats,
    GoverningCase,
    IrregularityCheck,
    MeasuringPointRow,
    RecordRow,
    RefinementRow,
    Seeds,
    StaticCheck,
    StudyResult,
    TrainLoadCases,
    ValidityFlag,
    VariantBandRow,
    VariantInfo,
    Verdict,
    VerdictNote,
    speed_label,
    verdict_statement,
)
from settlecheck.rules.criteria import criteria_for_line
from settlecheck.rules.evaluate import (
    ActiveRule,
    achieved_grade,
    active_rules,
    outcome,
    record_need,
    static_rule_critical,
    static_rule_value,
    with_record_need,
)
from settlecheck.rules.registry import RuleRegistry
from settlecheck.rules.transition import transition_study
from settlecheck.units import to_mm, to_ms


def timestamp() -> str:
    """UTC timestamp, from SOURCE_DATE_EPOCH when set (reproducible outputs)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    t = datetime.datetime.fromtimestamp(int(epoch), datetime.UTC) if epoch else datetime.datetime.now(datetime.UTC)
    return t.replace(microsecond=0).isoformat()


def cache_dir_of(rp, override: str | None = None, use_cache: bool = True) -> Path | None:
    """The cache directory of a project (relative paths are relative to the project file)."""
    if not use_cache:
        return None
    d = Path(override or rp.project.compute.cache_dir)
    return d if d.is_absolute() else rp.base_dir / d


@dataclass(frozen=True)
class _Sweep:
    """What one project's sweep produced (the base project or one variant)."""

    rp: object
    groups: list[GroupResult]
    keys: list[str]
    verification: list[Verification]
    runs: int
    stats: dict
    ctx: StudyContext
    crit: dict
    active: list[ActiveRule]


def _sweep(rp, registry, *, jobs, scheduler, cache, progress, method, trains=None) -> _Sweep:
    """Run (or read from the cache) the groups of ``rp`` (of ``trains`` only, when given) and verify them."""
    active = active_rules(registry, rp)
    ctx = build_context(rp)
    rp = ctx.rp  # at the step the stability check chose or admitted (the cache keys carry it)
    sweep.WORKER_CONTEXTS.put(ctx)  # this process (and forked workers) reuse it
    crit = {
        name: criteria_for_line(
            registry,
            active,
            lc.modes.frequencies,
            deck_points=deck_points(lc.geom, lc.line.girders, lc.modes.frequencies),
        )
        for name, lc in ctx.lines.items()
    }
    plan = [g for g in sweep.plan(rp) if trains is None or g.train in trains]
    keys = [task_key(sweep.group_inputs(rp, g, crit[g.line], method)) for g in plan]
    tasks = {}
    for g, key in zip(plan, keys):  # groups with identical physical inputs are simulated once
        tasks.setdefault(key, Task(key, g.label, sweep.group_task, (rp, g, crit[g.line], method)))
    stats: dict = {}
    done = run_tasks(list(tasks.values()), cache, jobs, scheduler, progress, stats=stats)
    by_key = {key: GroupResult.from_json(done[key]) for key in tasks}
    groups = [by_key[key].with_train(g.train) for g, key in zip(plan, keys)]
    stats["shared"] = len(plan) - len(tasks)
    verification: list[Verification] = []
    if method == "superposition" and rp.project.analysis.verify != "none":
        verification = _verify(rp, groups, crit, cache, jobs, scheduler, progress, stats)
        groups = _apply_fallbacks(groups, keys, verification)
    runs = int(sum(by_key[k].runs for k in tasks)) + len(verification)
    return _Sweep(rp, groups, keys, verification, runs, stats, ctx, crit, active)


def run_study(
    rp,
    *,
    jobs: int | None = None,
    scheduler=None,
    use_cache: bool = True,
    cache_dir: str | None = None,
    progress: bool | None = None,
    method: str | None = None,
) -> StudyResult:
    """Run (or reuse from the cache) every group of the study and of its variants and assemble the results.

    Parameters
    ----------
    rp : ResolvedProject
        From :func:`settlecheck.config.project.load_project`.
    jobs : int, optional
        Worker processes (default: ``[compute] jobs``; 0 = all cores, 1 = in this process).
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler (default: ``[compute] scheduler``).
    use_cache : bool
        Read and write the result cache.
    cache_dir : str, optional
        Cache directory instead of ``[compute] cache_dir``.
    progress : bool, optional
        Progress line on stderr (default: on a terminal outside CI).
    method : str, optional
        ``superposition`` or ``brute-force`` instead of ``[analysis] method``.
    """
    registry = RuleRegistry.discover()
    rp = with_record_need(rp, active_rules(registry, rp))
    sets = rp.project.rules.sets
    rule_files = tuple((n, registry.path_of(n, rp.base_dir, rp.file, f"rules.sets[{i}]")) for i, n in enumerate(sets))
    inputs = input_files(rp, rule_files)  # hashed before the run: the bytes the study reads
    method = method or rp.project.analysis.method
    cache = ResultCache(cache_dir_of(rp, cache_dir, use_cache), owner=rp.file)
    jobs = rp.project.compute.jobs if jobs is None else jobs
    scheduler = scheduler if scheduler is not None else rp.project.compute.scheduler
    opts = dict(jobs=jobs, scheduler=scheduler, cache=cache, progress=progress, method=method)
    base = _sweep(rp, registry, **opts)
    variant_sweeps = []
    for i, v in enumerate(rp.project.variants):
        vrp = apply_variant(rp, v, i)
        variant_sweeps.append((v, _sweep(vrp, registry, trains=affected_trains(rp, v), **opts)))
    deformation = run_deformation_study(rp, lambda drp: _governing_of(_sweep(drp, registry, **opts)))
    sweep.WORKER_CONTEXTS.put(base.ctx)
    speeds = _admissible_speeds(base, cache, jobs, scheduler, progress)
    stats = base.stats
    runs = base.runs + sum(vs.runs for _, vs in variant_sweeps) + sum(a.evaluations for a in speeds)
    tasks = stats["tasks"] + sum(vs.stats["tasks"] for _, vs in variant_sweeps)
    from_cache = stats["from_cache"] + sum(vs.stats["from_cache"] for _, vs in variant_sweeps)
    execution = ExecutionStats(tasks, from_cache, stats["shared"])
    result = assemble(
        base.rp,
        base.groups,
        base.active,
        method,
        base.verification,
        base.ctx,
        runs,
        execution,
        base.crit,
        variant_sweeps=variant_sweeps,
        admissible=speeds,
        identical=identical_inputs(base.groups, base.keys),
    )
    transition = transition_study(base.rp, base.ctx, base.active, base.crit, cache, jobs, scheduler, progress)
    if transition is not None and not transition.passed:  # a failing transition rule fails the check
        fail = dict(status="fail", statement=verdict_statement("fail", False))
        result = replace(
            result, design_check=replace(result.design_check, passed=False), verdict=replace(result.verdict, **fail)
        )
    return replace(
        result,
        transition=transition,
        cache_dir=cache.dir,
        inputs=inputs,
        environment=software_environment(),
        limit_verification=limit_verification_summary(rp, base.active),
        deformation=deformation,
    )


def _governing_of(s: _Sweep) -> tuple:
    """(governing case, runs, verifications, static checks, active rules) of a sweep: a deformation search."""
    a = s.rp.project.analysis
    rows = characteristic_rows(critical_rows(s.groups), a.characteristic, a.characteristic_k)
    gov = governing_case(_split_companions(rows, companion_ids(s.crit))[0])
    return gov, s.runs, s.verification, static_checks(s.rp, s.active, s.ctx), s.active


def limit_verification_summary(rp, active: list[ActiveRule]) -> dict | None:
    """The verification file of the study in display form (None without one): its title, whether it is an
    example, the rules it verifies and who verified them."""
    v = rp.verification
    if v is None:
        return None
    used = [a for a in active if a.verified]
    return {
        "file": rp.project.rules.verification,
        "path": str(Path(v.path).resolve()),
        "sha256": v.sha256,
        "title": v.data.verification.title,
        "example": v.data.verification.example or any(a.verification.example for a in used),
        "records": len(v.data.record),
        "verified_rules": [a.id for a in used],
        "verified_by": sorted({a.verification.verified_by for a in used}),
    }


def critical_rows(groups: list[GroupResult]) -> list[CriticalRow]:
    """Every critical settlement of the groups, one row per (group, realization, rule)."""
    return [
        CriticalRow(gr.train, gr.speed, gr.line, rid, block.realization, c)
        for gr in groups
        for block in gr.realizations
        for rid, c in block.critical.items()
    ]


def companion_ids(crit: dict) -> set[str]:
    """Ids of the companion criteria (a rule at another measuring point) of every line."""
    return {c.id for cs in crit.values() for c in cs if c.companion_of is not None}


def _verify(rp, groups, crit, cache, jobs, scheduler, progress, stats) -> list[Verification]:
    """Full-run verification of the governing case of each train (or of every reached case)."""
    companions = companion_ids(crit)
    rows = [r for r in critical_rows(groups) if r.critical.reached and r.rule_id not in companions]
    if rp.project.analysis.verify == "governing":
        best: dict[str, CriticalRow] = {}
        for r in rows:
            if r.train not in best or r.critical.settlement < best[r.train].critical.settlement:
                best[r.train] = r
        rows = list(best.values())
    tasks = []
    for r in rows:
        c = next(c for c in crit[r.line] if c.id == r.rule_id)
        d = r.critical.settlement
        key = task_key(
            sweep.verification_inputs(rp, r.train, r.speed, r.line, r.realization, d, c.id) | {"limit": c.limit_si}
        )
        tasks.append(
            Task(
                key,
                f"verify {r.train} {speed_label(r.speed)} {r.line}",
                sweep.verification_task,
                (rp, r.train, r.speed, r.line, r.realization, d, c, r.critical.value),
            )
        )
    done = run_tasks(tasks, cache, jobs, scheduler, progress, stats=stats)
    return [Verification.from_json(done[t.key]) for t in tasks]


def _apply_fallbacks(groups: list[GroupResult], keys: list[str], verification) -> list[GroupResult]:
    """Write the secant d* of every verification with a fallback into its group (and into every group
    that shares the group's physical inputs, hence its result)."""
    groups = list(groups)
    for v in verification:
        if v.fallback is None:
            continue
        crit = CriticalSettlement(REACHED, v.fallback.settlement, v.fallback.value, verified_by="secant")
        i = next(i for i, g in enumerate(groups) if g.train == v.train and g.speed == v.speed and g.line == v.line)
        for j, key in enumerate(keys):
            if key == keys[i]:
                groups[j] = groups[j].with_critical(v.realization, v.rule_id, crit)
    return groups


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


def _split_companions(rows, companions: set[str]):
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
    base_characteristic, _ = _split_companions(characteristic_rows(critical_rows(groups), statistic, k), companions)
    band, infos = _variant_band(base_characteristic, variant_sweeps, statistic, k)
    if p.project.verdict_basis == "envelope" and variant_sweeps:
        by_key: dict[tuple, list[GroupResult]] = {}
        for _, vs in variant_sweeps:
            for g in vs.groups:
                by_key.setdefault((g.train, g.speed, g.line), []).append(g)
        groups = [envelope_group(g, by_key.get((g.train, g.speed, g.line), [])) for g in groups]
    critical, companion_critical = _split_companions(critical_rows(groups), companions)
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


def load_case_notes(load_cases: list[TrainLoadCases]) -> list[VerdictNote]:
    """A page-1 note per train whose load cases are a demonstration: no compliance verdict rests on them."""
    return [
        VerdictNote("load-cases", f"{t.train}: load cases not for acceptance (demonstration) - {'; '.join(t.reasons)}")
        for t in load_cases
        if t.reasons
    ]


def train_load_cases(rp) -> list[TrainLoadCases]:
    """Per train: its load cases and why they are a demonstration (:mod:`settlecheck.config.load_cases`); a smooth
    track (no irregularity) is a demonstration too."""
    smooth = rp.spectrum is None and rp.project.track.irregularity.profile_csv is None
    out = []
    for t in rp.trains:
        speeds = t.spec.speed_list
        why = demonstration_reasons(t.spec.cars, speeds, t.operating or speeds, t.check_speed, t.resonances)
        if smooth:
            why.append("smooth track (no track irregularity)")
        out.append(
            TrainLoadCases(
                t.spec.name, t.spec.cars, t.operating or speeds, speeds, t.check_speed, t.resonances, tuple(why)
            )
        )
    return out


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
            if a.kind != "static" or not a.rule.applies_to(1.0, rp.project.track.track_type):
                continue
            d_crit = static_rule_critical(a, girders, gap, shape, twist)
            row = StaticCheck(name, a.id, a.rule.title, a.limit_si, a.rule.unit, d_crit)
            if design is not None:
                value = static_rule_value(a, girders, gap, shape, design, twist)
                o = outcome(a, value, f"line {name}")
                row = StaticCheck(
                    name, a.id, a.rule.title, a.limit_si, a.rule.unit, d_crit, value, o.status, o.utilisation
                )
            out.append(row)
    return out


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


def _first_failing(values: dict[str, float], criteria) -> str | None:
    """Id of the first criterion (in rule order) whose value [SI] fails its limit, None if all pass."""
    for c in criteria:
        if c.companion_of is None and c.id in values and not c.passes(values[c.id]):
            return c.id
    return None


def speed_check(rp, train: str, speed: float, line: str, settlement: float, criteria) -> str | None:
    """Full runs of every realization at one speed [m/s] and settlement [m]: the first failing rule or None."""
    ctx = sweep.context_for(rp)
    lc = ctx.lines[line]
    zone = evaluation_zone(lc)
    active = [c for c in criteria if c.companion_of is None and c.applies(speed, rp.project.track.track_type)]
    worst: dict[str, float] = {}
    for real in sweep.realizations(rp):
        res = run_case(ctx, Case(train, speed, line, settlement, real))
        for c in active:
            worst[c.id] = max(worst.get(c.id, -math.inf), c.value(res, zone))
    return _first_failing(worst, active)


def _speed_task(rp, train, speed, line, settlement, criteria) -> dict:
    """:func:`speed_check` in the JSON form the cache stores."""
    return {"failing": speed_check(rp, train, speed, line, settlement, criteria)}


def _admissible_speeds(base: _Sweep, cache, jobs, scheduler, progress) -> list[AdmissibleSpeedRow]:
    """Admissible speed of every train on every line at the design settlement (base data).

    The study's speed grid gives the bracket; bisection on speed with full runs of every realization
    refines it to 5 km/h (:func:`settlecheck.analysis.admissible.admissible_speed`).
    """
    rp = base.rp
    design = rp.project.project.design_settlement
    if design is None:
        return []
    out = []
    for t in rp.trains:
        for ln in rp.lines:
            line = ln.spec.name
            crit = base.crit[line]
            grid = []
            for g in base.groups:
                if g.train == t.spec.name and g.line == line:
                    worst = {rid: max(b.design[rid] for b in g.realizations) for rid in g.realizations[0].design}
                    grid.append((g.speed, _first_failing(worst, crit)))

            def evaluate(v, train=t.spec.name, line=line, crit=crit):
                key = task_key(
                    {"kind": "speed-check", "project": rp.input_sha256, "train": train, "line": line, "speed": v}
                    | {"settlement": design, "criteria": [[c.id, c.limit_si] for c in crit]}
                )
                task = Task(
                    key, f"speed check {train} {speed_label(v)} {line}", _speed_task, (rp, train, v, line, design, crit)
                )
                return run_tasks([task], cache, jobs, scheduler, progress, stats={})[key]["failing"]

            a = admissible_speed(grid, evaluate)
            out.append(
                AdmissibleSpeedRow(
                    t.spec.name, line, design, a.status, a.speed, a.first_failing, a.governing_rule, a.evaluations
                )
            )
    return out


def governing_time_history(study: StudyResult, train: str) -> tuple[Case | None, SimulationResult | None]:
    """Full run of the governing case of ``train`` at its critical settlement ((None, None) if not reached).

    The case is the critical row's own description (speed [m/s], d* [m], realization), not a value rebuilt
    from the display units.
    """
    row = study.governing_of(train)
    if row is None:
        return None, None
    return row.case, run_case(study.context, row.case)


def identical_inputs(groups: list[GroupResult], keys: list[str]) -> tuple[tuple[str, ...], ...]:
    """Sets of two or more trains whose groups have identical physical inputs at every (speed, line) they
    share (same task keys: one simulated result serves them all), in fleet order."""
    per_train: dict[str, set[str]] = {}
    for g, key in zip(groups, keys):
        per_train.setdefault(g.train, set()).add(key)
    classes: dict[frozenset, list[str]] = {}
    for train, ks in per_train.items():
        classes.setdefault(frozenset(ks), []).append(train)
    return tuple(tuple(ts) for ts in classes.values() if len(ts) > 1)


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


def refinement_checks(study: StudyResult, base_result: SimulationResult | None = None) -> tuple[RefinementRow, ...]:
    """Time-step halving and element refinement of the governing case: the governing index at d* with the
    project's numerics, with ``dt / 2`` and with twice the rail elements per fastener bay (two extra runs,
    read from the study's result cache when there).

    Parameters
    ----------
    study : StudyResult
        A finished study (its context and criteria).
    base_result : SimulationResult, optional
        A full run of the governing case with the project's numerics, when already made (saves a run).

    Returns
    -------
    tuple of RefinementRow
        Empty unless the governing case is reached.
    """
    gov = study.governing
    if gov.status != REACHED or gov.case is None or gov.case.line not in study.criteria:
        return ()
    ctx = study.context
    rp = ctx.rp
    a = rp.project.analysis
    crit = next(c for c in study.criteria[gov.case.line] if c.id == gov.rule_id)
    zone = evaluation_zone(ctx.lines[gov.case.line])
    unit = crit.active.rule.unit
    cache = ResultCache(study.cache_dir, owner=rp.file)

    def value(dt: float, epb: int, res: SimulationResult | None = None) -> float:
        c = gov.case
        key = task_key(
            {"kind": "refinement", "project": rp.input_sha256, "rule": crit.id, "limit": crit.limit_si}
            | {"case": [c.train, c.speed, c.line, c.settlement, c.realization], "dt": dt, "elements_per_bay": epb}
        )
        hit = cache.get(key) if res is None else None
        if hit is not None:
            return float(hit["value_si"])
        if res is None:
            refined = replace(rp, project=replace(rp.project, analysis=replace(a, dt=dt, elements_per_bay=epb)))
            res = run_case(replace(ctx, rp=refined), c)
        v = crit.value(res, zone)
        cache.put(key, {"value_si": v})
        return v

    v0 = value(a.dt, a.elements_per_bay, base_result)
    rows = [RefinementRow("project settings", a.dt, a.elements_per_bay, v0, unit, 0.0)]
    for label, dt, epb in (
        ("time step halved", a.dt / 2, a.elements_per_bay),
        ("elements per bay doubled", a.dt, 2 * a.elements_per_bay),
    ):
        v = value(dt, epb)
        rows.append(RefinementRow(label, dt, epb, v, unit, (v - v0) / v0 if v0 else math.inf))
    return tuple(rows)
