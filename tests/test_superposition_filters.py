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


@pytest.mark.parametrize("d", [0.0, 0.004, 0.02])
def test_min_force_ratio_from_the_cached_selection_equals_the_direct_minimum(d):
    from settlecheck.analysis.sweep import _min_force_ratio

    r0, s0, s1 = _result(1), _result(2), _result(3)
    g = unit_response(s1, s0, 1e-5)
    comb = Combined(r0, g, d)
    plain = dataclasses.replace(r0, **{c: getattr(r0, c) + d * g[c] for c in CHANNELS})
    for zone in ((-30.0, 100.0), (0.0, 20.0), (500.0, 600.0)):
        x = plain.wheel_x()
        m = (x >= zone[0]) & (x <= zone[1])
        direct = float(np.min(plain.wheel_force / plain.static_load, where=m, initial=np.inf))
        assert _min_force_ratio(comb, zone) == pytest.approx(direct, rel=1e-12)
        assert _min_force_ratio(plain, zone) == pytest.approx(direct, rel=1e-12)


def test_peak_pruning_gives_the_peaks_of_every_sample_and_reads_fewer():
    r0, s0, s1 = _result(1), _result(2), _result(3)
    plain_g = unit_response(s1, s0, 1e-5)
    pruned_g = unit_response(s1, s0, 1e-5, settlement_range=(0.0, 0.03))
    zone = (-30.0, 100.0)
    spec = ix.FilterSpec("lowpass", 4, 0.0, 20.0)
    for d in np.linspace(0.0, 0.03, 23):
        full, pruned = Combined(r0, plain_g, d), Combined(r0, pruned_g, d)
        for loc in ("bogie", "centre"):
            assert ix.carbody_acceleration(pruned, zone, loc, spec) == ix.carbody_acceleration(full, zone, loc, spec)
        assert ix.wheel_unloading_rate(pruned, zone, spec) == ix.wheel_unloading_rate(full, zone, spec)
        assert ix.wheel_rail_force(pruned, zone) == ix.wheel_rail_force(full, zone)
        n_all = ix.zone_samples(full, "carbody_acc", zone, spec, "bogie", keep="maxabs")[0].size
        n_kept = ix.zone_samples(pruned, "carbody_acc", zone, spec, "bogie", keep="maxabs")[0].size
        assert n_kept < n_all
        # "all" (any other use of the samples) is never pruned
        assert ix.zone_samples(pruned, "carbody_acc", zone, spec, "bogie")[0].size == n_all
    # outside the range nothing is pruned
    out = Combined(r0, pruned_g, 0.05)
    assert (
        ix.zone_samples(out, "carbody_acc", zone, spec, "bogie", keep="maxabs")[0].size
        == ix.zone_samples(Combined(r0, plain_g, 0.05), "carbody_acc", zone, spec, "bogie")[0].size
    )
