"""The embankment-abutment transition: its static rules on the settled track bed, the boundary table and the
critical embankment settlement (docs/embankment.md).

The static indices are linear in the embankment amplitude e and the pier pattern's settlement d: the differential
settlement = max_i |e u_i - d a| over the bed samples (u the unit bed settlement, a the abutment's unit
settlement), the angular change = max_i |e u'_i - d theta| (u' the bed slope dw/dx, theta the abutment girder's
tilt per unit d). Each is the largest of |e g_i - c_i|, convex in e, so the
largest e at which it stays within a limit L is closed form: min_i (c_i + L) / g_i over g_i > 0 and
(c_i - L) / g_i over g_i < 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.analysis import sweep
from settlecheck.analysis.cache import task_key
from settlecheck.analysis.execution import Task, run_tasks
from settlecheck.analysis.provenance import file_sha256
from settlecheck.analysis.transition import LineTransition, bed_of, line_boundaries, line_transition
from settlecheck.excitation.embankment import BedSamples, bed_samples
from settlecheck.rules.evaluate import ActiveRule, outcome
from settlecheck.units import to_kmh, to_mm


@dataclass(frozen=True)
class Terms:
    """One index as max_i |e g_i - d c_i| over the bed samples of one embankment.

    Attributes
    ----------
    side : str
        ``approach`` or ``exit``.
    g : ndarray
        Per unit embankment amplitude [-] (settlement) or [1/m] (slope).
    c : float
        Per unit pier-pattern settlement at that abutment [-] or [1/m].
    """

    side: str
    g: np.ndarray
    c: float


def abutment_terms(support_x: np.ndarray, shape: np.ndarray, side: str) -> tuple[float, float]:
    """(unit settlement a [-], unit deck tilt theta [1/m]) of the abutment on ``side`` from the pier pattern
    ``shape`` (one value per support at ``support_x`` [m]); theta = dw/dx of the abutment girder, w down."""
    sx, s = np.asarray(support_x, dtype=float), np.asarray(shape, dtype=float)
    if side == "approach":
        return float(s[0]), float((s[1] - s[0]) / (sx[1] - sx[0]))
    return float(s[-1]), float((s[-1] - s[-2]) / (sx[-1] - sx[-2]))


def index_terms(transition: str, samples: list[BedSamples], support_x, shape) -> list[Terms]:
    """The :class:`Terms` of an index for every settling embankment; ``transition`` is its catalogue entry's
    :attr:`~settlecheck.analysis.catalogue.IndexEntry.transition` (``settlement`` or ``angle``)."""
    out = []
    for smp in samples:
        a, theta = abutment_terms(support_x, shape, smp.side)
        if transition == "settlement":
            out.append(Terms(smp.side, smp.u, a))
        else:
            out.append(Terms(smp.side, smp.slope, theta))
    return out


@dataclass(frozen=True)
class IndexParts:
    """The parts of a static transition index at its governing bed sample, for a checker to recompute it by hand:
    value = |bed - deck|.

    Attributes
    ----------
    side : str
        The governing abutment: ``approach`` (x = 0) or ``exit`` (end of the last girder).
    distance : float
        Distance of the governing sample from the abutment face [m].
    bed : float
        The bed's settlement [m] (differential settlement) or slope dw/dx, w down [rad] (angular change) there.
    deck : float
        The abutment's settlement [m] or the abutment girder's tilt dw/dx [rad] from the pier pattern.
    bed_at_face : float
        The bed's settlement or slope at the sample nearest the abutment face [m or rad].
    """

    side: str
    distance: float
    bed: float
    deck: float
    bed_at_face: float


def index_parts(terms: list[Terms], faces: list[np.ndarray], e: float, d: float) -> IndexParts | None:
    """The :class:`IndexParts` of the governing sample; ``faces`` the distance from the abutment face of each
    term's samples [m] (None without samples)."""
    best = None
    for t, r in zip(terms, faces, strict=True):
        if len(t.g) == 0:
            continue
        v = np.abs(e * t.g - d * t.c)
        i, i0 = int(np.argmax(v)), int(np.argmin(r))
        if best is None or v[i] > best[0]:
            best = (v[i], IndexParts(t.side, float(r[i]), float(e * t.g[i]), float(d * t.c), float(e * t.g[i0])))
    return None if best is None else best[1]


