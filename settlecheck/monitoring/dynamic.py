"""Dynamic screening of a monitored line by superposition of per-support unit responses.

Model. A location (support ``k``) is simulated on its *window*: the ``window_spans`` girders on each side of the
pier (:func:`~settlecheck.monitoring.static.window`), rigid plain track before and after, the study's coupled
vertical train-track-bridge model (:mod:`settlecheck.analysis.simulate`). The indices of the location are evaluated
while the wheels (car bodies) are on the two spans adjacent to the pier (the location's *zone*); the deck
acceleration, as in the study, over every girder of the window.

Superposition (docs/monitoring.md, "Dynamic screening"). The track-bridge system is linear and the wheel-rail
contact only weakly nonlinear, so every output channel of a run with the support settlements ``s`` of the window
(one rail) is, to a very good approximation,

    r(t; s) = r0(t) + sum_j s_j g_j(t),   g_j = (r(t; d_ref e_j) - r(t; 0)) / d_ref

with r0 the run on the irregular track without settlement and g_j the response to a unit settlement of support
``j`` of the window on the smooth track (d_ref: ``[analysis] reference_settlement_mm``, as the study's
:func:`~settlecheck.analysis.superposition.unit_response`). Windows of one *type* (the girder ids of the window and
the pier's position in it, :func:`~settlecheck.monitoring.static.window_type`) have the same r0 and g_j: on a line
of repeated span types the response to the settlement of a pier is the response of its window type shifted in time
by the time the train needs to reach it. Hence one group of full runs per window type, train and speed
(1 + n_supports + n_realizations lanes of one kernel call), and every location and survey follows by a matrix
product (:func:`screen_values`). Filters are linear, so filtered channels superpose too.

Verification. Locations whose screened utilisation is at least ``verify_margin`` are re-run with the full model
(their own settlement profile, every realization; :func:`verification_task`), distributed by
:func:`~settlecheck.analysis.execution.run_tasks` (local processes or Dask) and cached, so an interrupted run
resumes. The full-run values replace the screened ones; their difference is the screening error reported.

The dynamic part of a line file is a set of project-file tables beside ``[line]``: ``[[fleet]]``, ``[track]``
(``irregularity`` and ``wheel_profile``; rail, fastener and track type come from ``[line]``), ``[rules]``,
``[analysis]``, ``[compute]``, and ``[monitor]`` (:class:`MonitorSpec`).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from settlecheck.analysis import indices as ix
from settlecheck.analysis.cases import evaluation_zone, numerics_of, structure_of, track_of
from settlecheck.analysis.context import PROFILE_DX, LineContext, StudyContext
from settlecheck.analysis.simulate import SimulationResult, run_lanes
from settlecheck.analysis.superposition import CHANNELS
from settlecheck.analysis.sweep import context_for, realizations, vehicle_physics
from settlecheck.config._schema import from_dict, spec, to_dict
from settlecheck.config.project import Project, ResolvedProject, resolve
from settlecheck.config.sections import series_stiffness_at
from settlecheck.config.textfile import read_user_toml
from settlecheck.errors import InputError
from settlecheck.excitation import geometry, mapping
from settlecheck.monitoring.lines import LINE_KEYS, MonitoredLine
from settlecheck.monitoring.static import DEFAULT_WINDOW_SPANS
from settlecheck.rules import registry as reg
from settlecheck.rules.criteria import Criterion, criteria_for_line
from settlecheck.rules.evaluate import active_rules
from settlecheck.units import KMH, to_kmh, to_mm

TRACK_KEYS_FROM_LINE = ("rail", "fastener", "track_type")
"""[track] keys a line file may not set: they come from its [line] table (the static mapping uses them too)."""
TRACK_KEYS_REFUSED = ("section", "defects")
"""[track] keys without meaning on a window (positions relative to one study line)."""


@dataclass(frozen=True, kw_only=True)
class MonitorSpec:
    """The ``[monitor]`` table of a line file."""

    window_spans: int = spec(
        "window_spans", ge=1, le=6, default=DEFAULT_WINDOW_SPANS, doc="girders on each side of a pier in its window"
    )
    window_max_spans: int = spec(
        "window_max_spans",
        ge=1,
        le=6,
        default=3,
        doc="widest window the convergence check of the window truncation may choose (at least window_spans)",
    )
    verify_margin: float = spec(
        "verify_margin", gt=0, le=1, default=0.8, doc="screened utilisation from which a location is verified"
    )
    verify: bool = spec("verify", default=True, doc="verify the locations near or above a limit by full runs")
    verify_worst: int = spec(
        "verify_worst", ge=0, le=100, default=3, doc="locations with the largest screened utilisation also verified"
    )
    restriction_step: float = spec(
        "restriction_step_kmh", unit=KMH, gt=0, le=100, default=10 * KMH, doc="step of the speed-restriction search"
    )
    restriction_min: float = spec(
        "restriction_min_kmh", unit=KMH, gt=0, le=600, default=80 * KMH, doc="lowest speed the search goes down to"
    )
    plan_horizon_months: float = spec(
        "plan_horizon_months", gt=0, le=120, default=12.0, doc="a crossing forecast within it classes a location plan"
    )
    watch_utilisation: float = spec(
        "watch_utilisation", gt=0, le=1, default=0.8, doc="utilisation from which a location is watched"
    )
    forecast_horizon_years: float = spec(
        "forecast_horizon_years", gt=0, le=50, default=10.0, doc="how far beyond the gate survey crossings are searched"
    )


@dataclass(frozen=True)
class DynamicSetup:
    """What the dynamic screening of a line needs: the window types as study lines of one project.

    Attributes
    ----------
    rp : ResolvedProject
        The line file's dynamic tables as a project whose lines are the window types (names :attr:`type_names`).
    monitor : MonitorSpec
    type_names : tuple of str
        Study line name of every window type (index as ``LocationWindows.types``).
    type_index : ndarray of int
        Window type of every support.
    window_first : ndarray of int
        First support of every support's window.
    n_window_supports : tuple of int
        Supports of every window type.
    pier_position : tuple of int
        Position of the pier in every window type.
    """

    rp: ResolvedProject
    monitor: MonitorSpec
    type_names: tuple[str, ...]
    type_index: np.ndarray
    window_first: np.ndarray
    n_window_supports: tuple[int, ...]
    pier_position: tuple[int, ...]

    @property
    def trains(self) -> tuple[str, ...]:
        """Train labels."""
        return tuple(t.spec.name for t in self.rp.trains)

    def speeds(self, train: str) -> tuple[float, ...]:
        """Operating speeds of ``train`` [m/s] (its ``speeds_kmh`` list)."""
        return self.rp.train(train).spec.speed_list

    def supports(self, k: int) -> np.ndarray:
        """Support indices of the window of support ``k``."""
        t = self.type_index[k]
        return self.window_first[k] + np.arange(self.n_window_supports[t])


def _input_sha(line: MonitoredLine, windows) -> str:
    """sha256 over the line file, its pier table and the window types (the inputs of the dynamic setup: setups of
    one line with other windows get contexts of their own)."""
    h = hashlib.sha256()
    for f in dict.fromkeys(x for x in (line.line_file, line.file) if x):
        h.update(Path(f).read_bytes())
    h.update(repr(windows.types).encode())
    return h.hexdigest()


def load_dynamic(line: MonitoredLine, windows) -> DynamicSetup | None:
    """The dynamic setup of ``line`` from its line file; None when the file has no ``[[fleet]]``.

    Parameters
    ----------
    line : MonitoredLine
    windows : LocationWindows
        Windows of every support (:func:`~settlecheck.monitoring.screening.location_windows`), with the
        ``window_spans`` of ``[monitor]``.

    Raises
    ------
    InputError
        Naming the line file and key path of a bad value (the project-file rules apply to the tables).
    """
    if line.line_file is None:
        return None
    file = line.line_file
    data = read_user_toml(file, "line file")
    if "fleet" not in data:
        return None
    monitor = from_dict(MonitorSpec, data.get("monitor", {}), file, "monitor")
    track = dict(data.get("track", {}))
    for k in TRACK_KEYS_FROM_LINE:
        if k in track:
            raise InputError(file, f"track.{k}", f"set by line.{k} in a line file (the static mapping uses it too)")
    for k in TRACK_KEYS_REFUSED:
        if k in track:
            raise InputError(file, f"track.{k}", "not supported in a line file (positions along one study line)")
    track.update(rail=line.info.rail, fastener=line.info.fastener, track_type=line.info.track_type)
    names, lines = [], []
    for i, (ids, pos) in enumerate(windows.types):
        name = f"W{i:03d} {'+'.join(ids)} @{pos}"
        names.append(name)
        lines.append({"name": name, "girders": list(ids), "gap_m": line.info.gap, "settled_pier": pos})
    project = {
        "schema_version": 1,
        "project": {"name": line.info.name, "description": line.info.description},
        "line": lines,
        "fleet": data["fleet"],
        "track": track,
        **{k: data[k] for k in ("rules", "analysis", "compute") if k in data},
    }
    unknown = set(data) - set(LINE_KEYS)
    assert not unknown, unknown  # load_line refused them
    proj = from_dict(Project, project, file)
    rp = resolve(proj, file, Path(file).parent, _input_sha(line, windows))
    if monitor.window_max_spans < monitor.window_spans:
        raise InputError(
            file,
            "monitor.window_max_spans",
            f"value {monitor.window_max_spans} is below monitor.window_spans = {monitor.window_spans}; allowed: "
            f"{monitor.window_spans}..6",
        )
    if monitor.restriction_min > min(min(t.spec.speed_list) for t in rp.trains) + 1e-9:
        raise InputError(
            file,
            "monitor.restriction_min_kmh",
            f"value {to_kmh(monitor.restriction_min):g} is above the lowest fleet speed; allowed: at most "
            f"{min(to_kmh(min(t.spec.speed_list)) for t in rp.trains):g} km/h",
        )
    n_sup = tuple(len(ids) + 1 for ids, _ in windows.types)
    pos = tuple(p for _, p in windows.types)
    first = np.array([w.first for w in windows.windows], dtype=int)
    return DynamicSetup(rp, monitor, tuple(names), windows.type_index.copy(), first, n_sup, pos)


def location_zone(lc: LineContext, pier_position: int) -> tuple[float, float]:
    """The location's zone on its window: the spans adjacent to the pier [m] (x from the window's first girder)."""
    geom, gap = lc.geom, lc.line.spec.gap
    g = pier_position
    x_pier = (geom.starts[g] if g < geom.n_girders else geom.end + gap) - 0.5 * gap
    lo = x_pier - (geom.lengths[g - 1] + gap) if g > 0 else x_pier
    hi = x_pier + (geom.lengths[g] + gap) if g < geom.n_girders else x_pier
    return float(lo), float(hi)


def criteria_of(setup: DynamicSetup, ctx: StudyContext, type_name: str) -> list[Criterion]:
    """The dynamic rules of the line file's rule sets (no companions) for the window type ``type_name``."""
    lc = ctx.lines[type_name]
    if "criteria" not in lc._cache:
        registry = reg.RuleRegistry.discover()
        active = active_rules(registry, setup.rp)
        lc._cache["criteria"] = criteria_for_line(registry, active, lc.modes.frequencies, companions=False)
    return lc._cache["criteria"]


