"""Thresholds per deformation component of the settled pier (docs/pier-deformation.md, "Thresholds").

Every search is the study's own threshold search on a derived project whose lines carry a
:class:`~settlecheck.config.deformation.DeformationMode`: the superposition of the unit responses, Brent's method
and the verification by full runs scale the mode instead of the settlement pattern (the study's "settlement"
variable is the mode's amplitude). The searches are

* ``lateral``: the lateral displacement of the settled pier's bearings [m] (or the line's lateral profile scaled);
* ``tilt``: the rotation of the settled pier about the track axis [rad] (or the line's tilt profile scaled);
* ``interaction``: rays at the angles alpha_k = k 90 deg / (n - 1) in the (d_y, d_z) plane, d_z = t cos alpha,
  d_y = t sin alpha; the critical t* of each ray is a point of the boundary of the admissible region.

The held lateral displacement and tilt of the lines (their design deformation) are not part of a search: each
search varies its own component with the others zero.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass

import numpy as np

from settlecheck.config.deformation import DeformationMode
from settlecheck.excitation.deformation import RAIL_CENTRE_SPACING, cross_from_tilt
from settlecheck.excitation.geometry import unit_settlement
from settlecheck.rules.registry import STATIC_TWIST
from settlecheck.units import MM, MRAD, to_kmh


@dataclass(frozen=True)
class SearchResult:
    """The governing outcome of one search (all lines, trains, speeds, realizations of the study).

    Attributes
    ----------
    search : str
        ``lateral``, ``tilt`` or ``ray <alpha> deg``.
    unit : str
        Unit of the search variable in the display form (``mm`` or ``mrad``).
    status : str
        ``reached``, ``not-reached`` or ``fails-without-settlement`` (of the governing case).
    critical : float or None
        Critical amplitude [m] or [rad] (0 failing without deformation, None not reached).
    upper : float
        Top of the searched range [m] or [rad] (per line the smallest).
    rule_id, train, line : str or None
        Governing rule and case.
    speed : float or None
        [m/s].
    realization : int or None
    angle_deg : float or None
        Ray angle [deg] (None for ``lateral`` and ``tilt``).
    runs : int
        Simulations of the search (including verifications).
    max_verification_miss : float or None
        Largest |relative miss| of the full runs at the surrogate d* [-].
    fallbacks : int
        Verifications that needed the secant fallback.
    governed_by : str
        ``dynamic`` (a dynamic rule of the runs) or ``static`` (a static check the mode moves: twist, settlement,
        beam-end rotation), whichever reaches its limit first.
    static_critical, static_rule_id : float or None, str or None
        The smallest critical amplitude of those static checks and its rule (None: none within the range).
    dynamic_critical, dynamic_rule_id : float or None, str or None
        Where a static check governs: the dynamic rules' critical amplitude and rule (None: not reached).
    scaled_supports : tuple of (str, tuple of str, str, str)
        Per line and component (``lateral``, ``tilt``, ``vertical``): the supports the search moves ("pier 2") and
        the source of the shape
        (``settled_pier`` or the line's ``lateral_profile_mm`` / ``tilt_profile_mrad``).
    held : tuple or None
        Components only: (line, support name, value [m] or [rad]) of the largest held design deformation of the
        component (the line's given profile), None when no line holds one.
    """

    search: str
    unit: str
    status: str
    critical: float | None
    upper: float
    rule_id: str | None = None
    train: str | None = None
    line: str | None = None
    speed: float | None = None
    realization: int | None = None
    angle_deg: float | None = None
    runs: int = 0
    max_verification_miss: float | None = None
    fallbacks: int = 0
    governed_by: str = "dynamic"
    static_critical: float | None = None
    static_rule_id: str | None = None
    dynamic_critical: float | None = None
    dynamic_rule_id: str | None = None
    scaled_supports: tuple = ()
    held: tuple | None = None

    @property
    def scale(self) -> float:
        """SI per display unit [m/mm or rad/mrad]."""
        return MRAD if self.unit == "mrad" else MM

    def to_json(self) -> dict:
        """Display form (results.json ``deformation``)."""
        key = f"critical_{self.unit}"
        dyn = self.critical if self.governed_by == "dynamic" else self.dynamic_critical
        out = {
            "search": self.search,
            "status": self.status,
            key: None if self.critical is None else self.critical / self.scale,
            f"range_top_{self.unit}": self.upper / self.scale,
            "rule_id": self.rule_id,
            "train": self.train,
            "girder": self.line,
            "speed_kmh": None if self.speed is None else round(to_kmh(self.speed), 6),
            "realization": self.realization,
            "runs": self.runs,
            "max_verification_miss": self.max_verification_miss,
            "fallbacks": self.fallbacks,
            "governed_by": self.governed_by,
            f"static_critical_{self.unit}": None if self.static_critical is None else self.static_critical / self.scale,
            "static_rule_id": self.static_rule_id,
            f"dynamic_critical_{self.unit}": None if dyn is None else dyn / self.scale,
            "dynamic_rule_id": self.rule_id if self.governed_by == "dynamic" else self.dynamic_rule_id,
        }
        out["scaled_supports"] = [
            {"girder": ln, "component": comp, "supports": list(sup), "shape": src}
            for ln, sup, src, comp in self.scaled_supports
        ]
        if self.angle_deg is None:
            out.update(self._held_json())
        if self.angle_deg is not None:
            t = self.critical
            a = np.radians(self.angle_deg)
            out["angle_deg"] = self.angle_deg
            out["critical_vertical_mm"] = None if t is None else t * np.cos(a) / MM
            out["critical_lateral_mm"] = None if t is None else t * np.sin(a) / MM
        return out

    def _held_json(self) -> dict:
        """The held design value of the component against its critical value (the CI gate's test case)."""
        key = f"held_design_{self.unit}"
        if self.held is None:
            return {key: None, "held_support": None, "held_girder": None, "held_status": None}
        line, support, value = self.held
        held = abs(value) / self.scale
        crit = None if self.critical is None else self.critical / self.scale
        status = "pass" if crit is None or held <= crit else "fail"
        return {key: held, "held_support": support, "held_girder": line, "held_status": status}


@dataclass(frozen=True)
class DeformationResult:
    """The thresholds per deformation component (results.json ``deformation``)."""

    components: tuple[SearchResult, ...]
    interaction: tuple[SearchResult, ...]
    held: tuple = ()

    @property
    def passed(self) -> bool:
        """Whether every component's held design value is at most its critical value (the CI gate)."""
        return all(c._held_json()["held_status"] != "fail" for c in self.components)

    def to_json(self) -> dict:
        """Display form: the component searches by name, the rays in angle order, and the conventions."""
        return {
            "components": {c.search: c.to_json() for c in self.components},
            "interaction": [r.to_json() for r in self.interaction],
            "held_design": [
                {"girder": ln, "support": sup, "lateral_mm": lat / MM, "tilt_mrad": tilt / MRAD}
                for ln, sup, lat, tilt in self.held
            ],
            "conventions": CONVENTIONS,
        }


CONVENTIONS = {
    "lateral": "lateral displacement of the bearings, positive to the left (x forward, y left)",
    "tilt": "rotation about the track axis, positive left side up; left-rail settlement -tilt * spacing / 2",
    "rail_centre_spacing_m": RAIL_CENTRE_SPACING,
    "interaction": "d_z = t cos(alpha), d_y = t sin(alpha); alpha = 0 deg pure settlement, 90 deg pure lateral",
    "girders": "the girders are laterally rigid and torsion-free: the bearings' lateral displacement moves each "
    "girder rigidly in plan and reaches the rails through their lateral pads",
}


def _normalised(values, fallback: np.ndarray) -> np.ndarray:
    """A profile scaled to max |v| = 1 [-], or ``fallback`` when none (or an all-zero one) is given."""
    if values is None or not np.any(values):
        return fallback
    v = np.asarray(values, dtype=float)
    return v / np.max(np.abs(v))


def component_shapes(line) -> dict[str, np.ndarray]:
    """Per-support shapes of a resolved line [-]: ``vertical`` (today's settlement pattern), ``lateral`` and
    ``tilt`` (the line's profiles scaled to a peak of 1, else 1 at the settled pier)."""
    spec = line.spec
    n = spec.n_girders
    pier = unit_settlement(n, spec.settled_pier) if spec.settled_pier is not None else np.zeros(n + 1)
    tilt = spec.tilt_profile
    if tilt is None and spec.cross_settlement_profile is not None:
        tilt = -np.asarray(spec.cross_settlement_profile) / RAIL_CENTRE_SPACING
    return {
        "vertical": _normalised(spec.settlement_profile, pier),
        "lateral": _normalised(spec.lateral_profile, pier),
        "tilt": _normalised(tilt, pier),
    }


def support_name(i: int, n_girders: int) -> str:
    """Reader's name of support ``i`` of a line of ``n_girders`` girders: left abutment, pier i, right abutment."""
    return "left abutment" if i == 0 else "right abutment" if i == n_girders else f"pier {i}"


def line_held(line) -> tuple:
    """(line, support name, lateral [m], tilt [rad]) of every support of a resolved line with a held lateral
    displacement or tilt (its design deformation, held in the base study)."""
    spec = line.spec
    n = spec.n_girders
    lat = np.zeros(n + 1) if spec.lateral_profile is None else np.asarray(spec.lateral_profile, dtype=float)
    tilt = spec.tilt_profile
    if tilt is None and spec.cross_settlement_profile is not None:
        tilt = -np.asarray(spec.cross_settlement_profile) / RAIL_CENTRE_SPACING
    tilt = np.zeros(n + 1) if tilt is None else np.asarray(tilt, dtype=float)
    idx = np.flatnonzero((lat != 0) | (tilt != 0))
    return tuple((spec.name, support_name(int(i), n), float(lat[i]), float(tilt[i])) for i in idx)


def held_profiles(rp) -> tuple:
    """:func:`line_held` of every line of ``rp``."""
    return tuple(h for ln in rp.lines for h in line_held(ln))


def scaled_supports(rp, component: str) -> tuple:
    """Per line (name, supports moved, shape source) of a component search (``lateral``, ``tilt`` or
    ``vertical``): the supports of the line's given profile, else the settled pier."""
    key = {"lateral": "lateral_profile", "tilt": "tilt_profile", "vertical": "settlement_profile"}[component]
    label = {"lateral": "lateral_profile_mm", "tilt": "tilt_profile_mrad", "vertical": "settlement_profile_mm"}
    out = []
    for ln in rp.lines:
        spec = ln.spec
        prof = getattr(spec, key)
        if component == "tilt" and prof is None and spec.cross_settlement_profile is not None:
            prof, source = spec.cross_settlement_profile, "cross_settlement_profile_mm"
        else:
            source = label[component]
        if prof is not None and np.any(prof):
            names = tuple(support_name(int(i), spec.n_girders) for i in np.flatnonzero(prof))
            out.append((spec.name, names, source, component))
        elif spec.settled_pier is not None:
            name = support_name(int(spec.settled_pier), spec.n_girders)
            out.append((spec.name, (name,), "settled_pier", component))
    return tuple(out)


def held_design(rp, component: str) -> tuple | None:
    """(line, support, value [m] or [rad]) of the largest held lateral displacement or tilt of the lines (their
    design deformation), None when no line holds one."""
    best = None
    for ln in rp.lines:
        spec = ln.spec
        prof = spec.lateral_profile if component == "lateral" else spec.tilt_profile
        if component == "tilt" and prof is None and spec.cross_settlement_profile is not None:
            prof = -np.asarray(spec.cross_settlement_profile) / RAIL_CENTRE_SPACING
        if prof is None or not np.any(prof):
            continue
        i = int(np.argmax(np.abs(prof)))
        if best is None or abs(prof[i]) > abs(best[2]):
            best = (spec.name, support_name(i, spec.n_girders), float(prof[i]))
    return best


def _mode(name: str, unit: str, vertical, lateral, cross) -> DeformationMode:
    return DeformationMode(name, unit, *(tuple(float(v) for v in a) for a in (vertical, lateral, cross)))


def searches(rp) -> list[tuple[str, float | None, dict]]:
    """The searches of ``[deformation]``: (name, ray angle [deg] or None, {line: (mode, (lo, hi))})."""
    d = rp.project.deformation
    out = []
    shapes = {ln.spec.name: component_shapes(ln) for ln in rp.lines}
    zero = {name: np.zeros_like(s["vertical"]) for name, s in shapes.items()}
    if "lateral" in d.components:
        modes = {
            n: (_mode("lateral", "mm", zero[n], s["lateral"], zero[n]), d.lateral_range) for n, s in shapes.items()
        }
        out.append(("lateral", None, modes))
    if "tilt" in d.components:
        modes = {
            n: (_mode("tilt", "mrad", zero[n], zero[n], cross_from_tilt(s["tilt"])), d.tilt_range)
            for n, s in shapes.items()
        }
        out.append(("tilt", None, modes))
    if "interaction" in d.components:
        for alpha in np.linspace(0.0, 90.0, d.directions):
            a = np.radians(alpha)
            c, s_ = (0.0 if abs(v) < 1e-12 else v for v in (np.cos(a), np.sin(a)))
            modes = {}
            for ln in rp.lines:
                n, sh = ln.spec.name, shapes[ln.spec.name]
                top = min(ln.spec.settlement_range[1] / c if c else np.inf, d.lateral_range[1] / s_ if s_ else np.inf)
                mode = _mode(f"ray {alpha:g} deg", "mm", c * sh["vertical"], s_ * sh["lateral"], zero[n])
                modes[n] = (mode, (0.0, float(top)))
            out.append((f"ray {alpha:g} deg", float(alpha), modes))
    return out


def derived_project(rp, modes: dict):
    """``rp`` with every line carrying its search mode and range, no design settlement, no variants, no held
    lateral displacement or tilt, and every reached rule verified; its input hash names the modes (so equal
    searches share their cache)."""
    lines, specs = [], []
    for ln in rp.lines:
        mode, rng = modes[ln.spec.name]
        spec = dataclasses.replace(
            ln.spec,
            settlement_range=tuple(rng),
            lateral_profile=None,
            tilt_profile=None,
            cross_settlement_profile=None,
        )
        specs.append(spec)
        lines.append(dataclasses.replace(ln, spec=spec, mode=mode))
    p = rp.project
    # every reached rule is verified by a full run (not only the governing one): the lateral response is far from
    # linear in the amplitude (surrogate misses of 10 % measured), so a rule the surrogate ranks second may govern
    verify = "none" if p.analysis.verify == "none" else "all"
    project = dataclasses.replace(
        p,
        project=dataclasses.replace(p.project, design_settlement=None, target_threshold=None),
        analysis=dataclasses.replace(p.analysis, verify=verify),
        line=tuple(specs),
        variants=(),
        deformation=None,
    )
    tag = json.dumps(
        {n: [m.vertical, m.lateral, m.cross, list(r)] for n, (m, r) in sorted(modes.items())}, sort_keys=True
    )
    sha = hashlib.sha256((rp.input_sha256 + tag).encode()).hexdigest()
    return dataclasses.replace(rp, project=project, lines=tuple(lines), input_sha256=sha)


def run_deformation_study(rp, governing_of) -> DeformationResult | None:
    """The searches of ``[deformation]`` (None without the table).

    Parameters
    ----------
    rp : ResolvedProject
        The study's project.
    governing_of : callable
        ``governing_of(derived_rp) -> (GoverningCase, runs, verifications, static checks, active rules)``: the
        study's sweep of a derived project and its static checks (:func:`settlecheck.study.run_study` passes its
        own).
    """
    if rp.project.deformation is None:
        return None
    components, rays = [], []
    for name, angle, modes in searches(rp):
        drp = derived_project(rp, modes)
        gov, runs, verification, static, active = governing_of(drp)
        mode = next(iter(modes.values()))[0]
        upper = min(r[1] for _, r in modes.values())
        misses = [abs(v.relative_error) for v in verification if np.isfinite(v.relative_error)]
        case = gov.case
        row = SearchResult(
            name,
            mode.unit,
            gov.status,
            gov.settlement,
            upper,
            gov.rule_id,
            None if case is None else case.train,
            None if case is None else case.line,
            None if case is None else case.speed,
            None if case is None else case.realization,
            angle,
            runs,
            max(misses) if misses else None,
            sum(v.fallback is not None for v in verification),
        )
        row = with_static(row, static, {a.id: a.rule.index for a in active}, {n: m for n, (m, _) in modes.items()})
        if angle is None:
            row = dataclasses.replace(row, scaled_supports=scaled_supports(rp, name), held=held_design(rp, name))
        else:
            parts = scaled_supports(rp, "vertical") + scaled_supports(rp, "lateral")
            row = dataclasses.replace(row, scaled_supports=parts)
        (components if angle is None else rays).append(row)
    return DeformationResult(tuple(components), tuple(rays), held_profiles(rp))


def moves(index: str, mode: DeformationMode) -> bool:
    """Whether a search's mode moves a static rule's index: the twist by its cross settlement, the settlement and
    beam-end rules by its vertical part."""
    return any(mode.cross) if index in STATIC_TWIST else any(mode.vertical)


def with_static(row: SearchResult, static, index_of: dict, modes: dict) -> SearchResult:
    """``row`` governed by the smallest critical amplitude of the static checks its mode moves, where that is below
    the dynamic one (the static limits bound the admissible region as they bound the admissible settlement)."""
    cands = [
        s
        for s in static
        if s.critical_settlement is not None
        and moves(index_of[s.rule_id], modes[s.line])
        and s.critical_settlement <= row.upper
    ]
    if not cands:
        return row
    s_min = min(cands, key=lambda s: s.critical_settlement)
    dynamic = row.critical if row.status == "reached" else (0.0 if row.status == "fails-without-settlement" else None)
    row = dataclasses.replace(row, static_critical=s_min.critical_settlement, static_rule_id=s_min.rule_id)
    if dynamic is not None and dynamic <= s_min.critical_settlement:
        return row
    status = "fails-without-settlement" if s_min.critical_settlement == 0 else "reached"
    return dataclasses.replace(
        row,
        status=status,
        critical=s_min.critical_settlement,
        rule_id=s_min.rule_id,
        governed_by="static",
        dynamic_critical=row.critical,
        dynamic_rule_id=row.rule_id,
        train=None,
        speed=None,
        realization=None,
        line=s_min.line,
    )
