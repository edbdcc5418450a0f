"""Project file, schema version 1: TOML -> frozen dataclasses in SI units.

Sections: ``[project]``, ``[[line]]`` (one entry per girder line / span type), ``[track]``
(rail, fastener, irregularity, defects), ``[[fleet]]``, ``[rules]``, ``[analysis]``, ``[report]``,
``[compute]``. Keys carry their units (``speeds_kmh``, ``settlement_mm``); values are converted to
SI once, here. Library names are resolved into data objects (:class:`ResolvedProject`).
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
from dataclasses import dataclass
from pathlib import Path

from settlecheck.config import library, load_cases, sections
from settlecheck.config._schema import from_dict, spec
from settlecheck.config.deformation import (
    MAX_LATERAL_MM,
    MAX_TILT_MRAD,
    DeformationMode,
    DeformationSpec,
    check_line_profiles,
    check_project_deformation,
)
from settlecheck.config.textfile import parse_toml, read_user_file
from settlecheck.config.variants import VariantSpec
from settlecheck.config.verification import LoadedVerification, load_verification
from settlecheck.errors import InputError
from settlecheck.units import KMH, MM, MRAD, to_kmh

SCHEMA_VERSION = 1
MAX_PROFILE_SETTLEMENT_MM = 200.0
"""Largest |value| of ``settlement_profile_mm`` [mm]: ten times the largest code limit on a pier's settlement
(20 mm uniform settlement, ballastless track, TB 10621-2014); a larger value is taken for a unit mistake."""
PROFILE_DESIGN_TOLERANCE = 1e-9
"""Allowed difference between ``design_settlement_mm`` and the largest |settlement| of a profile [m]."""
MAX_TITLE = 200
"""Longest project name or report title [characters]: five lines of the cover's 20 pt heading."""
MAX_DESCRIPTION = 2000
"""Longest project description [characters] (printed under the title on the cover)."""
MAX_FIELD = 100
"""Longest cover-sheet field (author, document number, revision, names) [characters]."""


@dataclass(frozen=True, kw_only=True)
class ProjectInfo:
    """Project identification and the design question."""

    name: str = spec("name", max_length=MAX_TITLE, doc="project name (shown in the report)")
    description: str = spec("description", default="", max_length=MAX_DESCRIPTION)
    design_settlement: float | None = spec(
        "design_settlement_mm", unit=MM, ge=0, default=None, doc="settlement the design must tolerate (check gate)"
    )
    target_threshold: float | None = spec(
        "target_threshold_mm", unit=MM, gt=0, default=None, doc="the governing threshold must be at least this"
    )
    verdict_basis: str = spec(
        "verdict_basis",
        default="base",
        choices=("base", "envelope"),
        doc="critical settlement the verdict uses: the base data, or the lowest over the base and every variant",
    )


@dataclass(frozen=True, kw_only=True)
class LineSpec:
    """One line of simply supported girders (a span type of the study)."""

    name: str = spec("name", doc="label of this line, e.g. '32 m'")
    girder: str | None = spec("girder", default=None, doc="girder library id or data-file path")
    count: int | None = spec("count", ge=1, le=200, default=None, doc="number of girders of type 'girder'")
    girders: tuple[str, ...] | None = spec(
        "girders", default=None, min_items=1, doc="explicit sequence of girder ids/paths (instead of girder x count)"
    )
    gap: float = spec("gap_m", ge=0, le=2, doc="gap between adjacent girder ends")
    settled_pier: int | None = spec(
        "settled_pier", ge=0, default=None, doc="support index settled for the threshold search (0 = left abutment)"
    )
    settlement_profile: tuple[float, ...] | None = spec(
        "settlement_profile_mm",
        unit=MM,
        ge=-MAX_PROFILE_SETTLEMENT_MM,
        le=MAX_PROFILE_SETTLEMENT_MM,
        default=None,
        doc="settlement of every support, evaluated as given at the design check (negative = heave); the "
        "threshold search scales its shape",
    )
    settlement_range: tuple[float, ...] = spec(
        "settlement_range_mm", unit=MM, ge=0, default=(0.0, 0.030), doc="[min, max] of the threshold search"
    )
    lateral_profile: tuple[float, ...] | None = spec(
        "lateral_profile_mm",
        unit=MM,
        ge=-MAX_LATERAL_MM,
        le=MAX_LATERAL_MM,
        default=None,
        doc="lateral displacement of the bearings of every support, positive to the left (spatial model; held "
        "in every run; docs/pier-deformation.md)",
    )
    tilt_profile: tuple[float, ...] | None = spec(
        "tilt_profile_mrad",
        unit=MRAD,
        ge=-MAX_TILT_MRAD,
        le=MAX_TILT_MRAD,
        default=None,
        doc="rotation of every support about the track axis, positive left side up (spatial model; held in every run)",
    )
    cross_settlement_profile: tuple[float, ...] | None = spec(
        "cross_settlement_profile_mm",
        unit=MM,
        ge=-MAX_PROFILE_SETTLEMENT_MM,
        le=MAX_PROFILE_SETTLEMENT_MM,
        default=None,
        doc="settlement under the left rail minus that under the right rail at every support (instead of "
        "tilt_profile_mrad; spatial model)",
    )
    rayleigh_alpha: float | None = spec(
        "girder_rayleigh_alpha_per_s", ge=0, default=None, doc="Rayleigh C = alpha M + beta K for every girder"
    )
    rayleigh_beta: float | None = spec("girder_rayleigh_beta_s", ge=0, default=None, doc="Rayleigh beta (with alpha)")

    def _check(self, file, path):
        if (self.girder is None) == (self.girders is None):
            raise InputError(file, f"{path}.girder", "give either 'girder' with 'count' or 'girders' (a list)")
        if (self.rayleigh_alpha is None) != (self.rayleigh_beta is None):
            raise InputError(
                file,
                f"{path}.girder_rayleigh_{'beta_s' if self.rayleigh_beta is None else 'alpha_per_s'}",
                "missing: Rayleigh damping needs both girder_rayleigh_alpha_per_s and girder_rayleigh_beta_s",
            )
        if self.girder is not None and self.count is None:
            raise InputError(file, f"{path}.count", "missing required key (number of girders of type 'girder')")
        n = self.n_girders
        if self.settled_pier is None and self.settlement_profile is None:
            raise InputError(file, f"{path}.settled_pier", "give 'settled_pier' or 'settlement_profile_mm'")
        if self.settled_pier is not None and self.settlement_profile is not None:
            raise InputError(
                file,
                f"{path}.settled_pier",
                "give one of 'settled_pier' (threshold search) and 'settlement_profile_mm' (a given settlement "
                "of every support), not both",
            )
        if self.settled_pier is not None and self.settled_pier > n:
            raise InputError(
                file,
                f"{path}.settled_pier",
                f"value {self.settled_pier} is out of range; allowed: 0..{n} (supports of {n} girders)",
            )
        if self.settlement_profile is not None and len(self.settlement_profile) != n + 1:
            raise InputError(
                file,
                f"{path}.settlement_profile_mm",
                f"has {len(self.settlement_profile)} values; allowed: {n + 1} (one per support)",
            )
        check_line_profiles(self, file, path, n + 1)
        r = self.settlement_range
        if len(r) != 2 or not r[1] > r[0]:
            raise InputError(
                file, f"{path}.settlement_range_mm", f"value {[v / MM for v in r]} must be [min, max] with max > min"
            )

    @property
    def n_girders(self) -> int:
        """Number of girders in the line [-]."""
        return self.count if self.girders is None else len(self.girders)