# --- profiles and runs --------------------------------------------------------------------------------------------


def unit_deformations(lc: LineContext) -> np.ndarray:
    """Static rail deformation on the profile grid per 1 m settlement of each window support [m/m],
    shape (n_profile, n_supports) (closed form, cached on the line context).

    Beyond the window the track follows the outer supports: a settlement of the first (last) window support also
    lowers the plain track before (after) the window by the same amount, so the truncated line has no artificial
    kink at the window ends (on the real line the neighbouring spans settle too). By linearity the deformation of
    "the plain track before the window lowered by 1" is 1 - sum_j u_j on the first half of the window's profile
    grid (u_j the closed-form unit deformations on rigid ground; 1 - sum_j u_j vanishes away from the two window
    ends, so the split at the middle is exact to rounding); likewise after the window.
    """
    if "unit_deformations" not in lc._cache:
        rp, geom, dom = lc.rp, lc.geom, lc.rail_domain
        kp = series_stiffness_at(rp, geom, dom.x_fasteners)
        cols = [
            mapping.rail_deformation_closed_form(
                dom,
                geom,
                geometry.unit_settlement(geom.n_girders, j),
                kp,
                rp.rail.bending_stiffness,
                lc.profile_x,
            )
            for j in range(geom.n_girders + 1)
        ]
        u = np.stack(cols, axis=1)
        rest = 1.0 - u.sum(axis=1)
        before = lc.profile_x < 0.5 * geom.end
        u[:, 0] += np.where(before, rest, 0.0)
        u[:, -1] += np.where(before, 0.0, rest)
        lc._cache["unit_deformations"] = u
    return lc._cache["unit_deformations"]


