"""Report part of the thresholds per deformation component (results.json ``deformation``; docs/pier-deformation.md):
a table of the searches and a figure of the admissible region in the (d_y, d_z) plane."""

from __future__ import annotations

import numpy as np

from settlecheck.report.deformation_text import scaled_text
from settlecheck.report.figures import admissible_region
from settlecheck.units import to_mm, to_mrad

STATUS_TEXT = {
    "reached": "reached",
    "not-reached": "not reached within the range",
    "fails-without-settlement": "fails without deformation",
}


def search_rows(dfm: dict) -> list[dict]:
    """One row per search: its variable, critical value with unit, governing rule and case."""
    rows = []
    for r in [*dfm["components"].values(), *dfm["interaction"]]:
        unit = "mrad" if "critical_mrad" in r else "mm"
        angle = r.get("angle_deg", 0)
        what = {
            "lateral": "lateral displacement d_y of the bearings",
            "tilt": "tilt about the track axis at bearing level (pure rotation)",
        }.get(r["search"], f"settlement and lateral displacement together, direction {angle:g}° from the settlement")
        rows.append(
            {
                "search": r["search"],
                "what": what,
                "unit": unit,
                "critical": r[f"critical_{unit}"],
                "range_top": r[f"range_top_{unit}"],
                "vertical_mm": r.get("critical_vertical_mm"),
                "lateral_mm": r.get("critical_lateral_mm"),
                "status": STATUS_TEXT.get(r["status"], r["status"]),
                "rule_id": r["rule_id"],
                "train": r["train"],
                "girder": r["girder"],
                "speed_kmh": r["speed_kmh"],
                "realization": r["realization"],
                "runs": r["runs"],
                "miss": r["max_verification_miss"],
                "fallbacks": r["fallbacks"],
                "governed_by": r["governed_by"],
                "scaled": scaled_text(r),
                "dynamic_critical": r[f"dynamic_critical_{unit}"],
                "dynamic_rule_id": r["dynamic_rule_id"],
            }
        )
    return rows


def ray_points(dfm: dict) -> list[tuple[float, float, bool]]:
    """(d_y, d_z, reached) of every ray [mm]: the critical point, or the end of the searched range."""
    out = []
    for r in dfm["interaction"]:
        a = np.radians(r["angle_deg"])
        t = r["critical_mm"] if r["critical_mm"] is not None else r["range_top_mm"]
        out.append((float(t * np.sin(a)), float(t * np.cos(a)), r["critical_mm"] is not None))
    return out


def settlement_cap(dfm: dict) -> tuple[float, str] | None:
    """(d_z [mm], rule) of the static settlement limit on the pure-settlement ray (None: no static limit there)."""
    ray0 = next((r for r in dfm["interaction"] if r["angle_deg"] == 0), None)
    if ray0 is None or ray0.get("static_critical_mm") is None:
        return None
    return float(
        ray0["static_critical_mm"]
    ), f"d_z = {ray0['static_critical_mm']:.2f} mm ({ray0['static_rule_id'].split('.')[-1]})"


def deformation_part(res: dict, num) -> dict | None:
    """The numbered table and figure of the deformation searches (None without ``[deformation]``)."""
    dfm = res.get("deformation")
    if dfm is None:
        return None
    conv = dfm["conventions"]
    table = num.table(
        "deformation",
        "Critical deformation per component: each search scales its own component of the supports named in "
        'column "scaled" (the line\'s given profile of that component, else the settled pier) with the other '
        "components zero — the design deformation held in the base study is not added — by the superposition "
        "of unit responses verified by full runs (every reached rule); a static "
        "check the component moves (twist by a tilt, the settlement and beam-end limits by a settlement) governs "
        "where it is reached first. "
        f"Tilt: {conv['tilt']}, rail centres {conv['rail_centre_spacing_m']:g} m; lateral: {conv['lateral']}. "
        f"{conv['girders'][0].upper()}{conv['girders'][1:]}.",
        "critical",
    )
    figure = None
    if dfm["interaction"]:
        figure = num.figure(
            "deformation_region",
            "Admissible region in the (d_y, d_z) plane of the supports the rays scale: the critical points of the rays "
            f"({conv['interaction']}) joined by straight lines (between the rays the boundary is interpolated, "
            "not computed).",
            admissible_region(ray_points(dfm), cap=settlement_cap(dfm)),
            "critical",
        )
    return {"table": table, "figure": figure, "rows": search_rows(dfm)}


def held_deformation(rp) -> list[dict]:
    """The lateral displacement and tilt every run of the study holds, per line that gives one (display units)."""
    out = []
    for ln in rp.lines:
        s = ln.spec
        parts = []
        if s.lateral_profile is not None and any(s.lateral_profile):
            parts.append("lateral displacement of the bearings [mm] " + _listed(s.lateral_profile, to_mm))
        if s.tilt_profile is not None and any(s.tilt_profile):
            parts.append("tilt about the track axis [mrad] " + _listed(s.tilt_profile, to_mrad))
        if s.cross_settlement_profile is not None and any(s.cross_settlement_profile):
            parts.append("left minus right rail settlement [mm] " + _listed(s.cross_settlement_profile, to_mm))
        if parts:
            out.append({"line": s.name, "text": "; ".join(parts)})
    return out


def _listed(values, convert) -> str:
    return "[" + ", ".join(f"{convert(v):g}" for v in values) + "]"