@dataclass(frozen=True, kw_only=True)
class IrregularitySpec:
    """Random track irregularity (vertical profile)."""

    spectrum: str = spec("spectrum", doc="spectrum library id, or 'none'")
    band: tuple[float, ...] = spec("band_m", ge=0.1, default=(2.0, 120.0), doc="wavelength band [min, max]")
    seed: int = spec("seed", ge=0, default=20150202, doc="base seed; realization i uses (seed, i)")
    realizations: int = spec("realizations", ge=1, le=1000, default=1)
    method: str = spec("method", default="ifft", choices=("ifft", "harmonic"))
    amplitudes: str = spec(
        "amplitudes",
        default="deterministic",
        choices=("deterministic", "random"),
        doc="bin amplitudes: sqrt(2 S df) with random phases, or Rayleigh-distributed (Gaussian sample)",
    )
    ramp: float = spec("ramp_m", ge=0, default=50.0, doc="distance-based ramp-in length at the path start")
    alignment_spectrum: str = spec(
        "alignment_spectrum",
        default="",
        doc="spatial model: alignment spectrum id ('' = the vertical id with _alignment, 'none' = off)",
    )
    cross_level_spectrum: str = spec(
        "cross_level_spectrum",
        default="",
        doc="spatial model: cross-level spectrum id ('' = the vertical id with _cross_level, 'none' = off)",
    )
    gauge_spectrum: str = spec(
        "gauge_spectrum",
        default="",
        doc="spatial model: gauge spectrum id ('' = the vertical id with _gauge, 'none' = off)",
    )
    profile_csv: str | None = spec(
        "profile_csv", default=None, doc="measured profile CSV (x_m, z_mm) instead of a spectrum"
    )

    def _check(self, file, path):
        if len(self.band) != 2 or not self.band[1] > self.band[0]:
            raise InputError(file, f"{path}.band_m", f"value {list(self.band)} must be [min, max] with max > min")


@dataclass(frozen=True, kw_only=True)
class DefectSpec:
    """A deterministic profile defect (x measured from the start of the first girder)."""

    kind: str = spec("kind", choices=("cosine-dip", "step", "csv"))
    depth: float | None = spec("depth_mm", unit=MM, default=None, doc="dip depth (positive = rail lower)")
    length: float | None = spec("length_m", gt=0, default=None, doc="dip length")
    centre: float | None = spec("centre_m", default=None, doc="dip centre")
    height: float | None = spec("height_mm", unit=MM, default=None, doc="step height (positive = lower)")
    position: float | None = spec("position_m", default=None, doc="step start")
    ramp_length: float | None = spec("ramp_length_m", ge=0, default=None, doc="step ramp length")
    path: str | None = spec("path", default=None, doc="CSV file (x_m, z_mm)")

    def _check(self, file, path):
        need = {
            "cosine-dip": ("depth", "length", "centre"),
            "step": ("height", "position", "ramp_length"),
            "csv": ("path",),
        }[self.kind]
        keys = {f.name: f.metadata["key"] for f in dataclasses.fields(self)}
        for name in need:
            if getattr(self, name) is None:
                raise InputError(file, f"{path}.{keys[name]}", f"missing required key for kind '{self.kind}'")


REGIONS = ("approach", "bridge", "exit")
"""Named regions of a line: before the first girder (x < 0), on the bridge (0 <= x < end of the last girder),
after it."""


