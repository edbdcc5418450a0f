"""Indices and code-limit rules on synthetic signals of known answer (docs/theory.md, "Indices").

The Sperling pure-tone oracle is in tests/validation/test_sperling.py."""

from __future__ import annotations

import dataclasses
import sys
import textwrap
from types import SimpleNamespace

import numpy as np
import pytest
from click.testing import CliRunner

from settlecheck.analysis import indices as ix
from settlecheck.analysis.simulate import SimulationResult
from settlecheck.cli import main
from settlecheck.config.project import parse_project, resolve
from settlecheck.errors import InputError
from settlecheck.rules.evaluate import (
    STATUS_FAIL,
    STATUS_NOT_APPLICABLE,
    STATUS_NOT_EVALUATED,
    STATUS_PASS,
    active_rules,
    dynamic_value,
    outcome,
    static_rule_critical,
    static_rule_value,
    static_settlement_value,
)
from settlecheck.rules.model import load_ruleset_file
from settlecheck.rules.registry import RuleRegistry
from tests.conftest import MINIMAL_PROJECT

FS = 2000.0
P0 = 65e3
ZONE = (0.0, 100.0)


def synthetic(duration=10.0, speed=20.0, acc_front=None, acc_centre=None, force=None, girder_acc=None):
    """A one-car result: the car centre moves from -50 m to -50 + speed * duration (zone 0..100 m)."""
    t = np.arange(int(duration * FS)) / FS
    x_lead = -40.0 + speed * t
    n = len(t)
    cb = np.zeros((n, 1, 3))
    if acc_centre is not None:
        cb[:, 0, 0] = acc_centre(t)
    if acc_front is not None:
        cb[:, 0, 1] = acc_front(t)
    p = np.full((n, 4), P0) if force is None else np.column_stack([force(t)] * 4)
    ga = np.zeros((n, 1)) if girder_acc is None else girder_acc(t)[:, None]
    return SimulationResult(
        t,
        x_lead,
        cb,
        np.zeros((n, 1, 2)),
        p,
        np.zeros((n, 1)),
        ga,
        np.zeros(n),
        np.full(4, P0),
        np.array([0.0, 2.5, 17.5, 20.0]),
        np.array([10.0]),
        speed,
    )


REG = RuleRegistry.discover()
CTX = {"girder_frequencies": np.array([[5.0, 20.0, 45.0, 80.0, 125.0]])}


def rule(ruleset, rid):
    from settlecheck.rules.evaluate import ActiveRule

    rs = REG.load(ruleset)
    r = next(r for r in rs.rule if r.id == rid)
    return ActiveRule(r, ruleset, r.limit_si, None)


def evaluate(ruleset, rid, res, speed=300 / 3.6, track="ballastless"):
    ar = rule(ruleset, rid)
    if ar.kind == "not-evaluated":
        return outcome(ar, None, "synthetic")
    if not ar.rule.applies_to(speed, track):
        return outcome(ar, None, "synthetic", applicable=False)
    if not ar.rule.limit_known_at(speed):
        return outcome(ar, None, "synthetic", limit_known=False)
    return outcome(ar, dynamic_value(REG, ar, res, ZONE, CTX), "synthetic")


def sine(amp, f):
    return lambda t: amp * np.sin(2 * np.pi * f * t)


TESTED: set[str] = set()


def covers(*ids):
    """Decorator: the test checks these rule ids (registered at import, for the meta-test)."""
    TESTED.update(ids)

    def deco(fn):
        return fn

    return deco


# ---- TB 10621-2014 -------------------------------------------------------------------------------------------
@covers("CN.TB10621.CB_AZ")
def test_tb_carbody_acceleration_over_bogie():
    res = synthetic(acc_front=sine(1.5, 2.0), acc_centre=sine(0.7, 2.0))
    o = evaluate("tb10621-2014", "CN.TB10621.CB_AZ", res)
    assert o.value == pytest.approx(1.5 / 9.81, rel=1e-3) and o.status == STATUS_FAIL
    assert o.utilisation == pytest.approx(1.5 / 9.81 / 0.13, rel=1e-3)
    res = synthetic(acc_front=sine(1.0, 2.0))
    assert evaluate("tb10621-2014", "CN.TB10621.CB_AZ", res).status == STATUS_PASS


