"""Document structure of the report: cover sheet, numbered sections, numbered figures and tables with
their captions and cross-references, and the figures themselves.

The numbers are generated here, once, so that the HTML and the PDF (the same HTML) agree and the text
can cite "Figure 3" or "Table 2". The templates only place what this module lists.
"""

from __future__ import annotations

import dataclasses
import textwrap
from dataclasses import dataclass, field

import numpy as np

from settlecheck.report import figures, sections, sensitivity
from settlecheck.report.conclusions import conclusions
from settlecheck.report.deformation import deformation_part, held_deformation
from settlecheck.report.deformation_text import deformation_summary
from settlecheck.report.transition import transition_section
from settlecheck.study import timestamp
from settlecheck.units import kmh_key, to_mm

SECTIONS = (
    ("headline", "Admissible settlement and verdict"),
    ("project", "Project and line description"),
    ("model", "Model description"),
    ("loadcases", "Load cases"),
    ("rules", "Evaluation criteria"),
    ("excitation", "Excitation: rail deformation and irregularity"),
    ("critical", "Critical settlement per train, girder line and rule"),
    ("sensitivity", "What moves the threshold: variants, measuring point, samples, speed"),
    ("index-figures", "Indices against settlement"),
    ("history", "Time histories of the governing case"),
    ("conclusions", "Conclusions, limitations and recommendations"),
    ("inputs", "Inputs and data provenance"),
    ("numerics", "Numerical settings and verification"),
    ("reproducibility", "Reproducibility"),
)
"""(anchor id, title) of the numbered sections, in document order; partial ``partials/<id>.html`` each."""


def _section_number(key: str) -> int:
    """Number of the section ``key`` of :data:`SECTIONS` [-]."""
    return [k for k, _ in SECTIONS].index(key) + 1


EVIDENCE = {
    "V": "V: read in a public source",
    "S": "S: from an open implementation",
    "R": "R: recalled, unverified",
    "?": "?: uncertain",
}
"""Evidence levels of rule values (rules/*.toml): only R and ? are unverified."""


@dataclass
class Numbering:
    """Figure and table numbers in order of appearance, keyed by a name the templates use."""

    figures: dict = field(default_factory=dict)
    tables: dict = field(default_factory=dict)

    def figure(self, key: str, caption: str, svg: str, section: str) -> dict:
        """Register the next figure [-]; returns its record (number, anchor, caption, svg)."""
        n = len(self.figures) + 1
        rec = {"key": key, "number": n, "anchor": f"fig-{n}", "label": f"Figure {n}", "caption": caption}
        rec["title"] = _title(caption)
        rec.update(svg=svg, section=section)
        self.figures[key] = rec
        return rec

    def table(self, key: str, caption: str, section: str) -> dict:
        """Register the next table [-]; returns its record (number, anchor, caption)."""
        n = len(self.tables) + 1
        rec = {"key": key, "number": n, "anchor": f"tab-{n}", "label": f"Table {n}", "caption": caption}
        rec["title"] = _title(caption)
        rec["section"] = section
        self.tables[key] = rec
        return rec


def _title(caption: str, limit: int = 100) -> str:
    """Contents entry of a caption: its first clause, at most ``limit`` characters [-]."""
    head = caption.split(" (cf.")[0].split("; ")[0].split(". ")[0].rstrip(".")
    return head if len(head) <= limit else head[: limit - 1].rsplit(" ", 1)[0] + " …"


def print_unit(u: str) -> str:
    """A rule unit for print: m/s2 -> m/s², 1 -> –, permille -> ‰ [-]."""
    return {"m/s2": "m/s²", "1": "–", "permille": "‰"}.get(u, u)


_unit = print_unit


@dataclass(frozen=True)
class _GridPoint:
    """One grid value of a rule in display form, as results.json's ``cases`` list it."""

    train: str
    line: str
    speed_kmh: float
    settlement_mm: float
    value: float  # [the rule's unit]