@dataclass(frozen=True, kw_only=True)
class TrackSectionSpec:
    """A stretch of track with one support stack: a named region or a chainage range [from_m, to_m).

    A range without ``from_m`` starts at -inf, one without ``to_m`` ends at +inf (x from the first girder) [m].
    """

    stack: str = spec("stack", doc="support-stack library id or data-file path")
    region: str | None = spec("region", default=None, choices=REGIONS, doc="approach, bridge or exit")
    from_x: float | None = spec("from_m", default=None, doc="start of a chainage range (none: from -inf)")
    to_x: float | None = spec("to_m", default=None, doc="end of a chainage range, exclusive (none: to +inf)")

    def _check(self, file, path):
        if (self.region is None) == (self.from_x is None and self.to_x is None):
            raise InputError(
                file, f"{path}.region", "give either 'region' (approach, bridge, exit) or 'from_m' and/or 'to_m'"
            )
        if self.from_x is not None and self.to_x is not None and not self.to_x > self.from_x:
            raise InputError(file, f"{path}.to_m", f"value {self.to_x:g} must be greater than from_m ({self.from_x:g})")


MAX_EMBANKMENT_SETTLEMENT_MM = 200.0
"""Largest embankment settlement amplitude [mm] (as :data:`MAX_PROFILE_SETTLEMENT_MM`: a larger value is taken for
a unit mistake)."""


@dataclass(frozen=True, kw_only=True)
class EmbankmentSpec:
    """Settlement of the track bed on the embankment next to the abutments (docs/embankment.md).

    A parametric shape rises from 0 at the abutment face to ``settlement_mm`` at ``length_m`` from it and stays
    there; a measured CSV (``x_m,z_mm``, x on the line's chainage, z the settlement, positive down) gives the bed
    off the bridge. The bed on the bridge is the deck: the abutment does not settle with the embankment.
    """

    shape: str = spec(
        "shape",
        choices=("linear", "cosine", "csv"),
        doc="linear or cosine ramp from the abutment over length_m, or a measured CSV (path)",
    )
    side: str | None = spec(
        "side",
        default=None,
        choices=("approach", "exit", "both"),
        doc="embankment(s) that settle (parametric shapes; default both); a CSV gives both sides by its chainage",
    )
    settlement: float | None = spec(
        "settlement_mm",
        unit=MM,
        ge=0,
        le=MAX_EMBANKMENT_SETTLEMENT_MM,
        default=None,
        doc="design settlement of the embankment far from the abutment (parametric shapes)",
    )
    length: float | None = spec(
        "length_m", gt=0, le=500, default=None, doc="distance from the abutment face to the full settlement"
    )
    path: str | None = spec("path", default=None, doc="measured settlement CSV (x_m, z_mm), shape = 'csv'")
    settlement_range: tuple[float, ...] = spec(
        "settlement_range_mm",
        unit=MM,
        ge=0,
        le=MAX_EMBANKMENT_SETTLEMENT_MM,
        default=(0.0, 0.030),
        doc="[0, max] of the embankment amplitude for the boundary table and the critical search",
    )

    def _check(self, file, path):
        need = ("path",) if self.shape == "csv" else ("settlement", "length")
        keys = {f.name: f.metadata["key"] for f in dataclasses.fields(self)}
        for name in need:
            if getattr(self, name) is None:
                raise InputError(file, f"{path}.{keys[name]}", f"missing required key for shape '{self.shape}'")
        unused = {"path", "settlement", "length"} - set(need) | ({"side"} if self.shape == "csv" else set())
        for name in sorted(unused):
            if getattr(self, name) is not None:
                why = " (a CSV's chainage says which embankment settles: x < 0 approach, x > end exit)"
                raise InputError(
                    file,
                    f"{path}.{keys[name]}",
                    f"not used with shape '{self.shape}'{why if name == 'side' else ''}; remove it",
                )
        r = self.settlement_range
        if len(r) != 2 or not r[1] > r[0] or r[0] != 0.0:
            raise InputError(
                file,
                f"{path}.settlement_range_mm",
                f"value {[v / MM for v in r]} must be [0, max] with max > 0: the boundary table and the critical "
                "search start at the level embankment",
            )
        if self.settlement is not None and self.settlement > r[1]:
            raise InputError(
                file,
                f"{path}.settlement_mm",
                f"value {self.settlement / MM:g} lies outside {path}.settlement_range_mm {[v / MM for v in r]}; "
                "allowed: 0 to the range's max (the boundary table and the critical search cover the design level)",
            )


@dataclass(frozen=True, kw_only=True)
class TrackSpec:
    """Ballastless track on the bridge."""

    rail: str = spec("rail", default="chn60", doc="rail library id or path")
    fastener: str = spec("fastener", default="double_block_default", doc="fastener library id or path")
    fastener_stiffness: float | None = spec(
        "fastener_stiffness_MN_per_m", unit=1e6, gt=0, default=None, doc="override of the fastener stiffness"
    )
    fastener_damping: float | None = spec("fastener_damping_kNs_per_m", unit=1e3, ge=0, default=None)
    fastener_spacing: float | None = spec("fastener_spacing_m", gt=0.1, le=2, default=None)
    track_type: str = spec(
        "track_type",
        default="ballastless",
        choices=("ballastless", "ballasted"),
        doc="selects the track-type specific rules",
    )
    support_off_bridge: str = spec("support_off_bridge", default="rigid", choices=("rigid",))
    wheel_profile: str = spec(
        "wheel_profile", default="worn", choices=("worn", "conical"), doc="tread for the Hertz constant G"
    )
    irregularity: IrregularitySpec = spec("irregularity", default=IrregularitySpec(spectrum="none"))
    defects: tuple[DefectSpec, ...] = spec("defects", default=())
    sections: tuple[TrackSectionSpec, ...] = spec(
        "section", default=(), doc="support stack along the line (none: the fastener spring everywhere)"
    )
    embankment: EmbankmentSpec | None = spec(
        "embankment", default=None, doc="settlement of the track bed on the embankments next to the abutments"
    )


