"""Pre-flight checks: everything ``run`` verifies before its first simulation, in one place.

``settlecheck validate`` and every command that simulates (``run``, ``report``, ``check``) call
:func:`preflight`, so a project that validates does not fail later for a reason that was knowable before
the first run, and both report the same message. The checks, in order:

1. the data files and their contents (measured profile CSV, defect CSVs: header, rows, finite values,
   strictly increasing x), each error naming the project file and the key that references the CSV;
   the design settlement inside every searched settlement range;
2. the coverage of the measured profile: it must span the whole path any wheel runs over, from the rear
   wheel at the start of the run-in to the leading wheel at the end of the run-out; every deterministic
   defect must overlap that path;
3. the stability of the numerical settings (``dt_s``, ``elements_per_bay``) for every train, and of the
   explicit integration of every girder mode and vehicle mode
   (:mod:`settlecheck.analysis.explicit_stability`);
4. the size of the study: estimated peak memory of one worker, the number of simulated runs and the CPU
   time, refused above :data:`MAX_MEMORY_BYTES`, :data:`MAX_RUNS` and :data:`MAX_CPU_SECONDS` unless forced.

Every failure is an :class:`~settlecheck.errors.InputError` (exit code 2) naming the file, the key path,
the value and the allowed range.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from settlecheck.analysis.cases import numerics_of, structure_of, supports_of, track_of
from settlecheck.analysis.context import PROFILE_DX, StudyContext, build_context
from settlecheck.analysis.explicit_stability import (
    describe,
    describe_vehicle,
    unstable_girder_mode,
    unstable_vehicle_mode,
)
from settlecheck.analysis.simulate import check_stability, check_supports, check_window_margin
from settlecheck.analysis.transition import expected_runs
from settlecheck.config.project import ResolvedProject
from settlecheck.config.sections import line_end
from settlecheck.config.variants import affected_trains
from settlecheck.errors import InputError, NumericalError
from settlecheck.excitation.embankment import bed_shape
from settlecheck.excitation.irregularity import read_profile_csv
from settlecheck.units import HOUR, to_hours, to_mm

MAX_MEMORY_BYTES = 2 * 1024**3
"""Largest accepted estimated peak memory of one worker process [B] (2 GiB) without ``--force``."""
MAX_RUNS = 20_000
"""Largest accepted number of simulated runs of a study [-] without ``--force`` (about 4 h on 2 cores at
the measured 0.75 s per run of the full sample study)."""
MAX_CPU_SECONDS = 8 * HOUR
"""Largest accepted estimated CPU time of the simulations of a study [s] without ``--force``: 8 CPU hours,
the 4 h on 2 cores that :data:`MAX_RUNS` stands for at the default time step; a small ``dt_s`` reaches it with
few runs."""
SECONDS_PER_LANE_STEP = 5.8e-6
"""Measured cost of one time step of one lane [s] on the benchmark case (8 cars, 2 elements per bay, 15 m
window margin: 0.116 s per lane-run of 20 000 steps in an 8-lane call; README, "Performance"), the unit of the
run-time estimate."""
BENCHMARK_WINDOW_M = 8 * 25.0 + 2 * 15.0
"""Rail window of that benchmark [m] (8 cars of 25 m and two 15 m margins): the cost of a step scales with the
window's rail DOFs."""
_BYTES = 8
"""Bytes per float64 value [B]."""
_PROFILE_ARRAYS = 6
"""Arrays of profile-grid length held at once per line besides the realizations [-]: grid, unit
deformation, defects, the summed profile and the complex spectrum of the irregularity synthesis (2)."""


