"""Thresholds per deformation component (docs/pier-deformation.md, "Thresholds"): the searches' modes and ranges,
the derived projects (input hash, verification, no held deformation), the pure-settlement ray equal to today's
vertical-only excitation, the results.json and report forms, and the time-step convergence of the lateral indices
under a lateral pier displacement."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from settlecheck.analysis.context import LineContext
from settlecheck.config.project import load_project
from settlecheck.excitation.deformation import RAIL_CENTRE_SPACING
from settlecheck.results import GoverningCase, StaticCheck
from settlecheck.study.deformation import (
    DeformationResult,
    SearchResult,
    derived_project,
    run_deformation_study,
    searches,
)
from tests.test_pier_deformation import project_text, write

DEFORMATION = '[deformation]\ncomponents = ["lateral", "tilt", "interaction"]\ninteraction_directions = 3\n'
HELD = "lateral_profile_mm = [0, 2, 0, 0]\ntilt_profile_mrad = [0, 0, 0.5, 0]\n"


@pytest.fixture(scope="module")
def rp(tmp_path_factory):
    return load_project(write(tmp_path_factory.mktemp("dfm"), project_text(HELD, DEFORMATION)))


def test_searches_scale_one_component_of_the_settled_pier(rp):
    found = {name: (angle, modes["24 m"]) for name, angle, modes in searches(rp)}
    assert list(found) == ["lateral", "tilt", "ray 0 deg", "ray 45 deg", "ray 90 deg"]
    (mode, rng) = found["lateral"][1]
    assert mode.lateral == (0.0, 1.0, 0.0, 0.0) and not any(mode.vertical) and not any(mode.cross)
    assert rng == pytest.approx((0.0, 0.020))
    (mode, rng) = found["tilt"][1]  # the line's tilt profile (pier 2) scaled to a peak of 1 rad
    assert mode.cross == pytest.approx((0.0, 0.0, -RAIL_CENTRE_SPACING, 0.0)) and mode.unit == "mrad"
    assert rng == pytest.approx((0.0, 0.005))
    (mode, rng) = found["ray 45 deg"][1]
    c = np.cos(np.pi / 4)
    assert mode.vertical == pytest.approx((0, c, 0, 0)) and mode.lateral == pytest.approx((0, c, 0, 0))
    assert rng[1] == pytest.approx(min(0.040, 0.020) / c)  # the ray ends on the box of both ranges
    assert found["ray 90 deg"][1][0].vertical == (0.0,) * 4


def test_derived_projects_hold_nothing_else_and_share_equal_searches(rp):
    by_name = {name: derived_project(rp, modes) for name, _, modes in searches(rp)}
    lat = by_name["lateral"]
    assert lat.project.project.design_settlement is None and lat.project.deformation is None
    assert lat.project.analysis.verify == "all"
    spec = lat.lines[0].spec
    assert spec.lateral_profile is None and spec.tilt_profile is None and spec.settlement_range == (0.0, 0.020)
    # the 90 degree ray is the lateral search over the same range: one input hash, one cache entry
    assert by_name["ray 90 deg"].input_sha256 == lat.input_sha256
    assert len({p.input_sha256 for p in by_name.values()} | {rp.input_sha256}) == 5


def test_the_pure_settlement_ray_sees_the_vertical_only_excitation(rp, tmp_path):
    plain = load_project(write(tmp_path, project_text("", DEFORMATION)))
    ray0 = derived_project(rp, next(m for n, _, m in searches(rp) if n == "ray 0 deg"))
    a, b = LineContext(plain, plain.lines[0], 26.0), LineContext(ray0, ray0.lines[0], 26.0)
    for d in (0.0, 0.003):
        assert np.array_equal(a.rail_excitation(d, None), b.rail_excitation(d, None))
    # the held lateral displacement and tilt of the base line reach its excitation, not the searches'
    base = LineContext(rp, rp.lines[0], 26.0)
    assert np.max(np.abs(base.rail_excitation(0.0, None) - a.rail_excitation(0.0, None))) > 1e-3


def test_results_and_report_forms(rp):
    from settlecheck.analysis.cases import Case
    from settlecheck.report.deformation import deformation_part, ray_points, settlement_cap
    from settlecheck.report.document import Numbering

    calls = []
    rule = SimpleNamespace
    active = [
        rule(id="TW", rule=rule(index="track_twist")),
        rule(id="SD", rule=rule(index="pier_differential_settlement")),
    ]

    def governing_of(drp):  # the study's sweep, replaced by a known answer per search
        name = drp.lines[0].mode.name
        calls.append(name)
        static = [  # a twist check the tilt moves, a settlement check the settlement moves (the 45 deg ray: t cos 45)
            StaticCheck("24 m", "TW", "twist", 1.5e-3, "mm", 0.004 if name == "tilt" else None),
            StaticCheck("24 m", "SD", "differential", 5e-3, "mm", 0.005 / max(drp.lines[0].mode.vertical + (1e-9,))),
        ]
        if name == "tilt":
            return GoverningCase("not-reached"), 3, [], static, active
        d = {"lateral": 0.009, "ray 0 deg": 0.022, "ray 45 deg": 0.012, "ray 90 deg": 0.009}[name]
        gov = GoverningCase("reached", d, "CN.TB10621.CB_AY", Case("CRH380A", 300 / 3.6, "24 m", d, 0))
        return gov, 4, [], static, active

    res = run_deformation_study(rp, governing_of)
    assert isinstance(res, DeformationResult) and len(calls) == 5
    js = res.to_json()
    lat = js["components"]["lateral"]  # moves neither the twist nor the settlement: the dynamic rule governs
    assert (
        lat["critical_mm"] == pytest.approx(9.0) and lat["governed_by"] == "dynamic" and lat["static_rule_id"] is None
    )
    tilt = js["components"]["tilt"]  # no dynamic rule within 5 mrad, the twist check at 4 mrad
    assert tilt["critical_mrad"] == pytest.approx(4.0) and tilt["governed_by"] == "static" and tilt["rule_id"] == "TW"
    assert tilt["dynamic_critical_mrad"] is None and tilt["train"] is None and tilt["range_top_mrad"] == 5.0
    ray0 = js["interaction"][0]  # the settlement limit (5 mm) below the dynamic 22 mm
    assert ray0["critical_vertical_mm"] == pytest.approx(5.0) and ray0["rule_id"] == "SD"
    assert ray0["dynamic_critical_mm"] == pytest.approx(22.0) and ray0["dynamic_rule_id"] == "CN.TB10621.CB_AY"
    ray = js["interaction"][1]  # 45 deg: settlement limit at t = 5 mm / cos 45 = 7.07 mm, below the dynamic 12 mm
    assert ray["angle_deg"] == 45 and ray["critical_vertical_mm"] == pytest.approx(5.0)
    assert ray["critical_lateral_mm"] == pytest.approx(5.0) and ray["governed_by"] == "static"
    pts = ray_points(js)
    assert pts[0] == pytest.approx((0.0, 5.0, True)) and pts[2][0] == pytest.approx(9.0)
    part = deformation_part({"deformation": js}, Numbering())
    assert part["figure"]["svg"].startswith("<svg") and len(part["rows"]) == 5
    assert settlement_cap(js) == (pytest.approx(5.0), "d_z = 5.00 mm (SD)")  # the static cap drawn as its own line
    assert part["rows"][1]["status"] == "reached" and part["rows"][1]["rule_id"] == "TW"
    assert SearchResult("tilt", "mrad", "reached", 2e-3, 5e-3).to_json()["critical_mrad"] == pytest.approx(2.0)


def test_lateral_indices_under_a_lateral_pier_displacement_converge_in_the_time_step(tmp_path):
    from settlecheck.analysis import indices as ix
    from settlecheck.analysis.cases import Case, evaluation_zone, run_spatial_case
    from settlecheck.analysis.context import build_context

    text = project_text("lateral_profile_mm = [0, 6, 0, 0]\n")  # held in every run; smooth track
    text = text.replace('[track.irregularity]\nspectrum = "tbt3352_vertical"\nrealizations = 1\n', "")
    ctx = build_context(load_project(write(tmp_path, text)))
    zone = evaluation_zone(ctx.lines["24 m"])
    out = {}
    for dt in (2.5e-4, 1.25e-4, 6.25e-5):
        a = dataclasses.replace(ctx.rp.project.analysis, dt=dt)
        c = dataclasses.replace(
            ctx, rp=dataclasses.replace(ctx.rp, project=dataclasses.replace(ctx.rp.project, analysis=a))
        )
        res = run_spatial_case(c, Case("CRH380A", 300 / 3.6, "24 m", 0.0, None))
        out[dt] = np.array(
            [
                ix.derailment_coefficient(res, zone),
                ix.wheelset_lateral_force(res, zone),
                ix.carbody_lateral_acceleration(res, zone),
            ]
        )
    ref = out[6.25e-5]
    assert np.all(ref > 0)
    err = {dt: np.max(np.abs(out[dt] / ref - 1)) for dt in (2.5e-4, 1.25e-4)}
    # measured: Q/P 0.07033 / 0.07031 / 0.07030, H 7.384 / 7.380 / 7.378 kN, a_y 0.49426 / 0.49424 / 0.49424 m/s2
    assert err[2.5e-4] < 2e-3 and err[1.25e-4] < 0.6 * err[2.5e-4]  # the default step within 0.2 %, converging


def test_the_report_names_the_held_deformation(rp):
    from settlecheck.report.deformation import held_deformation

    (row,) = held_deformation(rp)
    assert row["line"] == "24 m"
    assert "lateral displacement of the bearings [mm] [0, 2, 0, 0]" in row["text"]
    assert "tilt about the track axis [mrad] [0, 0, 0.5, 0]" in row["text"]


def test_the_tilt_search_is_bounded_by_the_twist_of_its_own_mode(rp):
    from settlecheck.analysis.twist import twist_inputs
    from settlecheck.rules.evaluate import active_rules, static_rule_critical
    from settlecheck.rules.registry import RuleRegistry

    tilt = derived_project(rp, next(m for n, _, m in searches(rp) if n == "tilt"))
    lc = LineContext(tilt, tilt.lines[0], 26.0)
    twist = twist_inputs(lc, (-20.0, lc.geom.end + 20.0), [None])
    tb = next(a for a in active_rules(RuleRegistry.discover(), tilt) if a.id == "CN.TB10621.TWIST")
    crit = static_rule_critical(tb, lc.line.girders, 0.1, lc.settlement_shape, twist)
    # 1.5 mm over 3 m x tilt x 1.5099 m / l_b0 (the girders' slope), +2.6 % of the rail's overshoot at the kinks
    hand = 1.5e-3 * lc.line.girders[0].span / (3.0 * RAIL_CENTRE_SPACING)
    assert hand / 1.04 < crit < hand
    assert not any(lc.settlement_shape)  # the search moves no settlement: the settlement limits do not bound it


def test_a_search_case_is_named_by_its_mode_in_messages(rp):
    from settlecheck.analysis.cases import Case, case_label

    tilt = derived_project(rp, next(m for n, _, m in searches(rp) if n == "tilt"))
    label = case_label(LineContext(tilt, tilt.lines[0], 26.0), Case("CRH380A", 300 / 3.6, "24 m", 0.0025, 0))
    assert "tilt amplitude 2.5 mrad" in label and "settlement" not in label
    assert "settlement 2.5 mm" in case_label(
        LineContext(rp, rp.lines[0], 26.0), Case("CRH380A", 80.0, "24 m", 0.0025, 0)
    )


def test_a_lateral_search_through_the_study_adds_its_key_and_changes_no_other(tmp_path):
    from settlecheck.study import run_study

    text = project_text("lateral_profile_mm = [0, 2, 0, 0]\n")  # smooth track, one car: a few runs
    text = text.replace('[track.irregularity]\nspectrum = "tbt3352_vertical"\nrealizations = 1\n', "")
    plain = run_study(load_project(write(tmp_path, text)), jobs=1, use_cache=False, progress=False).results
    f = write(tmp_path, text + '[deformation]\ncomponents = ["lateral"]\n')
    res = run_study(load_project(f), jobs=1, use_cache=False, progress=False).results
    assert "deformation" not in plain
    for key in ("governing", "critical", "characteristic", "design_check", "static_checks", "verification", "runs"):
        assert res[key] == plain[key], key
    lat = res["deformation"]["components"]["lateral"]
    # 2 mm are held in the base study; the search scales 1 mm of the settled pier from 0 with nothing else
    assert lat["status"] == "reached" and 2.0 < lat["critical_mm"] < 20.0
    assert lat["rule_id"] in ("CN.TB10621.CB_AY", "CN.TB10621.QP") and lat["governed_by"] == "dynamic"
    assert lat["runs"] >= 3 and lat["max_verification_miss"] is not None  # verified by a full run


def _known_study(rp, lateral_mm: float):
    """The deformation study of ``rp`` with a known dynamic answer: the lateral search reaches CB_AY at
    ``lateral_mm``, the tilt the twist at 4 mrad, every ray CB_AY at 10 mm."""
    from settlecheck.analysis.cases import Case

    active = [SimpleNamespace(id="TW", rule=SimpleNamespace(index="track_twist"))]

    def governing_of(drp):
        name = drp.lines[0].mode.name
        static = [StaticCheck("24 m", "TW", "twist", 1.5e-3, "mm", 0.004 if name == "tilt" else None)]
        if name == "tilt":
            return GoverningCase("not-reached"), 3, [], static, active
        d = lateral_mm * 1e-3 if name == "lateral" else 0.010
        return GoverningCase("reached", d, "CB_AY", Case("CRH380A", 350 / 3.6, "24 m", d, 0)), 4, [], static, active

    return run_deformation_study(rp, governing_of)


def _results(dfm, statement="PASS"):
    """A results.json around a deformation study: design settlement 3 mm, no dynamic outcome."""
    return {
        "project": {"name": "p"},
        "design_check": {"outcomes": [], "design_settlement_mm": 3.0, "target_threshold_mm": None, "not_evaluated": []},
        "static_checks": [],
        "verdict": {"statement": statement, "admissible_settlement_mm": 5.0},
        "deformation": dfm.to_json(),
    }


def test_the_searches_name_what_they_scaled_and_the_held_design_deformation(rp):
    js = _known_study(rp, 9.0).to_json()
    lat, tilt = js["components"]["lateral"], js["components"]["tilt"]
    # the line's lateral profile (pier 1) and tilt profile (pier 2) are scaled, not the settled pier's
    assert lat["scaled_supports"] == [
        {"girder": "24 m", "component": "lateral", "supports": ["pier 1"], "shape": "lateral_profile_mm"}
    ]
    assert tilt["scaled_supports"] == [
        {"girder": "24 m", "component": "tilt", "supports": ["pier 2"], "shape": "tilt_profile_mrad"}
    ]
    ray = js["interaction"][1]["scaled_supports"]  # the settled pier's settlement with the lateral profile
    assert [(s["component"], s["supports"], s["shape"]) for s in ray] == [
        ("vertical", ["pier 1"], "settled_pier"),
        ("lateral", ["pier 1"], "lateral_profile_mm"),
    ]
    assert lat["held_design_mm"] == pytest.approx(2.0) and lat["held_support"] == "pier 1"
    assert tilt["held_design_mrad"] == pytest.approx(0.5) and tilt["held_support"] == "pier 2"
    assert lat["held_status"] == tilt["held_status"] == "pass" and lat["speed_kmh"] == 350.0
    assert js["held_design"] == [
        {"girder": "24 m", "support": "pier 1", "lateral_mm": pytest.approx(2.0), "tilt_mrad": 0.0},
        {"girder": "24 m", "support": "pier 2", "lateral_mm": 0.0, "tilt_mrad": pytest.approx(0.5)},
    ]


def test_page_one_and_console_name_the_deformation_thresholds_and_the_held_deformation(rp):
    from settlecheck.report.conclusions import _recommendations
    from settlecheck.report.deformation_text import deformation_lines, deformation_recommendation

    res = _results(_known_study(rp, 9.0))
    lines = deformation_lines(res)
    assert (
        "Critical lateral displacement: 9.00 mm of pier 1 (the line's lateral displacement profile, scaled; line 24 m)"
        in lines[0]
    )
    assert "CB_AY, CRH380A, 350 km/h, line 24 m" in lines[0]
    assert "Critical tilt: 4.00 mrad of pier 2" in lines[1] and "TW, static check" in lines[1]
    assert "smallest t* = 10.00 mm" in lines[2]
    assert lines[-1] == (
        "The PASS at the design settlement 3.00 mm holds with the 2 mm lateral displacement of pier 1 and the "
        "0.5 mrad tilt of pier 2 held in every run of the base study."
    )
    assert "lateral displacement below 9.00 mm (CB_AY)" in deformation_recommendation(res)[0]
    res["verdict"].update(governed_by="static", governing_rule="X", not_evaluated=[], non_normative=[], caveats=[])
    res.update(irregularity_checks=[], variants={"declared": []})
    assert any("Survey and control the piers'" in t for t in _recommendations(res, []))


def test_the_ci_gate_fails_a_held_deformation_above_its_critical_value(rp):
    from settlecheck.report.junit import deformation_gate, junit_xml

    ok, bad = _known_study(rp, 9.0), _known_study(rp, 1.5)
    assert ok.passed and not bad.passed
    xml = junit_xml(_results(ok))
    assert 'classname="deformation.24 m" name="held lateral displacement of pier 1 [mm] &lt;= critical (CB_AY)"' in xml
    assert 'tests="2" failures="0"' in xml  # lateral, tilt; no ray is a gate
    gate = deformation_gate(_results(bad))
    assert [g["status"] for g in gate] == ["fail", "pass"]
    xml = junit_xml(_results(bad))
    assert 'failures="1"' in xml
    assert "held design lateral displacement 2 mm of pier 1 (line 24 m) &gt; critical 1.5 mm (CB_AY)" in xml


def test_a_held_tilt_that_alone_fails_the_twist_is_named_not_an_admissible_settlement_of_0():
    from settlecheck.report.conclusions import _governs
    from settlecheck.report.deformation_text import held_governs
    from settlecheck.report.junit import junit_xml

    tw = StaticCheck(
        "24 m",
        "CN.TB10621.TWIST",
        "twist",
        1.5e-3,
        "mm",
        0.0,
        1.7777e-3,
        "fail",
        1.185,
        "the held tilt of pier 2",
        False,
        3.0,
    ).to_json()
    res = _results(_known_study_none(), "FAIL")
    res["static_checks"] = [tw]
    res["verdict"].update(admissible_settlement_mm=0.0, governing_rule="CN.TB10621.TWIST", governing_girder="24 m")
    text = "the held tilt of pier 2 fails CN.TB10621.TWIST (1.78 mm per 3 m > 1.5 mm) at any settlement"
    assert held_governs(res) == text
    assert _governs(res) == [f"No settlement is admissible: {text}."]
    assert "1.778 mm per 3 m &gt; 1.5 mm (the held tilt of pier 2 fails it at any settlement)" in junit_xml(res)
    res["verdict"]["admissible_settlement_mm"] = 0.5  # another check governs: no held-failure headline
    assert held_governs(res) is None


def _known_study_none():
    return DeformationResult((), ())


def test_the_deformation_table_names_what_each_search_scaled_and_the_tilt_caveat(rp):
    from settlecheck.report.deformation import deformation_part
    from settlecheck.report.document import Numbering
    from settlecheck.report.render import environment

    part = deformation_part({"deformation": _known_study(rp, 9.0).to_json()}, Numbering())
    tpl = environment().get_template("partials/deformation.html")
    html = tpl.render(pier_deformation=part, held_deformation=[{"line": "24 m", "text": "held"}])
    assert "pier 2 (the line&#39;s tilt profile, scaled; line 24 m)" in html or "pier 2 (the line's tilt" in html
    assert "of the settled pier" not in html and "docs/" not in html and "secant" not in html
    assert "Design deformation held in the base study" in html and "each scales its own component" in html
    assert "pure rotation at bearing level" in html and "θ ≈ 0.90 mrad for H = 10 m" in html
