"""Failure modes, urgency classes, hot spots and the fastener adjustment of a monitored line (issue #29).

Seeded exponential settlement histories s(t) = A (1 - exp(-t / tau)) on short static-only lines give the true
crossing dates in closed form; the shipped sample gives the hot spots the issue names.
"""

from __future__ import annotations

import numpy as np
import pytest

from settlecheck.errors import InputError
from settlecheck.monitoring import adjustment as A
from settlecheck.monitoring.lines import FastenerAdjustmentSpec, k_chainage, load_line
from settlecheck.monitoring.modes import line_modes, mode_states, rail_forecasts
from settlecheck.monitoring.run import run_monitoring
from settlecheck.monitoring.screening import screen_line
from settlecheck.monitoring.static import static_rules
from settlecheck.monitoring.surveys import load_surveys
from settlecheck.monitoring.urgency import classify, hot_spots
from settlecheck.report.monitor import render_monitor_html
from tests.conftest import ROOT

SAMPLE = ROOT / "sample_projects" / "monitoring" / "line.toml"
SPAN = 32.7  # 32 m girder + 0.1 m gap... support spacing of pc_box_32m [m]
ORIGIN = np.datetime64("2021-01-01")
DAYS = np.array([0, 30, 91, 182, 273, 365, 547, 730, 912, 1095, 1278, 1461])
GATE = ORIGIN + int(DAYS[-1])
NOISE_MM = 0.03
ANGLE = "CN.TB10621.JOINT_ANGLE_SLAB"


def write_line(d, ultimate_mm, tau_days, extra=""):
    """A static-only line of 32 m spans, one exponential history per support (both rails, seeded noise)."""
    d.mkdir(parents=True, exist_ok=True)
    n = len(ultimate_mm)
    rows = ["pier_id,chainage_m,span_back,span_ahead"]
    ids = [f"A{i:03d}" if i in (0, n - 1) else f"P{i:03d}" for i in range(n)]
    for i, pid in enumerate(ids):
        back = "" if i == 0 else "pc_box_32m"
        ahead = "" if i == n - 1 else "pc_box_32m"
        rows.append(f"{pid},{1000.0 + i * SPAN:.3f},{back},{ahead}")
    (d / "piers.csv").write_text("\n".join(rows) + "\n")
    rng = np.random.default_rng(29)
    srows = ["survey,pier_id,date,left_mm,right_mm"]
    for j, t in enumerate(DAYS):
        for pid, a, tau in zip(ids, ultimate_mm, tau_days):
            s = a * (1 - np.exp(-t / tau))
            noise = rng.normal(0.0, NOISE_MM, 2) if j else np.zeros(2)
            srows.append(f"S{j:02d},{pid},{ORIGIN + int(t)},{s + noise[0]:.3f},{s + noise[1]:.3f}")
    (d / "surveys.csv").write_text("\n".join(srows) + "\n")
    text = f'[line]\nname = "test"\npiers_csv = "piers.csv"\nsurveys_csv = "surveys.csv"\n{extra}'
    (d / "line.toml").write_text(text)
    return d / "line.toml"


def states_of(path, overrides=None, horizon_years=10.0):
    line = load_line(path)
    surveys = load_surveys(path.parent / "surveys.csv", line)
    rules = static_rules("ballastless", overrides=overrides)
    sc = screen_line(line, surveys, overrides=overrides)
    per_rail = rail_forecasts(line, surveys, sc.forecasts, sc.forecast_rails, 0.02)
    st = mode_states(line_modes(line, rules), surveys, surveys.n_surveys - 1, per_rail, horizon_years)
    return line, surveys, {(s.mode.kind, s.mode.label): s for s in st}


def inside(c, true_date) -> bool:
    return (c.lower is None or c.lower <= true_date) and (c.upper is None or true_date <= c.upper)


def test_k_chainage():
    assert k_chainage(1206533.4) == "K1206+533.4"
    assert k_chainage(1200000.0) == "K1200+000.0"
    assert k_chainage(1206999.96) == "K1207+000.0"


