"""Superposed results filter r0 and g once: filter(r0) + d filter(g) equals filter(r0 + d g) (linear filters)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from settlecheck.analysis import indices as ix
from settlecheck.analysis.simulate import SimulationResult
from settlecheck.analysis.superposition import CHANNELS, Combined, unit_response

SPECS = [ix.FilterSpec(), ix.FilterSpec("lowpass", 4, 0.0, 20.0), ix.FilterSpec("bandpass", 4, 0.5, 10.0)]


def _result(seed, n=4000, cars=2):
    rng = np.random.default_rng(seed)
    t = (np.arange(n) + 0.5) / 2000.0
    p0 = np.full(4 * cars, 7e4)
    return SimulationResult(
        t,
        -50.0 + 80.0 * t,
        rng.normal(size=(n, cars, 3)) * 0.1,
        rng.normal(size=(n, cars, 2)),
        p0 + rng.normal(size=(n, 4 * cars)) * 3e3,
        rng.normal(size=(n, 3)) * 1e-3,
        rng.normal(size=(n, 3)) * 0.2,
        rng.normal(size=n) * 1e-3,
        p0,
        np.array([0.0, 2.5, 17.5, 20.0, 25.0, 27.5, 42.5, 45.0])[: 4 * cars],
        np.array([10.0, 35.0])[:cars],
        80.0,
    )


@pytest.mark.parametrize("d", [0.0, 0.004, 0.02])
def test_cached_filters_give_the_same_indices(d):
    r0, s0, s1 = _result(1), _result(2), _result(3)
    g = unit_response(s1, s0, 1e-5)
    zone = (-30.0, 100.0)
    comb = Combined(r0, g, d)
    plain = dataclasses.replace(r0, **{c: getattr(r0, c) + d * g[c] for c in CHANNELS})
    for spec in SPECS:
        for loc in ("bogie", "centre", "worst"):
            a, b = ix.carbody_acceleration(comb, zone, loc, spec), ix.carbody_acceleration(plain, zone, loc, spec)
            assert a == pytest.approx(b, rel=1e-10)
        assert ix.wheel_unloading_rate(comb, zone, spec) == pytest.approx(
            ix.wheel_unloading_rate(plain, zone, spec), rel=1e-10
        )
        assert ix.wheel_rail_force(comb, zone, spec) == pytest.approx(ix.wheel_rail_force(plain, zone, spec), rel=1e-10)
        assert ix.deck_acceleration(comb, spec) == pytest.approx(ix.deck_acceleration(plain, spec), rel=1e-10)


def test_filters_run_once_per_channel_and_spec(monkeypatch):
    r0, s0, s1 = _result(1), _result(2), _result(3)
    g = unit_response(s1, s0, 1e-5)
    calls = []
    real = ix.apply_filter
    monkeypatch.setattr(ix, "apply_filter", lambda x, fs, spec: calls.append(spec) or real(x, fs, spec))
    for d in np.linspace(0.0, 0.03, 25):
        ix.wheel_unloading_rate(Combined(r0, g, d), (-30.0, 100.0), SPECS[1])
    assert len(calls) == 2  # r0 and g, once each


def test_zone_selection_runs_once_per_base_run(monkeypatch):
    r0, s0, s1 = _result(1), _result(2), _result(3)
    g = unit_response(s1, s0, 1e-5)
    calls = []
    real = ix.select_zone
    monkeypatch.setattr(ix, "select_zone", lambda *a, **k: calls.append(a[2]) or real(*a, **k))
    for d in np.linspace(0.0, 0.03, 25):
        comb = Combined(r0, g, d)
        ix.carbody_acceleration(comb, (-30.0, 100.0), "bogie", SPECS[1])
        ix.wheel_unloading_rate(comb, (-30.0, 100.0), SPECS[1])
    assert calls == ["carbody_acc", "carbody_acc", "wheel_force", "wheel_force"]  # r0 and g, once each
