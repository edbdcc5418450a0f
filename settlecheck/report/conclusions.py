"""Conclusions, limitations and recommendations of the report, generated from ``results.json``.

Each sentence is built from the numbers of the study (what governs and by how much, what was not evaluated,
which inputs are proxies or estimated, the spread over the irregularity samples, the variant band), so the
text cannot drift from the results.
"""

from __future__ import annotations

from settlecheck.report.deformation_text import (
    component_lines,
    deformation_recommendation,
    held_failure_lines,
    held_governs,
    held_line,
    interaction_line,
)
from settlecheck.report.sensitivity import LOCATION_TEXT, tornado_data
from settlecheck.report.transition import transition_conclusions


def _mm(x: float | None) -> str:
    return "—" if x is None else f"{x:.2f} mm"


def _embankment(res: dict) -> bool:
    """Whether the study has a settled embankment at the abutments (its result is reported apart)."""
    return bool((res.get("transition") or {}).get("embankment"))


def _statement(res: dict) -> str:
    """The verdict statement; with an embankment, which part fails and what the piers do on their own."""
    vd = res["verdict"]
    fails = (res.get("transition") or {}).get("design_failures") or []
    if not fails:
        return vd["statement"]
    ids = ", ".join(dict.fromkeys(f["rule_id"] for f in fails))
    pier = "pass" if vd.get("pier_status") == "pass" else "fail"
    return f"{vd['statement']} — the embankment at the abutments fails ({ids}); the piers {pier} on their own"


def _governs(res: dict) -> list[str]:
    """What governs the admissible settlement, and by how much."""
    if held_governs(res):
        return [f"No settlement is admissible: {held_governs(res)}."]
    vd, g = res["verdict"], res["governing"]
    if vd["admissible_settlement_mm"] is None:
        return []
    s, d = vd["static"]["critical_settlement_mm"], vd["dynamic"]["critical_settlement_mm"]
    of = " of the piers (without the embankment settlement)" if _embankment(res) else ""
    text = (
        f"The admissible settlement{of} is {_mm(vd['admissible_settlement_mm'])}, governed by the "
        f"{vd['governed_by']} check {vd['governing_rule']} (girder line {vd['governing_girder']})."
    )
    if vd["governed_by"] == "static" and d is not None and s:
        text += (
            f" The dynamic threshold d* = {_mm(d)} ({g['rule_id']}, {g['train']}, {g['speed_kmh']:g} km/h, "
            f"line {g['girder']}) is {d / s:.2f} times the static limit."
        )
    elif vd["governed_by"] == "static" and vd["dynamic"]["status"] == "not-reached":
        text += " No dynamic rule reaches its limit within the searched settlement range."
    elif vd["governed_by"] == "dynamic" and s is not None and d:
        text += f" The static limit {_mm(s)} ({vd['static']['rule_id']}) is {s / d:.2f} times the dynamic d*."
    return [text]


def _at_design(res: dict) -> list[str]:
    """Verdict, lambda* of each check and the highest utilisation at the design settlement."""
    vd, dc = res["verdict"], res["design_check"]
    if dc["design_settlement_mm"] is None:
        return []
    st, dyn = vd["static"], vd["dynamic"]
    text = f"At the design settlement {_mm(dc['design_settlement_mm'])}: {_statement(res)}."
    if st["margin_factor"] is not None:
        util = (
            ""
            if st["max_utilisation"] is None
            else f" (utilisation {st['max_utilisation']:.2f}, {st['max_utilisation_rule']})"
        )
        text += f" Static λ* = {st['margin_factor']:.2f}{util}" + (" of the pier rules." if _embankment(res) else ".")
    if dyn["margin_factor"] is not None:
        text += f" Dynamic λ* = {dyn['margin_factor']:.2f}."
    mu = dyn["max_utilisation_case"]
    if mu is not None:
        text += (
            f" The highest dynamic utilisation{' of the pier rules' if _embankment(res) else ''} is "
            f"{mu['utilisation']:.2f} ({mu['rule_id']}, {mu['train']}, {mu['speed_kmh']:g} km/h, line {mu['girder']})."
        )
    return [text]


