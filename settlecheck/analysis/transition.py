"""The transition study: full runs across the track-section boundaries (the stiffness steps at the abutments)
with the study's irregularity, over a range of settlement levels, against a baseline without the step, and the
bracketed search of the critical embankment settlement (docs/embankment.md).

A *level* is the embankment amplitude e [m] when the project has an ``[track.embankment]`` (the pier pattern
then at the design settlement), otherwise the settlement d of the line's pier pattern [m]. The rail's static
deformation is the superposition of the pier pattern's (mapped as the study maps it) and the embankment bed's
(:func:`settlecheck.excitation.mapping.rail_on_base`), both with the static stiffness of every rail seat's stack
(:func:`unit_deformations`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.analysis.cases import evaluation_zone, numerics_of, structure_of, track_of
from settlecheck.analysis.context import PROFILE_DX, LineContext, StudyContext
from settlecheck.analysis.simulate import SimulationResult, run_lanes
from settlecheck.config.sections import series_stiffness_at, stack_index, stacks_of
from settlecheck.excitation import embankment, mapping
from settlecheck.model.coupled import support_stacks
from settlecheck.units import KMH, KN, MM, MN_PER_M, to_kmh, to_kn, to_mm, to_mn_per_m

WINDOW = 10.0
"""Half width [m] of the stretch around a boundary over which the extremes are taken (the stretch of the
stiffness-step convergence test)."""
LEVELS = 3
"""Settlement levels of the boundary table: evenly spaced over the range, both ends included [-]."""
CRITICAL_RESOLUTION = 0.25e-3
"""Bracket width at which the bisection of the critical embankment settlement stops [m]."""


def metres(mm: float | None) -> float | None:
    """A value in mm as metres [m] (None stays None)."""
    return None if mm is None else mm * MM


@dataclass(frozen=True)
class Boundary:
    """A boundary between two track sections, midway between the last rail seat of one and the first of the next.

    Attributes
    ----------
    x : float
        Chainage [m].
    from_stack, to_stack : str
        Stack ids before and after it (in the running direction, increasing x).
    from_stiffness, to_stiffness : float
        Static series stiffness of the two stacks per rail seat [N/m].
    """

    x: float
    from_stack: str
    to_stack: str
    from_stiffness: float
    to_stiffness: float


def line_boundaries(lc: LineContext) -> list[Boundary]:
    """The section boundaries of a line on its fastener grid (empty without sections)."""
    secs = lc.rp.project.track.sections
    if not secs:
        return []
    fx = lc.fastener_grid[0]
    idx = stack_index(secs, lc.geom, fx)
    stacks = stacks_of(lc.rp)
    out = []
    for j in np.nonzero(np.diff(idx))[0]:
        a, b = stacks[idx[j]], stacks[idx[j + 1]]
        out.append(Boundary(0.5 * (fx[j] + fx[j + 1]), a.id, b.id, a.series_stiffness, b.series_stiffness))
    return out


def seat_stiffness(lc: LineContext, uniform_stack: str | None = None) -> np.ndarray:
    """Static stiffness of every rail seat of the line's fastener grid [N/m]; with ``uniform_stack`` (an id) that
    stack's everywhere (the baseline without the step)."""
    stacks = stacks_of(lc.rp)
    fx = lc.fastener_grid[0]
    if uniform_stack is not None:
        k = next(st.series_stiffness for st in stacks if st.id == uniform_stack)
        return np.full(fx.shape, k)
    idx = stack_index(lc.rp.project.track.sections, lc.geom, fx)
    return np.array([st.series_stiffness for st in stacks])[idx]


def bed_of(lc: LineContext) -> embankment.BedShape | None:
    """The embankment bed shape of the project on this line (None without ``[track.embankment]``)."""
    spec = lc.rp.project.track.embankment
    if spec is None:
        return None
    key = ("bed",)
    if key not in lc._cache:
        lc._cache[key] = embankment.bed_shape(spec, lc.rp.base_dir, lc.geom.end)
    return lc._cache[key]