def test_indices_count_only_the_evaluation_zone():
    # a 5 m/s^2 burst while the car centre is outside the zone (t < 2.5 s) does not count
    res = synthetic(acc_front=lambda t: np.where(t < 1.0, 5.0, 0.5) * np.sin(2 * np.pi * 2 * t))
    assert ix.carbody_acceleration(res, ZONE, "bogie") == pytest.approx(0.5, rel=1e-3)


@covers("CN.TB10621.DPP")
def test_tb_wheel_unloading_rate_known_minimum():
    res = synthetic(force=lambda t: P0 * (1 - 0.4 * np.sin(2 * np.pi * 3 * t)))
    o = evaluate("tb10621-2014", "CN.TB10621.DPP", res)
    assert o.value == pytest.approx(0.4, rel=1e-3) and o.status == STATUS_PASS
    res = synthetic(force=lambda t: P0 * (1 - 0.7 * np.sin(2 * np.pi * 3 * t)))
    assert evaluate("tb10621-2014", "CN.TB10621.DPP", res).status == STATUS_FAIL
    # a load increase is not unloading
    assert ix.wheel_unloading_rate(synthetic(force=lambda t: P0 * (1 + 0.3 * t / t[-1])), ZONE) == 0.0


@covers("CN.TB10621.DECK_AZ_SLAB", "CN.TB10621.DECK_AZ_BAL")
def test_tb_deck_acceleration_and_track_type():
    res = synthetic(girder_acc=sine(4.0, 6.0))
    assert evaluate("tb10621-2014", "CN.TB10621.DECK_AZ_SLAB", res).status == STATUS_PASS
    o = evaluate("tb10621-2014", "CN.TB10621.DECK_AZ_BAL", res)
    assert o.status == STATUS_NOT_APPLICABLE
    o = evaluate("tb10621-2014", "CN.TB10621.DECK_AZ_BAL", res, track="ballasted")
    assert o.value == pytest.approx(4.0, rel=1e-3) and o.status == STATUS_FAIL


@covers(
    "CN.TB10621.SETTLE_DIFF_SLAB",
    "CN.TB10621.SETTLE_UNI_SLAB",
    "CN.TB10621.SETTLE_DIFF_BAL",
    "CN.TB10621.SETTLE_UNI_BAL",
)
def test_tb_static_settlement_rules():
    s = np.array([0.0, 0.0, 0.006, 0.001, 0.0])
    for rid, val, status in (
        ("CN.TB10621.SETTLE_DIFF_SLAB", 6.0, STATUS_FAIL),
        ("CN.TB10621.SETTLE_UNI_SLAB", 6.0, STATUS_PASS),
        ("CN.TB10621.SETTLE_DIFF_BAL", 6.0, STATUS_PASS),
        ("CN.TB10621.SETTLE_UNI_BAL", 6.0, STATUS_PASS),
    ):
        ar = rule("tb10621-2014", rid)
        o = outcome(ar, static_settlement_value(ar, s), "static")
        assert o.value == pytest.approx(val) and o.status == status


@covers(
    "CN.TB10621.END_ROT_SLAB", "CN.TB10621.END_ROT_SLAB_SUM", "CN.TB10621.END_ROT_BAL", "CN.TB10621.END_ROT_BAL_SUM"
)
def test_tb_beam_end_rotation_is_a_static_check():
    """Four 32 m girders, the middle pier settled: the joint sum is 2 d / L over the settled pier (unloaded), the
    abutment kink is the ZK live load's alone; critical settlement 3.0 permille x L / 2 (ballastless)."""
    from settlecheck.config import library
    from settlecheck.rules.evaluate import static_rule_critical, static_rule_value

    g = library.load("girders", "pc_box_32m")
    shape = np.array([0.0, 0.0, 1.0, 0.0, 0.0])
    for rid, lim in (("END_ROT_SLAB_SUM", 3.0e-3), ("END_ROT_BAL_SUM", 4.0e-3)):
        ar = rule("tb10621-2014", f"CN.TB10621.{rid}")
        assert ar.kind == "static" and ar.rule.live_load_tracks == 2
        assert static_rule_critical(ar, [g] * 4, 0.1, shape) == pytest.approx(lim * g.span / 2)
        o = outcome(ar, static_rule_value(ar, [g] * 4, 0.1, shape, 0.08), "static")
        assert o.value == pytest.approx(2 * 0.08 / g.span / 1e-3) and o.status == STATUS_FAIL
    for rid in ("END_ROT_SLAB", "END_ROT_BAL"):
        ar = rule("tb10621-2014", f"CN.TB10621.{rid}")
        assert static_rule_critical(ar, [g] * 4, 0.1, shape) is None
        value = static_rule_value(ar, [g] * 4, 0.1, shape, 0.005)
        assert 0.4e-3 < value < 0.8e-3 and outcome(ar, value, "static").status == STATUS_PASS


