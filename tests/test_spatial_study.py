"""``[analysis] model = "spatial"`` through the study: the lateral rules are evaluated, the report's "not evaluated"
list keeps only what the spatial model cannot evaluate, and bad input is an input error (exit code 2)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from settlecheck.cli import main
from settlecheck.config.project import load_project
from settlecheck.errors import InputError
from tests.conftest import one_car_project

SPATIAL = 'model = "spatial"\n'
RULES = '[rules]\nsets = ["tb10621-2014", "gbt5599-2019"]\n'
LATERAL = ("CN.TB10621.CB_AY", "CN.TB10621.QP", "CN.GB5599_2019.H", "CN.GB5599_2019.W_LATERAL")


@pytest.fixture(scope="module")
def spatial_results(tmp_path_factory):
    d = tmp_path_factory.mktemp("spatial")
    f = d / "spatial.toml"
    f.write_text(one_car_project(name="spatial", speeds="300", realizations=1, extra=SPATIAL + RULES))
    r = CliRunner().invoke(main, ["run", str(f), "-o", str(d / "out"), "--no-cache"])
    assert r.exit_code == 0, r.output
    return json.loads((d / "out" / "results.json").read_text())


def test_lateral_rules_are_evaluated(spatial_results):
    res = spatial_results
    assert "spatial" in res["model_version"]
    outcomes = {o["rule_id"]: o for o in res["design_check"]["outcomes"]}
    for rid in LATERAL:
        o = outcomes[rid]
        assert o["status"] in ("pass", "fail") and o["value"] is not None and o["value"] > 0, rid
    # a one-car train at 300 km/h on TB/T 3352 track: a running-safety margin, not a failure
    assert outcomes["CN.TB10621.QP"]["value"] < 0.8
    assert outcomes["CN.TB10621.CB_AY"]["value"] < 0.10
    not_evaluated = {r["rule_id"] for r in res["verdict"]["not_evaluated"]}
    assert not_evaluated == {"CN.TB10621.JOINT_ANGLE_SLAB"}  # a monitoring check; the twist is a static check
    assert not not_evaluated & set(LATERAL)


def test_every_irregularity_component_is_checked_against_its_spectrum(spatial_results):
    # TB/T 3352-2014, 2-120 m: vertical 0.715, alignment 0.534, cross level 0.449, gauge 0.326 mm
    targets = {"vertical": 0.715, "alignment": 0.534, "cross_level": 0.449, "gauge": 0.326}
    checks = spatial_results["irregularity_checks"]
    assert {c["component"]: c["spectrum"] for c in checks} == {k: f"tbt3352_{k}" for k in targets}
    for c in checks:
        assert c["target_rms_mm"] == pytest.approx(targets[c["component"]], abs=0.002), c["component"]
        assert 0.2 < c["ratio"] < 2.0
    assert len({c["rms_mm"] for c in checks}) == 4  # each component its own sample


def test_vertical_model_still_lists_the_lateral_rules_as_not_evaluated(tmp_path):
    from settlecheck.rules.evaluate import active_rules
    from settlecheck.rules.registry import RuleRegistry

    f = tmp_path / "v.toml"
    f.write_text(one_car_project(extra=RULES))
    kinds = {a.id: a.kind for a in active_rules(RuleRegistry.discover(), load_project(f))}
    assert all(kinds[r] == "not-evaluated" for r in LATERAL)
    f.write_text(one_car_project(extra=SPATIAL + RULES))
    kinds = {a.id: a.kind for a in active_rules(RuleRegistry.discover(), load_project(f))}
    assert all(kinds[r] == "dynamic" for r in LATERAL)
    assert kinds["CN.TB10621.TWIST"] == "static"


def test_a_train_without_spatial_data_is_an_input_error(tmp_path):
    from settlecheck.analysis.context import build_context

    f = tmp_path / "s.toml"
    f.write_text(one_car_project(trains=(("crh380a_v1", "v1"),), extra=SPATIAL))
    with pytest.raises(InputError, match=r"fleet\[0\]\.train.*no spatial vehicle data for vehicle 'crh380a_v1'"):
        build_context(load_project(f))


def test_vertical_only_options_are_refused_with_the_spatial_model(tmp_path):
    f = tmp_path / "rigid.toml"
    f.write_text(one_car_project(extra=SPATIAL + 'contact = "rigid"\n'))
    r = CliRunner().invoke(main, ["validate", str(f)])
    assert r.exit_code == 2 and "analysis.contact" in r.output and "vertical model only" in r.output


def test_bad_model_and_lateral_spectrum_exit_with_code_2(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(one_car_project(extra='model = "3d"\n'))
    r = CliRunner().invoke(main, ["run", str(f), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2 and "analysis.model" in r.output
    f.write_text(
        one_car_project(realizations=1, extra=SPATIAL).replace(
            "realizations = 1\n", 'realizations = 1\nalignment_spectrum = "tbt3352_gauge"\n'
        )
    )
    r = CliRunner().invoke(main, ["run", str(f), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2 and "track.irregularity.alignment_spectrum" in r.output


def test_governing_figure_shows_the_lateral_channel(tmp_path):
    """The governing-case figure of a lateral rule shows its own signal: |Y/Q| per wheel, |Y_L + Y_R| per wheelset,
    the car-body lateral acceleration; its peak is the rule's value."""
    from settlecheck.analysis import indices as ix
    from settlecheck.analysis.cases import Case, evaluation_zone, run_case
    from settlecheck.study import governing_channel, run_study, worst_lateral_channel

    f = tmp_path / "g.toml"
    f.write_text(one_car_project(name="g", speeds="300", realizations=1, extra=SPATIAL + RULES))
    study = run_study(load_project(f), use_cache=False, progress=False)
    case = Case("CRH380A", 300 / 3.6, "24 m", 0.005, 0)
    res = run_case(study.context, case)
    zone = evaluation_zone(study.context.lines["24 m"])
    expected = {
        "CN.TB10621.QP": ix.derailment_coefficient(res, zone),
        "CN.GB5599_2019.H": ix.wheelset_lateral_force_ratio(res, zone),
        "CN.TB10621.CB_AY": ix.carbody_lateral_acceleration(res, zone, "bogie") / 9.81,
    }

    def governed_by(rid):  # the finished study with its governing rule replaced by another rule
        return replace(study, governing=replace(study.governing, rule_id=rid))

    for rid, value in expected.items():
        h = governing_channel(governed_by(rid), case, res)
        assert h.peak_abs == pytest.approx(value, rel=1e-3), rid
    assert "lateral" in h.ylabel

    # a ride-index rule: the channel of the worst W, its acceleration in m/s^2, no limit line on that axis
    for rid, direction in (("CN.GB5599_2019.W_EXCELLENT", "vertical"), ("CN.GB5599_2019.W_LATERAL", "lateral")):
        h = governing_channel(governed_by(rid), case, res)
        w = ix.sperling_index(res, zone, "bogie", 5.0, 0.5, "hann", direction)
        assert h.ride_index == pytest.approx(w, rel=1e-12), rid
        assert h.unit == "m/s²" and h.limit_signs == () and f"W = {w:.3f}" in h.title

    # with a vertical governing rule, the lateral rule of highest utilisation in the run gets its own figure
    limits = {r["rule_id"]: r["limit"] for r in study.results["rules"]}
    util = {rid: v / limits[rid] for rid, v in expected.items()}
    util["CN.GB5599_2019.W_LATERAL"] = ix.sperling_index(res, zone, "bogie", 5.0, 0.5, "hann", "lateral") / 3.0
    lat = worst_lateral_channel(governed_by("CN.GB5599_2019.W_EXCELLENT"), case, res)
    worst = max(util, key=util.get)
    assert lat.rule_id == worst and lat.utilisation == pytest.approx(util[worst], rel=1e-3)
    assert worst_lateral_channel(governed_by("CN.TB10621.QP"), case, res) is None  # a lateral rule has its figure


