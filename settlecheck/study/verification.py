"""Verification of the superposition: the full runs at d* of the governing (or every reached) case and the
secant d* that replaces a superposed one when they disagree.
"""

from __future__ import annotations

from settlecheck.analysis import sweep
from settlecheck.analysis.cache import task_key
from settlecheck.analysis.execution import Task, run_tasks
from settlecheck.analysis.results import CriticalSettlement, GroupResult, Verification
from settlecheck.analysis.threshold import REACHED
from settlecheck.results import (
    CriticalRow,
    speed_label,
)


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


def verify_reached(rp, groups, crit, cache, jobs, scheduler, progress, stats) -> list[Verification]:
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


def apply_fallbacks(groups: list[GroupResult], keys: list[str], verification) -> list[GroupResult]:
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