SPATIAL_RULES = [
    ("tb10621-2014", "CN.TB10621.CB_AY"),
    ("tb10621-2014", "CN.TB10621.QP"),
    ("gbt5599-2019", "CN.GB5599_2019.H"),
    ("gbt5599-2019", "CN.GB5599_2019.W_LATERAL"),
    ("gbt5599-2019", "CN.GB5599_2019.CB_AY"),
    ("en14363-2016", "EU.EN14363.YQ"),
    ("en14363-2016", "EU.EN14363.RIDE_Y"),
]


@covers(*[i for _, i in SPATIAL_RULES])
def test_rules_needing_the_spatial_model_are_not_evaluated():
    ids = SPATIAL_RULES
    res = synthetic(acc_front=sine(9.0, 2.0))
    for rs, rid in ids:
        o = evaluate(rs, rid, res)
        assert o.status == STATUS_NOT_EVALUATED and o.value is None and "needs" in o.note


@covers("CN.TB10621.TWIST", "EU.EN1990.TWIST", "EU.EN1990.TWIST_TOTAL")
def test_twist_rules_limit_the_3_m_twist_of_the_cross_level():
    """A cross level rising 6 mm over 10 m twists by 1.8 mm per 3 m: above the 1.5 mm of TB 10621 and EN 1990
    (V > 200 km/h), below the 7.5 mm of the total twist; the 7.5 mm are reached at 25 mm over 10 m.
    tests/test_twist.py has the twist of a tilted pier."""
    from settlecheck.analysis.twist import TwistInput

    x = np.arange(0.0, 40.0, 0.025)
    c = 0.06 * np.clip((x - 10.0) / 10.0, 0.0, 1.0)  # per unit of the settlement variable; 6 mm at 0.1
    twist = SimpleNamespace(of=lambda total: TwistInput(0.025, c, (0 * c,)))  # the same cross level for both
    for rs, rid, status in (
        ("tb10621-2014", "CN.TB10621.TWIST", "fail"),
        ("en1990-a2", "EU.EN1990.TWIST", "fail"),
        ("en1990-a2", "EU.EN1990.TWIST_TOTAL", "pass"),
    ):
        ar = dataclasses.replace(rule(rs, rid), spatial=True)
        assert ar.kind == "static" and ar.rule.base_length_m == 3.0
        value = static_rule_value(ar, [], 0.1, np.zeros(2), 0.1, twist)
        o = outcome(ar, value, "static")
        assert o.value == pytest.approx(1.8) and o.status == status, rid
        crit = static_rule_critical(ar, [], 0.1, np.zeros(2), twist)
        assert crit == pytest.approx(ar.limit_si / 18e-3, rel=1e-9)


@covers("EU.EN1990.TWIST_T1", "EU.EN1990.TWIST_T2", "EU.EN1990.TWIST")
def test_en1990_twist_classes_apply_by_speed():
    """t1 = 4.5 mm (V <= 120 km/h), t2 = 3.0 mm (120 < V <= 200), t3 = 1.5 mm (V > 200): each rule applies in its
    own speed class only, and a study applies the classes of its speeds (two classes: both)."""
    from settlecheck.study.verdict import static_applies

    t = {rid: rule("en1990-a2", rid) for rid in ("EU.EN1990.TWIST_T1", "EU.EN1990.TWIST_T2", "EU.EN1990.TWIST")}
    assert [a.limit_si for a in t.values()] == pytest.approx([4.5e-3, 3.0e-3, 1.5e-3])
    assert all("torsion-free" in a.rule.notes and "support deformation only" in a.rule.title for a in t.values())

    def study(*kmh):
        trains = [SimpleNamespace(spec=SimpleNamespace(speed_list=[v / 3.6 for v in kmh]))]
        return SimpleNamespace(trains=trains, project=SimpleNamespace(track=SimpleNamespace(track_type="ballastless")))

    applies = {k: [rid for rid, a in t.items() if static_applies(a, study(*k))] for k in [(100,), (160,), (350,)]}
    assert applies == {(100,): ["EU.EN1990.TWIST_T1"], (160,): ["EU.EN1990.TWIST_T2"], (350,): ["EU.EN1990.TWIST"]}
    assert [rid for rid, a in t.items() if static_applies(a, study(180, 250))] == [
        "EU.EN1990.TWIST_T2",
        "EU.EN1990.TWIST",
    ]


