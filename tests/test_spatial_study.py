"""``[analysis] model = "spatial"`` through the study: the lateral rules are evaluated, the report's "not evaluated"
list keeps only what the spatial model cannot evaluate, and bad input is an input error (exit code 2)."""

from __future__ import annotations

import json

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
    assert not_evaluated == {"CN.TB10621.TWIST", "CN.TB10621.END_ROT_SLAB"}
    assert not not_evaluated & set(LATERAL)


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
    assert kinds["CN.TB10621.TWIST"] == "not-evaluated"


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
    from settlecheck.report.sections import governing_channel
    from settlecheck.study import run_study

    f = tmp_path / "g.toml"
    f.write_text(one_car_project(name="g", speeds="300", realizations=1, extra=SPATIAL + RULES))
    study = run_study(load_project(f), use_cache=False, progress=False)
    case = Case("CRH380A", 300 / 3.6, "24 m", 0.005, 0)
    res = run_case(study.context, case)
    zone = evaluation_zone(study.context.lines["24 m"])
    expected = {
        "CN.TB10621.QP": ix.derailment_coefficient(res, zone),
        "CN.GB5599_2019.H": ix.wheelset_lateral_force(res, zone) / 1e3,
        "CN.TB10621.CB_AY": ix.carbody_lateral_acceleration(res, zone, "bogie") / 9.81,
    }
    results = study.results

    class _Study:  # the finished study with its governing rule replaced by each lateral rule in turn
        context = study.context

    for rid, value in expected.items():
        _Study.results = {**results, "governing": {**results["governing"], "rule_id": rid}}
        h = governing_channel(_Study, case, res)
        assert h["peak_abs"] == pytest.approx(value, rel=1e-3), rid
    assert "lateral" in h["ylabel"]