def window_profile(lc: LineContext, settlements: np.ndarray, realization: int | None) -> np.ndarray:
    """Profile seen by the wheels [m]: irregularity of ``realization`` + rail deformation of the window support
    settlements ``settlements`` [m] (None: smooth track)."""
    z = lc.defect_profile + unit_deformations(lc) @ np.asarray(settlements, dtype=float)
    if realization is not None:
        sample = lc.irregularity(realization)
        if sample is not None:
            z = z + sample.z
    return z


def run_window(ctx: StudyContext, type_name: str, train: str, speed: float, profiles, labels) -> list:
    """Runs of one window type, train and speed [m/s] for several profiles (lanes of one kernel call)."""
    lc = ctx.lines[type_name]
    veh = ctx.vehicles[train]
    a = ctx.rp.project.analysis
    x0 = -a.run_in
    duration = (evaluation_zone(lc)[1] + veh.length - x0) / speed
    return run_lanes(
        veh, track_of(ctx), structure_of(lc), lc.profile_x[0], PROFILE_DX, profiles, speed, x0, duration,
        numerics_of(ctx), labels,
    )  # fmt: skip


@dataclass
class UnitResponses:
    """r0 per realization and g_j per window support of one (window type, train, speed) group.

    Attributes
    ----------
    smooth : SimulationResult
        Smooth track, no settlement (positions, static load).
    r0 : list of SimulationResult
        One per realization (``[smooth]`` on a smooth track).
    g : list of SimulationResult
        Per window support: channels per 1 m of its settlement [channel unit / m].
    zone : tuple of float or None
        The zone [m] whose samples a stored group holds (:mod:`~settlecheck.monitoring.groups`); None: full runs.
    plan : dict or None
        The storage plan of a stored group (channel -> "zone" or "full"; channels not in it are NaN); None: full.
    """

    smooth: SimulationResult
    r0: list
    g: list
    zone: tuple[float, float] | None = None
    plan: dict | None = None