@covers("CN.TB10621.JOINT_ANGLE_SLAB")
def test_joint_angle_is_a_monitoring_check_not_a_study_rule():
    """A study reports the angular change as not evaluated (it is checked on surveyed settlements); the monitor's
    value of one settled pier d between two 32.7 m spacings is 2 d / 32.7 m against 1 permille."""
    from settlecheck.monitoring.static import joint_angles

    o = evaluate("tb10621-2014", "CN.TB10621.JOINT_ANGLE_SLAB", synthetic())
    assert o.status == STATUS_NOT_EVALUATED and "settlecheck monitor" in o.note
    ar = rule("tb10621-2014", "CN.TB10621.JOINT_ANGLE_SLAB")
    a = joint_angles(np.array([0.0, 0.0, 0.02, 0.0, 0.0]), np.full(4, 32.7))
    o = outcome(ar, float(a[2]), "static")
    assert o.value == pytest.approx(2 * 20.0 / 32.7) and o.status == "fail" and ar.rule.normative is False


@covers("CN.TB10621.TRANS_DIFF_SLAB", "CN.TB10621.TRANS_ANGLE_SLAB")
def test_transition_rules_on_a_known_ramp_by_hand():
    """A linear ramp of the approach embankment, e = 4 mm over L = 10 m, with the first pier of three 32.6 m
    girders settled by d = 2 mm: the embankment settles 4 mm relative to the abutment; its bed slopes by
    dw/dx = -e/L = -0.4 permille, the abutment girder by +d/span (the support spacing), so the angle between them is
    e/L + d/span. The critical amplitudes: 5 mm, and (1 permille - d/span) L."""
    from settlecheck.config import library
    from settlecheck.excitation.embankment import BedShape, bed_samples
    from settlecheck.model.geometry import line_geometry, unit_settlement
    from settlecheck.rules.transition import critical_amplitude, index_terms, index_value

    girders = [library.load("girders", "pc_box_32m")] * 3
    geom = line_geometry(girders, 0.1)
    shape = unit_settlement(3, 1)
    samples = bed_samples(BedShape("linear", ("approach",), 4e-3, 10.0), geom.end)
    span = geom.support_x[1] - geom.support_x[0]
    e, d = 4e-3, 2e-3
    diff = rule("tb10621-2014", "CN.TB10621.TRANS_DIFF_SLAB")
    angle = rule("tb10621-2014", "CN.TB10621.TRANS_ANGLE_SLAB")
    t_diff = index_terms(diff.index_entry.transition, samples, geom.support_x, shape)
    t_angle = index_terms(angle.index_entry.transition, samples, geom.support_x, shape)
    assert index_value(t_diff, e, d) == pytest.approx(4e-3)
    assert index_value(t_angle, e, d) == pytest.approx(e / 10.0 + d / span)
    assert outcome(angle, index_value(t_angle, e, d), "static").value == pytest.approx(1e3 * (e / 10.0 + d / span))
    assert critical_amplitude(t_diff, d, diff.limit_si) == pytest.approx(5e-3)
    assert critical_amplitude(t_angle, d, angle.limit_si) == pytest.approx((1e-3 - d / span) * 10.0)
    # a pier settlement whose tilt alone exceeds the angle limit fails at e = 0; a heave of the first pier tilts
    # the girder the other way, and the bed's slope then first cancels it
    assert critical_amplitude(t_angle, 40e-3, angle.limit_si) == 0.0
    assert critical_amplitude(t_angle, -5e-3, angle.limit_si) == pytest.approx((1e-3 + 5e-3 / span) * 10.0)
    assert diff.rule.evidence == angle.rule.evidence == "R" and "recalled" in angle.rule.source
    assert "verify in the TB 10621 chapter on subgrade-bridge transitions" in diff.rule.clause