def face_distances(transition: str, samples: list[BedSamples], end: float) -> list[np.ndarray]:
    """Distance from the abutment face [m] of the points of each index term (:func:`index_terms`): the bed samples
    for the settlement, the slope points (the chord midpoints of a CSV) for the angle."""
    out = []
    for smp in samples:
        x = smp.x
        if transition == "angle" and len(smp.slope) != len(x):
            x = 0.5 * (x[1:] + x[:-1])
        out.append(np.abs(x) if smp.side == "approach" else np.abs(x - end))
    return out


def index_value(terms: list[Terms], e: float, d: float) -> float:
    """max over the embankments and samples of |e g_i - d c| [m or rad]."""
    return max((float(np.max(np.abs(e * t.g - d * t.c), initial=0.0)) for t in terms), default=0.0)


def critical_amplitude(terms: list[Terms], d: float, limit: float) -> float | None:
    """Largest e >= 0 with :func:`index_value` <= ``limit`` at pier settlement ``d`` [m]: 0 when it fails at e = 0,
    None when e does not move the index (module docstring)."""
    if index_value(terms, 0.0, d) > limit:
        return 0.0
    ups = []
    for t in terms:
        c = d * t.c
        pos, neg = t.g > 0, t.g < 0
        ups += list((c + limit) / t.g[pos]) + list((c - limit) / t.g[neg])
    ups = [u for u in ups if u >= 0.0]
    return min(ups) if ups else None


@dataclass(frozen=True)
class TransitionCheck:
    """A static transition rule on one line.

    Attributes
    ----------
    line, rule_id, title, unit : str
    limit : float
        [SI].
    value : float
        Index at the design state (design pier settlement, design embankment amplitude) [SI].
    status : str
        ``pass`` / ``fail``.
    utilisation : float
        value / limit [-].
    critical_embankment : float or None
        Largest embankment amplitude with the rule passing, the pier at its design settlement [m].
    parts : IndexParts or None
        The value's parts at its governing bed sample.
    """

    line: str
    rule_id: str
    title: str
    unit: str
    limit: float
    value: float
    status: str
    utilisation: float
    critical_embankment: float | None
    parts: IndexParts | None = None

    def to_json(self, ar: ActiveRule) -> dict:
        """Display form (the rule's unit)."""
        return {
            "girder": self.line,
            "rule_id": self.rule_id,
            "title": self.title,
            "unit": self.unit,
            "limit": ar.to_unit(self.limit),
            "value": ar.to_unit(self.value),
            "status": self.status,
            "utilisation": self.utilisation,
            "critical_embankment_settlement_mm": None
            if self.critical_embankment is None
            else to_mm(self.critical_embankment),
            "parts": None if self.parts is None else _parts_json(self.parts, ar),
        }


def _parts_json(p: IndexParts, ar: ActiveRule) -> dict:
    """:class:`IndexParts` in the rule's unit."""
    return {
        "abutment": p.side,
        "distance_from_face_m": p.distance,
        "bed": ar.to_unit(p.bed),
        "deck": ar.to_unit(p.deck),
        "bed_at_face": ar.to_unit(p.bed_at_face),
    }


def static_transition_checks(rp, ctx, active: list[ActiveRule]) -> list[TransitionCheck]:
    """The static transition rules on every line at the design state, with their critical embankment amplitudes
    (empty without ``[track.embankment]``)."""
    out = []
    d = rp.project.project.design_settlement or 0.0
    for name, lc in ctx.lines.items():
        bed = bed_of(lc)
        if bed is None:
            continue
        samples = bed_samples(bed, lc.geom.end)
        for a in active:
            if a.kind != "transition" or not a.rule.applies_to(1.0, rp.project.track.track_type):
                continue
            kind = a.index_entry.transition
            terms = index_terms(kind, samples, lc.geom.support_x, lc.settlement_shape)
            value = index_value(terms, bed.design, d)
            o = outcome(a, value, f"line {name}")
            e_crit = critical_amplitude(terms, d, a.limit_si)
            parts = index_parts(terms, face_distances(kind, samples, lc.geom.end), bed.design, d)
            out.append(
                TransitionCheck(
                    name, a.id, a.rule.title, a.rule.unit, a.limit_si, value, o.status, o.utilisation, e_crit, parts
                )
            )
    return out