def test_wheelset_lateral_force_rule_uses_the_axle_load_limit(tmp_path):
    """GB/T 5599-2019: H <= 15 + P0/3 kN with P0 the static axle load; CRH380A P0 = 2 x 65.00 kN = 130.0 kN gives
    58.3 kN (not the 15 kN of the rule before). The rule is the force over each wheelset's own limit."""
    from settlecheck.analysis import indices as ix
    from settlecheck.analysis.cases import Case, evaluation_zone, run_case
    from settlecheck.analysis.context import build_context
    from settlecheck.rules.evaluate import active_rules
    from settlecheck.rules.registry import RuleRegistry

    f = tmp_path / "h.toml"
    f.write_text(one_car_project(name="h", speeds="300", realizations=1, extra=SPATIAL + RULES))
    rp = load_project(f)
    h_rule = next(a for a in active_rules(RuleRegistry.discover(), rp) if a.id == "CN.GB5599_2019.H")
    assert h_rule.rule.index == "wheelset_lateral_force_ratio" and h_rule.limit_si == 1.0
    assert h_rule.rule.evaluation.statistic == "percentile" and "15 + P0/3" in h_rule.rule.notes
    ctx = build_context(rp)
    res = run_case(ctx, Case("CRH380A", 300 / 3.6, "24 m", 0.005, 0))
    zone = evaluation_zone(ctx.lines["24 m"])
    p0 = res.static_load[0::2] + res.static_load[1::2]
    assert p0 == pytest.approx(130.0e3, rel=1e-4)  # [N] static axle load of CRH380A
    limit = 15e3 + p0[0] / 3.0
    assert limit == pytest.approx(58.33e3, rel=1e-3)
    assert ix.wheelset_lateral_force_ratio(res, zone) == pytest.approx(ix.wheelset_lateral_force(res, zone) / limit)
    # the code's statistic (99.85th percentile of 2 m point samples) is at most the peak of the output samples
    from settlecheck.rules.registry import practice

    gb = ix.wheelset_lateral_force_ratio(res, zone, practice=practice(h_rule.rule))
    assert 0 < gb <= ix.wheelset_lateral_force_ratio(res, zone) * (1 + 1e-12)