@dataclass(frozen=True, kw_only=True)
class SpeedRange:
    """A speed range, inclusive."""

    start: float = spec("start", unit=KMH, gt=0, le=600)
    stop: float = spec("stop", unit=KMH, gt=0, le=600)
    step: float = spec("step", unit=KMH, gt=0)


@dataclass(frozen=True, kw_only=True)
class FleetEntry:
    """One train of the fleet."""

    train: str | None = spec("train", default=None, doc="vehicle library id or data-file path")
    vehicle: library.VehicleData | None = spec("vehicle", default=None, doc="inline vehicle data")
    label: str | None = spec("label", default=None, doc="name used in tables (default: the train id)")
    cars: int = spec("cars", ge=1, le=20, doc="number of cars")
    speeds: tuple[float, ...] | None = spec("speeds_kmh", unit=KMH, gt=0, le=600, min_items=1, default=None)
    speed_range: SpeedRange | None = spec("speed_range_kmh", default=None)
    load_cases: str = spec(
        "load_cases",
        default="listed",
        choices=("listed", "acceptance"),
        doc="listed: the given speeds; acceptance: also a sweep up to check_speed_kmh in speed_step_kmh steps, "
        "with every resonance speed of the girders and cars (docs/load-cases.md)",
    )
    check_speed: float | None = spec(
        "check_speed_kmh",
        unit=KMH,
        gt=0,
        le=600,
        default=None,
        doc="top of the sweep (default 1.2 x the highest speed)",
    )
    speed_step: float = spec(
        "speed_step_kmh", unit=KMH, gt=0, le=50, default=10 * KMH, doc="step of the acceptance sweep"
    )

    def _check(self, file, path):
        if (self.train is None) == (self.vehicle is None):
            raise InputError(file, f"{path}.train", "give either 'train' (library id or path) or a [vehicle] table")
        if (self.speeds is None) == (self.speed_range is None):
            raise InputError(file, f"{path}.speeds_kmh", "give either 'speeds_kmh' (a list) or 'speed_range_kmh'")
        r = self.speed_range
        if r is not None and not r.stop >= r.start:
            raise InputError(file, f"{path}.speed_range_kmh.stop", f"value {to_kmh(r.stop):g} is below start")
        if self.check_speed is not None and self.check_speed < max(self.speed_list) - 1e-9:
            raise InputError(
                file,
                f"{path}.check_speed_kmh",
                f"value {to_kmh(self.check_speed):g} is below the highest speed {to_kmh(max(self.speed_list)):g} km/h; "
                f"allowed: >= {to_kmh(max(self.speed_list)):g}",
            )
        if self.speeds is not None:
            _refuse_duplicates(file, f"{path}.speeds_kmh", [round(to_kmh(v), 6) for v in self.speeds], "speed", "km/h")

    @property
    def speed_list(self) -> tuple[float, ...]:
        """Speeds [m/s]."""
        if self.speeds is not None:
            return self.speeds
        r = self.speed_range
        n = int(round((r.stop - r.start) / r.step + 1e-9))
        return tuple(r.start + i * r.step for i in range(n + 1))

    @property
    def name(self) -> str:
        """Label in tables."""
        return self.label or (self.train if self.train else self.vehicle.id)


@dataclass(frozen=True, kw_only=True)
class RulesSpec:
    """Rule sets and limit overrides."""

    sets: tuple[str, ...] = spec("sets", default=("tb10621-2014",), min_items=1, doc="rule set names or paths")
    overrides: dict[str, float] = spec("overrides", default=None, doc="rule id -> new limit (rule's unit)")
    grades: dict[str, str] = spec(
        "grades",
        default=None,
        doc="classification id -> required grade (e.g. CN.GB5599_2019.W = 'good'); default the code's acceptance grade",
    )
    verification: str | None = spec(
        "verification",
        default=None,
        doc="verification file of the limits (records of values read in the codes), relative to the project file",
    )

    def _check(self, file, path):
        _refuse_duplicates(file, f"{path}.sets", [s.lower() for s in self.sets], "rule set")


def _refuse_duplicates(file: str, key: str, values: list, what: str, unit: str = "") -> None:
    """A list given twice the same value would run and report every case twice (duplicate JUnit cases): an
    input error naming the first repeated value."""
    seen = set()
    for i, v in enumerate(values):
        if v in seen:
            raise InputError(
                file,
                f"{key}[{i}]",
                f"{what} {f'{v:g} {unit}' if unit else repr(v)} is listed twice; allowed: each {what} once "
                "(remove the repeat)",
            )
        seen.add(v)


