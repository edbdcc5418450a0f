"""Sentences on the pier deformation for page 1, the conclusions and the console (read from ``results.json``:
``deformation`` and ``static_checks``; docs/pier-deformation.md). Nothing is computed here."""

from __future__ import annotations

WHAT = {"lateral": "lateral displacement", "tilt": "tilt"}


def _case(r: dict) -> str:
    """The governing rule and case of a search: "CN.TB10621.CB_AY, CRH380A, 350 km/h, line 24 m"."""
    if r["rule_id"] is None:
        return "no rule reached"
    if r["governed_by"] == "static":
        return f"{r['rule_id']}, static check, line {r['girder']}"
    return f"{r['rule_id']}, {r['train']}, {r['speed_kmh']:g} km/h, line {r['girder']}"


SHAPE_TEXT = {
    "settled_pier": "the settled pier",
    "lateral_profile_mm": "the line's lateral displacement profile, scaled",
    "tilt_profile_mrad": "the line's tilt profile, scaled",
    "cross_settlement_profile_mm": "the line's cross-settlement profile, scaled",
    "settlement_profile_mm": "the line's settlement profile, scaled",
}
COMPONENT_TEXT = {"vertical": "settlement", "lateral": "lateral displacement", "tilt": "tilt"}


def scaled_text(r: dict, component: str | None = None) -> str:
    """What a search scaled: "pier 2 (the line's tilt profile, scaled; line 24 m)", for one ``component`` of a
    ray or every entry."""
    parts = []
    for s in r.get("scaled_supports", []):
        if component is None or s["component"] == component:
            how = SHAPE_TEXT.get(s["shape"], s["shape"])
            parts.append(f"{' and '.join(s['supports'])} ({how}; line {s['girder']})")
    return "; ".join(parts) or "—"


def _value(r: dict, unit: str) -> str:
    c = r[f"critical_{unit}"]
    return f"> {r[f'range_top_{unit}']:g} {unit} (not reached)" if c is None else f"{c:.2f} {unit}"


def component_lines(res: dict) -> list[str]:
    """The critical lateral displacement and tilt, with the supports scaled, rule and case."""
    dfm = res.get("deformation") or {}
    out = []
    for name, r in (dfm.get("components") or {}).items():
        unit = "mrad" if "critical_mrad" in r else "mm"
        out.append(f"Critical {WHAT.get(name, name)}: {_value(r, unit)} of {scaled_text(r)} — {_case(r)}.")
    return out


def interaction_line(res: dict) -> list[str]:
    """The governing point of every interaction ray and the smallest t*."""
    rays = (res.get("deformation") or {}).get("interaction") or []
    if not rays:
        return []
    pts = []
    for r in rays:
        if r["critical_mm"] is None:
            pts.append(f"{r['angle_deg']:g}°: not reached within {r['range_top_mm']:.2f} mm")
        else:
            pts.append(
                f"{r['angle_deg']:g}°: (d_y, d_z) = ({r['critical_lateral_mm']:.2f}, {r['critical_vertical_mm']:.2f}) "
                f"mm, {r['rule_id']}"
            )
    reached = [r for r in rays if r["critical_mm"] is not None]
    low = f"; smallest t* = {min(r['critical_mm'] for r in reached):.2f} mm" if reached else ""
    what = (
        f"Interaction of the settlement of {scaled_text(rays[0], 'vertical')} and the lateral displacement of "
        f"{scaled_text(rays[0], 'lateral')}"
    )
    return [f"{what}: " + "; ".join(pts) + low]


def held_text(res: dict) -> str | None:
    """The held design deformation in words: "the 3 mm lateral displacement of pier 1 and the 0.5 mrad tilt of
    pier 2" (None when nothing is held)."""
    held = (res.get("deformation") or {}).get("held_design") or []
    parts = []
    for h in held:
        if h["lateral_mm"]:
            parts.append(f"the {h['lateral_mm']:g} mm lateral displacement of {h['support']}")
        if h["tilt_mrad"]:
            parts.append(f"the {h['tilt_mrad']:g} mrad tilt of {h['support']}")
    return " and ".join(parts) or None


def held_line(res: dict) -> list[str]:
    """The verdict at the design settlement together with the held design deformation."""
    held = held_text(res)
    d = res["design_check"]["design_settlement_mm"]
    if held is None or d is None:
        return []
    statement = (res.get("verdict") or {}).get("statement", "")
    word = "PASS" if statement.startswith("PASS") else "FAIL"
    verb = "holds with" if word == "PASS" else "is found with"
    return [f"The {word} at the design settlement {d:.2f} mm {verb} {held} held in every run of the base study."]


def deformation_lines(res: dict) -> list[str]:
    """All page-1 sentences on the pier deformation (console ``report`` / ``check``)."""
    return held_failure_lines(res) + component_lines(res) + interaction_line(res) + held_line(res)


def held_failures(res: dict) -> list[dict]:
    """Static twist checks that the held design deformation alone fails (results.json ``static_checks``)."""
    return [s for s in res.get("static_checks", []) if s.get("held_cause") and s.get("status", "fail") == "fail"]


def held_failure_message(s: dict) -> str:
    """ "the held tilt of pier 2 fails CN.TB10621.TWIST (1.78 mm per 3 m > 1.5 mm) at any settlement"."""
    where = "at any settlement" if not s.get("moved_by_settlement", True) else "already without settlement"
    base = s.get("base_length_m")
    per = f" per {base:g} m" if base else ""
    value = f"{s['value']:.2f} {s['unit']}{per} > " if s.get("value") is not None else ""
    return f"{s['held_cause']} fails {s['rule_id']} ({value}{s['limit']:g} {s['unit']}) {where}"


def held_failure_lines(res: dict) -> list[str]:
    """One sentence per twist check the held deformation alone fails (in place of an admissible settlement 0)."""
    return [f"On line {s['girder']} {held_failure_message(s)}." for s in held_failures(res)]


def deformation_recommendation(res: dict) -> list[str]:
    """Control the lateral displacement and the tilt of the piers against their critical values."""
    comps = (res.get("deformation") or {}).get("components") or {}
    parts = []
    for name, r in comps.items():
        unit = "mrad" if "critical_mrad" in r else "mm"
        if r[f"critical_{unit}"] is not None:
            parts.append(f"the {WHAT.get(name, name)} below {r[f'critical_{unit}']:.2f} {unit} ({r['rule_id']})")
    if not parts:
        return []
    return [
        "Survey and control the piers' "
        + " and ".join(WHAT.get(n, n) for n in comps)
        + " beside the settlement: keep "
        + " and ".join(parts)
        + "; each value holds with the other components zero, the interaction figure bounds settlement and "
        "lateral displacement together."
    ]


def held_governs(res: dict) -> str | None:
    """Where the admissible settlement is 0 because the held deformation alone fails a twist check: that failure
    in words (None otherwise)."""
    vd = res.get("verdict") or {}
    if vd.get("admissible_settlement_mm") != 0.0:
        return None
    for s in held_failures(res):
        if s["rule_id"] == vd.get("governing_rule") and s["girder"] == vd.get("governing_girder"):
            return held_failure_message(s)
    return None


def deformation_summary(res: dict) -> dict | None:
    """The page-1 block: held failure, component and interaction thresholds, the held design deformation (None
    without a held deformation or a ``[deformation]`` search)."""
    out = {
        "held_failure": held_failure_lines(res),
        "components": component_lines(res),
        "interaction": interaction_line(res),
        "held": held_line(res),
    }
    return out if any(out.values()) else None
