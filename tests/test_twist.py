"""Track twist (docs/pier-deformation.md, "Twist"): a known cross-level ramp, the critical scale, the rules
CN.TB10621.TWIST / EU.EN1990.TWIST / EU.EN1990.TWIST_TOTAL as static checks, and the twist of a tilted pier."""

from __future__ import annotations

import numpy as np
import pytest

from settlecheck.analysis.twist import TwistInput, critical_twist_scale, max_twist, twist_along, twist_inputs
from settlecheck.excitation.deformation import RAIL_CENTRE_SPACING
from settlecheck.rules.evaluate import (
    STATUS_FAIL,
    STATUS_PASS,
    active_rules,
    outcome,
    static_rule_critical,
    static_rule_value,
)
from settlecheck.rules.registry import RuleRegistry
from tests.test_pier_deformation import line_context, project_text, write

DX = 0.025


def ramp(x, rise, length):
    """Cross level rising linearly by ``rise`` over ``length`` from x = 0, constant beyond [m]."""
    return rise * np.clip(x / length, 0.0, 1.0)


def test_twist_of_a_known_cross_level_ramp():
    x = np.arange(-20.0, 60.0, DX)
    c = ramp(x, 0.006, 20.0)  # 6 mm over 20 m: 0.9 mm per 3 m
    t = twist_along(c, DX, 3.0)
    assert np.max(np.abs(t)) == pytest.approx(0.9e-3, rel=1e-12)
    inside = (x[:-120] > 0) & (x[:-120] < 17.0)  # both ends of the base on the ramp
    assert np.allclose(t[inside], 0.9e-3, rtol=1e-9, atol=0)
    assert np.all(t[x[:-120] > 20.0] == 0)  # constant cross level: no twist
    assert max_twist(TwistInput(DX, c, (np.zeros_like(c),)), 1.0, 3.0) == pytest.approx(0.9e-3)


def test_critical_scale_of_the_twist_is_exact_and_the_held_part_counts():
    x = np.arange(0.0, 40.0, DX)
    unit = ramp(x - 10, 1.0, 20.0)  # 1 m of cross level over 20 m per unit: 0.15 per 3 m
    inp = TwistInput(DX, unit, (np.zeros_like(x),))
    assert critical_twist_scale(inp, 3.0, 1.5e-3) == pytest.approx(1.5e-3 / 0.15, rel=1e-9)
    against = -ramp(x - 10, 0.004, 20.0)  # a held cross level against the unit's: 0.6 mm per 3 m
    held = TwistInput(DX, unit, (against,))
    assert critical_twist_scale(held, 3.0, 1.5e-3) == pytest.approx((1.5e-3 + 0.6e-3) / 0.15, rel=1e-9)
    # the worst realization governs
    both = TwistInput(DX, unit, (against, np.zeros_like(x)))
    assert critical_twist_scale(both, 3.0, 1.5e-3) == pytest.approx(1.5e-3 / 0.15, rel=1e-9)
    assert critical_twist_scale(TwistInput(DX, 0 * unit, (ramp(x, 0.03, 20.0),)), 3.0, 1.5e-3) == 0.0
    assert critical_twist_scale(TwistInput(DX, 0 * unit, (0 * unit,)), 3.0, 1.5e-3) is None
    with pytest.raises(ValueError, match="whole number"):
        twist_along(unit, DX, 3.01)


def rules_of(tmp_path, text):
    from settlecheck.config.project import load_project

    rp = load_project(write(tmp_path, text))
    return {a.id: a for a in active_rules(RuleRegistry.discover(), rp)}


RULES = '[rules]\nsets = ["tb10621-2014", "en1990-a2"]\n'


def test_twist_rules_are_static_checks_and_the_total_needs_the_spatial_model(tmp_path):
    spatial = rules_of(tmp_path, project_text(extra=RULES))
    vertical = rules_of(tmp_path, project_text(extra=RULES, model="vertical"))
    for rid in ("CN.TB10621.TWIST", "EU.EN1990.TWIST", "EU.EN1990.TWIST_TOTAL"):
        assert spatial[rid].kind == "static" and spatial[rid].rule.base_length_m == 3.0
    assert vertical["CN.TB10621.TWIST"].kind == "static"
    assert vertical["EU.EN1990.TWIST_TOTAL"].kind == "not-evaluated"
    assert "cross-level irregularity" in vertical["EU.EN1990.TWIST_TOTAL"].not_evaluated_reason
    assert spatial["CN.TB10621.TWIST"].limit_si == pytest.approx(1.5e-3)
    assert spatial["EU.EN1990.TWIST_TOTAL"].limit_si == pytest.approx(7.5e-3)


def test_a_tilted_pier_twists_the_track_by_its_slope_over_the_span(tmp_path):
    lc = line_context(tmp_path, "tilt_profile_mrad = [0, 4, 0, 0]\n")
    plain = line_context(tmp_path)
    ar = rules_of(tmp_path, project_text(extra=RULES))
    g = lc.line.girders[0]
    zone = (-20.0, lc.geom.end + 20.0)
    twist = twist_inputs(lc, zone, [0])
    # both rails follow the rigid girders: the cross level falls linearly from the tilted pier to the far
    # bearings, 4 mrad x 1.5099 m over the calculation span, i.e. 3 m x that slope per 3 m; where the girder line
    # kinks (girder ends) the rail on its pads overshoots the slope (beam on elastic foundation: by up to
    # e^(-3 pi / 4) / sqrt(2) = 6.7 % of the kink, over a length of about 2 m), so the largest 3 m twist is a
    # little above the girder's
    expect = 3.0 * 4e-3 * RAIL_CENTRE_SPACING / g.span
    tb = ar["CN.TB10621.TWIST"]
    value = static_rule_value(tb, lc.line.girders, 0.1, lc.settlement_shape, 0.005, twist)
    assert expect < value < 1.04 * expect  # measured +2.6 %
    assert outcome(tb, value, "static").status == STATUS_PASS  # 0.77 mm < 1.5 mm
    # the settlement is equal across the track: it does not move the twist
    assert static_rule_critical(tb, lc.line.girders, 0.1, lc.settlement_shape, twist) is None
    # the total twist adds the random cross level of the realization: larger, and equal to the plain track's
    # with the deformation removed
    total = static_rule_value(ar["EU.EN1990.TWIST_TOTAL"], lc.line.girders, 0.1, lc.settlement_shape, 0.0, twist)
    plain_total = max_twist(twist_inputs(plain, zone, [0]).total(), 0.0, 3.0)
    assert plain_total > 0.1e-3 and total >= value and abs(total - plain_total) <= value + 1e-12
    steep = line_context(tmp_path, "tilt_profile_mrad = [0, 10, 0, 0]\n")
    v10 = static_rule_value(tb, lc.line.girders, 0.1, lc.settlement_shape, 0.0, twist_inputs(steep, zone, [0]))
    assert v10 == pytest.approx(value * 2.5, rel=1e-12) and outcome(tb, v10, "static").status == STATUS_FAIL