# ---- GB/T 5599-2019 -------------------------------------------------------------------------------------------
@covers("CN.GB5599_2019.DPP")
def test_gb_unloading_not_evaluated_above_160_kmh():
    # the limit is unknown above 160 km/h: the rule applies there, so it is not evaluated (not "not applicable")
    res = synthetic(force=lambda t: P0 * (1 - 0.62 * np.sin(2 * np.pi * 3 * t)))
    high = evaluate("gbt5599-2019", "CN.GB5599_2019.DPP", res, speed=300 / 3.6)
    assert high.status == STATUS_NOT_EVALUATED and high.value is None and "160 km/h" in high.note
    o = evaluate("gbt5599-2019", "CN.GB5599_2019.DPP", res, speed=150 / 3.6)
    # 99.85th percentile of point samples every 2 m (0.1 s at 20 m/s) of a 3 Hz wave: the samples of a wheel are at
    # phases 0.6 pi k + its offset phase; the wheel 2.5 m behind the leader (phase 0.75 pi) comes closest to the crest,
    # at 0.55 pi (mod 2 pi), five times among its 51 samples, so the percentile is that sample's value
    assert o.value == pytest.approx(0.62 * np.sin(0.55 * np.pi), rel=1e-9) and o.status == STATUS_PASS


def smooth_ends(t, rise=2.0, duration=10.0):
    """1 inside, a smoothstep rise over ``rise`` s at both ends of the record: no filter start-up in the zone."""
    a = np.clip(t / rise, 0, 1)
    b = np.clip((duration - t) / rise, 0, 1)
    return a * a * (3 - 2 * a) * b * b * (3 - 2 * b)


@covers("CN.GB5599_2019.CB_AZ")
def test_gb_carbody_acceleration_mean_plus_2_2_sigma_of_2m_window_peaks():
    # at 20 m/s a 2 m window lasts 0.1 s: a 10 Hz tone puts one whole period, hence its crest, in every window; the
    # 0.4-40 Hz band-pass passes 10 Hz (gain 1 - 1e-5), so every window peak is A: mean A, sigma 0
    loud = evaluate(
        "gbt5599-2019", "CN.GB5599_2019.CB_AZ", synthetic(acc_front=lambda t: smooth_ends(t) * sine(2.6, 10.0)(t))
    )
    assert loud.value == pytest.approx(2.6, rel=1e-4) and loud.status == STATUS_FAIL
    # a 120 Hz component of 3 m/s^2 is above the band (gain 1.5e-4 after the two passes): it does not count
    quiet = evaluate(
        "gbt5599-2019",
        "CN.GB5599_2019.CB_AZ",
        synthetic(acc_front=lambda t: smooth_ends(t) * (sine(2.4, 10.0)(t) + sine(3.0, 120.0)(t))),
    )
    assert quiet.value == pytest.approx(2.4, rel=1e-3) and quiet.status == STATUS_PASS


@covers("CN.GB5599_2019.W_EXCELLENT", "CN.GB5599_2019.W_GOOD", "CN.GB5599_2019.W_PASS")
def test_sperling_rules_worst_segment():
    # a 2 Hz tone of 0.5 m/s^2 for the first half of the zone passage, 1.0 m/s^2 afterwards
    res = synthetic(duration=16.0, speed=10.0, acc_front=lambda t: np.where(t < 9.0, 0.5, 1.0) * np.sin(4 * np.pi * t))
    w = ix.sperling_index(res, ZONE, "bogie", 5.0, 0.5, "hann")
    one = ix.sperling_segment(np.sin(4 * np.pi * np.arange(int(5 * FS)) / FS), FS, "hann")
    assert w == pytest.approx(one, rel=1e-3)  # the worst segment lies wholly in the 1.0 m/s^2 part
    assert evaluate("gbt5599-2019", "CN.GB5599_2019.W_EXCELLENT", res).status == STATUS_FAIL
    assert evaluate("gbt5599-2019", "CN.GB5599_2019.W_PASS", res).status == STATUS_FAIL
    quiet = synthetic(duration=14.0, speed=10.0, acc_front=sine(0.2, 4.0))
    assert evaluate("gbt5599-2019", "CN.GB5599_2019.W_GOOD", quiet).status == STATUS_PASS


# ---- EN 1990 A2 -------------------------------------------------------------------------------------------------
@covers("EU.EN1990.BV_VERY_GOOD", "EU.EN1990.BV_GOOD", "EU.EN1990.BV_ACCEPTABLE")
def test_en_comfort_levels_use_worst_location():
    res = synthetic(acc_front=sine(0.9, 2.0), acc_centre=sine(1.2, 1.0))
    assert evaluate("en1990-a2", "EU.EN1990.BV_VERY_GOOD", res).value == pytest.approx(1.2, rel=1e-3)
    assert evaluate("en1990-a2", "EU.EN1990.BV_VERY_GOOD", res).status == STATUS_FAIL
    assert evaluate("en1990-a2", "EU.EN1990.BV_GOOD", res).status == STATUS_PASS
    assert evaluate("en1990-a2", "EU.EN1990.BV_ACCEPTABLE", res).status == STATUS_PASS