@dataclass(frozen=True)
class CriticalEmbankment:
    """The critical embankment settlement: the largest amplitude of the embankment shape at which every rule
    passes, with the pier pattern at its design settlement.

    Attributes
    ----------
    settlement : float or None
        [m]; None when no rule reaches its limit within the search range (dynamic) and no static rule bounds it.
    rule_id, kind, line : str or None
        The governing rule, ``static`` or ``dynamic``, and its line.
    case : str or None
        The dynamic case (train, speed) when a dynamic rule governs.
    """

    settlement: float | None
    rule_id: str | None
    kind: str | None
    line: str | None
    case: str | None

    def to_json(self) -> dict:
        """Display form."""
        return {
            "settlement_mm": None if self.settlement is None else to_mm(self.settlement),
            "rule_id": self.rule_id,
            "kind": self.kind,
            "girder": self.line,
            "case": self.case,
        }


def critical_embankment(static: list[TransitionCheck], lines: list[LineTransition]) -> CriticalEmbankment | None:
    """The smallest of the static critical amplitudes and the dynamic ones (the largest passing amplitude of each
    bracket); None without an embankment."""
    if not static and all(t.critical is None for t in lines):
        return None
    cands = [
        (s.critical_embankment, s.rule_id, "static", s.line, None) for s in static if s.critical_embankment is not None
    ]
    for t in lines:
        c = t.critical
        if c is None or c.status == "not-reached":
            continue
        e = 0.0 if c.status == "fails-at-range-min" else c.passing  # the range starts at 0: fails without it
        cands.append((e, c.rule_id, "dynamic", t.line, f"{t.train}, {to_kmh(t.speed):.0f} km/h"))
    if not cands:
        return CriticalEmbankment(None, None, None, None, None)
    return CriticalEmbankment(*min(cands, key=lambda c: c[0]))


@dataclass(frozen=True)
class TransitionResult:
    """The transition study (results.json ``transition``).

    Attributes
    ----------
    lines : tuple of LineTransition
        Per (train at its highest speed, line) with track sections.
    static : tuple of TransitionCheck
        The static transition rules at the design state.
    critical : CriticalEmbankment or None
    embankment : dict or None
        The embankment input in display form (shape, sides, design amplitude [mm], length [m]).
    not_evaluated : tuple of (str, str)
        Transition rules not evaluated and why.
    rules : dict
        Rule id -> ActiveRule of the study's rules (for their units; not serialised).
    """

    lines: tuple
    static: tuple
    critical: CriticalEmbankment | None
    embankment: dict | None
    not_evaluated: tuple
    rules: dict

    @property
    def passed(self) -> bool:
        """Every static transition rule passes at the design state, and with an embankment no dynamic rule fails on
        the runs at its design amplitude (without one the pier's design check is the study's own)."""
        dynamic_fail = self.embankment is not None and any(t.design_failing for t in self.lines)
        return not any(s.status == "fail" for s in self.static) and not dynamic_fail

    @property
    def evaluated(self) -> tuple[str, ...]:
        """Ids of the transition rules evaluated (a static check on some line)."""
        return tuple(dict.fromkeys(s.rule_id for s in self.static))

    @property
    def non_normative(self) -> tuple[str, ...]:
        """The evaluated transition rules whose limit is not normative (recalled, no verification record)."""
        return tuple(r for r in self.evaluated if not self.rules[r].normative)

    def failures(self) -> list[dict]:
        """Every failing rule of the embankment at its design settlement, value against limit in the rule's unit:
        the static transition rules, then (with an embankment) the dynamic rule failing on the design-level runs."""
        out = [
            {
                "rule_id": s.rule_id,
                "kind": "static",
                "girder": s.line,
                "case": None,
                "value": self.rules[s.rule_id].to_unit(s.value),
                "limit": self.rules[s.rule_id].to_unit(s.limit),
                "unit": s.unit,
            }
            for s in self.static
            if s.status == "fail"
        ]
        for t in self.lines if self.embankment is not None else ():
            if t.design_failing is None:
                continue
            ar = self.rules.get(t.design_failing)
            known = ar is not None and t.design_failing_value is not None
            out.append(
                {
                    "rule_id": t.design_failing,
                    "kind": "dynamic",
                    "girder": t.line,
                    "case": f"{t.train}, {to_kmh(t.speed):.0f} km/h",
                    "value": ar.to_unit(t.design_failing_value) if known else None,
                    "limit": ar.to_unit(t.design_failing_limit) if known else None,
                    "unit": ar.rule.unit if ar is not None else "",
                }
            )
        return out

    def max_utilisation(self) -> dict | None:
        """The static transition check of the highest utilisation at the design state (None without one)."""
        if not self.static:
            return None
        s = max(self.static, key=lambda s: s.utilisation)
        return {"rule_id": s.rule_id, "girder": s.line, "utilisation": s.utilisation}

    def to_json(self) -> dict:
        """Display form (no traces)."""
        return {
            "embankment": self.embankment,
            "lines": [t.to_json(with_trace=False) for t in self.lines],
            "design_failures": self.failures(),
            "max_utilisation": self.max_utilisation(),
            "evaluated": list(self.evaluated),
            "non_normative": list(self.non_normative),
            "static_checks": [s.to_json(self.rules[s.rule_id]) for s in self.static],
            "critical_embankment": None if self.critical is None else self.critical.to_json(),
            "not_evaluated": [{"rule_id": r, "reason": why} for r, why in self.not_evaluated],
            "passed": self.passed,
        }