def test_sperling_rules_get_a_whole_segment(spatial_results):
    """A one-line zone passed at 300 km/h is far shorter than the 5 s Sperling segment: the record of every Sperling
    rule is extended about the bridge centre to one whole segment (416.7 m at 300 km/h), and no case is left not
    evaluable."""
    rows = [r for r in spatial_results["records"] if "GB5599_2019.W" in r["rule_id"]]
    assert {r["rule_id"] for r in rows} >= {"CN.GB5599_2019.W_PASS", "CN.GB5599_2019.W_LATERAL"}
    for r in rows:
        assert r["extended"] and r["evaluable"] and r["needed_s"] == 5.0
        assert r["record_s"] == pytest.approx(5.0, abs=1e-9)
        assert r["zone_m"][1] - r["zone_m"][0] == pytest.approx(5.0 * 300 / 3.6)
    assert spatial_results["not_evaluable"] == []
    assert not [v for v in spatial_results["validity"] if v["kind"] == "not-evaluable"]


def test_spatial_report_sections_describe_the_spatial_model(tmp_path):
    """Section 3 of a spatial study: the 35-DOF car, two rails with lateral pads, Kalker / Shen-Hedrick-Elkins
    contact from the profiles (the proxy wheel profile named as such), four irregularity components."""
    from settlecheck.report import sections
    from settlecheck.report.conclusions import _limitations, _recommendations

    f = tmp_path / "m.toml"
    f.write_text(one_car_project(name="m", extra=SPATIAL + RULES))
    rp = load_project(f)
    rows = {r["component"]: r for r in sections.spatial_model_description(rp)}
    assert "35 DOF" in rows["vehicle"]["model"] and "crh380a_spatial" in rows["vehicle"]["data"]
    assert "two rails" in rows["rails"]["model"] and "EI_z" in rows["rails"]["data"]
    assert "lateral k = 30 MN/m" in rows["fastener"]["data"] and "not verified" in rows["fastener"]["data"]
    c = rows["wheel-rail contact"]
    assert "Kalker" in c["model"] and "Shen-Hedrick-Elkins" in c["model"] and "μ = 0.3" in c["data"]
    assert "lma_proxy (PROXY" in c["data"] and "chn60_head (definition not verified)" in c["data"]
    assert "four" in rows["excitation"]["model"] and "laterally rigid" in rows["girder"]["model"]
    assert not any("10 DOF" in r["model"] for r in rows.values())
    (t,) = sections.spatial_vehicle_tables(rp)
    assert t["id"] == "crh380a_spatial" and any(r["label"].startswith("anti-yaw") for r in t["rows"])
    damping = {d["part"]: d["assumption"] for d in sections.spatial_damping_assumptions(rp)}
    assert "Shen-Hedrick-Elkins" in damping["wheel-rail contact"] and "undamped" not in damping["wheel-rail contact"]
    data = sections.spatial_data_sets(rp)
    assert {d["id"] for d in data} == {"crh380a_spatial", "lma_proxy", "chn60_head"}
    assert next(d for d in data if d["id"] == "lma_proxy")["proxy"]
    res = {
        "model_version": "vertical-4+spatial-3",
        "rules": [{"rule_id": "TW", "note": "not evaluated - needs girder torsion or a settlement that differs"}],
        "verdict": {
            "not_evaluated": [{"rule_id": "TW", "title": "twist"}],
            "non_normative": [],
            "evaluated": [],
            "caveats": [],
            "governed_by": "dynamic",
            "governing_rule": "X",
            "admissible_settlement_mm": 5.0,
        },
        "variants": {"declared": []},
        "irregularity_checks": [],
        "seeds": {"realizations": [0]},
        "governing": {"train": "T", "speed_kmh": 300.0, "girder": "24 m", "rule_id": "X"},
        "characteristic": [],
    }
    rec = " ".join(_recommendations(res, data))
    assert "TW: needs girder torsion" in rec and "spatial (lateral)" not in rec
    lim = " ".join(_limitations(res, data))
    assert "laterally rigid" in lim and "single-point" in lim and "bump stops" in lim


def test_simulate_prints_and_writes_the_lateral_channels(tmp_path):
    f = tmp_path / "sim.toml"
    f.write_text(one_car_project(name="sim", speeds="300", realizations=1, extra=SPATIAL))
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["simulate", str(f), "--train", "CRH380A", "--speed", "300", "-o", str(out)])
    assert r.exit_code == 0, r.output
    for line in ("derailment coefficient Y/Q", "wheelset lateral force", "car-body lateral acceleration"):
        assert line in r.output, line
    npz = np.load(next(out.glob("*.npz")))
    n_wheels = npz["wheel_force"].shape[1]  # every wheel of the spatial model: left and right
    assert npz["wheel_lateral_force"].shape[1] == n_wheels == 2 * npz["wheelset_shift"].shape[1] == 8
    assert npz["carbody_lat_acc"].shape[1:] == (1, 3) and np.abs(npz["carbody_lat_acc"]).max() > 0
    head = next(out.glob("*.csv")).read_text().splitlines()[0].split(",")
    assert "car1_front_bogie_lat_acc_m_s2" in head and "wheel8_lateral_force_kN" in head
    assert head[-1] == "wheelset4_lateral_shift_mm"