def unit_deformations(lc: LineContext, uniform_stack: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Static rail deformation on the profile grid per unit pier pattern and per unit embankment amplitude [m/m].

    The pier pattern is mapped as the study maps it (:attr:`LineContext.unit_rail_deformation`: the same rail
    domain on rigid ground), the embankment bed on a rail over the whole fastener grid pinned at the bed's
    settlement at its ends (:func:`settlecheck.excitation.mapping.rail_on_base`); ``uniform_stack`` maps both with
    that stack's stiffness at every seat (the baseline).
    """
    key = ("unit", uniform_stack)
    if key in lc._cache:
        return lc._cache[key]
    fx = lc.fastener_grid[0]
    k_seats = seat_stiffness(lc, uniform_stack)
    ei = lc.rp.rail.bending_stiffness
    dom = mapping.seat_domain(fx)
    # the pier pattern as the study maps it (its rail domain on rigid ground); the baseline with one stack's
    # stiffness at every seat of that domain
    sdom = lc.rail_domain
    k_study = series_stiffness_at(lc.rp, lc.geom, sdom.x_fasteners)
    if uniform_stack is not None:
        k_study = np.full(sdom.x_fasteners.shape, k_seats[0])
    pier = mapping.rail_deformation_closed_form(sdom, lc.geom, lc.settlement_shape, k_study, ei, lc.profile_x)
    bed = bed_of(lc)
    if bed is None:
        emb = np.zeros_like(pier)
    else:
        z_bed = embankment.bed_settlement(bed, fx, lc.geom.end)
        ends = tuple(embankment.bed_settlement(bed, np.array([dom.x_left, dom.x_right]), lc.geom.end))
        emb = mapping.rail_on_base(dom, z_bed, ends, k_seats, ei, lc.profile_x)
    lc._cache[key] = (pier, emb)
    return pier, emb


def level_range(lc: LineContext) -> tuple[float, float]:
    """[min, max] of the levels [m]: the embankment's ``settlement_range_mm``, else the line's."""
    spec = lc.rp.project.track.embankment
    r = spec.settlement_range if spec is not None else lc.line.spec.settlement_range
    return float(r[0]), float(r[-1])


def level_state(lc: LineContext, level: float) -> tuple[float, float]:
    """(d, e) [m] of a level: the embankment amplitude with the pier at the design settlement, or the pier
    settlement without an embankment."""
    d = lc.rp.project.project.design_settlement or 0.0
    if lc.rp.project.track.embankment is not None:
        return d, level
    return level, 0.0


def run_levels(
    ctx: StudyContext,
    train: str,
    speed: float,
    line: str,
    states: list[tuple[float, float]],
    realizations: list,
    uniform_stack: str | None = None,
) -> list[list[SimulationResult]]:
    """Full runs at every (d, e) state [m] for every realization, as lanes of one kernel call: result[i][j] is
    state i, realization j. ``uniform_stack`` runs the baseline (that stack at every rail seat)."""
    lc = ctx.lines[line]
    veh = ctx.vehicles[train]
    pier, emb = unit_deformations(lc, uniform_stack)
    idx = stack_index(ctx.rp.project.track.sections, lc.geom, lc.fastener_grid[0])
    stacks = stacks_of(ctx.rp)
    if uniform_stack is not None:
        idx = np.full_like(idx, next(i for i, st in enumerate(stacks) if st.id == uniform_stack))
    profiles, labels = [], []
    for d, e in states:
        for r in realizations:
            z = lc.defect_profile + d * pier + e * emb
            sample = lc.irregularity(r) if r is not None else None
            profiles.append(z if sample is None else z + sample.z)
            labels.append(
                f"transition: train {train}, {to_kmh(speed):.0f} km/h, line {line}, pier {to_mm(d):.3g} mm, "
                f"embankment {to_mm(e):.3g} mm, "
                + ("smooth" if r is None else f"realization {r}")
                + ("" if uniform_stack is None else f", baseline {uniform_stack} everywhere")
            )
    x0 = lc.run_start
    duration = (lc.record_zone[1] + veh.length - x0) / speed
    res = run_lanes(
        veh,
        track_of(ctx),
        structure_of(lc),
        lc.profile_x[0],
        PROFILE_DX,
        profiles,
        speed,
        x0,
        duration,
        numerics_of(ctx),
        labels,
        support_stacks(stacks, idx),
    )
    n = len(realizations)
    return [res[i * n : (i + 1) * n] for i in range(len(states))]


@dataclass(frozen=True)
class Extremes:
    """Extremes of the first car at one boundary over a set of runs (the worst over the realizations).

    Attributes
    ----------
    max_force, min_force : float
        Largest and smallest wheel-rail force of the first car's wheels within the stretch [N].
    factor : float
        max_force / P0 [-].
    unloading : float
        (P0 - min_force) / P0 [-].
    carbody_acc : float
        Peak |a| of the first car's floor over a bogie while that bogie's centre is within the stretch [m/s^2].
    rail_deflection : float or None
        Largest rail displacement under the leading wheel within the stretch [m] (down positive; the static
        deformation of the settlement is in the excitation, not in this value); None when the leading wheel is
        not recorded there.
    """

    max_force: float
    min_force: float
    factor: float
    unloading: float
    carbody_acc: float
    rail_deflection: float | None

    def to_json(self) -> dict:
        """Display form (kN, m/s^2, mm)."""
        return {
            "max_force_kN": to_kn(self.max_force),
            "min_force_kN": to_kn(self.min_force),
            "dynamic_factor": self.factor,
            "unloading_rate": self.unloading,
            "carbody_acceleration_m_s2": self.carbody_acc,
            "rail_deflection_mm": None if self.rail_deflection is None else to_mm(self.rail_deflection),
        }

    @classmethod
    def from_json(cls, d: dict) -> Extremes:
        """Inverse of :meth:`to_json` (SI)."""
        return cls(
            d["max_force_kN"] * KN,
            d["min_force_kN"] * KN,
            d["dynamic_factor"],
            d["unloading_rate"],
            d["carbody_acceleration_m_s2"],
            metres(d["rail_deflection_mm"]),
        )


def stretch_extremes(results: list[SimulationResult], a: float, b: float) -> Extremes | None:
    """:class:`Extremes` of the first car over the stretch a <= x <= b [m] (None if no run passes it)."""
    hi, lo, acc, defl, p0 = -np.inf, np.inf, 0.0, -np.inf, None
    for res in results:
        per_car = res.wheel_force.shape[1] // res.carbody_acc.shape[1]
        xw = res.wheel_x()[:, :per_car]
        p = res.wheel_force[:, :per_car]
        sel = (xw >= a) & (xw <= b)
        if not sel.any():
            continue
        p0 = float(res.static_load[0])
        hi, lo = max(hi, float(p[sel].max())), min(lo, float(p[sel].min()))
        for k, (w0, w1) in enumerate(((0, 1), (per_car - 2, per_car - 1)), start=1):  # front, rear bogie
            xb = 0.5 * (xw[:, w0] + xw[:, w1])
            m = (xb >= a) & (xb <= b)
            if m.any():
                acc = max(acc, float(np.abs(res.carbody_acc[m, 0, k]).max()))
        m = (res.x_lead >= a) & (res.x_lead <= b)
        if m.any():
            defl = max(defl, float(res.rail_disp[m].max()))
    if p0 is None:
        return None
    return Extremes(hi, lo, hi / p0, (p0 - lo) / p0, acc, defl if np.isfinite(defl) else None)


def boundary_extremes(results: list[SimulationResult], xb: float) -> tuple[Extremes | None, Extremes | None]:
    """(at, before): the :class:`Extremes` within :data:`WINDOW` of a boundary at ``xb`` [m], and over
    WINDOW .. 2 WINDOW before it (the plain section the train comes from)."""
    return stretch_extremes(results, xb - WINDOW, xb + WINDOW), stretch_extremes(results, xb - 2 * WINDOW, xb - WINDOW)


@dataclass(frozen=True)
class BoundaryRow:
    """The extremes at one boundary at one level: with the stiffness step, and on the baseline (the stack the
    train comes from at every rail seat, the same excitation mapped on it).

    Attributes
    ----------
    boundary : Boundary
    pier, embankment : float
        Pier-pattern settlement d and embankment amplitude e of the level [m].
    at, before, baseline : Extremes or None
        Within :data:`WINDOW` of the boundary; over WINDOW .. 2 WINDOW before it; the baseline within WINDOW.
    """

    boundary: Boundary
    pier: float
    embankment: float
    at: Extremes | None
    before: Extremes | None
    baseline: Extremes | None

    def to_json(self) -> dict:
        """Display form (results.json ``transition.lines[].boundaries``)."""
        b = self.boundary
        return {
            "x_m": b.x,
            "from_stack": b.from_stack,
            "to_stack": b.to_stack,
            "from_stiffness_MN_per_m": to_mn_per_m(b.from_stiffness),
            "to_stiffness_MN_per_m": to_mn_per_m(b.to_stiffness),
            "stiffness_ratio": b.to_stiffness / b.from_stiffness,
            "pier_settlement_mm": to_mm(self.pier),
            "embankment_settlement_mm": to_mm(self.embankment),
            **{k: None if v is None else v.to_json() for k, v in self.extremes().items()},
        }

    def extremes(self) -> dict:
        """``{"at": ..., "before": ..., "baseline": ...}``."""
        return {"at": self.at, "before": self.before, "baseline": self.baseline}

    @classmethod
    def from_json(cls, d: dict) -> BoundaryRow:
        """Inverse of :meth:`to_json` (SI)."""
        b = Boundary(
            d["x_m"],
            d["from_stack"],
            d["to_stack"],
            d["from_stiffness_MN_per_m"] * MN_PER_M,
            d["to_stiffness_MN_per_m"] * MN_PER_M,
        )
        ex = {k: None if d[k] is None else Extremes.from_json(d[k]) for k in ("at", "before", "baseline")}
        return cls(b, metres(d["pier_settlement_mm"]), metres(d["embankment_settlement_mm"]), **ex)


def design_level(lc: LineContext) -> float:
    """The level of the design state [m]: the embankment's design amplitude, else the design settlement (0
    without one)."""
    bed = bed_of(lc)
    return bed.design if bed is not None else (lc.rp.project.project.design_settlement or 0.0)


def levels_of(lc: LineContext) -> list[float]:
    """The :data:`LEVELS` levels of the boundary table over :func:`level_range` [m], with the design level
    (:func:`design_level`) added when it lies inside the range."""
    lo, hi = level_range(lc)
    out = set(np.linspace(lo, hi, LEVELS).tolist())
    if lo <= design_level(lc) <= hi:
        out.add(design_level(lc))
    return sorted(out)


def boundary_table(ctx: StudyContext, train: str, speed: float, line: str, realizations: list):
    """Runs with the step and on the baselines at every level; returns (rows, results with the step per level).

    Returns
    -------
    rows : list of BoundaryRow
        One per (level, boundary), levels ascending.
    step_runs : list of list of SimulationResult
        The runs with the step, per level and realization (for the critical search on the same grid).
    """
    lc = ctx.lines[line]
    levels = levels_of(lc)
    states = [level_state(lc, v) for v in levels]
    bounds = line_boundaries(lc)
    step = run_levels(ctx, train, speed, line, states, realizations)
    base = {
        s: run_levels(ctx, train, speed, line, states, realizations, uniform_stack=s)
        for s in dict.fromkeys(b.from_stack for b in bounds)
    }
    rows = []
    for i, (d, e) in enumerate(states):
        for b in bounds:
            at, before = boundary_extremes(step[i], b.x)
            ref = stretch_extremes(base[b.from_stack][i], b.x - WINDOW, b.x + WINDOW)
            rows.append(BoundaryRow(b, d, e, at, before, ref))
    return rows, step


REACHED, NOT_REACHED, FAILS_AT_MIN = "reached", "not-reached", "fails-at-range-min"
"""Outcomes of the critical search: a rule reaches its limit inside the range; none does up to its max; one fails
already at its min."""


@dataclass(frozen=True)
class DynamicCritical:
    """The largest embankment amplitude at which every dynamic rule passes, by bisection of full runs.

    Attributes
    ----------
    status : str
        :data:`REACHED`, :data:`NOT_REACHED` or :data:`FAILS_AT_MIN`.
    passing, failing : float or None
        The bracket [m]: the largest amplitude found passing and the smallest found failing (width at most
        :data:`CRITICAL_RESOLUTION` when reached).
    rule_id : str or None
        The first rule (in rule order) failing at ``failing``.
    runs : int
        Full-run evaluations (each over every realization) [-].
    """

    status: str
    passing: float | None
    failing: float | None
    rule_id: str | None
    runs: int

    def to_json(self) -> dict:
        """Display form."""
        return {
            "status": self.status,
            "passing_mm": None if self.passing is None else to_mm(self.passing),
            "failing_mm": None if self.failing is None else to_mm(self.failing),
            "rule_id": self.rule_id,
            "runs": self.runs,
        }

    @classmethod
    def from_json(cls, d: dict) -> DynamicCritical:
        """Inverse of :meth:`to_json` (SI)."""
        return cls(d["status"], metres(d["passing_mm"]), metres(d["failing_mm"]), d["rule_id"], d["runs"])


def first_failing(results: list[SimulationResult], criteria, zone) -> str | None:
    """Id of the first criterion (in rule order) whose worst value over ``results`` fails its limit; None if all
    pass. ``criteria`` are :class:`settlecheck.rules.criteria.Criterion`-like (``id``, ``value``, ``passes``)."""
    for c in criteria:
        if not c.passes(max(c.value(res, zone) for res in results)):
            return c.id
    return None


def first_failure(results: list[SimulationResult], criteria, zone) -> tuple[str, float, float] | None:
    """(id, worst value [SI], limit [SI]) of the first criterion (in rule order) failing over ``results``; None if
    all pass (:func:`first_failing` with the numbers a checker needs)."""
    for c in criteria:
        v = max(c.value(res, zone) for res in results)
        if not c.passes(v):
            return c.id, float(v), float(c.limit_si)
    return None


def dynamic_critical(ctx, train, speed, line, criteria, levels, level_runs, realizations) -> DynamicCritical:
    """Bracket on the table's levels (their runs ``level_runs``), then bisect with full runs of every realization
    to :data:`CRITICAL_RESOLUTION`. The dynamic indices are taken as monotone in the amplitude between the
    bracket's ends (one pass-to-fail change, as the pier's bisection of the admissible speed assumes)."""
    lc = ctx.lines[line]
    zone = evaluation_zone(lc)
    fails = [first_failing(runs, criteria, zone) for runs in level_runs]
    if fails[0] is not None:
        return DynamicCritical(FAILS_AT_MIN, None, levels[0], fails[0], 0)
    k = next((i for i, f in enumerate(fails) if f is not None), None)
    if k is None:
        return DynamicCritical(NOT_REACHED, levels[-1], None, None, 0)
    lo, hi, rule, runs = levels[k - 1], levels[k], fails[k], 0
    while hi - lo > CRITICAL_RESOLUTION:
        mid = 0.5 * (lo + hi)
        res = run_levels(ctx, train, speed, line, [level_state(lc, mid)], realizations)[0]
        runs += 1
        f = first_failing(res, criteria, zone)
        if f is None:
            lo = mid
        else:
            hi, rule = mid, f
    return DynamicCritical(REACHED, lo, hi, rule, runs)


@dataclass(frozen=True)
class WheelTrace:
    """Wheel-rail forces of the first car along the line in one run (the report's figure).

    Attributes
    ----------
    x : tuple of ndarray
        Position of each wheel of the first car per output sample [m].
    force : tuple of ndarray
        Its force [N].
    p0 : float
        Static wheel load [N].
    label : str
        The run.
    """

    x: tuple
    force: tuple
    p0: float
    label: str

    @classmethod
    def of(cls, res: SimulationResult) -> WheelTrace:
        """The trace of a run's first car."""
        per_car = res.wheel_force.shape[1] // res.carbody_acc.shape[1]
        xw = res.wheel_x()
        return cls(
            tuple(xw[:, w] for w in range(per_car)),
            tuple(res.wheel_force[:, w] for w in range(per_car)),
            float(res.static_load[0]),
            res.label,
        )

    def to_json(self) -> dict:
        """Cache form [m, N] (not in results.json)."""
        return {"x": [a.tolist() for a in self.x], "force": [a.tolist() for a in self.force]} | {
            "p0": self.p0,
            "label": self.label,
        }

    @classmethod
    def from_json(cls, d: dict) -> WheelTrace:
        """Inverse of :meth:`to_json`."""
        return cls(tuple(np.array(a) for a in d["x"]), tuple(np.array(a) for a in d["force"]), d["p0"], d["label"])


@dataclass(frozen=True)
class LineTransition:
    """The transition study of one (train at one speed, line).

    Attributes
    ----------
    train, line : str
    speed : float
        [m/s].
    zone : (float, float)
        Evaluation zone [m].
    supports_x : tuple of float
        Support positions [m].
    rows : tuple of BoundaryRow
        The boundary table, levels ascending.
    trace : WheelTrace
        The run with the step at the design level, first realization.
    critical : DynamicCritical or None
        The dynamic critical embankment amplitude (None without an embankment).
    design_failing : str or None
        The first dynamic rule failing at the design level (None: all pass).
    design_failing_value, design_failing_limit : float or None
        Its worst value over the realizations and its limit at the design level [SI of the index].
    """

    train: str
    speed: float
    line: str
    zone: tuple
    supports_x: tuple
    rows: tuple
    trace: WheelTrace
    critical: DynamicCritical | None
    design_failing: str | None = None
    design_failing_value: float | None = None
    design_failing_limit: float | None = None

    def to_json(self, with_trace: bool = True) -> dict:
        """Display form; the trace only in the cache (``with_trace``)."""
        out = {
            "train": self.train,
            "speed_kmh": round(to_kmh(self.speed), 6),
            "girder": self.line,
            "zone_m": list(self.zone),
            "supports_x_m": list(self.supports_x),
            "boundaries": [r.to_json() for r in self.rows],
            "dynamic_critical": None if self.critical is None else self.critical.to_json(),
            "design_failing_rule": self.design_failing,
            "design_failing_value_si": self.design_failing_value,
            "design_failing_limit_si": self.design_failing_limit,
        }
        return out | ({"trace": self.trace.to_json()} if with_trace else {})

    @classmethod
    def from_json(cls, d: dict) -> LineTransition:
        """Inverse of :meth:`to_json` (with the trace)."""
        crit = d["dynamic_critical"]
        return cls(
            d["train"],
            d["speed_kmh"] * KMH,
            d["girder"],
            tuple(d["zone_m"]),
            tuple(d["supports_x_m"]),
            tuple(BoundaryRow.from_json(r) for r in d["boundaries"]),
            WheelTrace.from_json(d["trace"]),
            None if crit is None else DynamicCritical.from_json(crit),
            d["design_failing_rule"],
            d.get("design_failing_value_si"),
            d.get("design_failing_limit_si"),
        )


def line_transition(ctx: StudyContext, train: str, speed: float, line: str, criteria, realizations) -> LineTransition:
    """The boundary table, the design-level trace and (with an embankment) the dynamic critical embankment
    amplitude of one (train, speed [m/s], line); ``criteria`` the dynamic criteria that apply at the speed."""
    lc = ctx.lines[line]
    rows, step = boundary_table(ctx, train, speed, line, realizations)
    levels = levels_of(lc)
    if design_level(lc) in levels:
        design_runs = step[levels.index(design_level(lc))]
    else:
        design_runs = run_levels(ctx, train, speed, line, [level_state(lc, design_level(lc))], realizations)[0]
    crit = None
    if bed_of(lc) is not None:
        crit = dynamic_critical(ctx, train, speed, line, criteria, levels, step, realizations)
    return LineTransition(
        train,
        speed,
        line,
        evaluation_zone(lc),
        tuple(lc.geom.support_x.tolist()),
        tuple(rows),
        WheelTrace.of(design_runs[0]),
        crit,
        *(first_failure(design_runs, criteria, evaluation_zone(lc)) or (None, None, None)),
    )


def expected_runs(ctx: StudyContext, realizations: int) -> int:
    """Full runs the transition study makes at most (for the study-size estimate) [-]: per (train, line) with
    boundaries or an embankment, every level on the step and on each baseline, and the bisection steps."""
    rp = ctx.rp
    if not rp.project.track.sections or rp.project.analysis.model != "vertical":
        return 0
    runs = 0
    for lc in ctx.lines.values():
        bounds = line_boundaries(lc)
        if not bounds and bed_of(lc) is None:
            continue
        per_level = 1 + len({b.from_stack for b in bounds})
        lo, hi = level_range(lc)
        bisection = int(np.ceil(np.log2(max(hi - lo, CRITICAL_RESOLUTION) / CRITICAL_RESOLUTION)))
        runs += (len(levels_of(lc)) * per_level + (bisection if bed_of(lc) is not None else 0)) * realizations
    return runs * len(rp.trains)
