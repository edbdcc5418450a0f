"""Everything a run needs that does not depend on the speed or settlement: built once per study.

A :class:`LineContext` holds, for one line, the geometry, the girder modes per rail, the global fastener
grid with girder indices and mode shapes, the profile grid, the static rail deformation per unit
settlement (closed form, docs/theory.md, "Settlement to rail deformation") and one base profile per
irregularity realization (random irregularity + defects). All arrays, vectorised, no per-step Python.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from settlecheck.analysis.step_stability import TimeStep, resolve_time_step
from settlecheck.config import library
from settlecheck.config.project import ResolvedLine, ResolvedProject
from settlecheck.config.sections import evaluation_extent, line_end, require_uniform_pad, series_stiffness_at
from settlecheck.errors import InputError
from settlecheck.excitation import defects, geometry, irregularity, mapping, rails
from settlecheck.excitation.deformation import SupportDeformation, cross_from_tilt, rail_deformations
from settlecheck.model import girder, vehicle

PROFILE_DX = 0.025
"""Profile grid spacing [m]: linear interpolation error < 0.1 % at the 2 m wavelength."""
MAPPING_EXTENSION = 40.0
"""Rigid ground modelled beyond each line end in the settlement mapping [m] (converged, tested)."""
PROFILE_PAD_MARGIN = 40.0
"""Smallest window margin the profile and fastener grids are padded for [m]. The grids' extent (and so the
irregularity samples drawn on them) does not change with the rail window margin below this value: a smaller
margin shortens the rail window, not the excitation."""


IRREGULARITY_PERIOD = 2**19 * PROFILE_DX
"""Period of the random irregularity samples [m] (13.1 km), centred on the line origin: a point of track gets the
same irregularity whatever run-in, evaluation margin or record the study uses (a longer period is taken only for a
path that leaves it)."""
RECORD_SETTLE = 50.0
"""Full irregularity a train runs over after the ramp-in before an extended record starts [m] (two car lengths: the
start transient of the leading car has decayed)."""


def irregularity_frame(x_min: float, x_max: float) -> tuple[float, float]:
    """(x_ref, period) [m] of the irregularity samples (:func:`settlecheck.excitation.irregularity.generate_sample`):
    :data:`IRREGULARITY_PERIOD` centred on x = 0, doubled until it holds [x_min, x_max]."""
    period = IRREGULARITY_PERIOD
    while -period / 2 > x_min or period / 2 < x_max + PROFILE_DX:
        period *= 2
    return -period / 2, period


def extended_zone(zone: tuple[float, float], length: float) -> tuple[float, float]:
    """``zone`` [m] extended symmetrically about its centre to at least ``length`` [m] (unchanged if longer)."""
    lo, hi = zone
    if hi - lo >= length:
        return lo, hi
    c = 0.5 * (lo + hi)
    return c - 0.5 * length, c + 0.5 * length


def needed_record_length(need: tuple[float, float], speed: float) -> float:
    """Track length [m] a record of ``need`` = (duration [s], length [m]) takes at ``speed`` [m/s]."""
    return max(need[0] * speed, need[1])


def path_record_zone(rp: ResolvedProject, line_end: float, max_train_length: float) -> tuple[float, float]:
    """The longest record zone of a line [m]: the evaluation zone extended to the project's minimum record
    (:attr:`ResolvedProject.record_need`) at the study's highest speed; the simulated path covers it.

    Over a measured profile (``profile_csv``) the record is not extended beyond the measured track (the track
    beyond is unknown, not of the same kind): it ends a train length, the ramp-in and :data:`RECORD_SETTLE` inside
    the profile, but never inside the evaluation zone; a rule whose record this cuts short is not evaluable.
    """
    a = rp.project.analysis
    lo, hi = evaluation_extent(rp, line_end)
    zone = (lo - a.evaluation_margin, hi + a.evaluation_margin)
    v_max = max((v for t in rp.trains for v in t.spec.speed_list), default=0.0)
    rec_lo, rec_hi = extended_zone(zone, needed_record_length(rp.record_need, v_max))
    csv = rp.project.track.irregularity.profile_csv
    if csv is not None and (rec_lo < zone[0] or rec_hi > zone[1]):
        xs = _measured_extent(rp)
        if xs is not None:
            lead = max_train_length + rp.project.track.irregularity.ramp + RECORD_SETTLE
            rec_lo = min(zone[0], max(rec_lo, xs[0] + lead))
            rec_hi = max(zone[1], min(rec_hi, xs[1] - max_train_length))
    return rec_lo, rec_hi


def _measured_extent(rp: ResolvedProject) -> tuple[float, float] | None:
    """x range of the measured profile [m] (None if it cannot be read: the preflight names the file)."""
    try:
        xs, _ = irregularity.read_profile_csv(rp.base_dir / rp.project.track.irregularity.profile_csv)
    except (InputError, OSError, ValueError):
        return None
    return float(xs[0]), float(xs[-1])


def run_start_of(rp: ResolvedProject, line_end: float, max_train_length: float) -> float:
    """x of the leading wheel at the start of every run of a line [m]: ``-run_in_m``, or earlier where the record
    zone extends beyond the evaluation zone, so that the ramp-in and :data:`RECORD_SETTLE` precede the record."""
    a = rp.project.analysis
    zone_lo = evaluation_extent(rp, line_end)[0] - a.evaluation_margin
    rec_lo = path_record_zone(rp, line_end, max_train_length)[0]
    if rec_lo >= zone_lo:
        return -a.run_in
    return min(-a.run_in, rec_lo - rp.project.track.irregularity.ramp - RECORD_SETTLE)


@dataclass(frozen=True)
class PathExtent:
    """x range [m] that every run of the study can touch (rail windows of the longest train)."""

    x_min: float
    x_max: float


def study_extent(rp: ResolvedProject, line_end: float, max_train_length: float) -> PathExtent:
    """Extent of the profile and fastener grids for a line."""
    a = rp.project.analysis
    pad = max(a.window_margin, PROFILE_PAD_MARGIN) + 5.0
    hi = path_record_zone(rp, line_end, max_train_length)[1]
    lo = run_start_of(rp, line_end, max_train_length)
    return PathExtent(lo - max_train_length - pad, hi + max_train_length + pad)


@dataclass
class LineContext:
    """Per-line precomputed data (see module docstring)."""

    rp: ResolvedProject
    line: ResolvedLine
    max_train_length: float
    _cache: dict = field(default_factory=dict)

    @cached_property
    def geom(self) -> geometry.LineGeometry:
        """Line geometry."""
        return geometry.line_geometry(self.line.girders, self.line.spec.gap)

    @cached_property
    def modes(self) -> girder.GirderModes:
        """Girder modes per rail."""
        return girder.girder_modes(self.line.girders)

    @cached_property
    def extent(self) -> PathExtent:
        """Grid extent [m]."""
        return study_extent(self.rp, self.geom.end, self.max_train_length)

    @cached_property
    def fastener_grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Global fastener x [m] at (j + 0.5) l_f from the line origin, girder index and mode shapes."""
        lf = self.rp.fastener.spacing
        j0 = int(np.floor(self.extent.x_min / lf)) - 1
        j1 = int(np.ceil(self.extent.x_max / lf)) + 1
        x = (np.arange(j0, j1) + 0.5) * lf
        idx, phi = girder.mode_shapes_at(self.geom, self.line.girders, self.modes.n_modes, x)
        return x, idx.astype(np.int64), np.ascontiguousarray(phi)

    @cached_property
    def profile_x(self) -> np.ndarray:
        """Profile grid [m], on whole multiples of :data:`PROFILE_DX` from the line origin (the irregularity frame's
        grid)."""
        i0 = int(np.floor(self.extent.x_min / PROFILE_DX))
        n = int(np.ceil(self.extent.x_max / PROFILE_DX)) - i0 + 1
        return PROFILE_DX * (i0 + np.arange(n))

    @cached_property
    def run_start(self) -> float:
        """x of the leading wheel at the start of every run [m] (:func:`run_start_of`)."""
        return run_start_of(self.rp, self.geom.end, self.max_train_length)

    @cached_property
    def record_zone(self) -> tuple[float, float]:
        """The longest record zone of the line [m] (:func:`path_record_zone`): runs end when the last wheel has
        left it."""
        return path_record_zone(self.rp, self.geom.end, self.max_train_length)

    @cached_property
    def settlement_shape(self) -> np.ndarray:
        """Support settlement vector of the line's settlement pattern, scaled so that max |s| = 1 [-]."""
        spec = self.line.spec
        if self.line.mode is not None:  # a component search: its vertical part per unit of its variable
            return np.asarray(self.line.mode.vertical, dtype=float)
        if spec.settlement_profile is not None:
            s = np.asarray(spec.settlement_profile, dtype=float)
            peak = np.max(np.abs(s))
            return s / peak if peak > 0 else s
        return geometry.unit_settlement(self.geom.n_girders, spec.settled_pier)

    @cached_property
    def rail_domain(self) -> mapping.RailDomain:
        """Rail domain of the closed-form mapping."""
        return mapping.rail_domain(self.geom, self.rp.fastener.spacing, MAPPING_EXTENSION)

    @cached_property
    def unit_rail_deformation(self) -> np.ndarray:
        """Static rail deformation on the profile grid per 1 m of the settlement pattern [m/m]."""
        return mapping.rail_deformation_closed_form(
            self.rail_domain,
            self.geom,
            self.settlement_shape,
            series_stiffness_at(self.rp, self.geom, self.rail_domain.x_fasteners),
            self.rp.rail.bending_stiffness,
            self.profile_x,
        )

    def _rails_of(self, deformation: SupportDeformation) -> np.ndarray:
        """Per-rail static deformation (n_x, 4) of a support deformation on the profile grid [m]
        (:func:`settlecheck.excitation.deformation.rail_deformations`)."""
        a = self.rp.project.analysis
        return rail_deformations(
            self.rail_domain,
            self.geom,
            deformation,
            series_stiffness_at(self.rp, self.geom, self.rail_domain.x_fasteners),
            self.rp.rail.bending_stiffness,
            a.fastener_lateral_stiffness,
            a.rail_lateral_bending_stiffness,
            self.profile_x,
        )

    @cached_property
    def given_deformation(self) -> SupportDeformation | None:
        """The line's lateral displacement and tilt held in every run [m] (None when it gives neither, or in a
        component search, which scales its own mode)."""
        spec = self.line.spec
        if self.line.mode is not None or all(
            v is None for v in (spec.lateral_profile, spec.tilt_profile, spec.cross_settlement_profile)
        ):
            return None
        n = self.geom.n_girders + 1
        zero = np.zeros(n)
        lateral = zero if spec.lateral_profile is None else np.asarray(spec.lateral_profile, dtype=float)
        if spec.tilt_profile is not None:
            cross = cross_from_tilt(spec.tilt_profile)
        else:
            cross = zero if spec.cross_settlement_profile is None else np.asarray(spec.cross_settlement_profile)
        return SupportDeformation(zero, lateral, np.asarray(cross, dtype=float))

    @cached_property
    def extra_rail_deformation(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The part of the per-rail deformation beyond the common vertical profile (n_x, 4) [m]: (per unit of the
        search variable, held) -- the cross level (+-c/2 on the two rails) and the lateral deformation of a
        component search's mode and of the line's given lateral displacement and tilt; None for a deformation
        equal across the track and without a lateral part (then the spatial excitation is today's)."""
        mode, given = self.line.mode, self.given_deformation
        if mode is None and given is None:
            return None
        n = self.geom.n_girders + 1
        unit = np.zeros((len(self.profile_x), 4))
        if mode is not None:
            unit = self._rails_of(SupportDeformation(np.zeros(n), np.asarray(mode.lateral), np.asarray(mode.cross)))
        held = np.zeros_like(unit) if given is None else self._rails_of(given)
        return unit, held

    @cached_property
    def defect_profile(self) -> np.ndarray:
        """Deterministic defects on the profile grid [m]."""
        return defects.defects_profile(self.profile_x, self.rp.project.track.defects, self.rp.base_dir)

    def irregularity(self, realization: int) -> irregularity.ProfileSample | None:
        """Random irregularity sample of ``realization`` on the profile grid (None if no spectrum)."""
        key = ("irr", realization)
        if key not in self._cache:
            irr = self.rp.project.track.irregularity
            x = self.profile_x
            if self.rp.spectrum is not None:
                sample = irregularity.generate_sample(
                    self.rp.spectrum,
                    irr.band,
                    x[0],
                    x[-1] - x[0],
                    PROFILE_DX,
                    irr.seed,
                    realization,
                    method=irr.method,
                    ramp=0.0,
                    amplitudes=irr.amplitudes,
                    frame=irregularity_frame(x[0], x[-1]),
                )
                z = sample.z[: len(x)] * _ramp(x, self.run_start, irr.ramp)
                sample = irregularity.ProfileSample(
                    x[0], PROFILE_DX, z, sample.discrete_rms, sample.target_rms, sample.seed
                )
            elif irr.profile_csv is not None:
                xs, zs = irregularity.read_profile_csv(self.rp.base_dir / irr.profile_csv)
                z = np.interp(x, xs, zs, left=0.0, right=0.0) * _ramp(x, self.run_start, irr.ramp)
                sample = irregularity.ProfileSample(x[0], PROFILE_DX, z)
            else:
                sample = None
            self._cache[key] = sample
        return self._cache[key]

    def profile(self, settlement: float, realization: int | None) -> np.ndarray:
        """Total profile seen by the wheels [m]: irregularity + settlement * unit deformation + defects.

        ``realization=None`` gives the smooth track (no random irregularity).
        """
        z = self.defect_profile.copy()  # a new array, as with a settlement: callers may write into it
        if settlement != 0.0:  # without settlement the mapping is not needed (nor scipy, docs/performance.md)
            z = z + settlement * self.unit_rail_deformation
        if realization is not None:
            sample = self.irregularity(realization)
            if sample is not None:
                z = z + sample.z
        return z

    def lateral_component(self, component: str, realization: int) -> np.ndarray | None:
        """Random sample of one lateral irregularity component (alignment, cross level, gauge) of ``realization``
        on the profile grid [m], with the vertical profile's band, ramp and amplitudes and its own seed
        (:func:`settlecheck.excitation.rails.component_seed`); None when the component is off."""
        key = ("irr", component, realization)
        if key not in self._cache:
            sp = spatial_spectra(self.rp).get(component)
            irr = self.rp.project.track.irregularity
            z = None
            if sp is not None:
                x = self.profile_x
                sample = irregularity.generate_sample(
                    sp,
                    irr.band,
                    x[0],
                    x[-1] - x[0],
                    PROFILE_DX,
                    rails.component_seed(irr.seed, component),
                    realization,
                    method=irr.method,
                    ramp=0.0,
                    amplitudes=irr.amplitudes,
                    frame=irregularity_frame(x[0], x[-1]),
                )
                z = sample.z[: len(x)] * _ramp(x, self.run_start, irr.ramp)
            self._cache[key] = z
        return self._cache[key]

    def rail_excitation(self, settlement: float, realization: int | None) -> np.ndarray:
        """Excitation of the spatial model (n_x, 4): z_left, z_right, y_left, y_right [m]
        (:func:`settlecheck.excitation.rails.rail_excitation`). The vertical profile is :meth:`profile` (the
        settlement deformation and the defects on both rails); the lateral components are added for a random
        realization when ``[analysis] lateral_excitation`` is on."""
        v = self.profile(settlement, realization)
        comp = {c: np.zeros_like(v) for c in rails.COMPONENTS[1:]}
        if realization is not None and self.rp.project.analysis.lateral_excitation:
            for c in comp:
                z = self.lateral_component(c, realization)
                if z is not None:
                    comp[c] = z
        exc = rails.rail_excitation(v, comp["alignment"], comp["cross_level"], comp["gauge"])
        extra = self.extra_rail_deformation
        if extra is None:
            return exc
        return exc + settlement * extra[0] + extra[1]


def lateral_spectra_in_use(rp: ResolvedProject) -> dict:
    """The lateral components' spectra a study's random realizations use {component: SpectrumData}: on the
    spatial model with ``[analysis] lateral_excitation`` on, the components that are not off; else none."""
    if rp.project.analysis.model != "spatial" or not rp.project.analysis.lateral_excitation:
        return {}
    return {c: sp for c, sp in spatial_spectra(rp).items() if sp is not None}


def spatial_spectra(rp: ResolvedProject) -> dict:
    """Spectra of the lateral components of the spatial model {component: SpectrumData or None}.

    ``[track.irregularity] <component>_spectrum``: an id, ``"none"`` (off), or ``""`` -- the vertical spectrum's
    id with ``_vertical`` replaced by ``_<component>`` (``tbt3352_vertical`` -> ``tbt3352_alignment``, ...).
    """
    irr = rp.project.track.irregularity
    out = {}
    ids = library.list_ids("spectra")
    for comp in rails.COMPONENTS[1:]:
        key = f"track.irregularity.{comp}_spectrum"
        name = getattr(irr, f"{comp}_spectrum").strip().lower()
        if name == "none" or (name == "" and rp.spectrum is None):
            out[comp] = None
            continue
        if name == "":
            name = rp.spectrum.id.replace("_vertical", f"_{comp}")
            if name not in ids:
                raise InputError(
                    rp.file,
                    key,
                    f"no {comp} spectrum {name!r} derived from {rp.spectrum.id!r}; set one of "
                    f"{', '.join(i for i in ids if comp in i)} or 'none'",
                )
        sp = library.load("spectra", name, file=rp.file, key=key)
        if sp.component != comp:
            raise InputError(rp.file, key, f"spectrum {sp.id!r} is a {sp.component} spectrum, not {comp}")
        out[comp] = sp
    return out


def _ramp(x, x_start, length):
    if length <= 0:
        return np.where(x >= x_start, 1.0, 0.0)
    u = np.clip((x - x_start) / length, 0.0, 1.0)
    return 0.5 * (1 - np.cos(np.pi * u))


@dataclass
class StudyContext:
    """Per-study precomputed data: one :class:`LineContext` per line, one vehicle model per train."""

    rp: ResolvedProject
    lines: dict[str, LineContext]
    vehicles: dict[str, vehicle.VehicleModel]
    spatial: dict = field(default_factory=dict)
    """``[analysis] model = "spatial"``: train label -> (SpatialTrain, ContactArrays)."""
    time_step: TimeStep | None = None
    """The step of every run and how it was chosen (:func:`settlecheck.analysis.step_stability.resolve_time_step`);
    ``rp`` carries it as ``[analysis] dt_s``."""


def build_context(rp: ResolvedProject) -> StudyContext:
    """Build the study context of a resolved project (lazy: heavy arrays are computed on first use); its
    ``rp`` runs at the step :func:`settlecheck.analysis.step_stability.resolve_time_step` chooses or admits."""
    require_uniform_pad(rp)
    rp, time_step = resolve_time_step(rp)
    for ln in rp.lines:
        end = line_end(ln.girders, ln.spec.gap)
        lo = evaluation_extent(rp, end)[0] - rp.project.analysis.evaluation_margin
        if lo < -rp.project.analysis.run_in:
            raise InputError(
                rp.file,
                "analysis.run_in_m",
                f"value {rp.project.analysis.run_in:g} m: the evaluation zone of line {ln.spec.name!r} starts at "
                f"x = {lo:g} m (the first track-section boundary - evaluation_margin_m); allowed: run_in_m >= "
                f"{-lo:g} m, so that the train starts before the zone",
            )
    profile = rp.project.track.wheel_profile
    vehicles = {t.spec.name: vehicle.train_model(t.vehicle.car_sequence(t.spec.cars), profile) for t in rp.trains}
    longest = max(v.length for v in vehicles.values())
    lines = {ln.spec.name: LineContext(rp, ln, longest) for ln in rp.lines}
    if rp.project.analysis.model == "spatial":
        require_vertical_only_options_off(rp)
    spatial = spatial_trains(rp) if rp.project.analysis.model == "spatial" else {}
    if spatial:
        spatial_spectra(rp)  # bad lateral spectrum keys fail here, before any run
    return StudyContext(rp, lines, vehicles, spatial, time_step)


def require_vertical_only_options_off(rp: ResolvedProject) -> None:
    """Refuse, for ``[analysis] model = "spatial"``, the options only the vertical model carries: track sections
    (support stacks) and rigid contact."""
    a = rp.project.analysis
    if a.contact == "rigid":
        raise InputError(
            rp.file,
            "analysis.contact",
            "value 'rigid' with model = 'spatial': rigid contact is an option of the vertical model only; "
            "allowed with the spatial model: 'hertz'",
        )
    if rp.project.track.sections:
        raise InputError(
            rp.file,
            "track.section",
            f"{len(rp.project.track.sections)} track section(s) with model = 'spatial': support stacks and track "
            "sections are carried by the vertical model only; allowed with the spatial model: no [[track.section]] "
            "(the fastener spring everywhere)",
        )


def spatial_vehicle_of(rp: ResolvedProject, index: int):
    """The spatial data set (:class:`settlecheck.config.spatial_data.SpatialVehicleData`) of fleet entry ``index``:
    the one whose ``vertical_vehicle`` is the entry's vehicle id."""
    t = rp.trains[index]
    found = []
    for sid in library.list_ids("spatial_vehicles"):
        sp = library.load("spatial_vehicles", sid)
        if sp.vertical_vehicle == t.vehicle.id:
            return sp
        found.append(f"{sid} ({sp.vertical_vehicle})")
    raise InputError(
        rp.file,
        f"fleet[{index}].train",
        f"no spatial vehicle data for vehicle {t.vehicle.id!r} ([analysis] model = 'spatial'); spatial data sets "
        f"(vertical vehicle): {', '.join(found)}",
    )


def spatial_trains(rp: ResolvedProject) -> dict:
    """Spatial train model and contact arrays of every fleet entry {label: (SpatialTrain, ContactArrays)}
    (docs/spatial.md, 'Coupled spatial model'): the entry's own car data (variants and factors included) with the
    lateral data of its spatial data set; one contact table per profile pair, radius and rolling-circle spacing."""
    from settlecheck.contact.geometry import contact_table
    from settlecheck.contact.profiles import profile as profile_of
    from settlecheck.model.spatial_coupled import contact_arrays, spatial_train_model
    from settlecheck.model.spatial_vehicle import spatial_car
    from settlecheck.model.vehicle import hertz_constant

    a = rp.project.analysis
    tables: dict = {}
    out = {}
    for i, t in enumerate(rp.trains):
        sp = spatial_vehicle_of(rp, i)
        cars = t.vehicle.car_sequence(t.spec.cars)
        built: dict = {}
        scars = tuple(built.setdefault(id(c), spatial_car(c, sp.car)) for c in cars)
        r0 = float(cars[0].wheel_radius)
        g = hertz_constant(r0, rp.project.track.wheel_profile) if a.spatial_hertz == "wheel_profile" else None
        key = (sp.wheel_profile, sp.rail_profile, r0, sp.rolling_circle_spacing, a.friction, g)
        if key not in tables:
            ct = contact_table(
                profile_of(sp.wheel_profile),
                profile_of(sp.rail_profile),
                nominal_radius=r0,
                rolling_circle_spacing=sp.rolling_circle_spacing,
                y_max=CONTACT_TABLE_RANGE,
                dy=CONTACT_TABLE_STEP,
            )
            tables[key] = contact_arrays(ct, a.friction, g)
        out[t.spec.name] = (spatial_train_model(scars, cars, sp.rolling_circle_spacing / 2), tables[key])
    return out


CONTACT_TABLE_RANGE = 0.012
"""Lateral shift range +-y of the contact tables of the spatial model [m] (beyond the flange clearance)."""
CONTACT_TABLE_STEP = 1e-4
"""Step of the contact tables [m]."""
