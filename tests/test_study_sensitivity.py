"""What decides the threshold: variants, measuring points, irregularity samples, admissible speed."""

from __future__ import annotations

import pytest

from settlecheck.analysis.admissible import LIMITED
from settlecheck.config.project import load_project
from settlecheck.excitation.irregularity import rms_tolerance
from settlecheck.study import run_study
from settlecheck.units import kmh_key
from tests.conftest import one_car_project

UNIT = """
[[variants]]
name = "unit factor"
reason = "a factor of one must change nothing"
vehicle_factors = { secondary_damping_Ns_per_m = 1.0 }
"""
DAMPED = """
[[variants]]
name = "c_sz x2"
reason = "secondary damping doubled"
vehicle_factors = { secondary_damping_Ns_per_m = 2.0 }
"""


def _study(tmp_path, speeds="350", extra="", verdict="", rules=""):
    f = tmp_path / "p.toml"
    f.write_text(one_car_project(speeds=speeds, realizations=2, project_extra=verdict + "\n", extra=rules + extra))
    return run_study(load_project(f), jobs=1, use_cache=False, progress=False)


@pytest.fixture(scope="module")
def variant_study(tmp_path_factory):
    return _study(tmp_path_factory.mktemp("v"), extra=UNIT + DAMPED)


def test_factor_one_variant_gives_the_base_results_exactly(variant_study):
    rows = [b for b in variant_study.variant_band if b.rule_id == "CN.TB10621.CB_AZ"]
    assert rows
    for b in rows:
        u = b.variants["unit factor"]
        assert (u.status, u.settlement) == (b.base.status, b.base.settlement)  # bit-identical d*
    assert [v.name for v in variant_study.variants] == ["unit factor", "c_sz x2"]
    assert all(v.runs > 0 for v in variant_study.variants)


def test_variant_that_changes_the_suspension_moves_the_threshold(variant_study):
    b = next(b for b in variant_study.variant_band if b.rule_id == "CN.TB10621.CB_AZ")
    assert b.base.reached and b.variants["c_sz x2"].reached
    assert b.variants["c_sz x2"].settlement != pytest.approx(b.base.settlement, rel=1e-3)
    lo, hi = b.band
    assert lo == min(b.base.settlement, b.variants["c_sz x2"].settlement) and hi >= lo
    # base verdict: the governing threshold is the base's
    assert variant_study.governing.settlement == pytest.approx(b.base.settlement)
    js = variant_study.to_json()["variants"]
    assert js["verdict_basis"] == "base" and len(js["band"]) == len(variant_study.variant_band)


def test_envelope_verdict_uses_the_lowest_over_the_variants(tmp_path, variant_study):
    env = _study(tmp_path, extra=UNIT + DAMPED, verdict='verdict_basis = "envelope"')
    b = next(b for b in variant_study.variant_band if b.rule_id == "CN.TB10621.CB_AZ")
    assert env.governing.settlement == pytest.approx(b.band[0])
    assert env.verdict_basis == "envelope"


def test_both_measuring_points_are_reported_and_only_the_rules_location_decides(variant_study):
    mp = [m for m in variant_study.measuring_points if m.rule_id == "CN.TB10621.CB_AZ"]
    assert mp and all((m.location, m.other_location) == ("bogie", "centre") for m in mp)
    m = mp[0]
    # over the bogies the pitch adds to the bounce: the centre threshold is higher (or not reached)
    assert (not m.other.reached) or m.other.settlement > m.critical.settlement
    assert all("@" not in c.rule_id for c in variant_study.characteristic)
    assert all("@" not in o.rule_id for o in variant_study.design_check.outcomes)
    assert variant_study.governing.rule_id == "CN.TB10621.CB_AZ"


def test_irregularity_samples_are_checked_against_the_target(variant_study):
    checks = variant_study.irregularity_checks
    assert [c.realization for c in checks] == [0, 1]
    from settlecheck.config import library

    sp = library.load("spectra", "tbt3352_vertical")
    for c in checks:
        assert c.target == pytest.approx(0.715e-3, rel=2e-3)
        assert c.tolerance == pytest.approx(rms_tolerance(sp, (2.0, 120.0), c.zone_length))
        assert 0.2 < c.ratio < 2.0
    assert len({c.rms for c in checks}) == 2  # two independent samples


def test_admissible_speed_bisects_between_grid_speeds(tmp_path):
    # a limit low enough that 5 mm fails at the higher speed
    rules = '[rules]\nsets = ["tb10621-2014"]\noverrides = { "CN.TB10621.CB_AZ" = 0.03 }\n'
    s = _study(tmp_path, speeds="200, 350", rules=rules)
    a = s.admissible_speeds[0]
    design_fail = {kmh_key(o.speed) for o in s.design_check.outcomes if o.status == "fail"}
    # the precondition of the bisection: the lowered limit fails at the design settlement at 350 km/h, not at 200
    assert design_fail == {350.0}, f"precondition: 0.03 m/s^2 fails at 5 mm at 350 km/h only, got {design_fail} km/h"
    assert a.status == LIMITED and a.governing_rule == "CN.TB10621.CB_AZ"
    assert 200 / 3.6 <= a.speed < a.first_failing <= 350 / 3.6
    assert (a.first_failing - a.speed) * 3.6 <= 5.0 + 1e-9 and a.evaluations >= 4
    js = s.to_json()["admissible_speeds"][0]
    assert js["admissible_speed_kmh"] == round(a.speed * 3.6, 1)