def test_differential_over_since_the_survey_that_first_exceeded_it(tmp_path):
    """P003 settles to 10 mm, its neighbours to 2 mm (tau 200 d): the difference 8 (1 - exp(-t/200)) mm reaches
    5 mm at t = 200 ln(8/3) = 196 d, so the pair is over since the first survey after it (day 273)."""
    ult = [2.0, 2.0, 2.0, 10.0, 2.0, 2.0, 2.0]
    _line, surveys, st = states_of(write_line(tmp_path, ult, [200.0] * 7))
    d = st[("differential", "P002-P003")]
    assert d.state == "over" and d.over_since == ORIGIN + 273 and d.over_since_survey == "S04"
    assert d.first_exceeded == d.over_since and d.utilisation == pytest.approx(8.0 / 5.0, rel=0.02)
    assert d.crossing is None and "over since 2021-10-01 (survey S04)" in d.text(10.0)
    assert st[("differential", "P003-P004")].state == "over"
    # the uniform 10 mm tends to its ultimate below 20 mm: not expected, and no date without a band crossing
    u = st[("uniform", "P003")]
    assert u.state == "not-expected" and u.crossing.date is None and u.crossing.lower is None
    assert st[("angular", "P003")].value == pytest.approx(2 * 8.0e-3 / SPAN, rel=0.02)


def test_uniform_crossing_expected_within_its_interval(tmp_path):
    """Every support follows 30 (1 - exp(-t/tau)) mm with tau = (1461 + 180) / ln 3 d: 20 mm is reached 180 days
    after the gate survey. The mode takes the earlier of the two rails' crossings (conservative: with equal rails
    that is biased early by the noise), so the true date is not before its interval and within a month of the
    forecast; the class is plan (within 12 months)."""
    tau = (1461 + 180) / np.log(3.0)
    path = write_line(tmp_path, [30.0] * 6, [tau] * 6)
    line, surveys, st = states_of(path)
    true = GATE + 180
    for k in range(1, 5):
        u = st[("uniform", f"P{k:03d}")]
        assert u.state == "expected" and u.crossing.lower <= true, u.crossing
        assert abs((u.crossing.date - true).astype(int)) < 30 and u.months == pytest.approx(180 / 30.44, abs=1.0)
        assert u.rate == pytest.approx(30.0 / tau * np.exp(-1278 / tau) * 1e-3 / 86400, rel=0.15)  # slope, last year
    assert st[("differential", "P001-P002")].state == "not-expected"  # equal settlements
    classes = classify(
        line.ids, tuple(st.values()), {}, None, plan_months=12, watch_utilisation=0.8, horizon_years=10,
        gate_date=surveys.dates[-1].max(),
    )  # fmt: skip
    assert {c.cls for c in classes} == {"plan"}
    assert "crossing expected in 5 months" in classes[2].reasons[0]
    spots = hot_spots(line.ids, classes, tuple(st.values()), 0.8)
    assert len(spots) == 1 and spots[0].supports == tuple(range(6)) and spots[0].cls == "plan"
    # a shorter plan horizon leaves them at watch (utilisation about 0.95 >= 0.8)
    classes = classify(
        line.ids, tuple(st.values()), {}, None, plan_months=3, watch_utilisation=0.8, horizon_years=10,
        gate_date=surveys.dates[-1].max(),
    )  # fmt: skip
    assert {c.cls for c in classes} == {"watch"}


def test_angular_mode_forecast(tmp_path):
    """With the angle limit lowered to 0.2 permille (an override) a 4 mm settlement of P003 (tau 1036 d) kinks the
    girder line by 8 (1 - exp(-t/tau)) / 32.7 permille: 0.2 permille at t = tau ln(4 / (4 - 3.27)) = 1763 d."""
    tau = 1036.0
    ult = [0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0]
    _line, _s, st = states_of(write_line(tmp_path, ult, [tau] * 7), overrides={ANGLE: 0.2})
    a = st[("angular", "P003")]
    true = ORIGIN + int(round(tau * np.log(4.0 / (4.0 - 0.2e-3 * SPAN / 2 / 1e-3))))
    assert a.state == "expected" and inside(a.crossing, true), (a.crossing, true)
    assert a.mode.coeffs == pytest.approx((1 / SPAN, -2 / SPAN, 1 / SPAN))