def group_inputs(setup: DynamicSetup, type_name: str, train: str, speed: float, zone=None, plan=None) -> dict:
    """Everything a group's unit responses depend on (cache key); ``zone`` [m] and ``plan``: what a stored group
    holds (:mod:`~settlecheck.monitoring.groups`)."""
    rp = setup.rp
    ln = next(x for x in rp.lines if x.spec.name == type_name)
    t = rp.train(train)
    return {
        "kind": "monitor-unit-responses",
        "speed": speed,
        "vehicle": vehicle_physics(t.vehicle, t.spec.cars),
        "girders": [to_dict(g) for g in ln.girders],
        "gap": ln.spec.gap,
        "rail": to_dict(rp.rail),
        "fastener": to_dict(rp.fastener),
        "spectrum": to_dict(rp.spectrum) if rp.spectrum else None,
        "track": to_dict(rp.project.track),
        "analysis": to_dict(rp.project.analysis),
        "stored_zone": None if zone is None else [float(v) for v in zone],
        "stored_plan": plan,
    }


def compute_unit_responses(rp: ResolvedProject, type_name: str, train: str, speed: float) -> UnitResponses:
    """Full runs of a group: smooth at 0 and at d_ref per support, irregular at 0 per realization."""
    ctx = context_for(rp)
    lc = ctx.lines[type_name]
    d_ref = rp.project.analysis.reference_settlement
    n_sup = lc.geom.n_girders + 1
    reals = [r for r in realizations(rp) if r is not None]
    profiles = [window_profile(lc, np.zeros(n_sup), None)]
    profiles += [window_profile(lc, d_ref * np.eye(n_sup)[j], None) for j in range(n_sup)]
    profiles += [window_profile(lc, np.zeros(n_sup), r) for r in reals]
    tag = f"{type_name}, train {train}, {to_kmh(speed):.0f} km/h"
    labels = [f"{tag}, smooth"] + [f"{tag}, support {j} settled" for j in range(n_sup)]
    labels += [f"{tag}, realization {r}" for r in reals]
    runs = run_window(ctx, type_name, train, speed, profiles, labels)
    smooth = runs[0]
    g = [
        replace(smooth, **{c: (getattr(runs[1 + j], c) - getattr(smooth, c)) / d_ref for c in CHANNELS})
        for j in range(n_sup)
    ]
    r0 = runs[1 + n_sup :] or [smooth]
    return UnitResponses(smooth, r0, g)


