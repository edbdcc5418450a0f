"""JUnit XML of a design check: one test case per train x speed x girder x rule (plus static checks)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from settlecheck.report.transition import failure_text


def _unit(u: str) -> str:
    """A unit after a value in a message: " g", " mm"; nothing for a dimensionless value ("1") [-]."""
    return "" if u == "1" else f" {u}"


def _static_message(s: dict) -> str:
    """Failure message of a static check: value and limit with units (a twist per its base length), and what
    fails it where the held pier deformation alone does."""
    per = f" per {s['base_length_m']:g} m" if s.get("base_length_m") else ""
    u = _unit(s["unit"])
    text = f"{s['rule_id']}: {s['value']:.4g}{u}{per} > {s['limit']:.4g}{u}"
    if s.get("held_cause"):
        where = "at any settlement" if not s.get("moved_by_settlement", True) else "already without settlement"
        text += f" ({s['held_cause']} fails it {where})"
    return text


def _transition_cases(suite, tr: dict) -> tuple[int, int]:
    """Test cases of the transition (results.json ``transition``): every static transition rule, and with an
    embankment the dynamic rules at its design settlement per (train, line); returns (cases, failures) [-]."""
    n = fail = 0
    for s in tr.get("static_checks", []):
        case = ET.SubElement(suite, "testcase", classname=f"transition.{s['girder']}", name=s["rule_id"])
        n += 1
        if s["status"] == "fail":
            fail += 1
            ET.SubElement(
                case,
                "failure",
                message=f"{s['rule_id']}: {s['value']:.4g}{_unit(s['unit'])} > {s['limit']:.4g}{_unit(s['unit'])}",
            )
    dynamic = {(f["girder"], f["case"]): f for f in tr.get("design_failures", []) if f["kind"] == "dynamic"}
    for t in tr.get("lines", []) if tr.get("embankment") else []:
        name = f"dynamic rules at the design embankment settlement, {t['train']} {t['speed_kmh']:.0f} km/h"
        case = ET.SubElement(suite, "testcase", classname=f"transition.{t['girder']}", name=name)
        n += 1
        if t["design_failing_rule"]:
            fail += 1
            f = dynamic.get((t["girder"], f"{t['train']}, {t['speed_kmh']:.0f} km/h"))
            text = failure_text(f) if f else f"{t['design_failing_rule']} exceeds its limit"
            ET.SubElement(case, "failure", message=f"{text} at the design embankment settlement")
    return n, fail


DEFORMATION_WHAT = {"lateral": "lateral displacement", "tilt": "tilt"}


def deformation_gate(results: dict) -> list[dict]:
    """The CI gate of each deformation component search (results.json ``deformation.components``): the held
    design value of the component against its critical value, with pier, unit and rule; [] without one."""
    dfm = results.get("deformation") or {}
    out = []
    for name, c in (dfm.get("components") or {}).items():
        unit = "mrad" if "critical_mrad" in c else "mm"
        held, crit = c.get(f"held_design_{unit}"), c.get(f"critical_{unit}")
        if held is None:
            continue
        out.append(
            {
                "search": name,
                "what": DEFORMATION_WHAT.get(name, name),
                "unit": unit,
                "held": held,
                "critical": crit,
                "support": c["held_support"],
                "girder": c["held_girder"],
                "rule_id": c["rule_id"],
                "status": c["held_status"],
            }
        )
    return out


def _deformation_cases(suite, results: dict) -> tuple[int, int]:
    """One test case per deformation component search with a held design value; returns (cases, failures)."""
    n = fail = 0
    for g in deformation_gate(results):
        name = f"held {g['what']} of {g['support']} [{g['unit']}] <= critical ({g['rule_id'] or 'not reached'})"
        case = ET.SubElement(suite, "testcase", classname=f"deformation.{g['girder']}", name=name)
        n += 1
        if g["status"] == "fail":
            fail += 1
            crit = "0" if g["critical"] is None else f"{g['critical']:.4g}"
            ET.SubElement(
                case,
                "failure",
                message=f"{g['search']}: held design {g['what']} {g['held']:.4g} {g['unit']} of {g['support']} "
                f"(line {g['girder']}) > critical {crit} {g['unit']} ({g['rule_id']})",
            )
    return n, fail


def junit_xml(results: dict) -> str:
    """JUnit XML text of the design check in ``results``."""
    dc = results["design_check"]
    suite = ET.Element("testsuite", name=f"settlecheck: {results['project']['name']}")
    n = fail = skip = 0
    for o in dc["outcomes"]:
        case = ET.SubElement(
            suite, "testcase", classname=f"{o['train']}.{o['girder']}.{o['speed_kmh']:g}kmh", name=o["rule_id"]
        )
        n += 1
        if o["status"] == "fail":
            fail += 1
            ET.SubElement(
                case,
                "failure",
                message=f"{o['rule_id']}: value {o['value']:.4g}{_unit(o['unit'])} > limit "
                f"{o['limit']:.4g}{_unit(o['unit'])} (clause: {o['clause']})",
            )
        elif o["status"] != "pass":
            skip += 1
            ET.SubElement(case, "skipped", message=o["status"])
    for s in results["static_checks"]:
        if "status" not in s:
            continue
        case = ET.SubElement(suite, "testcase", classname=f"static.{s['girder']}", name=s["rule_id"])
        n += 1
        if s["status"] == "fail":
            fail += 1
            ET.SubElement(case, "failure", message=_static_message(s))
    t_n, t_fail = _transition_cases(suite, results.get("transition") or {})
    d_n, d_fail = _deformation_cases(suite, results)
    n, fail = n + t_n + d_n, fail + t_fail + d_fail
    if dc["target_threshold_mm"] is not None:
        case = ET.SubElement(suite, "testcase", classname="threshold", name="governing threshold >= target")
        n += 1
        if not dc["target_pass"]:
            fail += 1
            gov = results["governing"]["critical_settlement_mm"]
            ET.SubElement(
                case,
                "failure",
                message=f"governing threshold {gov:.2f} mm < target "
                f"{dc['target_threshold_mm']:.2f} mm ({results['governing']['rule_id']})",
            )
    for rid in dc["not_evaluated"]:
        case = ET.SubElement(suite, "testcase", classname="not-evaluated", name=rid)
        n += 1
        skip += 1
        ET.SubElement(case, "skipped", message="not evaluated by this model (reasons: report, criteria table)")
    suite.set("tests", str(n))
    suite.set("failures", str(fail))
    suite.set("errors", "0")
    suite.set("skipped", str(skip))
    ET.indent(suite)
    return ET.tostring(suite, encoding="unicode", xml_declaration=True)