def _location(res: dict) -> list[str]:
    """The governing rule's measuring point and the threshold at the other one."""
    mp = res["verdict"]["measuring_point"]
    if mp is None:
        return []
    reached = mp["other_status"] in ("reached", "fails-without-settlement")
    other = _mm(mp["other_critical_settlement_mm"]) if reached else "not reached within the range"
    return [
        f"The governing rule {mp['rule_id']} is measured {LOCATION_TEXT.get(mp['location'], mp['location'])} "
        f"(d* = {_mm(mp['critical_settlement_mm'])}); {LOCATION_TEXT.get(mp['other_location'], '')} the "
        f"threshold would be {other}."
    ]


def _band(res: dict) -> list[str]:
    """The variant band of the governing case."""
    t = tornado_data(res)
    if t is None:
        return []
    b = t["row"]
    lo, hi = b["band_mm"]
    hi_text = _mm(hi) if hi is not None else "beyond the range"
    who = "the base data" if b["governing_variant"] == "base" else f"variant {b['governing_variant']}"
    return [
        f"Over the {len(t['bars'])} declared variant(s) the governing d* ranges from {_mm(lo)} to {hi_text} "
        f"(base {_mm(t['base_mm'])}); the lowest is given by {who}. Verdict basis: "
        f"{res['variants']['verdict_basis']}."
    ]


def _speeds(res: dict) -> list[str]:
    """Speed restrictions at the design settlement."""
    limited = [a for a in res["admissible_speeds"] if a["status"] != "all-speeds-pass"]
    if not limited:
        if res["admissible_speeds"]:
            if _embankment(res):
                return [
                    "At the design settlement every evaluated pier rule holds at every study speed of every train "
                    "(without the embankment settlement; the embankment's result is stated apart)."
                ]
            return ["At the design settlement every evaluated rule holds at every study speed of every train."]
        return []
    parts = []
    for a in limited:
        v = a["admissible_speed_kmh"]
        speed = f"{v:g} km/h" if v is not None else "below the study speeds"
        parts.append(f"{a['train']} on line {a['girder']}: {speed} ({a['governing_rule']})")
    return ["At the design settlement a speed restriction applies: " + "; ".join(parts) + "."]


def _conclusions(res: dict) -> list[str]:
    failures = [] if held_governs(res) else held_failure_lines(res)
    deformation = failures + component_lines(res) + interaction_line(res) + held_line(res)
    return _governs(res) + _at_design(res) + _location(res) + _band(res) + _speeds(res) + deformation


def _for(d: dict) -> str:
    return f", for {d['proxy_for']}" if d.get("proxy_for") else ""


def _limitations(res: dict, data_sets: list[dict]) -> list[str]:
    vd = res["verdict"]
    out = []
    if vd["not_evaluated"]:
        out.append(
            f"Not evaluated ({'spatial' if 'spatial' in res.get('model_version', '') else 'vertical'} model): "
            + "; ".join(f"{r['title']} ({r['rule_id']})" for r in vd["not_evaluated"])
            + ". The verdict does not cover them."
        )
    if vd["non_normative"]:
        out.append(
            f"{len(vd['non_normative'])} of {len(vd['evaluated'])} evaluated limits "
            f"({100 * (vd['non_normative_share'] or 0):.0f} %) are not verified as normative values: "
            + ", ".join(vd["non_normative"])
            + "."
        )
    if "spatial" in res.get("model_version", ""):
        out.append(
            "Spatial model simplifications: girders laterally rigid and without torsion; no rail "
            "torsion; single-point wheel-rail contact (no two-point or flange-root contact); spin creepage neglected; "
            "lateral bump stops not modelled; car-body lateral acceleration at the CG height (floor height not in "
            "the vehicle sources)."
        )
    for c in vd["caveats"]:
        out.append(f"The governing case rests on {c}.")
    proxies = [d for d in data_sets if d.get("proxy")]
    estimated = [d for d in data_sets if d.get("estimated")]
    if proxies:
        out.append(
            "Proxy data sets: "
            + "; ".join(f"{d.get('label', d['id'])} ({d['kind']} {d['id']}{_for(d)})" for d in proxies)
            + "."
        )
    if estimated:
        out.append("Estimated data sets: " + ", ".join(f"{d['kind']} {d['id']}" for d in estimated) + ".")
    for ts in res.get("identical_inputs", []):
        out.append(f"{' and '.join(ts)} share identical physical inputs: their results are one result, not two.")
    checks = res["irregularity_checks"]
    if checks:
        ratios = [c["ratio"] for c in checks]
        outside = [c for c in checks if not c["within_tolerance"]]
        components = list(dict.fromkeys(c.get("component", "vertical") for c in checks))
        of = f" ({', '.join(c.replace('_', ' ') for c in components)})" if len(components) > 1 else ""
        text = (
            f"The {len(checks)} irregularity sample(s){of} have a band RMS of {min(ratios):.2f}–{max(ratios):.2f} "
            "times their target over the evaluation zone"
        )
        text += (
            f"; {len(outside)} lie outside the stated tolerance." if outside else ", all within the stated tolerance."
        )
        out.append(text)
    g = res["governing"]
    sp = next(
        (
            c["spread"]
            for c in res["characteristic"]
            if (c["train"], c["speed_kmh"], c["girder"], c["rule_id"])
            == (g["train"], g["speed_kmh"], g["girder"], g["rule_id"])
        ),
        None,
    )
    if sp is not None and sp["realizations"] > 1 and sp.get("min_mm") is not None:
        std = f", s = {sp['std_mm']:.2f} mm" if sp.get("std_mm") is not None else ""
        out.append(
            f"Over {sp['realizations']} realizations the governing d* spreads from {sp['min_mm']:.2f} to "
            f"{sp['max_mm']:.2f} mm (mean {sp['mean_mm']:.2f} mm{std})."
        )
    elif sp is not None and sp["realizations"] == 1:
        out.append("One irregularity realization only: the spread of d* over samples is not known.")
    return out