def test_classes_and_hot_spots_worst_first(tmp_path):
    """One line, three kinds: P002-P004 over their differential limit (act now), P008 near its differential limit
    (watch: 4.5 of 5 mm, stable), the rest normal; one hot spot per run of adjacent classified supports."""
    ult = [2.0, 2.0, 2.0, 10.0, 2.0, 2.0, 2.0, 2.0, 6.5, 2.0, 2.0]
    line, surveys, st = states_of(write_line(tmp_path, ult, [200.0] * 11))
    classes = classify(
        line.ids, tuple(st.values()), {}, None, plan_months=12, watch_utilisation=0.8, horizon_years=10,
        gate_date=surveys.dates[-1].max(),
    )  # fmt: skip
    by = {c.pier: c.cls for c in classes}
    assert [by[p] for p in ("P002", "P003", "P004")] == ["act-now"] * 3
    assert by["P008"] == by["P007"] == by["P009"] == "watch"  # both spans of P008 at 0.9
    assert by["P001"] == by["P005"] == by["A010"] == "normal"
    spots = hot_spots(line.ids, classes, tuple(st.values()), 0.8)
    assert [s.label for s in spots] == ["P002-P004", "P007-P009"]
    assert spots[0].states[0].state == "over" and spots[0].states[0].mode.kind == "differential"


def test_a_settlement_within_the_reserve_leaves_a_straight_rail():
    """8 mm at one pier, 26 mm range: every rail seat of the two spans is raised by the girder's settlement there
    (the overhang beyond the unsettled bearing lifts), the reserve is the range minus it, the rail is straight."""
    line = load_line(SAMPLE)
    s = np.zeros(line.n_supports)
    k = line.index("P100")
    s[k] = 0.008
    spec = FastenerAdjustmentSpec(up=0.026, down=0.004, source="test")
    r = A.adjust_rail(line, A.stretch_of(line, (k,)), s, spec, "left")
    assert r.peak_before == pytest.approx(0.008, rel=0.02) and r.exhausted == 0
    assert r.peak_after < 1e-9  # straight to solver precision
    assert np.max(r.adjustment) == pytest.approx(0.008, rel=0.02) and np.min(r.adjustment) < 0  # overhang lifts
    np.testing.assert_allclose(r.reserve_up, 0.026 - np.maximum(r.adjustment, 0) - np.minimum(r.adjustment, 0))
    np.testing.assert_allclose(r.needed, r.adjustment)


def test_a_settlement_beyond_the_reserve_exhausts_it():
    """40 mm at one pier against a 26 mm range: the seats near the pier need more than the range, the rail keeps
    the rest (about 14 mm), and the actions call for a structural measure."""
    line = load_line(SAMPLE)
    s = np.zeros(line.n_supports)
    k = line.index("P100")
    s[k] = 0.040
    spec = FastenerAdjustmentSpec(up=0.026, down=0.004, source="test")
    r = A.adjust_rail(line, A.stretch_of(line, (k,)), s, spec, "left")
    assert r.exhausted > 0 and np.max(r.adjustment) == pytest.approx(0.026)
    assert r.peak_after == pytest.approx(0.040 - 0.026, rel=0.03)
    assert np.min(r.reserve_up) == 0.0


def test_fastener_adjustment_table_is_checked(tmp_path):
    path = write_line(
        tmp_path, [1.0] * 4, [300.0] * 4, '[fastener_adjustment]\nup_mm = 260\ndown_mm = 4\nsource = "x"\n'
    )
    with pytest.raises(InputError) as e:
        load_line(path)
    assert "fastener_adjustment.up_mm" in str(e.value) and "260" in str(e.value)
    path = write_line(tmp_path, [1.0] * 4, [300.0] * 4, "[fastener_adjustment]\nup_mm = 26\ndown_mm = 4\n")
    with pytest.raises(InputError) as e:
        load_line(path)
    assert "source" in str(e.value)