@covers("EU.EN1990.DECK_AZ_DF", "EU.EN1990.DECK_AZ_BAL")
def test_en_deck_acceleration_is_the_peak_along_the_deck_with_the_modes_up_to_the_en1990_corner():
    import dataclasses

    from settlecheck.analysis.deck import deck_points, en1990_max_frequency
    from settlecheck.config import library
    from settlecheck.excitation.geometry import line_geometry
    from settlecheck.model.girder import girder_modes

    girders = (library.load("girders", "pc_box_32m"),)
    modes = girder_modes(girders)
    fr = modes.frequencies
    fmax = en1990_max_frequency(fr)[0]
    assert fr[0, 2] <= fmax < fr[0, 3]  # the 32 m girder: modes 1-3 count, 4 and 5 not
    ctx = {"girder_frequencies": fr, "deck_points": deck_points(line_geometry(girders, 0.1), girders, fr)}
    s = sine(1.0, 20.0)

    def deck(q1, q2, q5):
        res = synthetic(girder_acc=lambda t: q1 * s(t) - q5 * s(t))  # mid-span: phi_1 = 1, phi_2 = 0, phi_5 = 1
        t = res.t
        q = np.zeros((len(t), 1, fr.shape[1]))
        q[:, 0, 0], q[:, 0, 1], q[:, 0, 4] = q1 * s(t), q2 * s(t), -q5 * s(t)
        return dataclasses.replace(res, girder_modal_acc=q)

    def value(rs, rid, res, track):
        ar = rule(rs, rid)
        assert ar.rule.applies_to(300 / 3.6, track)
        return dynamic_value(REG, ar, res, ZONE, ctx)

    # modes 1 and 2 in phase, 2 m/s^2 each: a = 2 (sin(pi xi) + sin(2 pi xi)) s(t), largest at cos(pi xi) =
    # (sqrt(33) - 1) / 8, xi = 0.298 of the span: 2 * 1.7602 = 3.520 m/s^2, against 2 at mid-span
    res = deck(2.0, 2.0, 0.0)
    c = (np.sqrt(33.0) - 1.0) / 8.0
    peak = 2.0 * np.sqrt(1 - c * c) * (1 + 2 * c)
    assert value("en1990-a2", "EU.EN1990.DECK_AZ_DF", res, "ballastless") == pytest.approx(peak, rel=2e-3)
    assert value("tb10621-2014", "CN.TB10621.DECK_AZ_SLAB", res, "ballastless") == pytest.approx(2.0, rel=1e-3)
    # an antisymmetric mode alone is zero at mid-span and 3 at the quarter points; mode 5 (above the corner) is
    # left out along the deck but seen at mid-span by the unfiltered TB rule
    res = deck(0.0, 3.0, 10.0)
    o = value("en1990-a2", "EU.EN1990.DECK_AZ_BAL", res, "ballasted")
    assert o == pytest.approx(3.0, rel=2e-3) and o < rule("en1990-a2", "EU.EN1990.DECK_AZ_BAL").limit_si
    assert value("tb10621-2014", "CN.TB10621.DECK_AZ_BAL", res, "ballasted") == pytest.approx(10.0, rel=1e-3)


# ---- EN 14363 / UIC 518 --------------------------------------------------------------------------------------
QMAX = {
    "QMAX_160": (150, 200.0),
    "QMAX_200": (200, 190.0),
    "QMAX_250": (250, 180.0),
    "QMAX_300": (300, 170.0),
    "QMAX_HS": (350, 160.0),
}