def _grid_points(study, rule) -> list[_GridPoint]:
    """Every grid value of the active rule ``rule`` over the groups and realizations (settlement [mm], value in the
    rule's unit: the conversions of results.json)."""
    return [
        _GridPoint(g.train, g.line, kmh_key(g.speed), float(to_mm(row.settlement)), rule.to_unit(row.rules[rule.id]))
        for g in study.groups
        for b in g.realizations
        for row in b.grid
        if rule.id in row.rules
    ]


def _index_panels(study) -> list[dict]:
    """Per train: one grid figure, rows = dynamic rules, columns = girder lines; utilisation per speed (worst
    realization at each settlement), read from the typed groups and characteristic rows."""
    with_grid = [g for g in study.groups if any(b.grid for b in g.realizations)]
    lines = list(dict.fromkeys(g.line for g in with_grid))
    characteristic: dict[tuple, object] = {}
    for c in study.characteristic:
        characteristic.setdefault((c.train, c.line, c.rule_id, kmh_key(c.speed)), c)
    points = {a.id: _grid_points(study, a) for a in study.rules if a.kind == "dynamic"}
    out = []
    for train in dict.fromkeys(g.train for g in with_grid):
        speeds = sorted({kmh_key(g.speed) for g in with_grid if g.train == train})
        panels, rules = [], []
        for a in (a for a in study.rules if a.kind == "dynamic"):
            mine = [p for p in points[a.id] if p.train == train]
            if not mine:
                continue
            rules.append(a.id)
            limit = a.to_unit(a.limit_si)
            for line in lines:
                series, crit = {}, {}
                for v in speeds:
                    pts = [p for p in mine if p.line == line and p.speed_kmh == v]
                    if not pts:
                        continue
                    d = sorted({p.settlement_mm for p in pts})
                    worst = [max(p.value for p in pts if p.settlement_mm == x) for x in d]
                    label = f"{v:g} km/h"
                    series[label] = (np.array(d), np.array(worst) / limit)
                    ch = characteristic.get((train, line, a.id, v))
                    crit[label] = None if ch is None else _mm(ch.settlement)
                panels.append(
                    None
                    if not series
                    else {
                        "title": f"{textwrap.shorten(a.rule.title, 48, placeholder=' …')}\nline {line}",
                        "series": series,
                        "critical": crit,
                        "limit_label": limit_text(limit, a.rule.unit, prose=True),
                    }
                )
        if panels:
            out.append({"train": train, "rules": rules, "lines": lines, "panels": panels})
    return out


def _mm(x_m: float | None) -> float | None:
    """A settlement [m] in mm as results.json writes it (None stays None)."""
    return None if x_m is None else float(to_mm(x_m))


def _excitation_figures(num, exc: dict | None, rp) -> list:
    """Numbered excitation figures and tables: rail deformation grid, irregularity sample."""
    rep = rp.project.report
    p = rp.project
    exc_figs = []
    if exc is not None and exc["lines"]:
        svg = figures.deformation_grid(exc["lines"], [to_mm(d) for d in rep.profile_settlements])
        exc_figs.append(
            num.figure(
                "deformation",
                "Static rail deformation from the pier settlement per settlement d, one panel per girder line "
                "(cf. Fig. 6 of the basis study); thin verticals: supports.",
                svg,
                "excitation",
            )
        )
        for ln in exc["lines"]:
            num.table(
                f"deformation_{ln['line']}",
                f"Rail deformation and excitation frequency, line {ln['line']}.",
                "excitation",
            )
        for irr in exc["irregularity"][:1]:
            svg = figures.irregularity_sample(
                irr["_sample"],
                rp.spectrum,
                p.track.irregularity.band,
                f"Irregularity sample, realization {irr['realization']}",
            )
            exc_figs.append(
                num.figure(
                    "irregularity",
                    f"Vertical profile sample (seed {irr['seed']}) and its Welch PSD against the target spectrum"
                    f"{'' if rp.spectrum is None else ' ' + rp.spectrum.id} over "
                    f"{p.track.irregularity.band[0]:g}–{p.track.irregularity.band[1]:g} m; RMS of the whole generated "
                    f"sample {irr['sample_rms_mm']:.3f} mm, target {irr['target_rms_mm']:.3f} mm (the RMS over "
                    f"each evaluation zone is checked in Section {_section_number('sensitivity')}, 'Irregularity "
                    "samples'; cf. Fig. 5 of the basis study).",
                    svg,
                    "excitation",
                )
            )
    return exc_figs