@dataclass(frozen=True, kw_only=True)
class AnalysisSpec:
    """Numerical settings."""

    dt: float = spec(
        "dt_s",
        gt=0,
        le=1e-3,
        default=2.5e-4,
        doc="time step; not given: the largest step up to 2.5e-4 s that the stability check admits",
    )
    dt_given: bool = False
    """True if the file gives ``dt_s`` (a given step the stability check refuses is an input error; without
    it the study takes the largest admitted step, settlecheck.analysis.step_stability)."""
    rail_newmark_gamma: float = spec(
        "rail_newmark_gamma", ge=0.5, le=0.6, default=0.505, doc="Newmark gamma of the rail (0.5: no numerical damping)"
    )
    rail_newmark_beta: float = spec(
        "rail_newmark_beta", gt=0, le=0.5, default=0.25250625, doc="Newmark beta of the rail, >= (gamma + 0.5)^2 / 4"
    )
    elements_per_bay: int = spec("elements_per_bay", ge=1, le=4, default=2, doc="rail elements per fastener bay")
    window_margin: float = spec(
        "window_margin_m", ge=5, le=200, default=15.0, doc="rail window beyond the first and last wheel"
    )
    run_in: float = spec("run_in_m", ge=0, default=80.0, doc="plain track before the first girder")
    evaluation_margin: float = spec(
        "evaluation_margin_m", ge=0, default=30.0, doc="evaluation zone = bridge +- this margin"
    )
    evaluation_zone: str = spec(
        "evaluation_zone",
        default="bridge",
        choices=("bridge", "transitions"),
        doc="bridge: the girders +- evaluation_margin_m; transitions: also every track-section boundary +- the margin",
    )
    method: str = spec("method", default="superposition", choices=("superposition", "brute-force"))
    contact: str = spec(
        "contact",
        default="hertz",
        choices=("hertz", "rigid"),
        doc="wheel-rail contact: Hertz spring, or rigid (wheel follows rail + profile, force from equilibrium)",
    )
    reference_settlement: float = spec(
        "reference_settlement_mm", unit=MM, gt=0, default=0.010, doc="d_ref of the per-unit-settlement run"
    )
    grid_step: float = spec(
        "settlement_grid_step_mm", unit=MM, gt=0, default=0.005, doc="settlement grid for plots and brute force"
    )
    characteristic: str = spec(
        "characteristic",
        default="min",
        choices=("min", "mean", "mean-k-sigma"),
        doc="statistic of d* over realizations (mean-k-sigma: mean - k s, at least 3 realizations)",
    )
    characteristic_k: float = spec("characteristic_k", ge=0, le=5, default=1.645, doc="k of the mean-k-sigma statistic")
    verify: str = spec("verify", default="governing", choices=("governing", "all", "none"))
    output_rate: float = spec("output_rate_hz", gt=0, default=2000.0, doc="rate of the stored time histories")
    deformation_threshold: float = spec(
        "deformation_threshold_mm", unit=MM, gt=0, default=1e-4, doc="|z_r| bound of the deformation length"
    )
    divergence_factor: float = spec(
        "divergence_factor", gt=1, default=10.0, doc="contact force > factor x P0 is treated as divergence"
    )
    model: str = spec(
        "model",
        default="vertical",
        choices=("vertical", "spatial"),
        doc="vertical: per-rail vertical model; spatial: 35-DOF cars on two rails with lateral dynamics",
    )
    friction: float = spec(
        "friction_coefficient", gt=0, le=1, default=0.3, doc="wheel-rail friction coefficient (spatial model)"
    )
    spatial_hertz: str = spec(
        "spatial_hertz",
        default="profiles",
        choices=("profiles", "wheel_profile"),
        doc="Hertz constant of the spatial model: from the wheel/rail profiles, or the vertical model's "
        "[track] wheel_profile constant",
    )
    lateral_excitation: bool = spec(
        "lateral_excitation", default=True, doc="spatial model: alignment, cross level and gauge irregularities on"
    )
    rail_lateral_bending_stiffness: float = spec(
        "rail_lateral_bending_stiffness_MNm2",
        unit=1e6,
        gt=0,
        default=2.059e11 * 5.24e-6,
        doc="rail E I_z (spatial model; CHN60: I_z = 5.24e-6 m^4, Zhai 2020)",
    )
    fastener_lateral_stiffness: float = spec(
        "fastener_lateral_stiffness_MN_per_m",
        unit=1e6,
        gt=0,
        default=30e6,
        doc="lateral pad stiffness per rail seat (spatial model; Zhai 2020 standard track)",
    )
    fastener_lateral_damping: float = spec(
        "fastener_lateral_damping_kNs_per_m",
        unit=1e3,
        ge=0,
        default=50e3,
        doc="lateral pad damping per rail seat (spatial model; Zhai 2020 standard track)",
    )


SPATIAL_ONLY_ANALYSIS_KEYS = (
    "friction_coefficient",
    "spatial_hertz",
    "lateral_excitation",
    "rail_lateral_bending_stiffness_MNm2",
    "fastener_lateral_stiffness_MN_per_m",
    "fastener_lateral_damping_kNs_per_m",
)
"""``[analysis]`` keys that only the spatial model (``model = "spatial"``) reads."""


@dataclass(frozen=True, kw_only=True)
class RevisionEntry:
    """One row of the report's revision history."""

    revision: str = spec("revision", doc="revision index, e.g. 'A' or '01'")
    date: str = spec("date", doc="date of the revision, YYYY-MM-DD ('' if not given)")
    description: str = spec("description", doc="what the revision changed")
    by: str = spec("by", doc="who made the revision")

    def _check(self, file, path):
        if not self.revision.strip():
            raise InputError(file, f"{path}.revision", "must not be empty")
        if self.date:
            try:
                datetime.date.fromisoformat(self.date)
            except ValueError:
                raise InputError(
                    file, f"{path}.date", f"value {self.date!r} is not a date; allowed: YYYY-MM-DD"
                ) from None


