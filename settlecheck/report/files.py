"""Every file settlecheck writes besides the report itself: results.json, time histories (CSV, NPZ, SVG),
the excitation study (JSON, CSV, SVG) and JUnit XML.

Values in the files carry their unit in the column or key name (``z_mm``, ``wheel1_force_kN``); the
conversions use :mod:`settlecheck.units`.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from settlecheck.analysis.cases import Case
from settlecheck.analysis.simulate import SimulationResult
from settlecheck.report.outputs import atomic_path, write_text_atomic
from settlecheck.units import to_kmh, to_kn, to_mm

if TYPE_CHECKING:  # the study, the report and matplotlib load where used (`simulate` writes only its own files)
    from settlecheck.results import StudyResult


def _savez(path: Path, compressed: bool = True, **arrays) -> None:
    """``numpy.savez_compressed`` (``numpy.savez`` if not ``compressed``) to an open file, so that the name is
    kept as given (no ``.npz`` added)."""
    with open(path, "wb") as f:
        (np.savez_compressed if compressed else np.savez)(f, **arrays)


def slug(text: str) -> str:
    """File-name-safe form of a label (letters and digits kept, the rest ``_``)."""
    return "".join(c if c.isalnum() else "_" for c in text).strip("_") or "line"


def write_json(data: dict, path: Path, indent: int = 1, newline: bool = False) -> Path:
    """Write ``data`` as indented JSON (creates the directory; ``newline`` ends the file with one)."""
    return write_text_atomic(path, json.dumps(data, indent=indent) + ("\n" if newline else ""))


def write_results_json(study: StudyResult, path: Path) -> Path:
    """Write results.json of ``study`` (format: docs/results.md)."""
    return write_json(study.to_json(), path)


def write_junit(study: StudyResult, path: Path) -> Path:
    """Write the JUnit XML of the design check."""
    from settlecheck.report.junit import junit_xml

    return write_text_atomic(path, junit_xml(study.to_json()))


def case_tag(case: Case) -> str:
    """File-name tag of a case: train, speed [km/h], settlement [mm], line."""
    return f"{slug(case.train)}_{to_kmh(case.speed):g}kmh_{to_mm(case.settlement):g}mm_{slug(case.line)}"


CARBODY_POINTS = ("centre", "front_bogie", "rear_bogie")
"""Column-name tags of the car-body acceleration points (third axis of ``carbody_acc``)."""


def _carbody_columns(acc: np.ndarray, channel: str) -> tuple[list, list[str]]:
    """Columns and names of a car-body acceleration channel (n_out, n_cars, 3) [m/s^2]."""
    cols, names = [], []
    for c in range(acc.shape[1]):
        for k, loc in enumerate(CARBODY_POINTS):
            cols.append(acc[:, c, k])
            names.append(f"car{c + 1}_{loc}_{channel}_m_s2")
    return cols, names


def time_history_columns(res: SimulationResult) -> tuple[np.ndarray, list[str]]:
    """Columns of the time-history CSV and their names (unit in each name)."""
    cols, names = _carbody_columns(res.carbody_acc, "acc")
    cols, names = [res.t, res.x_lead, *cols], ["t_s", "x_lead_m", *names]
    for w in range(res.wheel_force.shape[1]):
        cols.append(to_kn(res.wheel_force[:, w]))
        names.append(f"wheel{w + 1}_force_kN")
    for g in range(res.girder_disp.shape[1]):
        cols += [to_mm(res.girder_disp[:, g]), res.girder_acc[:, g]]
        names += [f"girder{g + 1}_mid_disp_mm", f"girder{g + 1}_mid_acc_m_s2"]
    cols.append(to_mm(res.rail_disp))
    names.append("rail_disp_under_wheel1_mm")
    if hasattr(res, "wheel_lateral_force"):  # the spatial model's lateral channels
        lat_cols, lat_names = _carbody_columns(res.carbody_lat_acc, "lat_acc")
        cols += lat_cols
        names += lat_names
        for w in range(res.wheel_lateral_force.shape[1]):
            cols.append(to_kn(res.wheel_lateral_force[:, w]))
            names.append(f"wheel{w + 1}_lateral_force_kN")
        for ws in range(res.wheelset_shift.shape[1]):
            cols.append(to_mm(res.wheelset_shift[:, ws]))
            names.append(f"wheelset{ws + 1}_lateral_shift_mm")
    return np.column_stack(cols), names


def write_simulation(res: SimulationResult, case: Case, outdir: Path, svg=None) -> list[Path]:
    """Write the time histories of one run as ``sim_<tag>.npz`` (SI), ``.csv`` (units in the header) and
    ``.svg``; returns the paths. ``svg``: a function returning the figure's SVG text, called after the NPZ and
    CSV are written (the command line draws it in another process meanwhile); None draws it here."""

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    stem = out / f"sim_{case_tag(case)}"
    lateral = {}
    if hasattr(res, "wheel_lateral_force"):  # the spatial model's lateral channels
        lateral = dict(
            wheel_lateral_force=res.wheel_lateral_force,
            carbody_lat_acc=res.carbody_lat_acc,
            wheelset_shift=res.wheelset_shift,
        )
    with atomic_path(stem.with_suffix(".npz")) as tmp:
        _savez(  # not compressed: float time histories shrink by a tenth only, for 0.25 s of an 8-car run
            tmp,
            compressed=False,
            **lateral,
            t=res.t,
            x_lead=res.x_lead,
            carbody_acc=res.carbody_acc,
            bogie_acc=res.bogie_acc,
            wheel_force=res.wheel_force,
            girder_disp=res.girder_disp,
            girder_acc=res.girder_acc,
            rail_disp=res.rail_disp,
            static_load=res.static_load,
            wheel_offset=res.wheel_offset,
            car_centre_offset=res.car_centre_offset,
        )
    cols, names = time_history_columns(res)
    with atomic_path(stem.with_suffix(".csv")) as tmp:
        np.savetxt(tmp, cols, delimiter=",", header=",".join(names), comments="", fmt="%.6g")
    if svg is None:
        from settlecheck.report import figures

        text = figures.time_histories(res, case.label)
    else:
        text = svg()
    write_text_atomic(stem.with_suffix(".svg"), text)
    return [stem.with_suffix(s) for s in (".csv", ".npz", ".svg")]


def write_governing_histories(study: StudyResult, outdir: Path) -> dict[str, tuple[Case, SimulationResult]]:
    """Write ``governing_<train>.npz`` of every governing run of the study
    (:attr:`~settlecheck.results.StudyResult.governing_runs`, set by
    :func:`settlecheck.study.report_data.with_governing_runs`).

    Returns
    -------
    dict
        Train label -> (case, result) of the written runs.
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    runs = {}
    for run in _governing_runs(study):
        case, res = run.case, run.result
        runs[run.train] = (case, res)
        with atomic_path(out / f"governing_{slug(run.train)}.npz") as tmp:
            _savez(
                tmp,
                t=res.t,
                x_lead=res.x_lead,
                carbody_acc=res.carbody_acc,
                wheel_force=res.wheel_force,
                girder_disp=res.girder_disp,
                girder_acc=res.girder_acc,
                rail_disp=res.rail_disp,
                static_load=res.static_load,
                case=case.label,
            )
    return runs