@dataclass(frozen=True)
class StudySize:
    """Size estimate of a study.

    Attributes
    ----------
    groups : int
        (train, speed, line) groups [-].
    runs : int
        Simulated runs, estimated [-] (superposition: 2 + realizations per group, plus one verification run
        per train; brute force: every settlement grid point of every realization).
    memory_bytes : int
        Estimated peak memory of one worker [B]: profile and fastener grids of every line plus the time
        histories of the longest run.
    time_step : TimeStep or None
        The step of every run and how it was chosen (:mod:`settlecheck.analysis.step_stability`).
    cpu_seconds : float
        Estimated CPU time of the simulations [s]: runs x time steps of the slowest run x the measured cost of
        a step (:data:`SECONDS_PER_LANE_STEP`, scaled with the rail window and the elements per bay).
    """

    groups: int
    runs: int
    memory_bytes: int
    time_step: object = None
    cpu_seconds: float = 0.0


def preflight(rp: ResolvedProject, *, method: str | None = None, force: bool = False) -> StudySize:
    """Run every check that precedes the first simulation; returns the size estimate.

    Parameters
    ----------
    rp : ResolvedProject
        The loaded project.
    method : str, optional
        Override of ``[analysis] method`` ("superposition" or "brute-force").
    force : bool
        Accept a study above :data:`MAX_MEMORY_BYTES` or :data:`MAX_RUNS`.

    Raises
    ------
    InputError
        The first failed check, naming the file, the key path, the value and the allowed range.
    """
    ctx = build_context(rp)
    check_data_files(rp)
    check_design_settlement(rp)
    check_profile_coverage(ctx)
    check_defects_on_path(ctx)
    check_numerics(ctx)
    size = dataclasses.replace(study_size(ctx, method or rp.project.analysis.method), time_step=ctx.time_step)
    if not force:
        check_size(rp, size)
    return size


def read_referenced_csv(rp: ResolvedProject, key: str, relpath: str) -> tuple[np.ndarray, np.ndarray]:
    """Read a profile CSV referenced by the project; returns x [m] and z [m].

    Parameters
    ----------
    rp : ResolvedProject
        The loaded project.
    key : str
        Key path of the reference in the project file, e.g. ``track.irregularity.profile_csv``.
    relpath : str
        The value of that key (relative to the project file's directory).

    Raises
    ------
    InputError
        Naming the project file, the key path and its value, then the CSV file and line that is wrong.
    """
    try:
        return read_profile_csv(rp.base_dir / relpath)
    except InputError as exc:
        where = f"{exc.file}: {exc.key}" if exc.key else exc.file
        raise InputError(rp.file, f'{key} = "{relpath}"', f"{where}: {exc.message}") from None


def check_data_files(rp: ResolvedProject) -> None:
    """Read the measured profile, every defect CSV and the measured embankment bed (errors name the project file,
    the key path, the CSV file and its line)."""
    irr = rp.project.track.irregularity
    if irr.profile_csv is not None:
        read_referenced_csv(rp, "track.irregularity.profile_csv", irr.profile_csv)
    for i, d in enumerate(rp.project.track.defects):
        if d.kind == "csv":
            read_referenced_csv(rp, f"track.defects[{i}].path", d.path)
    emb = rp.project.track.embankment
    if emb is not None and emb.path is not None:
        read_referenced_csv(rp, "track.embankment.path", emb.path)
        for ln in rp.lines:  # a settlement off the bridge of every line
            try:
                bed_shape(emb, rp.base_dir, line_end(ln.girders, ln.spec.gap))
            except InputError as exc:
                where = f"{exc.file}: {exc.key}" if exc.key else exc.file
                raise InputError(rp.file, f'track.embankment.path = "{emb.path}"', f"{where}: {exc.message}") from None


