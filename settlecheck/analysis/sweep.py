"""Fleet x speed x line sweep: critical settlement of every rule, verification, governing threshold.

A *group* (train, speed, line) is the unit of work and of caching. With ``method = "superposition"`` a
group runs the smooth track at d = 0 and d = d_ref (-> the per-unit-settlement response g) and one run per
irregularity realization at d = 0, then finds every rule's d* on r0 + d g by Brent's method. With
``method = "brute-force"`` it runs the settlement grid with full runs and refines each crossing by a secant
search on full runs. Criteria (the dynamic rules) are passed in, so this module does not depend on the
rules layer.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from settlecheck.analysis import indices as ix
from settlecheck.analysis.cases import Case, evaluation_zone, run_case, run_cases
from settlecheck.analysis.context import StudyContext, build_context
from settlecheck.analysis.results import (
    CriticalSettlement,
    Fallback,
    GridRow,
    GroupResult,
    RealizationResult,
    Verification,
)
from settlecheck.analysis.superposition import Combined, unit_response
from settlecheck.analysis.threshold import FAILS_WITHOUT, NOT_REACHED, REACHED, Critical, first_crossing, secant_on_runs
from settlecheck.config._schema import to_dict
from settlecheck.units import to_kmh

SUPERPOSITION_MIN_FORCE_RATIO = 0.1
"""Superposed signals are trusted where every wheel keeps at least this share of its static load in the evaluation
zone [-]; below it (the Hertz contact far from its linearisation, loss of contact ahead) the value at the design
settlement comes from full runs and grid values are flagged as outside the superposition's validity."""

VERIFY_TOLERANCE = 0.005
"""Relative miss of the full run at d* that triggers the secant fallback (docs/theory.md, "Superposition and
threshold search")."""


@dataclass(frozen=True)
class Group:
    """One (train, speed, line) group."""

    train: str
    speed: float
    line: str

    @property
    def label(self) -> str:
        """Human-readable name."""
        return f"{self.train} {to_kmh(self.speed):.0f} km/h line {self.line}"


def plan(rp) -> list[Group]:
    """All groups of a study: lines x trains x speeds."""
    return [Group(t.spec.name, v, ln.spec.name) for ln in rp.lines for t in rp.trains for v in t.spec.speed_list]


def realizations(rp) -> list[int | None]:
    """Irregularity realizations of the study; [None] for a smooth track."""
    irr = rp.project.track.irregularity
    if rp.spectrum is not None:
        return list(range(irr.realizations))
    if irr.profile_csv is not None:
        return [0]
    return [None]


def settlement_grid(rp, line: str) -> np.ndarray:
    """Plotting / brute-force grid of a line [m]."""
    ln = next(x for x in rp.lines if x.spec.name == line)
    lo, hi = ln.spec.settlement_range
    step = rp.project.analysis.grid_step
    n = int(np.floor((hi - lo) / step + 1e-9))
    grid = lo + step * np.arange(n + 1)
    return grid if np.isclose(grid[-1], hi) else np.append(grid, hi)


def group_inputs(rp, group: Group, criteria, method: str) -> dict:
    """Everything a group's result depends on (for the cache key)."""
    train = next(t for t in rp.trains if t.spec.name == group.train)
    line = next(x for x in rp.lines if x.spec.name == group.line)
    p = rp.project
    stacks = {"stacks": [to_dict(st) for st in rp.stacks]} if rp.stacks else {}  # the section stacks' data
    return (
        stacks
        | {
            "kind": "group",
            "method": method,
            "speed": group.speed,
            "vehicle": vehicle_physics(train.vehicle, train.spec.cars),
            "cars": train.spec.cars,
            "line": to_dict(line.spec),
            "girders": [to_dict(g) for g in line.girders],
            "rail": to_dict(rp.rail),
            "fastener": to_dict(rp.fastener),
            "spectrum": to_dict(rp.spectrum) if rp.spectrum else None,
            "track": to_dict(p.track),
            "analysis": to_dict(p.analysis),
            "design": p.project.design_settlement,
            "criteria": [[c.id, to_dict(c.active.rule), c.limit_si] for c in criteria],
        }
        | _spatial_inputs(rp, train)
        | ({} if line.mode is None else {"deformation_mode": _mode_inputs(line.mode)})
    )


def _mode_inputs(mode) -> dict:
    """The physics of a deformation search's mode (its name and display unit left out: equal modes share runs)."""
    d = dataclasses.asdict(mode)
    return {k: d[k] for k in ("vertical", "lateral", "cross")}


def _spatial_inputs(rp, train) -> dict:
    """The spatial model's own inputs of a train (its spatial data set and model version); none for the vertical
    model, so vertical cache keys are unchanged."""
    if rp.project.analysis.model != "spatial":
        return {}
    from settlecheck import SPATIAL_MODEL_VERSION
    from settlecheck.analysis.context import spatial_vehicle_of

    sp = spatial_vehicle_of(rp, list(rp.trains).index(train))
    return {"spatial_model": SPATIAL_MODEL_VERSION, "spatial_vehicle": to_dict(sp)}