def _governing_runs(study: StudyResult) -> tuple:
    """The study's governing runs; a study without them is refused (the report does not simulate)."""
    if study.governing_runs is None:
        raise ValueError(
            "the study carries no governing runs: pass it through settlecheck.study.with_governing_runs (or "
            "with_report_data) first, as settlecheck.write_results and settlecheck.write_report do"
        )
    return study.governing_runs


def write_results(study: StudyResult, outdir: Path) -> dict[str, tuple[Case, SimulationResult]]:
    """Write results.json and the governing time histories; returns {train: (case, result)} of those runs."""
    out = Path(outdir)
    write_results_json(study, out / "results.json")
    return write_governing_histories(study, out)


def write_excitation(ctx, outdir: Path) -> dict:
    """Write the excitation study of a context: ``excitation.json``, rail deformation per line and the
    irregularity samples as CSV (mm) and SVG. Returns the excitation data (with the private arrays)."""
    from settlecheck.analysis.excitation_study import excitation_data, strip_private
    from settlecheck.report import figures

    rp = ctx.rp
    data = excitation_data(ctx)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    settl_mm = [to_mm(d) for d in rp.project.report.profile_settlements]
    for ln in data["lines"]:
        tag = slug(ln["line"])
        cols = np.column_stack([ln["_x"]] + [to_mm(d * ln["_unit"]) for d in rp.project.report.profile_settlements])
        header = "x_m," + ",".join(f"z_mm_d{d:g}mm" for d in settl_mm)
        with atomic_path(out / f"rail_deformation_{tag}.csv") as tmp:
            np.savetxt(tmp, cols, delimiter=",", header=header, comments="", fmt="%.6g")
        write_text_atomic(
            out / f"rail_deformation_{tag}.svg",
            figures.deformation_profiles(ln, settl_mm, f"Rail deformation, line {ln['line']}"),
        )
    for irr in data["irregularity"]:
        s = irr["_sample"]
        with atomic_path(out / f"irregularity_r{irr['realization']}.csv") as tmp:
            np.savetxt(
                tmp, np.column_stack([s.x, to_mm(s.z)]), delimiter=",", header="x_m,z_mm", comments="", fmt="%.6g"
            )
        write_text_atomic(
            out / f"irregularity_r{irr['realization']}.svg",
            figures.irregularity_sample(
                s, rp.spectrum, rp.project.track.irregularity.band, f"Irregularity, realization {irr['realization']}"
            ),
        )
    write_json(strip_private(data), out / "excitation.json", indent=2)
    return data