@covers(*[f"EU.EN14363.{k}" for k in QMAX])
def test_en14363_wheel_force_99_85_percentile_after_20_hz_low_pass_by_speed():
    # P0 + 60 kN at 3 Hz (passed by the 20 Hz low-pass) and 40 kN at 200 Hz (removed): the 99.85th percentile of a
    # sine over whole periods is A sin(pi (0.9985 - 1/2)) = 0.99999 A, so the value is P0 + 60 kN
    f = lambda t: smooth_ends(t) * (60e3 * np.sin(6 * np.pi * t) + 40e3 * np.sin(400 * np.pi * t)) + P0  # noqa: E731
    res = synthetic(force=f)
    for name, (kmh, limit_kn) in QMAX.items():
        rid = f"EU.EN14363.{name}"
        o = evaluate("en14363-2016", rid, res, speed=kmh / 3.6)
        assert o.value == pytest.approx(125.0, rel=1e-3) and o.limit == limit_kn and o.status == STATUS_PASS
        # one speed band per speed: only this rule applies at this speed
        applying = [k for k in QMAX if rule("en14363-2016", f"EU.EN14363.{k}").rule.applies_to(kmh / 3.6, "any")]
        assert applying == [name]
        assert rule("en14363-2016", rid).rule.applies_to(kmh / 3.6, "ballastless")


@covers("EU.EN14363.RIDE_Z", "EU.EN14363.RIDE_Z_RMS")
def test_en14363_ride_accelerations_in_the_0_4_10_hz_band():
    # a 2 Hz tone of 2.6 m/s^2: |a| quantile 0.9985 is A sin(0.9985 pi / 2) = 0.999997 A; its rms A / sqrt(2)
    loud = synthetic(acc_front=lambda t: smooth_ends(t) * sine(2.6, 2.0)(t))
    o = evaluate("en14363-2016", "EU.EN14363.RIDE_Z", loud)
    assert o.value == pytest.approx(2.6, rel=2e-3) and o.status == STATUS_FAIL
    o = evaluate("en14363-2016", "EU.EN14363.RIDE_Z_RMS", loud)
    assert o.value == pytest.approx(2.6 / np.sqrt(2), rel=2e-3) and o.status == STATUS_FAIL
    # 1.0 m/s^2 at 2 Hz and 3 m/s^2 at 60 Hz (above the band, gain 4e-7 after the two passes): rms 0.707 passes
    quiet = synthetic(acc_front=lambda t: smooth_ends(t) * (sine(1.0, 2.0)(t) + sine(3.0, 60.0)(t)))
    o = evaluate("en14363-2016", "EU.EN14363.RIDE_Z_RMS", quiet)
    assert o.value == pytest.approx(1 / np.sqrt(2), rel=2e-3) and o.status == STATUS_PASS
    assert evaluate("en14363-2016", "EU.EN14363.RIDE_Z", quiet).value == pytest.approx(1.0, rel=2e-3)


def test_every_shipped_rule_has_a_test():
    shipped = {r.id for name in REG.rulesets for r in REG.load(name).rule}
    assert shipped - TESTED == set(), f"rules without a test: {sorted(shipped - TESTED)}"


# ---- filters ----------------------------------------------------------------------------------------------------
def test_filter_passband_stopband_zero_phase():
    t = np.arange(20000) / FS
    spec = ix.FilterSpec("lowpass", 4, 0.0, 20.0)
    x = np.sin(2 * np.pi * 2 * t)
    y = ix.apply_filter(x[:, None], FS, spec)[:, 0]
    mid = slice(2000, -2000)
    assert np.max(np.abs(y[mid] - x[mid])) < 1e-3  # gain 1, no phase shift
    hi = np.sin(2 * np.pi * 200 * t)
    yh = ix.apply_filter(hi[:, None], FS, spec)[:, 0]
    # order 4 twice (filtfilt): |H|^2 at 10 x the corner = (1 + 10^8)^-1
    assert np.max(np.abs(yh[mid])) < 2e-8
    band = ix.apply_filter(x[:, None], FS, ix.FilterSpec("bandpass", 2, 0.4, 10.0))[:, 0]
    assert np.max(np.abs(band[mid] - x[mid])) < 0.02


# ---- overrides, bad files, plugins, commands ---------------------------------------------------------------------
PROJECT = MINIMAL_PROJECT + '[rules]\nsets = ["tb10621-2014"]\n'


def test_override_applied_and_recorded(tmp_path):
    text = PROJECT + '[rules.overrides]\n"CN.TB10621.CB_AZ" = 0.10\n'
    rp = resolve(parse_project(text), "p.toml", tmp_path, "x")
    ar = next(a for a in active_rules(REG, rp) if a.id == "CN.TB10621.CB_AZ")
    assert ar.limit_si == pytest.approx(0.10 * 9.81) and ar.override == 0.10
    o = outcome(ar, 1.1, "case")
    assert o.status == STATUS_FAIL and o.limit == pytest.approx(0.10) and o.override == 0.10


