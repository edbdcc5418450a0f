"""Cases of a study and the run of one case on the project's model.

A case is (train, speed, line, settlement, realization); ``realization=None`` is the smooth track.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from settlecheck.analysis.context import PROFILE_DX, LineContext, StudyContext
from settlecheck.analysis.simulate import Numerics, SimulationResult, Structure, TrackModel, run_lanes
from settlecheck.config.sections import evaluation_extent, rail_pad, stack_index, stacks_of
from settlecheck.model.coupled import SupportStacks, structure_on_grid, support_stacks
from settlecheck.units import to_kmh, to_mm, to_mrad

if TYPE_CHECKING:  # the spatial model's modules load its kernel and contact code: imported where run
    from settlecheck.analysis.spatial_simulate import LateralTrack, SpatialResult


@dataclass(frozen=True)
class Case:
    """One simulation case.

    Attributes
    ----------
    train : str
        Fleet label.
    speed : float
        [m/s].
    line : str
        Line name.
    settlement : float
        Scale of the line's settlement pattern [m] (the settled pier's settlement).
    realization : int or None
        Irregularity realization; None = smooth track.
    """

    train: str
    speed: float
    line: str
    settlement: float
    realization: int | None

    @property
    def label(self) -> str:
        """Human-readable case name."""
        irr = "smooth" if self.realization is None else f"realization {self.realization}"
        return (
            f"train {self.train}, {to_kmh(self.speed):.0f} km/h, line {self.line}, "
            f"settlement {to_mm(self.settlement):.3g} mm, {irr}"
        )


def numerics_of(ctx: StudyContext) -> Numerics:
    """Numerical settings from the project's [analysis]."""
    a = ctx.rp.project.analysis
    return Numerics(
        a.dt,
        a.elements_per_bay,
        a.window_margin,
        a.output_rate,
        a.divergence_factor,
        rail_gamma=a.rail_newmark_gamma,
        rail_beta=a.rail_newmark_beta,
        contact=a.contact,
    )


def track_of(ctx: StudyContext) -> TrackModel:
    """Rail and rail pad of the project (one rail): the track fastener, or with track sections the common top
    layer of their stacks (:func:`settlecheck.config.sections.require_uniform_pad`)."""
    k_p, c_p = rail_pad(ctx.rp)
    r = ctx.rp.rail
    return TrackModel(r.bending_stiffness, r.mass_per_length, k_p, c_p, ctx.rp.fastener.spacing)


def structure_of(lc: LineContext) -> Structure:
    """Fastener grid and girder modes of a line (built once per line)."""
    if "structure" not in lc._cache:
        lc._cache["structure"] = structure_on_grid(lc.geom, lc.line.girders, lc.fastener_grid[0])
    return lc._cache["structure"]


def supports_of(lc: LineContext) -> SupportStacks | None:
    """Support stacks of a line on its fastener grid (built once per line); None without track sections."""
    if not lc.rp.project.track.sections:
        return None
    if "supports" not in lc._cache:
        idx = stack_index(lc.rp.project.track.sections, lc.geom, lc.fastener_grid[0])
        lc._cache["supports"] = support_stacks(stacks_of(lc.rp), idx)
    return lc._cache["supports"]


def evaluation_zone(lc: LineContext) -> tuple[float, float]:
    """Evaluation zone: bridge +- the evaluation margin [m]; with ``evaluation_zone = "transitions"`` the
    track-section boundaries +- the margin too (:func:`settlecheck.config.sections.evaluation_extent`)."""
    m = lc.rp.project.analysis.evaluation_margin
    lo, hi = evaluation_extent(lc.rp, lc.geom.end)
    return lo - m, hi + m


def run_case(ctx: StudyContext, case: Case) -> SimulationResult:
    """Simulate one case: the train starts ``run_in`` before the bridge (earlier for an extended record,
    :attr:`LineContext.run_start`), in static equilibrium, and runs until its last wheel leaves the record zone
    (:attr:`LineContext.record_zone`, the evaluation zone or the longer record the rules need)."""
    return run_cases(ctx, [case])[0]


def run_cases(ctx: StudyContext, cases: Sequence[Case]) -> list[SimulationResult]:
    """Simulate cases of one (train, speed, line) group together, as lanes of one kernel call (they differ
    only in settlement and realization); each result equals that of :func:`run_case`."""
    if not cases:
        return []
    first = cases[0]
    if any((c.train, c.speed, c.line) != (first.train, first.speed, first.line) for c in cases):
        raise ValueError("run_cases needs cases of one (train, speed, line) group")
    lc = ctx.lines[first.line]
    veh = ctx.vehicles[first.train]
    a = ctx.rp.project.analysis
    if a.model == "spatial":
        return run_spatial_cases(ctx, cases)
    x0 = lc.run_start
    x_end = lc.record_zone[1] + veh.length
    duration = (x_end - x0) / first.speed
    return run_lanes(
        veh,
        track_of(ctx),
        structure_of(lc),
        lc.profile_x[0],
        PROFILE_DX,
        [lc.profile(c.settlement, c.realization) for c in cases],
        first.speed,
        x0,
        duration,
        numerics_of(ctx),
        [c.label for c in cases],
        supports_of(lc),
    )


def lateral_track_of(ctx: StudyContext) -> LateralTrack:
    """Lateral bending data of one rail from the project's [analysis] (spatial model)."""
    from settlecheck.analysis.spatial_simulate import LateralTrack

    a = ctx.rp.project.analysis
    return LateralTrack(a.rail_lateral_bending_stiffness, a.fastener_lateral_stiffness, a.fastener_lateral_damping)


def case_label(lc: LineContext, case: Case) -> str:
    """The case's name in messages; in a deformation search the amplitude of its mode in the mode's unit instead
    of a settlement (docs/pier-deformation.md)."""
    mode = lc.line.mode
    if mode is None:
        return case.label
    amplitude = to_mrad(case.settlement) if mode.unit == "mrad" else to_mm(case.settlement)
    return case.label.replace(
        f"settlement {to_mm(case.settlement):.3g} mm", f"{mode.name} amplitude {amplitude:.3g} {mode.unit}"
    )


def run_spatial_case(ctx: StudyContext, case: Case) -> SpatialResult:
    """Simulate one case on the spatial model (``[analysis] model = "spatial"``): same path, start and end as
    :func:`run_case`, the excitation of both rails from :meth:`LineContext.rail_excitation`."""
    return run_spatial_cases(ctx, [case])[0]


def run_spatial_cases(ctx: StudyContext, cases: Sequence[Case]) -> list[SpatialResult]:
    """Simulate cases of one (train, speed, line) group on the spatial model together, as lanes of one kernel
    call (:func:`settlecheck.analysis.spatial_simulate.run_spatial_lanes`); each result equals that of
    :func:`run_spatial_case`."""
    from settlecheck.analysis.spatial_simulate import run_spatial_lanes

    first = cases[0]
    lc = ctx.lines[first.line]
    train, contact = ctx.spatial[first.train]
    x0 = lc.run_start
    duration = (lc.record_zone[1] + train.length - x0) / first.speed
    return run_spatial_lanes(
        train,
        contact,
        track_of(ctx),
        lateral_track_of(ctx),
        structure_of(lc),
        lc.profile_x[0],
        PROFILE_DX,
        [lc.rail_excitation(c.settlement, c.realization) for c in cases],
        first.speed,
        x0,
        duration,
        numerics_of(ctx),
        [case_label(lc, c) for c in cases],
    )
