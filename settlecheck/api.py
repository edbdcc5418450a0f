"""The public Python API of settlecheck (exported from :mod:`settlecheck`; documented in docs/api.md).

Arguments at this edge carry their unit in the name (``speed_kmh``, ``settlement_mm``); every returned
object holds SI values (:class:`~settlecheck.results.StudyResult`,
:class:`~settlecheck.analysis.simulate.SimulationResult`). The command line is a thin layer over these
functions. Bad arguments raise :class:`~settlecheck.errors.InputError` naming the argument, the value and
the allowed range.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from settlecheck.analysis.cases import Case, evaluation_zone, run_case
from settlecheck.analysis.context import build_context
from settlecheck.analysis.indices import summary
from settlecheck.analysis.preflight import preflight
from settlecheck.analysis.simulate import SimulationResult
from settlecheck.analysis.step_stability import resolve_time_step
from settlecheck.analysis.threads import one_blas_thread
from settlecheck.config import project as _project
from settlecheck.config.project import ResolvedProject
from settlecheck.errors import InputError
from settlecheck.units import from_kmh, from_mm

if TYPE_CHECKING:  # the study, the report and their libraries load where used (a fast `validate`, `simulate`)
    from settlecheck.report.files import ReportFiles
    from settlecheck.results import DesignCheck, StudyResult

ARGUMENTS = "<arguments>"
"""File name used in the errors of bad API arguments."""

MAX_SPEED_KMH = 600.0
"""Upper bound of a simulated speed [km/h] (the project schema's bound of ``speeds_kmh``)."""
MAX_SETTLEMENT_MM = 500.0
"""Upper bound of a simulated settlement [mm]."""


def load_project(path: str | Path) -> ResolvedProject:
    """Load, validate and resolve a project file.

    Parameters
    ----------
    path : str or Path
        The project TOML file.

    Returns
    -------
    ResolvedProject
        The project in SI units with every library data set resolved.

    Raises
    ------
    InputError
        For any problem with the file, naming the key path, the value and the allowed range.
    """
    return _project.load_project(path)


def study_project(project: ResolvedProject | str | Path) -> ResolvedProject:
    """The resolved project with the minimum record of its rules
    (:func:`settlecheck.rules.evaluate.with_record_need`)."""
    from settlecheck.rules.evaluate import active_rules, with_record_need
    from settlecheck.rules.registry import RuleRegistry

    rp = project if isinstance(project, ResolvedProject) else load_project(project)
    try:
        active = active_rules(RuleRegistry.discover(), rp)
    except InputError:
        return rp  # the same error is raised by the checks that follow, in their order (preflight first)
    return with_record_need(rp, active)


def run_study(
    project: ResolvedProject | str | Path,
    *,
    jobs: int | None = None,
    scheduler=None,
    use_cache: bool = True,
    cache_dir: str | None = None,
    progress: bool | None = None,
    method: str | None = None,
    force: bool = False,
) -> StudyResult:
    """Run the threshold study: every critical settlement, the governing case and the design check.

    The checks of ``settlecheck validate`` (data files, profile coverage, numerical stability, study size)
    run first, so a study never starts on input that would fail part-way.

    Parameters
    ----------
    project : ResolvedProject or path
        A loaded project or the path of its file.
    jobs : int, optional
        Worker processes, >= 0 (default: the project's ``[compute] jobs``; 0 = all cores, 1 = serial).
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler address (``tcp://host:8786``) or client.
    use_cache : bool
        Read and write the result cache (``[compute] cache_dir``).
    cache_dir : str, optional
        Another cache directory.
    progress : bool, optional
        Progress line on stderr (default: on a terminal outside CI).
    method : str, optional
        ``"superposition"`` or ``"brute-force"`` instead of ``[analysis] method``.
    force : bool
        Accept a study above the size limits (memory, number of runs).

    Returns
    -------
    StudyResult
        Typed results in SI units; ``to_json()`` gives the results.json dictionary.
    """
    if jobs is not None and jobs < 0:
        raise InputError(ARGUMENTS, "jobs", f"value {jobs} out of range; allowed: >= 0")
    if method is not None and method not in ("superposition", "brute-force"):
        raise InputError(ARGUMENTS, "method", f"value {method!r}; allowed: 'superposition', 'brute-force'")
    rp = study_project(project)
    preflight(rp, method=method, force=force)
    from settlecheck.study import run_study as _run_study

    with one_blas_thread():  # the kernel's core is not shared with idle BLAS threads
        return _run_study(
            rp,
            jobs=jobs,
            scheduler=scheduler,
            use_cache=use_cache,
            cache_dir=cache_dir,
            progress=progress,
            method=method,
        )


def simulation_case(
    project: ResolvedProject,
    train: str,
    speed_kmh: float,
    settlement_mm: float = 0.0,
    realization: int | None = 0,
    line: str | None = None,
) -> Case:
    """The case of one simulation, with every argument checked.

    Parameters
    ----------
    project : ResolvedProject
        A loaded project.
    train : str
        Fleet label (case-insensitive).
    speed_kmh : float
        Speed, 0 < v <= 600 [km/h].
    settlement_mm : float
        Settlement of the settled pier, 0..500 [mm] (scales the line's settlement pattern).
    realization : int or None
        Irregularity realization 0..n-1; None or -1 for a smooth track.
    line : str, optional
        Line name (default: the first line).

    Returns
    -------
    Case
        In SI units.
    """
    t = project.train(train)
    if not 0 < speed_kmh <= MAX_SPEED_KMH:
        raise InputError(
            ARGUMENTS, "speed_kmh", f"value {speed_kmh} out of range; allowed: 0 < v <= {MAX_SPEED_KMH:g} km/h"
        )
    if not 0 <= settlement_mm <= MAX_SETTLEMENT_MM:
        raise InputError(
            ARGUMENTS, "settlement_mm", f"value {settlement_mm} out of range; allowed: 0..{MAX_SETTLEMENT_MM:g} mm"
        )
    names = [ln.spec.name for ln in project.lines]
    line = line or names[0]
    if line not in names:
        raise InputError(ARGUMENTS, "line", f"unknown line {line!r}; lines: {', '.join(names)}")
    n_real = project.project.track.irregularity.realizations
    if realization is not None and not -1 <= realization < n_real:
        raise InputError(ARGUMENTS, "realization", f"value {realization} out of range; allowed: -1..{n_real - 1}")
    real = None if realization is None or realization < 0 else realization
    return Case(t.spec.name, from_kmh(speed_kmh), line, from_mm(settlement_mm), real)


def simulate(
    project: ResolvedProject | str | Path,
    train: str,
    speed_kmh: float,
    settlement_mm: float = 0.0,
    realization: int | None = 0,
    line: str | None = None,
) -> SimulationResult:
    """Simulate one train at one speed over one line.

    Parameters are those of :func:`simulation_case`; ``project`` may also be a path.

    Returns
    -------
    SimulationResult
        Time histories in SI units (car-body accelerations [m/s^2], wheel-rail forces [N], girder
        displacements [m], ...).
    """
    rp = study_project(project)
    case = simulation_case(rp, train, speed_kmh, settlement_mm, realization, line)
    rp, _ = resolve_time_step(rp, (case.speed,))  # the moving window at this speed too
    with one_blas_thread():
        return run_case(build_context(rp), case)


def indices(project: ResolvedProject, result: SimulationResult, line: str | None = None) -> dict[str, float]:
    """Summary indices of a simulation in the evaluation zone of its line (unit in each key name).

    Parameters
    ----------
    project : ResolvedProject
        The project the result was simulated on.
    result : SimulationResult
        From :func:`simulate`.
    line : str, optional
        Line name (default: the first line).
    """
    ctx = build_context(project)
    lc = ctx.lines[line or project.lines[0].spec.name]
    return summary(result, evaluation_zone(lc))


def evaluation_zone_of(project: ResolvedProject, line: str | None = None) -> tuple[float, float]:
    """Evaluation zone of a line: bridge +- the evaluation margin [m]."""
    ctx = build_context(project)
    return evaluation_zone(ctx.lines[line or project.lines[0].spec.name])


def write_results(study: StudyResult, outdir: str | Path) -> Path:
    """Write results.json and the governing time histories (``governing_<train>.npz``) to ``outdir``.

    Returns
    -------
    Path
        The results.json file.
    """
    from settlecheck.report import files
    from settlecheck.study.report_data import with_governing_runs

    with one_blas_thread():  # as the study: the same rounding in its late computations (excitation, histories)
        files.write_results(with_governing_runs(study), Path(outdir))
    return Path(outdir) / "results.json"


def write_report(study: StudyResult, outdir: str | Path, pdf: bool | None = None) -> ReportFiles:
    """Write report.html, report.pdf (optional), results.json and the governing time histories.

    The study computes what the report shows beyond results.json first
    (:func:`settlecheck.study.report_data.with_report_data`: the governing runs, channels, refinement runs and
    natural frequencies, from its result cache when there); the report only formats it.

    Parameters
    ----------
    study : StudyResult
        From :func:`run_study`.
    outdir : str or Path
        Output directory (created).
    pdf : bool, optional
        Write the PDF (default: the project's ``[report] pdf``).

    Returns
    -------
    ReportFiles
        The paths written and, if the PDF could not be written, why.
    """
    from settlecheck.report import files
    from settlecheck.study.report_data import with_report_data

    with one_blas_thread():  # as the study: the same rounding in its late computations (excitation, histories)
        return files.write_report(with_report_data(study), Path(outdir), pdf=pdf)


def reproduce(results: str | Path, run=None):
    """Re-run the study of an archived results.json against the current installation and compare every value.

    Parameters
    ----------
    results : str or Path
        The archived results.json; its project file must be at the recorded path with the recorded SHA-256.
    run : callable, optional
        ``run(project_path) -> StudyResult`` (default: :func:`run_study` without the cache, in this process, with
        the archived method).

    Returns
    -------
    settlecheck.report.reproduce.Reproduction
        Values compared, the differences (JSON path, archived, current), changed inputs and environment.
    """
    from settlecheck.report.reproduce import reproduce as _reproduce

    if run is None:
        method = archived_method(results)

        def run(path):
            return run_study(load_project(path), jobs=1, use_cache=False, method=method)

    return _reproduce(results, run)


def archived_method(results: str | Path) -> str:
    """The threshold method (``superposition`` or ``brute-force``) an archived results.json was computed with."""
    from settlecheck.report.reproduce import read_archive

    return read_archive(results)["method"]


def require_check_inputs(project: ResolvedProject) -> None:
    """Raise :class:`InputError` unless the project sets a design settlement or a target threshold."""
    pj = project.project.project
    if pj.design_settlement is None and pj.target_threshold is None:
        raise InputError(
            project.file,
            "project.design_settlement_mm",
            "check needs project.design_settlement_mm or project.target_threshold_mm",
        )


def check(project_or_study: ResolvedProject | StudyResult | str | Path, **study_options) -> DesignCheck:
    """The CI verdict: every rule passes at the design settlement and the threshold meets its target.

    Parameters
    ----------
    project_or_study : ResolvedProject, path or StudyResult
        A finished study, or a project to run (it must set ``design_settlement_mm`` or
        ``target_threshold_mm``).
    **study_options
        Passed to :func:`run_study` when a project is given.

    Returns
    -------
    DesignCheck
        ``passed`` is the verdict (exit code 0 / 1 of ``settlecheck check``).
    """
    from settlecheck.results import StudyResult

    if isinstance(project_or_study, StudyResult):
        return project_or_study.design_check
    rp = study_project(project_or_study)
    require_check_inputs(rp)
    return run_study(rp, **study_options).design_check


def run_monitoring(
    line: str | Path,
    surveys: str | Path | None = None,
    *,
    survey: str | None = None,
    jobs: int | None = None,
    scheduler=None,
    use_cache: bool = True,
    progress: bool | None = False,
):
    """Monitoring of a line: static and dynamic screening of every survey, full-run verification of the locations
    near a limit in the gate survey, speed restrictions and the gate verdict (docs/monitoring.md).

    Parameters
    ----------
    line : str or Path
        The line file (TOML).
    surveys : str or Path, optional
        The survey table (default: ``[line] surveys_csv``).
    survey : str, optional
        Gate survey, by label or date (default: the latest).
    jobs : int, optional
        Worker processes (default ``[compute] jobs``; 0 = all cores, 1 = this process).
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler for the unit-response groups and the verification runs.
    use_cache : bool
        Read and write the result cache (``[compute] cache_dir`` relative to the line file).
    progress : bool or None
        Progress on stderr (None: on a terminal).

    Returns
    -------
    MonitoringResult
        SI values; ``.passed``, ``.failing``, ``.to_json()`` (the results.json of ``settlecheck monitor``).

    Raises
    ------
    InputError
        For any problem with the files or arguments (naming file, line or key and value).
    """
    from settlecheck.monitoring.run import run_monitoring as _run

    if jobs is not None and jobs < 0:
        raise InputError(ARGUMENTS, "jobs", f"value {jobs} out of range; allowed: >= 0")
    return _run(line, surveys, survey=survey, jobs=jobs, scheduler=scheduler, use_cache=use_cache, progress=progress)


def write_monitoring(result, outdir: str | Path, *, pdf: bool = True, junit: str | Path | None = None):
    """Write results.json, monitor.html (and monitor.pdf with ``pdf``) of a :func:`run_monitoring` result into
    ``outdir``, and the JUnit XML (one test case per location) to ``junit`` when given; returns the paths
    (:class:`~settlecheck.report.monitor.MonitorFiles`)."""
    from settlecheck.report.monitor import write_monitor_outputs

    return write_monitor_outputs(result, outdir, pdf=pdf, junit=junit)