def vehicle_physics(vehicle, n_cars: int) -> list[dict]:
    """The physical data of a train's cars, without names or provenance: trains with identical data (e.g.
    two labels on one proxy set) share their cache entries and are simulated once."""
    return [to_dict(c) for c in vehicle.car_sequence(n_cars)]


class ContextCache:
    """Study contexts built in this process, keyed by the project's input hash and file.

    A worker evaluates many groups of one study; building the context (geometry, modes, profiles) once
    per process instead of once per group is what this cache is for. It holds ``max_size`` contexts.
    """

    def __init__(self, max_size: int = 1):
        self.max_size = max_size
        self._items: dict[str, StudyContext] = {}

    @staticmethod
    def key(rp) -> str:
        """Cache key of a resolved project."""
        return f"{rp.input_sha256}{rp.file}{rp.record_need}"

    def put(self, ctx: StudyContext) -> None:
        """Store an already built context (e.g. the coordinating process's, inherited by forked workers)."""
        key = self.key(ctx.rp)
        if key not in self._items and len(self._items) >= self.max_size:
            self._items.pop(next(iter(self._items)))
        self._items[key] = ctx

    def get(self, rp) -> StudyContext:
        """The context of ``rp``, built on first use."""
        ctx = self._items.get(self.key(rp))
        if ctx is None:
            ctx = build_context(rp)
            self.put(ctx)
        return ctx


WORKER_CONTEXTS = ContextCache()
"""The contexts of this process (each worker process has its own copy)."""


def context_for(rp) -> StudyContext:
    """Study context of ``rp`` from this process's :data:`WORKER_CONTEXTS`."""
    return WORKER_CONTEXTS.get(rp)


def _min_force_ratio(res, zone) -> float:
    """min P / P0 over the unfiltered wheel-force samples in the evaluation zone [-] (inf without samples): one
    minus the largest unloading ratio, whose zone selection a superposed result makes once per base run."""
    return float(1.0 - np.max(ix.unloading_samples(res, zone, keep="max"), initial=-np.inf))


def _grid_row(res, zone, criteria, d, superposed: bool) -> GridRow:
    rules = {c.id: c.value(res, zone) for c in criteria}
    return GridRow(float(d), ix.summary(res, zone), rules, _min_force_ratio(res, zone), superposed)


def _design_values(zone, active, design, real, full, superposed=None):
    """Rule values [SI] at the design settlement, from the superposition where it is valid, else from a full run;
    returns (values, from a full run, longest loss of contact [s])."""
    if superposed is not None and _min_force_ratio(superposed, zone) >= SUPERPOSITION_MIN_FORCE_RATIO:
        return {c.id: c.value(superposed, zone) for c in active}, False, 0.0
    rd = full(design, real)
    return {c.id: c.value(rd, zone) for c in active}, True, ix.contact_loss_duration(rd, zone)


def evaluate_group(rp, group: Group, criteria, method: str) -> GroupResult:
    """Critical settlements of every criterion for one group, all realizations (SI)."""
    ctx = context_for(rp)
    lc = ctx.lines[group.line]
    zone = evaluation_zone(lc)
    a = rp.project.analysis
    line = lc.line.spec
    lo, hi = line.settlement_range
    grid = settlement_grid(rp, group.line)
    track_type = rp.project.track.track_type
    active = [c for c in criteria if c.applies(group.speed, track_type)]
    design = rp.project.project.design_settlement
    blocks = []
    runs = 0

    def full(d, real):
        nonlocal runs
        runs += 1
        return run_case(ctx, Case(group.train, group.speed, group.line, d, real))

    # every run of the group known in advance, in one lane call: {(settlement, realization): result}
    if method == "superposition":
        wanted = [(0.0, None), (a.reference_settlement, None)] + [(0.0, r) for r in realizations(rp) if r is not None]
    else:
        wanted = [(float(d), r) for r in realizations(rp) for d in grid]
    cases = [Case(group.train, group.speed, group.line, d, r) for d, r in wanted]
    pre = dict(zip(wanted, run_cases(ctx, cases)))
    runs += len(cases)

    if method == "superposition":
        s0 = pre[(0.0, None)]
        s1 = pre[(a.reference_settlement, None)]
        g = unit_response(s1, s0, a.reference_settlement, settlement_range=(lo, hi))
        for real in realizations(rp):
            r0 = s0 if real is None else pre[(0.0, real)]
            crit = {}
            for c in active:
                crit[c.id] = CriticalSettlement.of(
                    first_crossing(lambda d, c=c, r0=r0: c.value(Combined(r0, g, d), zone), c.limit_si, lo, hi)
                )
            rows = tuple(_grid_row(Combined(r0, g, d), zone, active, d, True) for d in grid)
            at_design, full_design, loss = None, False, 0.0
            if design is not None:
                at_design, full_design, loss = _design_values(zone, active, design, real, full, Combined(r0, g, design))
            mfr = _min_force_ratio(Combined(r0, g, hi), zone)
            blocks.append(RealizationResult(real, crit, rows, mfr, at_design, full_design, loss))
    else:
        for real in realizations(rp):
            results = [pre[(float(d), real)] for d in grid]
            rows = tuple(_grid_row(r, zone, active, d, False) for r, d in zip(results, grid))
            crit = {}
            for c in active:
                vals = [row.rules[c.id] for row in rows]
                crit[c.id] = CriticalSettlement.of(_grid_crossing(c, vals, grid, zone, full, real))
            at_design, full_design, loss = None, False, 0.0
            if design is not None:
                at_design, full_design, loss = _design_values(zone, active, design, real, full)
            mfr = _min_force_ratio(results[-1], zone)
            blocks.append(RealizationResult(real, crit, rows, mfr, at_design, full_design, loss))
    not_applicable = tuple(c.id for c in criteria if c not in active)
    return GroupResult(group.train, group.speed, group.line, method, not_applicable, tuple(blocks), runs)