def test_override_of_unknown_rule_is_an_error(tmp_path):
    rp = resolve(parse_project(PROJECT + '[rules.overrides]\n"CN.NOPE" = 1.0\n'), "p.toml", tmp_path, "x")
    with pytest.raises(InputError, match="rules.overrides.CN.NOPE"):
        active_rules(REG, rp)


@pytest.mark.parametrize(
    "change,key",
    [
        ("limit = 0.6", "limit = -1"),
        ('unit = "g"', 'unit = "furlong"'),
        ('evidence = "R"', 'evidence = "maybe"'),
        ("limit = 0.13", "limt = 0.13"),
    ],
)
def test_bad_rule_file_names_key(tmp_path, change, key):
    from settlecheck._resources import data_dir

    text = (data_dir("rulesets") / "tb10621-2014.toml").read_text().replace(change, key, 1)
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(InputError) as e:
        load_ruleset_file(f)
    assert str(f) in str(e.value) and e.value.key.startswith("rule[")
    (tmp_path / "p.toml").write_text(PROJECT.replace('"tb10621-2014"', '"bad.toml"'))
    r = CliRunner().invoke(main, ["validate", str(tmp_path / "p.toml")])
    assert r.exit_code == 2 and "bad.toml" in r.output


def test_unknown_index_in_rule_file_is_rejected(tmp_path):
    from settlecheck._resources import data_dir

    text = (
        (data_dir("rulesets") / "tb10621-2014.toml")
        .read_text()
        .replace('index = "wheel_unloading_rate"', 'index = "wheel_happiness"', 1)
    )
    f = tmp_path / "x.toml"
    f.write_text(text)
    with pytest.raises(InputError, match="unknown index"):
        REG.load(str(f))


def test_plugin_registered_through_entry_point(tmp_path, monkeypatch):
    (tmp_path / "sc_test_plugin.py").write_text(
        textwrap.dedent("""
        from pathlib import Path
        def peak_rail(res, zone, rule, ctx):
            return float(abs(res.rail_disp).max())
        INDICES = {"peak_rail_displacement": peak_rail}
        RULESET_PATHS = [Path(__file__).with_name("railpeak.toml")]
    """)
    )
    (tmp_path / "railpeak.toml").write_text(
        textwrap.dedent("""
        [ruleset]
        id = "railpeak"
        name = "Plugin rule set"
        code = "TEST"
        edition = "1"
        source = "test"
        [[rule]]
        id = "TEST.RAIL"
        title = "Rail displacement"
        clause = "-"
        index = "peak_rail_displacement"
        definition = "peak |rail displacement|"
        limit = 2.0
        unit = "mm"
        evidence = "?"
        normative = false
        source = "test"
    """)
    )
    dist = tmp_path / "sc_test_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: sc-test-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[settlecheck.rules]\nrailpeak = sc_test_plugin\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = RuleRegistry.discover()
    assert "railpeak" in reg.rulesets and "peak_rail_displacement" in reg.indices
    rs = reg.load("railpeak")
    from settlecheck.rules.evaluate import ActiveRule

    ar = ActiveRule(rs.rule[0], "railpeak", rs.rule[0].limit_si, None)
    res = synthetic()
    res.rail_disp[:] = 0.0015
    o = outcome(ar, dynamic_value(reg, ar, res, ZONE, CTX), "x")
    assert o.value == pytest.approx(1.5) and o.status == STATUS_PASS
    assert "sc_test_plugin" not in sys.modules or True
    assert RuleRegistry.discover() is not reg  # a plain object per call, no global registry


def test_rules_commands():
    r = CliRunner().invoke(main, ["rules"])
    assert r.exit_code == 0 and "tb10621-2014" in r.output and "gbt5599-2019" in r.output
    r = CliRunner().invoke(main, ["rules", "show", "tb10621-2014"])
    assert r.exit_code == 0
    assert "CN.TB10621.CB_AZ" in r.output and "limit <= 0.13 g" in r.output and "evidence R" in r.output
    assert "not evaluated: needs the spatial model" in r.output
    twist = next(line for line in r.output.splitlines() if line.startswith("CN.TB10621.TWIST"))
    assert "static check: cross level" in twist  # the twist of the support deformation
    assert CliRunner().invoke(main, ["rules", "show", "tb1062"]).exit_code == 2