# --- screening by superposition -----------------------------------------------------------------------------------


def _entries(c: Criterion, res, zone, base: bool) -> tuple[np.ndarray, str]:
    """The (masked, flattened) samples whose maximum (or maximum magnitude) is the index of ``c``, and the reduction.

    ``base``: ``res`` is r0 (the affine constant of the unloading rate is added), else a unit response.
    """
    kind = c.active.index_entry.screening
    filt = reg.rule_filter(c.active.rule, {"girder_frequencies": c.girder_frequencies})
    wheel_mask, car_mask = ix.zone_masks(res, zone)
    if kind == "carbody":
        loc = c.active.rule.location
        sig = ix.carbody_signals(res, loc, filt)
        mask = np.repeat(car_mask, {"centre": 1, "bogie": 2, "worst": 3}[loc], axis=1)
        return sig[mask], "maxabs"
    if kind == "deck":
        return ix.filtered(res, "girder_acc", filt).ravel(), "maxabs"
    p = ix.filtered(res, "wheel_force", filt)
    if kind == "force":
        return p[wheel_mask], "max"
    p0 = res.static_load[None, :]
    rate = ((p0 - p) / p0) if base else (-p / p0)
    return rate[wheel_mask], "unloading"


def vectorised(c: Criterion) -> bool:
    """Whether ``c`` is screened in vectorised form: a built-in index with a screening form in its catalogue entry
    (:attr:`settlecheck.analysis.catalogue.IndexEntry.screening`: max over the zone of an affine function of a
    linear channel); any other index (Sperling, plugins) is evaluated per location on a superposed result
    (:class:`Superposed`)."""
    entry = c.active.index_entry
    return entry is not None and bool(entry.screening) and c.index_fn == reg.CatalogueIndex(entry)


def _reduce(v: np.ndarray, how: str) -> np.ndarray:
    if how == "maxabs":
        return np.max(np.abs(v), axis=1, initial=0.0)
    if how == "max":
        return np.max(v, axis=1, initial=0.0)
    return np.maximum(0.0, np.max(v, axis=1, initial=0.0))


class Superposed:
    """A result-like object with channels r0 + sum_j s_j g_j (SI), for indices screened per location."""

    def __init__(self, base: SimulationResult, g: list, s: np.ndarray):
        self._base, self._g, self._s = base, g, np.asarray(s, dtype=float)
        for k in ("t", "x_lead", "static_load", "wheel_offset", "car_centre_offset", "speed"):
            setattr(self, k, getattr(base, k))
        for c in CHANNELS:
            setattr(self, c, getattr(base, c) + sum(sj * getattr(gj, c) for sj, gj in zip(self._s, g)))

    wheel_x = SimulationResult.wheel_x
    car_x = SimulationResult.car_x


CHUNK_ELEMENTS = 4_000_000
"""Largest (profiles x samples) block of one matrix product of the vectorised screening [-] (32 MB)."""