def check_design_settlement(rp: ResolvedProject) -> None:
    """The design settlement must lie inside the settlement range of every searched line.

    The threshold search, the governing-case verification run and the contact-loss check cover the
    settlement range only; a design settlement beyond it would be judged by superposition outside every
    simulated state, so it is refused rather than extrapolated. On a line with a settlement profile the range
    is one of the profile's largest |settlement| (its shape scaled), and the design state is the profile.
    """
    d = rp.project.project.design_settlement
    if d is None:
        return
    for i, ln in enumerate(rp.project.line):
        lo, hi = ln.settlement_range
        if not lo <= d <= hi:
            key, what = "project.design_settlement_mm", "value"
            if ln.settlement_profile is not None:
                key, what = f"line[{i}].settlement_profile_mm", "largest |settlement| (the design settlement)"
            raise InputError(
                rp.file,
                key,
                f"{what} {to_mm(d):g} mm lies outside line[{i}].settlement_range_mm = [{to_mm(lo):g}, {to_mm(hi):g}] "
                f"(line {ln.name!r}); allowed: {to_mm(lo):g} <= design_settlement_mm <= {to_mm(hi):g}. Widen "
                "the settlement range to cover the design settlement (the search and its verification run "
                "cover the range only)",
            )


def simulated_path(ctx: StudyContext) -> tuple[float, float]:
    """x range [m] the wheels run over in any run of the study: from the rear wheel of the longest train at
    the start (the run start - train length) to its leading wheel at the end (run-out past the record zone)."""
    length = max(v.length for v in ctx.vehicles.values())
    x_end = max(lc.record_zone[1] for lc in ctx.lines.values())
    return min(lc.run_start for lc in ctx.lines.values()) - length, x_end + length


def check_profile_coverage(ctx: StudyContext) -> None:
    """A measured profile must cover the whole simulated path (a profile that misses the track would
    silently leave it smooth)."""
    rp = ctx.rp
    irr = rp.project.track.irregularity
    if irr.profile_csv is None:
        return
    path = rp.base_dir / irr.profile_csv
    xs, _ = read_referenced_csv(rp, "track.irregularity.profile_csv", irr.profile_csv)
    lo, hi = simulated_path(ctx)
    if xs[0] > lo or xs[-1] < hi:
        raise InputError(
            str(path),
            "x_m",
            f"covers x = {xs[0]:g} .. {xs[-1]:g} m; the simulated path needs at least {lo:g} .. {hi:g} m "
            "(from the rear wheel of the longest train at the start of the run-in to its leading wheel at the "
            f"end of the run-out; x from the start of the first girder); referenced by {rp.file}: "
            "track.irregularity.profile_csv",
        )


def check_defects_on_path(ctx: StudyContext) -> None:
    """Every deterministic defect must act on the simulated path (a dip or a step the wheels never reach would
    be silently ignored; a step before the path's start only shifts the whole profile)."""
    rp = ctx.rp
    lo, hi = simulated_path(ctx)
    where = f"the simulated path {lo:g} .. {hi:g} m (x from the start of the first girder)"
    for i, d in enumerate(rp.project.track.defects):
        key = f"track.defects[{i}]"
        if d.kind == "cosine-dip" and (d.centre + d.length / 2 <= lo or d.centre - d.length / 2 >= hi):
            raise InputError(
                rp.file,
                f"{key}.centre_m",
                f"value {d.centre:g} m: the dip ({d.centre - d.length / 2:g} .. {d.centre + d.length / 2:g} m) lies "
                f"entirely off {where}; allowed: a dip that overlaps it",
            )
        if d.kind == "step" and (d.position >= hi or d.position + d.ramp_length <= lo):
            raise InputError(
                rp.file,
                f"{key}.position_m",
                f"value {d.position:g} m: the step (ramp {d.position:g} .. {d.position + d.ramp_length:g} m) lies "
                f"entirely off {where}; allowed: a step whose ramp ends after {lo:g} m and starts before {hi:g} m",
            )
        if d.kind == "csv":
            xs, _ = read_referenced_csv(rp, f"{key}.path", d.path)
            if xs[-1] <= lo or xs[0] >= hi:
                raise InputError(
                    rp.file,
                    f'{key}.path = "{d.path}"',
                    f"the defect covers x = {xs[0]:g} .. {xs[-1]:g} m, entirely off {where} (it is zero outside its "
                    "range); allowed: a defect that overlaps the path",
                )


