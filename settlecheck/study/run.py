"""Running the study: the sweep of every group of the base project and its variants (from the result cache
when there), the verification runs, the admissible speeds, and :func:`run_study`, which assembles them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

from settlecheck.analysis import sweep
from settlecheck.analysis.admissible import admissible_speed
from settlecheck.analysis.cache import ResultCache, task_key
from settlecheck.analysis.cases import Case, evaluation_zone, run_case
from settlecheck.analysis.context import (
    StudyContext,
    build_context,
)
from settlecheck.analysis.deck import deck_points
from settlecheck.analysis.execution import Task, run_tasks
from settlecheck.analysis.provenance import input_files, software_environment
from settlecheck.analysis.results import GroupResult, Verification
from settlecheck.config.variants import affected_trains, apply_variant
from settlecheck.results import (
    AdmissibleSpeedRow,
    ExecutionStats,
    StudyResult,
    speed_label,
    verdict_statement,
    with_transition,
)
from settlecheck.rules.criteria import criteria_for_line
from settlecheck.rules.evaluate import (
    ActiveRule,
    active_rules,
    with_record_need,
)
from settlecheck.rules.registry import RuleRegistry
from settlecheck.rules.transition import transition_study
from settlecheck.study.assemble import assemble, characteristic_rows, governing_case, split_companions
from settlecheck.study.deformation import run_deformation_study
from settlecheck.study.verdict import static_checks
from settlecheck.study.verification import apply_fallbacks, companion_ids, critical_rows, verify_reached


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
        verification = verify_reached(rp, groups, crit, cache, jobs, scheduler, progress, stats)
        groups = apply_fallbacks(groups, keys, verification)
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
        result = replace(result, design_check=replace(result.design_check, passed=False))
    result = replace(result, verdict=with_transition(result.verdict, transition))
    if deformation is not None and not deformation.passed:  # a held deformation above its critical value fails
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
    gov = governing_case(split_companions(rows, companion_ids(s.crit))[0])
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