def screen_values(c: Criterion, ur: UnitResponses, zone, settlements: np.ndarray) -> np.ndarray:
    """Index values [SI] of criterion ``c`` for many window settlement vectors, by superposition.

    Parameters
    ----------
    ur : UnitResponses
    zone : tuple of float
        The location's zone [m].
    settlements : ndarray, shape (m, n_supports)
        Window support settlements [m], one row per profile (location, survey, rail).

    Returns
    -------
    ndarray, shape (n_realizations, m)
    """
    if ur.zone is not None and tuple(zone) != tuple(ur.zone):
        raise ValueError(f"unit responses stored for the zone {ur.zone} m, asked for {tuple(zone)} m")
    S = np.atleast_2d(np.asarray(settlements, dtype=float))
    out = np.empty((len(ur.r0), len(S)))
    if not vectorised(c):
        for i, r0 in enumerate(ur.r0):
            out[i] = [c.value(Superposed(r0, ur.g, s), zone) for s in S]
        return out
    G = np.stack([_entries(c, g, zone, base=False)[0] for g in ur.g])  # (n_sup, K)
    order = np.argsort(np.abs(S).sum(axis=1), kind="stable")  # similar rows together: tighter bounds per block
    for i, r0 in enumerate(ur.r0):
        f0, how = _entries(c, r0, zone, base=True)
        for a in range(0, len(S), BOUND_ROWS):
            idx = order[a : a + BOUND_ROWS]
            block = S[idx]
            keep = _candidates(f0, G, block, how)
            fk, gk = f0[None, keep], G[:, keep]
            rows = max(1, CHUNK_ELEMENTS // max(len(keep), 1))
            for b in range(0, len(idx), rows):
                out[i, idx[b : b + rows]] = _reduce(fk + block[b : b + rows] @ gk, how)
    return out


BOUND_ROWS = 256
"""Profiles that share one pruning bound in :func:`screen_values` [-]."""


PRUNE_PROBE = 256
"""Samples with the largest upper bound evaluated first to bound the maximum from below [-]."""


def _candidates(f0: np.ndarray, G: np.ndarray, S: np.ndarray, how: str) -> np.ndarray:
    """Indices of the samples that can hold the maximum of some row of ``f0 + S @ G`` (exact pruning).

    Over the box of the rows' settlements, ub_k bounds |v_k| (or v_k) from above for every row. The largest values
    at the ``PRUNE_PROBE`` samples of largest ub bound each row's maximum from below; the smallest of these, LB,
    is exceeded by no sample with ub_k < LB, so only the samples with ub_k >= LB are kept.
    """
    if G.shape[1] <= PRUNE_PROBE:
        return np.arange(G.shape[1])
    lo, hi = S.min(axis=0)[:, None] * G, S.max(axis=0)[:, None] * G
    up = f0 + np.maximum(lo, hi).sum(axis=0)
    ub = np.maximum(np.abs(up), np.abs(f0 + np.minimum(lo, hi).sum(axis=0))) if how == "maxabs" else up
    probe = np.argpartition(-ub, PRUNE_PROBE)[:PRUNE_PROBE]
    v = f0[None, probe] + S @ G[:, probe]
    lb = float(np.min(np.max(np.abs(v) if how == "maxabs" else v, axis=1)))
    # ub and v sum the same products in different orders: a sample whose bound is the row maximum itself (one row,
    # or a box of zero width) may round a few ulp below it, so the cut keeps a relative slack of 1e-9
    return np.nonzero(ub >= lb - 1e-9 * abs(lb))[0]


# --- verification by full runs ------------------------------------------------------------------------------------


def verification_inputs(setup: DynamicSetup, type_name: str, train: str, speed: float, s: np.ndarray, crit) -> dict:
    """Cache-key inputs of the full-run verification of one window settlement vector [m]."""
    return group_inputs(setup, type_name, train, speed) | {
        "kind": "monitor-verification",
        "settlements": [float(v) for v in s],
        "zone_position": type_name.rsplit("@", 1)[1],
        "criteria": [[c.id, to_dict(c.active.rule), c.limit_si] for c in crit],
    }


def full_values(rp: ResolvedProject, type_name: str, train: str, speed: float, s: np.ndarray, crit) -> dict:
    """Index values [SI] of full runs (every realization) of a window with support settlements ``s`` [m]:
    criterion id -> list over realizations, plus the smallest wheel-force ratio P/P0 in the zone [-]."""
    ctx = context_for(rp)
    lc = ctx.lines[type_name]
    pos = int(type_name.rsplit("@", 1)[1])
    zone = location_zone(lc, pos)
    reals = [r for r in realizations(rp) if r is not None] or [None]
    tag = f"{type_name}, train {train}, {to_kmh(speed):.0f} km/h, settlements {np.round(to_mm(np.asarray(s)), 2)} mm"
    runs = run_window(ctx, type_name, train, speed, [window_profile(lc, s, r) for r in reals], [tag] * len(reals))
    values = {c.id: [float(c.value(res, zone)) for res in runs] for c in crit}
    ratio = min(
        float(np.min(res.wheel_force / res.static_load, where=ix.zone_masks(res, zone)[0], initial=np.inf))
        for res in runs
    )
    return {"values": values, "min_force_ratio": ratio}


def verification_task(rp, type_name, train, speed, s, crit) -> dict:
    """Worker function of :func:`full_values` (JSON, what the cache stores)."""
    return full_values(rp, type_name, train, speed, np.asarray(s, dtype=float), crit)