def _recommendations(res: dict, data_sets: list[dict]) -> list[str]:
    vd = res["verdict"]
    out = []
    if held_governs(res):
        out.append(f"Correct the held pier deformation first: {held_governs(res)}.")
    elif vd["governed_by"] == "static":
        out.append(
            f"Control the settlement against the static limit {vd['governing_rule']} "
            f"({_mm(vd['admissible_settlement_mm'])}); the dynamic check is not the binding one."
        )
    elif vd["governed_by"] == "dynamic":
        out.append(
            f"Monitor the pier settlement against the dynamic threshold {_mm(vd['admissible_settlement_mm'])} "
            f"({vd['governing_rule']}); where it is approached, apply the admissible speeds of this report."
        )
    out += deformation_recommendation(res)
    if vd["not_evaluated"]:
        notes = {r["rule_id"]: r.get("note", "") for r in res["rules"]}
        need = [
            f"{r['rule_id']}: {notes.get(r['rule_id'], '').removeprefix('not evaluated - ') or 'not evaluated'}"
            for r in vd["not_evaluated"]
        ]
        out.append(
            "Evaluate the criteria not covered ("
            + "; ".join(need)
            + ") with an analysis that provides them before the report is used for acceptance."
        )
    if vd["non_normative"]:
        out.append("Confirm the clauses and values of the non-normative limits against the current code text.")
    if vd["caveats"] or any(d.get("proxy") or d.get("estimated") for d in data_sets):
        band = (
            "the variant band shows how far the threshold may move"
            if res["variants"]["declared"]
            else "until then, declare data variants ([[variants]]) to show how far the threshold may move"
        )
        out.append(
            "Replace proxy vehicle data and estimated girder data by the manufacturer's and designer's values and "
            f"rerun; {band}."
        )
    if res["irregularity_checks"] and len(res["seeds"]["realizations"]) < 5:
        out.append("Run at least 5 irregularity realizations so that the characteristic statistic rests on a spread.")
    return out


def _numerics(refinement: list[dict]) -> list[str]:
    """The largest difference of the governing index under time-step halving and element refinement."""
    if len(refinement) < 2:
        return []
    worst = max(refinement[1:], key=lambda r: abs(r["relative_difference"]))
    runs = " and with the ".join(r["label"] for r in refinement[1:])
    return [
        f"Numerical convergence of the governing case: with the {runs} "
        f"the governing index changes by at most {100 * abs(worst['relative_difference']):.2g} % ({worst['label']})."
    ]


def conclusions(res: dict, data_sets: list[dict], refinement: list[dict] | None = None) -> dict:
    """Lists of sentences: ``conclusions``, ``limitations`` and ``recommendations``.

    Parameters
    ----------
    res : dict
        results.json of the study (with ``verdict``).
    data_sets : list of dict
        Provenance records of the report context (``kind``, ``id``, ``proxy``, ``estimated`` ...).
    refinement : list of dict, optional
        Refinement runs of the governing case (display form).
    """
    return {
        "conclusions": _conclusions(res) + transition_conclusions(res) + _numerics(refinement or []),
        "limitations": _limitations(res, data_sets),
        "recommendations": _recommendations(res, data_sets),
    }