@dataclass(frozen=True, kw_only=True)
class ReportSpec:
    """Report settings."""

    title: str | None = spec(
        "title", default=None, max_length=MAX_TITLE, doc="report title (default: the project name)"
    )
    author: str = spec("author", default="", max_length=MAX_FIELD, doc="author line under the title")
    document_number: str = spec(
        "document_number", default="", max_length=MAX_FIELD, doc="document number on the cover sheet"
    )
    revisions: tuple[RevisionEntry, ...] = spec(
        "revision",
        default=(),
        doc="revision history ([[report.revision]]); the last entry is the revision on the cover sheet. A plain "
        "string (revision = 'A') gives the revision index alone",
    )
    prepared_by: str = spec("prepared_by", default="", max_length=MAX_FIELD, doc="name in the cover's 'prepared' box")
    checked_by: str = spec("checked_by", default="", max_length=MAX_FIELD, doc="name in the cover's 'checked' box")
    approved_by: str = spec("approved_by", default="", max_length=MAX_FIELD, doc="name in the cover's 'approved' box")
    pdf: bool = spec("pdf", default=True, doc="write report.pdf beside report.html")
    profile_settlements: tuple[float, ...] = spec(
        "profile_settlements_mm",
        unit=MM,
        gt=0,
        default=(0.005, 0.010, 0.015, 0.020, 0.025, 0.030),
        doc="settlements of the rail-deformation figure",
    )

    @property
    def revision(self) -> str:
        """The current revision index (the last of the history; '' without one)."""
        return self.revisions[-1].revision if self.revisions else ""

    @property
    def draft(self) -> bool:
        """Whether the report is an unchecked draft: the 'checked' or the 'approved' name is empty."""
        return not (self.checked_by.strip() and self.approved_by.strip())


@dataclass(frozen=True, kw_only=True)
class ComputeSpec:
    """Execution settings."""

    jobs: int = spec("jobs", ge=0, le=1024, default=0, doc="worker processes (0 = all cores)")
    scheduler: str | None = spec("scheduler", default=None, doc="Dask scheduler address tcp://host:port")
    cache_dir: str = spec("cache_dir", default=".settlecheck-cache", doc="result cache (relative to the file)")
    connect_timeout: float = spec(
        "connect_timeout_s", gt=0, le=600, default=10.0, doc="time allowed to connect to the Dask scheduler"
    )


@dataclass(frozen=True, kw_only=True)
class Project:
    """A settlecheck project (schema version 1)."""

    schema_version: int = spec("schema_version", ge=1, le=SCHEMA_VERSION)
    project: ProjectInfo = spec("project")
    line: tuple[LineSpec, ...] = spec("line", min_items=1, doc="one [[line]] table per girder line")
    fleet: tuple[FleetEntry, ...] = spec(
        "fleet", min_items=1, doc="one [[fleet]] table per train: train, cars, speeds_kmh"
    )
    track: TrackSpec = spec("track", default=TrackSpec())
    rules: RulesSpec = spec("rules", default=RulesSpec())
    analysis: AnalysisSpec = spec("analysis", default=AnalysisSpec())
    report: ReportSpec = spec("report", default=ReportSpec())
    compute: ComputeSpec = spec("compute", default=ComputeSpec())
    variants: tuple[VariantSpec, ...] = spec("variants", default=(), doc="data variants run beside the base")
    deformation: DeformationSpec | None = spec(
        "deformation", default=None, doc="thresholds of the lateral displacement and tilt of the settled pier"
    )

    def _check(self, file, path):
        vnames = [v.name for v in self.variants]
        if len(set(vnames)) != len(vnames) or "base" in vnames:
            raise InputError(file, "variants", f"variant names must be unique and not 'base', got {vnames}")
        names = [ln.name for ln in self.line]
        if len(set(names)) != len(names):
            raise InputError(file, "line", f"line names must be unique, got {names}")
        labels = [f.name for f in self.fleet]
        if len(set(labels)) != len(labels):
            raise InputError(file, "fleet", f"train labels must be unique, got {labels}; set 'label'")
        check_profile_design(self, file)
        check_project_deformation(self, file)


def profile_peak(line: LineSpec) -> float | None:
    """Largest |settlement| of a line's ``settlement_profile_mm`` [m] (None without a profile): the settlement
    the design check of the profile is at, and what its critical settlement d* measures (the profile scaled)."""
    if line.settlement_profile is None:
        return None
    return max(abs(v) for v in line.settlement_profile)


def check_profile_design(proj: Project, file: str) -> None:
    """A given settlement profile is the design state of its line, so ``design_settlement_mm`` must be its
    largest |settlement| (or absent: then that value is the design settlement); one project checks one design
    settlement, so every profile must share it, and a line with ``settled_pier`` beside profiles needs it given.

    Raises
    ------
    InputError
        Naming both keys and their values.
    """
    peaks = [(i, profile_peak(ln)) for i, ln in enumerate(proj.line) if ln.settlement_profile is not None]
    if not peaks:
        return
    for i, peak in peaks:
        if peak == 0:
            raise InputError(
                file,
                f"line[{i}].settlement_profile_mm",
                "every value is 0: nothing settles; allowed: at least one support with a settlement (or heave) "
                f"of up to {MAX_PROFILE_SETTLEMENT_MM:g} mm",
            )
    design = proj.project.design_settlement
    i0, p0 = peaks[0]
    if design is not None:
        for i, peak in peaks:
            if abs(peak - design) > PROFILE_DESIGN_TOLERANCE:
                raise InputError(
                    file,
                    "project.design_settlement_mm",
                    f"value {design / MM:g} mm contradicts line[{i}].settlement_profile_mm = "
                    f"{[round(v / MM, 9) for v in proj.line[i].settlement_profile]}, whose largest |settlement| is "
                    f"{peak / MM:g} mm: the profile is checked as given, so the design settlement is {peak / MM:g} mm; "
                    f"allowed: design_settlement_mm = {peak / MM:g} or no design_settlement_mm",
                )
        return
    for i, peak in peaks[1:]:
        if abs(peak - p0) > PROFILE_DESIGN_TOLERANCE:
            raise InputError(
                file,
                f"line[{i}].settlement_profile_mm",
                f"largest |settlement| {peak / MM:g} mm differs from line[{i0}].settlement_profile_mm's "
                f"{p0 / MM:g} mm: a project checks one design settlement; allowed: profiles with the same largest "
                "|settlement| (or one project per profile)",
            )
    for i, ln in enumerate(proj.line):
        if ln.settled_pier is not None:
            raise InputError(
                file,
                "project.design_settlement_mm",
                f"missing: line[{i}] settles support {ln.settled_pier} and needs a design settlement, which is not "
                f"taken from line[{i0}].settlement_profile_mm silently; allowed: design_settlement_mm = {p0 / MM:g} "
                "(the profile's largest |settlement|)",
            )