def check_numerics(ctx: StudyContext) -> None:
    """Stability of ``dt_s`` and ``elements_per_bay`` for every train (the simulation's own check)."""
    a = ctx.rp.project.analysis
    track = track_of(ctx)
    numerics = numerics_of(ctx)
    for name, veh in ctx.vehicles.items():
        bad = unstable_vehicle_mode(a.dt, veh)
        if bad is not None:
            i, fl = next((i, f) for i, f in enumerate(ctx.rp.project.fleet) if f.name == name)
            key = f"fleet[{i}].vehicle" if fl.vehicle is not None else f"fleet[{i}].train"
            raise InputError(ctx.rp.file, key, f"train {name} refused: {describe_vehicle(bad, a.dt)}")
        try:
            check_stability(numerics, track, veh)
        except NumericalError as exc:
            raise InputError(
                ctx.rp.file,
                "analysis",
                f"dt_s = {a.dt:g}, elements_per_bay = {a.elements_per_bay} refused for train {name}: {exc}",
            ) from None
    try:
        check_window_margin(numerics, track)
    except NumericalError as exc:
        raise InputError(ctx.rp.file, "analysis.window_margin_m", f"value {a.window_margin:g} refused: {exc}") from None
    check_girder_modes(ctx)
    for lc in ctx.lines.values():
        sup = supports_of(lc)
        if sup is None:
            continue
        try:
            check_supports(numerics, track, sup, structure_of(lc))
        except NumericalError as exc:
            raise InputError(
                ctx.rp.file, "analysis.dt_s", f"value {a.dt:g} refused on line {lc.line.spec.name!r}: {exc}"
            ) from None


def check_girder_modes(ctx: StudyContext) -> None:
    """The highest girder mode must be stable at ``dt_s`` (:mod:`settlecheck.analysis.explicit_stability`)."""
    a = ctx.rp.project.analysis
    track = track_of(ctx)
    for i, ln in enumerate(ctx.rp.project.line):
        lc = ctx.lines[ln.name]
        bad = unstable_girder_mode(a.dt, track, structure_of(lc))
        if bad is None:
            continue
        g = lc.line.girders[bad.girder]
        key = f"line[{i}].girders[{bad.girder}]" if ln.girders is not None else f"line[{i}].girder"
        raise InputError(
            ctx.rp.file,
            key,
            f"girder {g.id!r} (line {ln.name!r}) with modes = {g.modes} refused: {describe(bad, a.dt)}",
        )


def deformation_runs(rp, per_group: float) -> float:
    """Runs of the ``[deformation]`` searches [-]: each sweeps the base groups again (``per_group`` runs each) and
    verifies every reached rule (one run per group counted)."""
    d = rp.project.deformation
    if d is None:
        return 0.0
    searches = ("lateral" in d.components) + ("tilt" in d.components)
    searches += d.directions - 1 if "interaction" in d.components else 0  # the 90 deg ray is the lateral search
    groups = sum(len(t.spec.speed_list) for t in rp.trains) * len(rp.lines)
    return searches * groups * (per_group + 1)