def test_line_without_a_range_says_the_adjustment_was_not_assessed(tmp_path):
    ult = [2.0, 2.0, 10.0, 2.0, 2.0]
    res = run_monitoring(write_line(tmp_path, ult, [200.0] * 5), progress=False)
    js = res.to_json()
    assert js["fastener_adjustment"] == {"assessed": False, "range": None, "hot_spots": []}
    spot = js["hot_spots"][0]
    assert spot["hot_spot"] == "P001-P003" and spot["class"] == "act-now"
    assert any(a["kind"] == "fastener adjustment" and "not assessed" in a["text"] for a in spot["actions"])
    assert "adjustment-not-assessed" in render_monitor_html(res)


@pytest.fixture(scope="module")
def sample_static():
    return run_monitoring(SAMPLE, dynamic=False, progress=False)


def test_sample_hot_spots_classes_and_adjustment(sample_static):
    """The sample as the issue asks: P202-P204 one hot spot over its differential limit since the survey that first
    exceeded it, with rates, class and actions; P255 classified with its forecast; the adjustment with its
    reserve and residual."""
    js = sample_static.to_json()
    spots = {s["hot_spot"]: s for s in js["hot_spots"]}
    s = spots["P202-P204"]
    assert s["class"] == "act-now" and s["modes"][:2] == ["differential P202-P203", "differential P203-P204"]
    modes = {(m["mode"], m["label"]): m for m in js["modes"]}
    d = modes[("differential", "P202-P203")]
    assert d["state"] == "over" and d["over_since_survey"] == "S03" and d["over_since"] == "2021-10-03"
    assert d["value_at_gate"] == pytest.approx(9.14, abs=0.01) and d["rate_per_year"] is not None
    kinds = [a["kind"] for a in s["actions"]]
    assert kinds[:3] == ["re-survey", "track-geometry check", "fastener adjustment"]
    # every table worst first: act-now before plan before watch
    rank = {"act-now": 0, "plan": 1, "watch": 2}
    assert [rank[x["class"]] for x in js["hot_spots"]] == sorted(rank[x["class"]] for x in js["hot_spots"])
    p255 = next(c for c in js["classes"] if c["pier"] == "P255")
    assert p255["class"] == "watch" and "not expected within the horizon" in p255["reasons"][0]
    assert "upper 95 % band reaches it" in p255["reasons"][0]  # the forecast is stated, consistently
    fa = {x["hot_spot"]: x for x in js["fastener_adjustment"]["hot_spots"]}
    x = fa["P202-P204"]
    assert x["stretch"] == ["P201", "P205"] and x["exhausted_seats"] == 0
    assert x["max_adjustment_mm"] == pytest.approx(8.8, abs=0.2) and x["min_reserve_up_mm"] == pytest.approx(
        26.0 - x["max_adjustment_mm"], abs=1e-3
    )
    assert x["residual_peak_mm"] < 0.05 * x["rails"][0]["peak_before_mm"]
    assert js["classes"][sample_static.line.index("P202")]["chainage"] == "K1206+533.4"


def test_sample_report_page_one_names_the_locations(sample_static):
    html = render_monitor_html(sample_static)
    cover = html[html.index('id="cover"') : html.index('id="hot-spots"')]
    assert "<b>P202</b> (K1206+533.4)" in cover and "P202-P204" in cover and "act-now" in cover
    assert 'id="signature-block"' in cover and "SYNTHETIC-MON-0001" in cover
    assert "Static screening only" in html and "CN.TB10621.SETTLE_DIFF_SLAB" in html


def test_resurvey_intervals_of_the_classes():
    """Act now monthly; watch half the line's interval (a line surveyed every 6 months by date, 5.98 months, gets
    3); plan the smaller of half of it and half the months to the crossing; never below a month."""
    from settlecheck.monitoring.urgency import resurvey_months

    assert resurvey_months("act-now", 5.98, None) == 1
    assert resurvey_months("watch", 5.98, None) == 3
    assert resurvey_months("watch", 5.0, None) == 2
    assert resurvey_months("plan", 5.98, 5.0) == 2 and resurvey_months("plan", 5.98, None) == 3
    assert resurvey_months("plan", 5.98, 0.5) == 1
    assert resurvey_months("normal", 5.98, None) == 6
