"""Full runs of the governing cases (the time histories written beside results.json and shown in the report),
read from the study's result cache when there.

A cached run is stored in its JSON cache entry with every array as its raw bytes (base64, with dtype and shape),
so it reads back bit for bit: the governing run of a cached study is not simulated again.
"""

from __future__ import annotations

import base64
import dataclasses
from dataclasses import dataclass

import numpy as np

from settlecheck.analysis.cache import ResultCache, task_key
from settlecheck.analysis.cases import Case, run_case
from settlecheck.analysis.simulate import SimulationResult
from settlecheck.analysis.spatial_simulate import SpatialResult
from settlecheck.results import StudyResult

RESULT_TYPES = {cls.__name__: cls for cls in (SimulationResult, SpatialResult)}
"""The run types a cache entry may hold, by name."""


@dataclass(frozen=True)
class GoverningRun:
    """The full run of one train's governing case at its critical settlement.

    Attributes
    ----------
    train : str
        Train label.
    case : Case
        Train, speed [m/s], line, d* [m], realization.
    result : SimulationResult
        Its time histories (SI).
    """

    train: str
    case: Case
    result: SimulationResult


def governing_time_history(study: StudyResult, train: str) -> tuple[Case | None, SimulationResult | None]:
    """Full run of the governing case of ``train`` at its critical settlement ((None, None) if not reached).

    The case is the critical row's own description (speed [m/s], d* [m], realization), not a value rebuilt
    from the display units.
    """
    row = study.governing_of(train)
    if row is None:
        return None, None
    return row.case, run_case(study.context, row.case)


def governing_runs(study: StudyResult) -> tuple[GoverningRun, ...]:
    """The governing run of every train whose governing case is reached, in fleet order, from the study's result
    cache when there (else simulated and stored)."""
    cache = ResultCache(study.cache_dir, owner=study.context.rp.file)
    out = []
    for t in study.context.rp.trains:
        row = study.governing_of(t.spec.name)
        if row is None:
            continue
        key = task_key(run_key(study, row.case))
        hit = cache.get(key)
        if hit is not None:
            res = result_from_json(hit)
        else:
            res = run_case(study.context, row.case)
            cache.put(key, result_to_json(res))
        out.append(GoverningRun(t.spec.name, row.case, res))
    return tuple(out)


def run_key(study: StudyResult, case: Case) -> dict:
    """Cache-key inputs of the full run of ``case`` with the study's numerics."""
    rp = study.context.rp
    a = rp.project.analysis
    return {
        "kind": "governing-run",
        "project": rp.input_sha256,
        "model": a.model,
        "case": [case.train, case.speed, case.line, case.settlement, case.realization],
        "dt": a.dt,
        "elements_per_bay": a.elements_per_bay,
    }


def result_to_json(res: SimulationResult) -> dict:
    """A run as JSON: its type and every field (arrays as ``{dtype, shape, base64}`` of their C-order bytes)."""
    fields = {}
    for f in dataclasses.fields(res):
        v = getattr(res, f.name)
        if isinstance(v, np.ndarray):
            v = {"dtype": v.dtype.str, "shape": list(v.shape), "base64": base64.b64encode(v.tobytes()).decode("ascii")}
        fields[f.name] = v
    return {"type": type(res).__name__, "fields": fields}


def result_from_json(data: dict) -> SimulationResult:
    """The run of :func:`result_to_json` (bit for bit)."""
    kwargs = {}
    for name, v in data["fields"].items():
        if isinstance(v, dict) and set(v) == {"dtype", "shape", "base64"}:
            v = np.frombuffer(base64.b64decode(v["base64"]), dtype=v["dtype"]).reshape(v["shape"]).copy()
        kwargs[name] = v
    return RESULT_TYPES[data["type"]](**kwargs)