@dataclass(frozen=True)
class ReportFiles:
    """What :func:`write_report` wrote.

    Attributes
    ----------
    html, results : Path
        report.html and results.json.
    pdf : Path or None
        report.pdf, None when not written.
    pdf_note : str or None
        Why the PDF could not be written (None when written or not asked for).
    """

    html: Path
    results: Path
    pdf: Path | None = None
    pdf_note: str | None = None


def write_report(study: StudyResult, outdir: Path, pdf: bool | None = None) -> ReportFiles:
    """Write results.json, the governing time histories, report.html and (optionally) report.pdf.

    A report whose results, templates, report code and settings are unchanged is copied from the report cache
    beside the study's result cache (:mod:`settlecheck.report.cache`; none with ``--no-cache``) instead of being
    rendered again.

    Parameters
    ----------
    study : StudyResult
        A finished study.
    outdir : Path
        Output directory (created).
    pdf : bool, optional
        Write report.pdf (default: the project's ``[report] pdf``).
    """
    from settlecheck.report.cache import ReportCache, report_key

    out = Path(outdir)
    want_pdf = study.context.rp.project.report.pdf if pdf is None else pdf
    results = study.results
    cache = ReportCache(study.cache_dir)
    key = report_key(results, want_pdf)
    cached = cache.get(key)
    if cached is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_json(results, out / "results.json")
        for name, path in cached.items():
            with atomic_path(out / name) as tmp:
                shutil.copyfile(path, tmp)
        return ReportFiles(out / "report.html", out / "results.json", out / "report.pdf" if want_pdf else None)
    files, histories = _render_report(study, out, want_pdf)
    if files.pdf_note is None:  # a report without its asked-for PDF is not reused
        cache.put(key, [files.html, *histories] + ([files.pdf] if files.pdf else []))
    return files


def _render_report(study: StudyResult, out: Path, want_pdf: bool) -> tuple[ReportFiles, list[Path]]:
    """Write results.json and the governing time histories and render report.html (and report.pdf) of ``study``
    (with its report data, :func:`settlecheck.study.report_data.with_report_data`) into ``out``; returns the files
    and the time-history files written."""
    from settlecheck.report.context import build_context as report_context
    from settlecheck.report.render import render_html, write_pdf

    if study.report is None:
        raise ValueError(
            "the study carries no report data: pass it through settlecheck.study.with_report_data first, as "
            "settlecheck.write_report does"
        )
    runs = write_results(study, out)
    histories = [out / f"governing_{slug(train)}.npz" for train in runs]
    ctx = report_context(study)
    html = render_html(ctx)
    html_path = out / "report.html"
    write_text_atomic(html_path, html)
    if not want_pdf:
        return ReportFiles(html_path, out / "results.json"), histories
    note = write_pdf(html, out / "report.pdf")
    if note:
        write_text_atomic(html_path, render_html({**ctx, "pdf_note": note}))
        return ReportFiles(html_path, out / "results.json", None, note), histories
    return ReportFiles(html_path, out / "results.json", out / "report.pdf"), histories