def group_task(rp, group: Group, criteria, method: str) -> dict:
    """:func:`evaluate_group` in its JSON form: the function a worker runs and the cache stores."""
    return evaluate_group(rp, group, criteria, method).to_json()


def _grid_crossing(c, vals, grid, zone, full, real) -> Critical:
    """First crossing on the grid, refined by a secant search on full runs."""
    lim = c.limit_si
    if vals[0] > lim:
        return Critical(FAILS_WITHOUT, None, vals[0])
    for k in range(1, len(grid)):
        if vals[k] > lim:
            d_lo, d_hi = grid[k - 1], grid[k]
            d_est = d_lo + (lim - vals[k - 1]) * (d_hi - d_lo) / (vals[k] - vals[k - 1])
            d, v, _ = secant_on_runs(lambda d: c.value(full(d, real), zone), lim, d_est, d_est + 0.02 * (d_hi - d_lo))
            return Critical(REACHED, float(d), float(v))
    return Critical(NOT_REACHED, None, vals[-1])


def characteristic(values: list[CriticalSettlement], statistic: str, k: float = 0.0) -> CriticalSettlement:
    """Characteristic critical settlement over realizations.

    Parameters
    ----------
    values : list of CriticalSettlement
        One per realization.
    statistic : str
        ``min`` (default), ``mean``, or ``mean-k-sigma`` (mean - k s with the sample standard deviation s,
        at least three realizations); the mean forms need every realization reached, else the minimum is used.
    k : float
        Factor of ``mean-k-sigma`` [-].

    Returns
    -------
    CriticalSettlement
        Its settlement [m] is 0 when any realization fails without settlement, None when none reaches
        the limit; its value is NaN (a statistic of d*, not an index value).
    """
    nan = float("nan")
    if any(v.status == FAILS_WITHOUT for v in values):
        return CriticalSettlement(FAILS_WITHOUT, 0.0, nan)
    reached = [v.settlement for v in values if v.status == REACHED]
    if not reached:
        return CriticalSettlement(NOT_REACHED, None, nan)
    if len(reached) == len(values):
        if statistic == "mean":
            return CriticalSettlement(REACHED, float(np.mean(reached)), nan)
        if statistic == "mean-k-sigma" and len(reached) >= 3:
            return CriticalSettlement(REACHED, max(0.0, float(np.mean(reached) - k * np.std(reached, ddof=1))), nan)
    return CriticalSettlement(REACHED, float(min(reached)), nan)


def verification_inputs(rp, train, speed, line, real, d, crit_id) -> dict:
    """Cache key inputs of a verification."""
    return {
        "kind": "verification",
        "speed": speed,
        "train": train,
        "line": line,
        "realization": real,
        "settlement": d,
        "criterion": crit_id,
        "project": rp.input_sha256,
    }


def verify_case(
    rp, train: str, speed: float, line: str, real, d_star: float, criterion, surrogate: float
) -> Verification:
    """Full nonlinear run at d*; secant fallback on full runs when the miss exceeds 0.5 % or contact is lost.

    Parameters
    ----------
    speed : float
        [m/s].
    d_star : float
        Surrogate critical settlement [m].
    surrogate : float
        Surrogate index value at d* [SI].
    """
    ctx = context_for(rp)
    lc = ctx.lines[line]
    zone = evaluation_zone(lc)
    res = run_case(ctx, Case(train, speed, line, d_star, real))
    value = criterion.value(res, zone)
    rel = (value - surrogate) / surrogate if surrogate else float("nan")
    lost = _min_force_ratio(res, zone) <= 0.0
    fallback = None
    if abs(rel) > VERIFY_TOLERANCE or lost:

        def val(d):
            return criterion.value(run_case(ctx, Case(train, speed, line, d, real)), zone)

        d_new, v_new, n = secant_on_runs(val, criterion.limit_si, d_star, d_star * 1.01)
        fallback = Fallback("secant on full runs", d_new, v_new, n)
    return Verification(train, speed, line, real, criterion.id, d_star, surrogate, value, rel, bool(lost), fallback)


def verification_task(rp, train: str, speed: float, line: str, real, d_star: float, criterion, surrogate: float):
    """:func:`verify_case` in its JSON form (the function a worker runs and the cache stores)."""
    return verify_case(rp, train, speed, line, real, d_star, criterion, surrogate).to_json()