def with_profile_design(proj: Project) -> Project:
    """``proj`` with the design settlement of its settlement profiles when ``design_settlement_mm`` is absent
    (:func:`check_profile_design` has made sure they agree)."""
    peaks = [profile_peak(ln) for ln in proj.line if ln.settlement_profile is not None]
    if not peaks or proj.project.design_settlement is not None:
        return proj
    return dataclasses.replace(proj, project=dataclasses.replace(proj.project, design_settlement=peaks[0]))


def design_settlement_source(proj: Project) -> str | None:
    """Where the design settlement comes from, in words (None without one)."""
    i = next((i for i, ln in enumerate(proj.line) if ln.settlement_profile is not None), None)
    if i is not None:
        return f"largest |settlement| of line[{i}].settlement_profile_mm (the profile is checked as given)"
    return None if proj.project.design_settlement is None else "project.design_settlement_mm"


@dataclass(frozen=True)
class ResolvedLine:
    """A line with its girders resolved to data."""

    spec: LineSpec
    girders: tuple[library.GirderData, ...]
    mode: DeformationMode | None = None
    """The deformation a component search scales instead of the settlement pattern (None: the line's own
    pattern; :mod:`settlecheck.study.deformation`)."""


@dataclass(frozen=True)
class ResolvedTrain:
    """A fleet entry with its vehicle resolved to data.

    With ``load_cases = "acceptance"`` the ``spec``'s speeds are the acceptance sweep
    (:func:`settlecheck.config.load_cases.acceptance_sweep`); ``operating`` keeps the speeds the file gives.
    """

    spec: FleetEntry
    vehicle: library.VehicleData
    operating: tuple[float, ...] = ()
    """The speeds of the project file [m/s] (the operating speeds)."""
    check_speed: float = 0.0
    """Top of the acceptance sweep [m/s] (:func:`settlecheck.config.load_cases.check_speed`)."""
    resonances: tuple = ()
    """Resonance speeds of the train on the study's girders up to the check speed
    (:class:`settlecheck.config.load_cases.Resonance`)."""


@dataclass(frozen=True)
class ResolvedProject:
    """A validated project with every library reference resolved."""

    project: Project
    file: str
    base_dir: Path
    input_sha256: str
    rail: library.RailData
    fastener: library.FastenerData
    spectrum: library.SpectrumData | None
    lines: tuple[ResolvedLine, ...]
    trains: tuple[ResolvedTrain, ...]
    stacks: tuple[library.StackData, ...] = ()
    """Support stacks of ``project.track.sections`` in that order (empty without sections; see
    :func:`settlecheck.config.sections.stacks_of`)."""
    verification: LoadedVerification | None = None
    """The ``[rules] verification`` file (None: no limit is verified)."""
    record_need: tuple[float, float] = (0.0, 0.0)
    """Longest minimum record of the project's dynamic rules: (duration [s], length [m]) of track a car must run
    over in the evaluated record (:func:`settlecheck.rules.evaluate.with_record_need`; (0, 0) until set). The
    simulated path is extended to carry it (:func:`settlecheck.analysis.context.record_zone`)."""

    def train(self, name: str) -> ResolvedTrain:
        """The fleet entry labelled ``name``."""
        for t in self.trains:
            if t.spec.name.lower() == name.lower():
                return t
        raise InputError(
            self.file, "--train", f"unknown train {name!r}; fleet: {', '.join(t.spec.name for t in self.trains)}"
        )


def _train_load_cases(fl: FleetEntry, veh: library.VehicleData, lines: list[ResolvedLine]) -> ResolvedTrain:
    """A fleet entry with its check speed, resonance speeds and (``load_cases = "acceptance"``) speed sweep."""
    operating = fl.speed_list
    v_check = load_cases.check_speed(operating, fl.check_speed)
    girders = [g for ln in lines for g in ln.girders]
    res = load_cases.resonance_speeds(girders, load_cases.car_lengths(veh, fl.cars), min(operating), v_check)
    if fl.load_cases == "acceptance":
        swept = load_cases.acceptance_sweep(operating, v_check, fl.speed_step, res)
        fl = dataclasses.replace(fl, speeds=swept, speed_range=None)
    return ResolvedTrain(fl, veh, operating, v_check, res)