def _line_task(rp, train: str, speed: float, line: str, criteria) -> dict:
    """:func:`settlecheck.analysis.transition.line_transition` in the JSON form the cache stores."""
    ctx = sweep.context_for(rp)
    return line_transition(ctx, train, speed, line, criteria, sweep.realizations(rp)).to_json()


def transition_inputs(rp, train: str, speed: float, line: str, criteria) -> dict:
    """Everything a transition task depends on (its cache key): the group's physical inputs (the stacks, the
    track with its embankment, the design settlement, the criteria), the measured bed's content and this
    module's kind of task."""
    inputs = sweep.group_inputs(rp, sweep.Group(train, speed, line), criteria, "transition")
    emb = rp.project.track.embankment
    if emb is not None and emb.path is not None:
        inputs["embankment_csv_sha256"] = file_sha256(rp.base_dir / emb.path)
    return inputs | {"kind": "transition"}


def transition_study(rp, ctx, active, criteria: dict, cache, jobs, scheduler, progress) -> TransitionResult | None:
    """The transition study of a project with track sections (None without): every train at its highest speed
    on every line, cached with the study (one task per pair)."""
    if not rp.project.track.sections or rp.project.analysis.model != "vertical":
        return None
    tasks = []
    for t in rp.trains:
        v = max(t.spec.speed_list)
        for ln in rp.lines:
            name = ln.spec.name
            if not line_boundaries(ctx.lines[name]) and rp.project.track.embankment is None:
                continue  # no stiffness step and no settled bed: nothing to run
            crit = [c for c in criteria[name] if c.companion_of is None and c.applies(v, rp.project.track.track_type)]
            key = task_key(transition_inputs(rp, t.spec.name, v, name, crit))
            tasks.append(
                Task(
                    key,
                    f"transition {t.spec.name} {to_kmh(v):.0f} km/h {name}",
                    _line_task,
                    (rp, t.spec.name, v, name, crit),
                )
            )
    done = run_tasks(tasks, cache, jobs, scheduler, progress, stats={})
    lines = [LineTransition.from_json(done[task.key]) for task in tasks]
    static = static_transition_checks(rp, ctx, active)
    trans = [a.id for a in active if a.kind == "transition"]
    emb = rp.project.track.embankment
    missing = () if emb is not None else tuple((r, "no [track.embankment] settlement in the project") for r in trans)
    return TransitionResult(
        tuple(lines),
        tuple(static),
        critical_embankment(static, lines),
        embankment_json(rp, ctx),
        missing,
        {a.id: a for a in active},
    )


def embankment_json(rp, ctx) -> dict | None:
    """The embankment input in display form (None without one)."""
    emb = rp.project.track.embankment
    if emb is None:
        return None
    bed = bed_of(next(iter(ctx.lines.values())))
    return {
        "shape": emb.shape,
        "sides": list(bed.sides),
        "design_settlement_mm": to_mm(bed.design),
        "length_m": emb.length,
        "path": emb.path,
        "settlement_range_mm": [to_mm(v) for v in emb.settlement_range],
    }