def _index_figures(num, study) -> list:
    """One numbered utilisation-grid figure per train."""
    index_figs = []
    for f in _index_panels(study):
        nl = len(f["lines"])
        ncols = 2 if nl == 1 and len(f["rules"]) > 1 else nl  # one girder line: the rules side by side, two per row
        per_fig = INDEX_ROWS_PER_FIGURE * (ncols if nl == 1 else 1)  # rules per figure (a row is one rule per line)
        parts = [f["rules"][i : i + per_fig] for i in range(0, len(f["rules"]), per_fig)]
        for k, rules in enumerate(parts):
            panels = f["panels"][k * per_fig * nl : (k * per_fig + len(rules)) * nl]
            nrows = -(-len(rules) // ncols) if nl == 1 else len(rules)
            part = f" (part {k + 1} of {len(parts)})" if len(parts) > 1 else ""
            svg = figures.index_grid(panels, nrows, ncols, f"{f['train']}: utilisation against settlement{part}")
            index_figs.append(
                num.figure(
                    f"index_{f['train']}" + (f"_{k + 1}" if k else ""),
                    f"{f['train']}{part}: utilisation (value / limit) of each dynamic rule against the pier "
                    "settlement, worst realization at each settlement, one line style and marker per speed; dotted "
                    "verticals and labels: critical settlements d* (cf. Figs. 7–8 of the basis study).",
                    svg,
                    "index-figures",
                )
            )
    return index_figs


INDEX_ROWS_PER_FIGURE = 3
"""Panel rows of one utilisation-grid figure: three rows (about 7.3 in high) fit an A4 page with the caption."""


def _history(num, study, res: dict) -> dict | None:
    """The numbered figure of the governing channel (None without a governing run): the study's report data
    (:attr:`settlecheck.study.report_data.ReportData.history`)."""
    data = study.report
    h = data.history
    if h is None:
        return None
    settlement_mm = to_mm(data.governing_run.case.settlement)
    g = res["governing"]
    other = ""
    if h.other_peak is not None:
        other = f"; {h.other_text}: {h.other_peak:.4g} {h.unit} peak in the zone"
    filt = " (peak located on the unfiltered signal; the rule filters)" if h.filtered else ""
    if h.ride_index is not None:  # ride index: W of the channel, the plot its acceleration
        what = (
            f"W = {h.ride_index:.3f} at this channel (the worst), limit "
            f"{limit_text(h.limit, '1', prose=True)}; plotted: the car-body acceleration W is computed "
            f"from, peak {h.peak_abs:.4g} {h.unit} in the zone"
        )
        limits = "no limit line (the limit is on W, not on the acceleration)"
    else:
        what = f"peak {h.peak_abs:.4g} {h.unit}, limit {limit_text(h.limit, h.unit, prose=True)}"
        limits = "dashed: limits"
    caption = (
        f"Governing case {g['train']}, {g['speed_kmh']:g} km/h, line {g['girder']}, realization "
        f"{g['realization']}, at d* = {settlement_mm:.4f} mm: {h.rule_id} at the "
        f"governing channel, {h.channel} ({what}"
        f"{other}){filt}. Shaded: evaluation zone; {limits}; thin verticals: supports, the settled "
        "support dashed. Middle: wheel-rail forces of the same car; bottom: girder mid-span displacements."
    )
    history = {
        "channel": h.channel,
        "figure": num.figure("history", caption, figures.governing_history(h), "history"),
        "settlement_mm": settlement_mm,
        "lateral": None,
    }
    lat = data.lateral_history
    if lat is not None:
        w = f"W = {lat.ride_index:.3f}, " if lat.ride_index is not None else ""
        cap = (
            f"The lateral rule of highest utilisation in the same run, {lat.rule_id}: its channel, "
            f"{lat.channel} ({w}utilisation {lat.utilisation:.3f}, peak {lat.peak_abs:.4g} "
            f"{lat.unit}). Shaded: evaluation zone"
            + ("" if not lat.limit_signs else "; dashed: limits")
            + "; thin verticals: supports, the settled support dashed. Middle: wheel-rail forces of the "
            "same car; bottom: girder mid-span displacements."
        )
        history["lateral"] = {
            "rule_id": lat.rule_id,
            "channel": lat.channel,
            "utilisation": lat.utilisation,
            "figure": num.figure("history_lateral", cap, figures.governing_history(lat), "history"),
        }
    return history


def _number_headline_and_model(num: Numbering, study, res: dict, rp, spatial: bool) -> tuple[list, list]:
    """Number the tables of the headline, project and model sections in order of appearance; the vehicle tables
    (vertical data, and the spatial data of a spatial study) they number."""
    num.table(
        "summary",
        "Static and dynamic checks: critical settlement, margin factor λ* and the highest utilisation at the design "
        "settlement.",
        "headline",
    )
    if study.admissible_speeds:
        num.table(
            "admissible",
            "Admissible speed per train and girder line at the design settlement (every evaluated "
            + (
                "pier rule holds, without the embankment settlement)."
                if (res.get("transition") or {}).get("embankment")
                else "rule holds)."
            ),
            "headline",
        )
    num.table("static", "Static code limits on the settlement pattern at the design settlement.", "headline")
    if study.design_check.outcomes:
        num.table(
            "design",
            "Dynamic rules at the design settlement: the case of highest utilisation of each rule (worst realization).",
            "headline",
        )
    num.table("lines", "Girder lines of the study.", "project")
    num.table(
        "model",
        "Components of the spatial train-track-bridge model (35-DOF cars on two rails)."
        if spatial
        else "Components of the vertical train-track-bridge model.",
        "model",
    )
    num.table("girder_freq", "Vertical natural frequencies of the girder types (as modelled).", "model")
    num.table(
        "vehicle_freq",
        "Car-body bounce and pitch modes per car type (half car, wheelsets fixed: rigid track)"
        + (
            "; vertical modes only, the lateral, roll and yaw modes of the 35-DOF car are not listed."
            if spatial
            else "."
        ),
        "model",
    )
    vtabs = sections.vehicle_tables(rp)
    for t in vtabs:
        num.table(
            f"vehicle_{t['id']}",
            f"Vehicle parameters of data set {t['id']} ({t['name']}), full car"
            + (": the vertical data of the 35-DOF car." if spatial else "."),
            "model",
        )
    stabs = sections.spatial_vehicle_tables(rp) if spatial else []
    for t in stabs:
        num.table(
            f"spatial_vehicle_{t['id']}",
            f"Lateral, roll and yaw parameters of spatial data set {t['id']} ({t['name']}), every car.",
            "model",
        )
    return vtabs, stabs


def _cover(p, generated: str) -> dict:
    """The cover page: title, project, document number, revision and dates, signatures and the revisions."""
    rep = p.report
    return {
        "title": rep.title or p.project.name,
        "project": p.project.name,
        "description": p.project.description,
        "document_number": rep.document_number,
        "revision": rep.revision,
        "date": generated[:10],
        "report_written": timestamp(),
        "prepared_by": rep.prepared_by,
        "checked_by": rep.checked_by,
        "approved_by": rep.approved_by,
        "revisions": [dataclasses.asdict(r) for r in rep.revisions],
    }


def build_document(study, ctx: dict, exc: dict | None = None) -> dict:
    """Cover, sections, numbered figures and tables and the model sections, to merge into the context.

    Parameters
    ----------
    study : StudyResult
        The finished study with its report data (governing channel, natural frequencies; nothing is simulated
        or derived here).
    ctx : dict
        The context of :func:`settlecheck.report.context.build_context` (results, rules, lines, ...).
    exc : dict, optional
        :func:`settlecheck.analysis.excitation_study.excitation_data` of the study (for the excitation figures).
    """
    res = ctx["results"]  # the display copy (with the forces of axle-load limits)
    rp = study.context.rp
    p = rp.project
    rep = p.report
    num = Numbering()
    secs = [{"id": sid, "number": i + 1, "title": title} for i, (sid, title) in enumerate(SECTIONS)]
    sec = {s["id"]: s for s in secs}

    # --- tables and figures in order of appearance (the partials place them in the same order)
    spatial = p.analysis.model == "spatial"
    vtabs, stabs = _number_headline_and_model(num, study, res, rp, spatial)
    num.table("damping", "Damping assumptions.", "model")
    num.table("loadcases", "Load cases.", "loadcases")
    num.table(
        "resonance", "Resonance speeds v = f_i d / k of the girders and car lengths up to the check speed.", "loadcases"
    )
    num.table("rules", "Evaluation criteria: clause, index, location, filter, statistic, limit and evidence.", "rules")
    exc_figs = _excitation_figures(num, exc, rp)
    for t in ctx["critical_tables"]:
        r = t["rule"]
        num.table(
            f"critical_{r['rule_id']}",
            f"Critical settlement d* [mm] for {r['rule_id']}: {r['title']} (limit {r['comparison']} "
            f"{limit_text(r['limit'], r['unit'], prose=True)}).",
            "critical",
        )
    if study.design_check.outcomes:
        num.table("design_all", "Every dynamic rule and case at the design settlement (worst realization).", "critical")
    deformation = deformation_part(res, num)
    top = max(ln["range_mm"][1] for ln in ctx["lines"])
    sens = sensitivity.build(res, num, top, study.characteristic_k)
    index_figs = _index_figures(num, study)
    history = _history(num, study, res)
    transition = transition_section(num, study)
    num.table("provenance", "Data sets and their provenance.", "inputs")
    num.table("numerics", "Numerical settings.", "numerics")
    if study.verification:
        num.table("verification", "Verification of the superposition by full nonlinear runs.", "numerics")
    if ctx["refinement"]:
        num.table(
            "refinement",
            "Time-step halving and element refinement of the governing case at d*: the governing index and its "
            "difference to the project's numerical settings.",
            "numerics",
        )
    num.table("reproducibility", "Reproducibility.", "reproducibility")

    for s in secs:
        s["figures"] = [f for f in num.figures.values() if f["section"] == s["id"]]
        s["tables"] = [t for t in num.tables.values() if t["section"] == s["id"]]
    data_sets = ctx["data_sets"] + (sections.spatial_data_sets(rp) if spatial else [])
    rules = [
        {**r, "evidence_label": EVIDENCE.get(r["evidence"], r["evidence"]), "unit_text": _unit(r["unit"])}
        for r in res["rules"]
    ]
    return {
        "cover": _cover(p, study.generated),
        "draft": rep.draft,
        "sections": secs,
        "sec": sec,
        "fig": num.figures,
        "tab": num.tables,
        "exc_figures": exc_figs,
        "index_figures": index_figs,
        "history": history,
        "transition": transition,
        "rules": rules,
        "evidence_levels": EVIDENCE,
        "project_info": sections.project_description(rp),
        "spatial_model": spatial,
        "model_rows": sections.spatial_model_description(rp) if spatial else sections.model_description(rp),
        "girder_frequencies": study.report.girder_frequencies,
        "vehicle_frequencies": study.report.vehicle_frequencies,
        "vehicle_tables": vtabs,
        "spatial_vehicle_tables": stabs,
        "damping": sections.spatial_damping_assumptions(rp) if spatial else sections.damping_assumptions(rp),
        "load_cases": sections.load_cases(rp, len(study.seeds.realizations)),
        "execution": res.get("execution", {}),
        "sensitivity": sens,
        "pier_deformation": deformation,
        "held_deformation": held_deformation(rp),
        "deformation_summary": deformation_summary(res),
        "data_sets": data_sets,
        "findings": conclusions(res, data_sets, ctx["refinement"]),
    }


def limit_text(value: float, unit: str, prose: bool = False) -> str:
    """A limit with its unit for print: "0.60 –" in a table ("0.60" in ``prose``), "0.13 g", "5.0 m/s²",
    "1.5 ‰" [-]."""
    u = _unit(unit)
    if unit == "1" and prose:
        return f"{value:.2f}"
    if unit in ("1", "g"):
        return f"{value:.2f} {u}"
    return f"{value:.1f} {u}" if abs(value) < 1000 else f"{value:.0f} {u}"
