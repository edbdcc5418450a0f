"""Time-step halving and element refinement of the governing case (the report's numerical check)."""

from __future__ import annotations

import math
from dataclasses import replace

from settlecheck.analysis.cache import ResultCache, task_key
from settlecheck.analysis.cases import evaluation_zone, run_case
from settlecheck.analysis.simulate import SimulationResult
from settlecheck.analysis.threshold import REACHED
from settlecheck.results import (
    RefinementRow,
    StudyResult,
)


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