def study_size(ctx: StudyContext, method: str) -> StudySize:
    """Estimate the number of runs and the peak memory of one worker (see :class:`StudySize`)."""
    rp = ctx.rp
    a = rp.project.analysis
    irr = rp.project.track.irregularity
    n_real = irr.realizations if rp.spectrum is not None else 1
    speeds = {t.spec.name: len(t.spec.speed_list) for t in rp.trains}
    groups = sum(speeds.values()) * len(rp.lines)
    for v in rp.project.variants:  # each data variant sweeps the trains it can change again
        groups += sum(speeds[name] for name in affected_trains(rp, v)) * len(rp.lines)
    if method == "superposition":
        runs = groups * (2 + (n_real if (rp.spectrum is not None or irr.profile_csv is not None) else 0))
        runs += len(rp.trains) if a.verify == "governing" else 0
    else:
        per_line = [
            int(np.floor((ln.spec.settlement_range[1] - ln.spec.settlement_range[0]) / a.grid_step)) + 2
            for ln in rp.lines
        ]
        runs = groups // len(rp.lines) * n_real * sum(per_line)
    runs += deformation_runs(rp, runs / groups if groups else 0.0)
    runs += expected_runs(ctx, n_real)
    memory = 0
    for lc in ctx.lines.values():
        ext = lc.extent
        span = ext.x_max - ext.x_min
        n_profile = span / PROFILE_DX + 1
        n_modes = max(g.modes for g in lc.line.girders)
        n_fast = span / rp.fastener.spacing + 3
        memory += _BYTES * (n_profile * (_PROFILE_ARRAYS + n_real) + n_fast * (2 + n_modes))
    path_lo, path_hi = simulated_path(ctx)
    v_min = min(min(t.spec.speed_list) for t in rp.trains)
    n_out = (path_hi - path_lo) / v_min * a.output_rate
    n_cols = max(4 * v.n_cars + len(v.wheel_dof) for v in ctx.vehicles.values())
    n_girders = max(len(ln.girders) for ln in rp.lines)
    memory += _BYTES * n_out * (n_cols + 2 * n_girders + 2)
    return StudySize(groups, int(runs), int(memory), cpu_seconds=cpu_seconds(ctx, int(runs)))


def cpu_seconds(ctx: StudyContext, runs: int) -> float:
    """Estimated CPU time [s] of ``runs`` runs at the slowest speed (see :class:`StudySize`)."""
    a = ctx.rp.project.analysis
    path_lo, path_hi = simulated_path(ctx)
    length = max(v.length for v in ctx.vehicles.values())
    v_min = min(min(t.spec.speed_list) for t in ctx.rp.trains)
    steps = (path_hi - path_lo - length) / v_min / a.dt
    window = (length + 2 * a.window_margin) / BENCHMARK_WINDOW_M * a.elements_per_bay / 2
    return runs * steps * SECONDS_PER_LANE_STEP * window


def check_size(rp: ResolvedProject, size: StudySize) -> None:
    """Refuse a study above :data:`MAX_MEMORY_BYTES`, :data:`MAX_RUNS` or :data:`MAX_CPU_SECONDS` (the user
    may ``--force``)."""
    if size.memory_bytes > MAX_MEMORY_BYTES:
        a = rp.project.analysis
        raise InputError(
            rp.file,
            "analysis",
            f"run_in_m = {a.run_in:g}, output_rate_hz = {a.output_rate:g}: the study needs an estimated "
            f"{size.memory_bytes / 1024**3:.1f} GiB per worker (profile grids over the simulated path and the "
            f"time histories of the slowest run); allowed: <= {MAX_MEMORY_BYTES / 1024**3:g} "
            "GiB. Shorten run_in_m / the lines, lower output_rate_hz, or pass --force",
        )
    if size.runs > MAX_RUNS:
        i, fl = max(enumerate(rp.project.fleet), key=lambda e: len(e[1].speed_list))
        key = "speeds_kmh" if fl.speeds is not None else "speed_range_kmh"
        raise InputError(
            rp.file,
            f"fleet[{i}].{key}",
            f"{len(fl.speed_list)} speeds: the study needs about {size.runs} simulated runs ({size.groups} "
            f"train-speed-line groups); allowed: "
            f"<= {MAX_RUNS}. Use fewer speeds, trains or realizations, or pass --force",
        )
    if size.cpu_seconds > MAX_CPU_SECONDS:
        a = rp.project.analysis
        raise InputError(
            rp.file,
            "analysis.dt_s",
            f"value {a.dt:g} s: the study's {size.runs} runs need an estimated {to_hours(size.cpu_seconds):.3g} CPU "
            f"hours (at {SECONDS_PER_LANE_STEP:g} s per time step of the benchmark); allowed: <= "
            f"{to_hours(MAX_CPU_SECONDS):g} CPU hours. The default dt_s = 2.5e-4 s is converged to 0.5 %; use a "
            "larger dt_s, fewer runs, or pass --force",
        )
