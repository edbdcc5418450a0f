"""The report's context: a plain dictionary built from the study before a single render.

No HTML here: the templates in ``templates/`` do the markup; this module gathers numbers, tables and
figures (SVG strings), and every value shown comes from ``results.json`` or the study's typed report data
(:class:`settlecheck.study.report_data.ReportData`).
"""

from __future__ import annotations

from dataclasses import dataclass

from settlecheck import MODEL_VERSION, __version__
from settlecheck.analysis.context import lateral_spectra_in_use
from settlecheck.config._schema import to_dict
from settlecheck.config.project import SPATIAL_ONLY_ANALYSIS_KEYS
from settlecheck.report.axle_load import add_forces
from settlecheck.report.document import build_document
from settlecheck.report.sections import stack_layers_text
from settlecheck.units import kmh_key, to_kmh, to_mm


def _provenance(kind: str, d) -> dict:
    pv = d.provenance
    return {
        "kind": kind,
        "id": d.id,
        "name": d.name,
        "source": pv.source,
        "date": pv.date,
        "evidence": pv.evidence,
        "notes": pv.notes,
        "proxy": pv.proxy,
        "proxy_for": pv.proxy_for,
        "proxy_reason": pv.proxy_reason,
        "estimated": getattr(d, "estimated", False),
    }


def provenance_rows(rp) -> list[dict]:
    """The rows of the provenance table: rail, fastener, spectrum, girders, vehicles and support stacks.

    With track sections the fastener row says that only its rail-seat spacing is used, and every support
    stack gets a row with its layers (stiffness, damping, masses per rail seat) and its per-rail conversion.
    """
    p = rp.project
    data_sets = [_provenance("rail", rp.rail), _provenance("fastener", rp.fastener)]
    if p.track.sections:
        data_sets[-1]["notes"] = (
            f"Used for the rail-seat spacing only: the support stacks of the track sections replace its spring "
            f"and dashpot. {data_sets[-1]['notes']}"
        ).strip()
    for st in dict((st.id, st) for st in rp.stacks).values():
        row = _provenance("support stack", st)
        row["notes"] = " ".join(
            x for x in (f"Layers per rail seat: {stack_layers_text(st)}.", st.per_rail_conversion, row["notes"]) if x
        )
        data_sets.append(row)
    if rp.spectrum is not None:
        data_sets.append(_provenance("spectrum", rp.spectrum))
        data_sets += [_provenance("spectrum", sp) for sp in lateral_spectra_in_use(rp).values()]
    seen = set()
    for ln in rp.lines:
        for g in ln.girders:
            if g.id not in seen:
                seen.add(g.id)
                data_sets.append(_provenance("girder", g))
    for t in rp.trains:
        data_sets.append({**_provenance("vehicle", t.vehicle), "label": t.spec.name})
    return data_sets


def numerical_settings(analysis, method: str) -> list[tuple[str, object]]:
    """Rows (key, value) of the numerical-settings table: the ``[analysis]`` keys the chosen model reads, and
    ``method`` once, as run (with the project file's value if the command line overrode it).

    Parameters
    ----------
    analysis : AnalysisSpec
        The project's ``[analysis]`` section.
    method : str
        The method the study ran ("superposition" or "brute-force").
    """
    skip = () if analysis.model == "spatial" else SPATIAL_ONLY_ANALYSIS_KEYS
    rows = [(k, v) for k, v in to_dict(analysis).items() if k not in skip and k != "method"]
    note = "" if method == analysis.method else f" (project file: {analysis.method}; set on the command line)"
    return [*rows, ("method", f"{method}{note}")]


@dataclass(frozen=True)
class CriticalCell:
    """One cell of a critical-settlement table: a characteristic d* in display form (as results.json writes it)."""

    girder: str
    speed_kmh: float
    status: str
    critical_settlement_mm: float | None


def _critical_tables(study, rules: list[dict]) -> list[dict]:
    """One table per dynamic rule: rows trains, columns (girder, speed) - like the paper's Table 3; from the typed
    characteristic rows. ``rules`` are results.json's rule records (the table's heading)."""
    cells = {}
    for c in study.characteristic:
        cell = CriticalCell(
            c.line, kmh_key(c.speed), c.critical.status, None if c.settlement is None else to_mm(c.settlement)
        )
        cells.setdefault((c.rule_id, c.train, cell.girder, cell.speed_kmh), cell)
    by_id: dict[str, dict] = {}
    for r in rules:
        by_id.setdefault(r["rule_id"], r)
    tables = []
    for rid in sorted({c.rule_id for c in study.characteristic}):
        sub = [c for c in study.characteristic if c.rule_id == rid]
        cols = sorted({(c.line, kmh_key(c.speed)) for c in sub})
        trains = list(dict.fromkeys(c.train for c in sub))
        body = [{"train": t, "cells": [cells.get((rid, t, *col)) for col in cols]} for t in trains]
        tables.append({"rule": by_id[rid], "columns": cols, "rows": body})
    return tables


