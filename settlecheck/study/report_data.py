"""Everything the report shows beyond results.json, computed by the study so that the report only reads: the
governing runs of every train, the governing channel of the governing run and the lateral rule of highest
utilisation in it, the time-step halving and element refinement of the governing case, the natural frequencies of
the cars and girders, and the excitation study (rail deformation, irregularity samples).

:func:`with_report_data` returns the study with :attr:`~settlecheck.results.StudyResult.report` set. The runs
come from the study's result cache when there (:mod:`settlecheck.study.histories`, the refinement values
:mod:`settlecheck.study.refinement`), so the report data of a cached study cost no simulation.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from settlecheck.analysis.excitation_study import excitation_data
from settlecheck.analysis.threshold import REACHED
from settlecheck.results import RefinementRow, StudyResult
from settlecheck.study.axle_load import AxleLoadLimit, axle_load_limits
from settlecheck.study.channels import GoverningChannel, governing_channel, worst_lateral_channel
from settlecheck.study.histories import GoverningRun, governing_runs
from settlecheck.study.modes import (
    CarBodyFrequencies,
    GirderFrequencies,
    girder_frequency_rows,
    vehicle_frequency_rows,
)
from settlecheck.study.refinement import refinement_checks


@dataclass(frozen=True)
class ReportData:
    """What the report shows beyond results.json (SI unless a field says otherwise).

    Attributes
    ----------
    governing_runs : tuple of GoverningRun
        The governing run of every train whose governing case is reached (the ``governing_<train>.npz`` files).
    governing_run : GoverningRun or None
        The run of the study's governing case (None unless it is reached).
    history : GoverningChannel or None
        The governing rule's channel in that run.
    lateral_history : GoverningChannel or None
        Spatial model: the lateral rule of highest utilisation in the same run (None when the governing rule is
        lateral itself, or without lateral rules).
    refinement : tuple of RefinementRow
        Time-step halving and element refinement of the governing case (empty unless reached).
    girder_frequencies : tuple of GirderFrequencies
        Vertical modes of every girder type.
    vehicle_frequencies : tuple of CarBodyFrequencies
        Car-body bounce and pitch modes per train and car type.
    axle_limits : tuple of AxleLoadLimit
        Per rule with a limit constant + factor x P0 and per train: the axle loads and force limits [N].
    excitation : dict
        :func:`settlecheck.analysis.excitation_study.excitation_data` of the study: rail deformation per line and
        irregularity samples (the excitation figures and tables).
    """

    governing_runs: tuple[GoverningRun, ...]
    governing_run: GoverningRun | None
    history: GoverningChannel | None
    lateral_history: GoverningChannel | None
    refinement: tuple[RefinementRow, ...]
    girder_frequencies: tuple[GirderFrequencies, ...]
    vehicle_frequencies: tuple[CarBodyFrequencies, ...]
    axle_limits: tuple[AxleLoadLimit, ...]
    excitation: dict


def with_governing_runs(study: StudyResult) -> StudyResult:
    """``study`` with :attr:`~settlecheck.results.StudyResult.governing_runs` set (kept when already set)."""
    if study.governing_runs is not None:
        return study
    return replace(study, governing_runs=governing_runs(study))


def with_report_data(study: StudyResult) -> StudyResult:
    """``study`` with its governing runs and :attr:`~settlecheck.results.StudyResult.report` set (kept when
    already set)."""
    study = with_governing_runs(study)
    if study.report is not None:
        return study
    return replace(study, report=report_data(study))


def report_data(study: StudyResult) -> ReportData:
    """The report's data of a finished study whose governing runs are set (:func:`with_governing_runs`)."""
    runs = study.governing_runs
    gov = study.governing
    run = None
    if gov.status == REACHED and gov.case is not None:
        run = next((r for r in runs if r.train == gov.case.train), None)
    history = lateral = None
    if run is not None:
        history = governing_channel(study, run.case, run.result)
        if history is not None and study.context.rp.project.analysis.model == "spatial":
            lateral = worst_lateral_channel(study, run.case, run.result)
    same = run is not None and run.case == gov.case
    rp = study.context.rp
    return ReportData(
        governing_runs=runs,
        governing_run=run,
        history=history,
        lateral_history=lateral,
        refinement=refinement_checks(study, run.result if same else None),
        girder_frequencies=girder_frequency_rows(rp),
        vehicle_frequencies=vehicle_frequency_rows(rp),
        axle_limits=axle_load_limits(study),
        excitation=excitation_data(study.context),
    )
