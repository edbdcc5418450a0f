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

from settlecheck.config.project import ResolvedLine, ResolvedProject
from settlecheck.config.sections import evaluation_extent, line_end, require_uniform_pad, series_stiffness_at
from settlecheck.errors import InputError
from settlecheck.excitation import defects, geometry, irregularity, mapping
from settlecheck.model import girder, vehicle

PROFILE_DX = 0.025
"""Profile grid spacing [m]: linear interpolation error < 0.1 % at the 2 m wavelength."""
MAPPING_EXTENSION = 40.0
"""Rigid ground modelled beyond each line end in the settlement mapping [m] (converged, tested)."""
PROFILE_PAD_MARGIN = 40.0
"""Smallest window margin the profile and fastener grids are padded for [m]. The grids' extent (and so the
irregularity samples drawn on them) does not change with the rail window margin below this value: a smaller
margin shortens the rail window, not the excitation."""


@dataclass(frozen=True)
class PathExtent:
    """x range [m] that every run of the study can touch (rail windows of the longest train)."""

    x_min: float
    x_max: float


def study_extent(rp: ResolvedProject, line_end: float, max_train_length: float) -> PathExtent:
    """Extent of the profile and fastener grids for a line."""
    a = rp.project.analysis
    pad = max(a.window_margin, PROFILE_PAD_MARGIN) + 5.0
    hi = evaluation_extent(rp, line_end)[1]
    return PathExtent(-a.run_in - max_train_length - pad, hi + a.evaluation_margin + max_train_length + pad)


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
        """Profile grid [m]."""
        n = int(np.ceil((self.extent.x_max - self.extent.x_min) / PROFILE_DX)) + 1
        return self.extent.x_min + PROFILE_DX * np.arange(n)

    @cached_property
    def settlement_shape(self) -> np.ndarray:
        """Support settlement vector of the line's settlement pattern, scaled so that max |s| = 1 [-]."""
        spec = self.line.spec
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
                )
                z = sample.z[: len(x)] * _ramp(x, -self.rp.project.analysis.run_in, irr.ramp)
                sample = irregularity.ProfileSample(
                    x[0], PROFILE_DX, z, sample.discrete_rms, sample.target_rms, sample.seed
                )
            elif irr.profile_csv is not None:
                xs, zs = irregularity.read_profile_csv(self.rp.base_dir / irr.profile_csv)
                z = np.interp(x, xs, zs, left=0.0, right=0.0) * _ramp(x, -self.rp.project.analysis.run_in, irr.ramp)
                sample = irregularity.ProfileSample(x[0], PROFILE_DX, z)
            else:
                sample = None
            self._cache[key] = sample
        return self._cache[key]

    def profile(self, settlement: float, realization: int | None) -> np.ndarray:
        """Total profile seen by the wheels [m]: irregularity + settlement * unit deformation + defects.

        ``realization=None`` gives the smooth track (no random irregularity).
        """
        z = self.defect_profile + settlement * self.unit_rail_deformation
        if realization is not None:
            sample = self.irregularity(realization)
            if sample is not None:
                z = z + sample.z
        return z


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


def build_context(rp: ResolvedProject) -> StudyContext:
    """Build the study context of a resolved project (lazy: heavy arrays are computed on first use)."""
    require_uniform_pad(rp)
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
    return StudyContext(rp, lines, vehicles)