def _migrate(data: dict, file: str) -> dict:
    """Migration hook: bring an older schema version up to :data:`SCHEMA_VERSION`."""
    version = data.get("schema_version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise InputError(file, "schema_version", f"missing or not an integer (got {version!r}); allowed: 1")
    if version < 1:
        raise InputError(file, "schema_version", f"value {version} is out of range; allowed: 1..{SCHEMA_VERSION}")
    if version > SCHEMA_VERSION:
        raise InputError(
            file,
            "schema_version",
            f"value {version} is newer than this settlecheck (supports <= {SCHEMA_VERSION}); upgrade settlecheck",
        )
    migrations: dict[int, callable] = {}  # version -> function(dict) -> dict of version + 1
    while data["schema_version"] < SCHEMA_VERSION:
        data = migrations[data["schema_version"]](data)
    return data


def scaffold_text(sample: str, name: str) -> str:
    """Project file text for ``settlecheck init``: the sample text, comments kept, with the ``name`` key of
    ``[project]`` set to ``name`` (a TOML basic string)."""
    out, section, done = [], "", False
    for line in sample.splitlines(keepends=True):
        stripped = line.strip()
        if stripped.startswith("["):
            section = stripped
        elif not done and section == "[project]" and stripped.split("=")[0].strip() == "name":
            escaped = name.replace("\\", "\\\\").replace('"', '\\"')
            line = f'name = "{escaped}"\n'
            done = True
        out.append(line)
    return "".join(out)


def _revision_shorthand(data: dict) -> dict:
    """``[report] revision = "C"`` (the index alone, as before the history) -> a history of that one revision."""
    rep = data.get("report")
    if isinstance(rep, dict) and isinstance(rep.get("revision"), str):
        index = rep["revision"]
        entries = [{"revision": index, "date": "", "description": "", "by": ""}] if index.strip() else []
        data = {**data, "report": {**rep, "revision": entries}}
    return data


def parse_project(text: str, file: str = "<inline>") -> Project:
    """Parse and validate project TOML text (no library resolution)."""
    data = parse_toml(text, file)
    proj = from_dict(Project, _revision_shorthand(_migrate(data, file)), file)
    if isinstance(data.get("analysis"), dict) and "dt_s" in data["analysis"]:
        proj = dataclasses.replace(proj, analysis=dataclasses.replace(proj.analysis, dt_given=True))
    return with_profile_design(proj)


def load_project(path: str | Path) -> ResolvedProject:
    """Load, validate and resolve a project file.

    Raises
    ------
    InputError
        For any problem with the file, naming the key path, value and allowed range.
    """
    path = Path(path)
    file = str(path)
    raw, text = read_user_file(path, "project file")
    proj = parse_project(text, file)
    return resolve(proj, file, path.parent, hashlib.sha256(raw).hexdigest())


def resolve(proj: Project, file: str, base_dir: Path, sha: str) -> ResolvedProject:
    """Resolve library names of ``proj`` into data sets."""
    t = proj.track
    rail = library.load(
        "rails",
        t.rail.lower() if not t.rail.endswith(".toml") else t.rail,
        base_dir=base_dir,
        file=file,
        key="track.rail",
    )
    fast = library.load(
        "fasteners",
        t.fastener.lower() if not t.fastener.endswith(".toml") else t.fastener,
        base_dir=base_dir,
        file=file,
        key="track.fastener",
    )
    fast = dataclasses.replace(
        fast,
        stiffness=t.fastener_stiffness or fast.stiffness,
        damping=fast.damping if t.fastener_damping is None else t.fastener_damping,
        spacing=t.fastener_spacing or fast.spacing,
    )
    irr = t.irregularity
    spectrum = None
    if irr.spectrum.lower() != "none":
        spectrum = library.load("spectra", irr.spectrum.lower(), file=file, key="track.irregularity.spectrum")
        if spectrum.component != "vertical":
            raise InputError(
                file,
                "track.irregularity.spectrum",
                f"spectrum {spectrum.id!r} is a "
                f"{spectrum.component} spectrum; the vertical model needs a vertical profile spectrum",
            )
    if irr.profile_csv is not None and spectrum is not None:
        raise InputError(file, "track.irregularity.profile_csv", "give either a spectrum or a profile CSV, not both")
    lines = []
    for i, ln in enumerate(proj.line):
        names = ln.girders if ln.girders is not None else (ln.girder,) * ln.count
        gs = tuple(
            library.load(
                "girders",
                n.lower() if not n.endswith(".toml") else n,
                base_dir=base_dir,
                file=file,
                key=f"line[{i}].girder{'s' if ln.girders else ''}",
            )
            for n in names
        )
        if ln.rayleigh_alpha is not None:  # the line's Rayleigh damping replaces the girders' damping
            gs = tuple(
                dataclasses.replace(g, rayleigh_alpha=ln.rayleigh_alpha, rayleigh_beta=ln.rayleigh_beta) for g in gs
            )
        lines.append(ResolvedLine(ln, gs))
    trains = []
    for i, fl in enumerate(proj.fleet):
        if fl.vehicle is not None:
            veh = fl.vehicle
        else:
            name = fl.train if fl.train.endswith(".toml") else fl.train.lower()
            veh = library.load("vehicles", name, base_dir=base_dir, file=file, key=f"fleet[{i}].train")
        trains.append(_train_load_cases(fl, veh, lines))
    stacks = sections.resolve_stacks(t.sections, fast, lines, base_dir, file)
    if t.embankment is not None and not t.sections:
        raise InputError(
            file,
            "track.embankment",
            "an embankment settlement needs the track sections it settles: add [[track.section]] entries (e.g. "
            "region = 'approach', 'bridge', 'exit' with their support stacks; docs/embankment.md)",
        )
    verification = None
    if proj.rules.verification is not None:
        vp = Path(proj.rules.verification)
        verification = load_verification(vp if vp.is_absolute() else base_dir / vp, file, "rules.verification")
    return ResolvedProject(
        proj, file, base_dir, sha, rail, fast, spectrum, tuple(lines), tuple(trains), stacks, verification
    )