def _design_worst(study, outcomes: list[dict]) -> list[dict]:
    """Per dynamic rule (in rule order): the outcome of highest utilisation, the number of cases and failures; the
    selection reads the typed outcomes, the rows shown are their display copies ``outcomes`` (same order)."""
    per: dict[str, list] = {}
    for typed, shown in zip(study.design_check.outcomes, outcomes):
        if typed.status != "not-applicable":
            per.setdefault(typed.rule_id, []).append((typed, shown))
    return [
        {
            "outcome": max(pairs, key=lambda p: -1.0 if p[0].utilisation is None else p[0].utilisation)[1],
            "count": len(pairs),
            "failing": sum(p[0].status == "fail" for p in pairs),
        }
        for pairs in per.values()
    ]


def build_context(study, pdf_note: str | None = None) -> dict:
    """Everything the templates show (plain data + SVG strings).

    Parameters
    ----------
    study : StudyResult
        The finished study with its report data (:func:`settlecheck.study.report_data.with_report_data`); every
        number shown comes from its ``to_json()`` (display units) or its typed report data.
    pdf_note : str, optional
        Why the PDF could not be written.
    """
    res = study.to_json()
    add_forces(res, study.report.axle_limits)  # display only: H and its limit in kN beside the ratio
    rp = study.context.rp
    p = rp.project
    exc = study.report.excitation
    speeds_kmh = sorted({f"{to_kmh(v):g}" for t in rp.trains for v in t.spec.speed_list}, key=float)
    deformation = [{"line": ln["line"], "rows": ln["deformation"]} for ln in exc["lines"]]
    irregularity = [{k: v for k, v in irr.items() if not k.startswith("_")} for irr in exc["irregularity"][:1]]
    data_sets = provenance_rows(rp)
    unverified = [r for r in res["rules"] if not r["normative"]]
    ctx = {
        "title": p.report.title or p.project.name,
        "project": p.project,
        "author": p.report.author,
        "results": res,
        "governing": res["governing"],
        "design": res["design_check"],
        "static_checks": [
            {**s, "notes": next((r.get("notes", "") for r in res["rules"] if r["rule_id"] == s["rule_id"]), "")}
            for s in res["static_checks"]
        ],
        "critical_tables": _critical_tables(study, res["rules"]),
        "deformation": deformation,
        "deformation_threshold_mm": to_mm(p.analysis.deformation_threshold),
        "speeds_kmh": speeds_kmh,
        "irregularity": irregularity,
        "band_m": list(p.track.irregularity.band),
        "data_sets": data_sets,
        "lines": [
            {
                "name": ln.spec.name,
                "girders": len(ln.girders),
                "girder": ln.girders[0].name,
                "gap_m": ln.spec.gap,
                "settled_pier": ln.spec.settled_pier,
                "profile": ln.spec.settlement_profile,
                "range_mm": [to_mm(x) for x in ln.spec.settlement_range],
            }
            for ln in rp.lines
        ],
        "fleet": [
            {
                "label": t.spec.name,
                "vehicle": t.vehicle.name,
                "cars": t.spec.cars,
                "speeds": [f"{to_kmh(v):g}" for v in t.spec.speed_list],
                "proxy": t.vehicle.provenance.proxy,
            }
            for t in rp.trains
        ],
        "track": to_dict(p.track),
        "analysis": to_dict(p.analysis),
        "numerical_settings": numerical_settings(p.analysis, res["method"]),
        "rules": res["rules"],
        "unverified_rules": unverified,
        "verification": res["verification"],
        "version": __version__,
        "model_version": MODEL_VERSION,
        "pdf_note": pdf_note,
        "verdict": res["verdict"],
        # the facts page 1 states beside the verdict (results.json verdict.notes); a report part may append its own
        "page1_notes": list((res["verdict"] or {}).get("notes", [])),
        "limit_unknown_ids": _limit_unknown_ids(res),
        "admissible_speeds": res["admissible_speeds"],
        "identical_inputs": res["identical_inputs"],
        "design_worst": _design_worst(study, res["design_check"]["outcomes"]),
        "refinement": [r.to_json() for r in study.report.refinement],
    }
    return ctx | build_document(study, ctx, exc)


def _limit_unknown_ids(res: dict) -> dict[str, str]:
    """Rule id -> the speeds (text) at which the rule applies but its limit is unknown (not evaluated there)."""
    out: dict[str, set[float]] = {}
    for c in res.get("not_evaluated_cases", []):
        out.setdefault(c["rule_id"], set()).add(c["speed_kmh"])
    return {rid: ", ".join(f"{v:g} km/h" for v in sorted(vs)) for rid, vs in out.items()}
