"""Natural frequencies of the study (settlecheck.study.modes) against closed forms; report sections from the resolved
project: parameter tables, load cases."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from settlecheck.config import library
from settlecheck.config.project import load_project
from settlecheck.report import sections
from settlecheck.study import modes


def _car(**changes):
    v = library.load("vehicles", "crh380a")
    return dataclasses.replace(next(iter(v.cars.values())), **changes)


def test_bounce_and_pitch_of_a_rigid_bogie_car_match_the_closed_form():
    """Rigid primary suspension: the car body rests on two air springs per side of the half car, so
    f_bounce = sqrt(4 k_sz / M_c) / (2 pi) and f_pitch = sqrt(4 k_sz l_c^2 / J_c) / (2 pi)."""
    car = _car(primary_stiffness=1e11, secondary_damping=0.0, primary_damping=0.0)
    md = modes.car_body_modes(car)
    k, mc, jc, lc = car.secondary_stiffness, car.car_body_mass, car.car_body_pitch_inertia, car.half_bogie_spacing
    assert md["bounce"].frequency_hz == pytest.approx(math.sqrt(4 * k / mc) / (2 * math.pi), rel=1e-4)
    assert md["pitch"].frequency_hz == pytest.approx(math.sqrt(4 * k * lc**2 / jc) / (2 * math.pi), rel=1e-4)
    assert md["bounce"].damping_ratio == pytest.approx(0.0, abs=1e-9)


def test_damping_ratio_of_the_bounce_mode_matches_the_closed_form():
    """Rigid bogies, air-spring damping c_sz: zeta = 2 c_sz / (2 sqrt(2 k_sz M_c / 2)) = c_sz / sqrt(k_sz M_c)."""
    car = _car(primary_stiffness=1e11, primary_damping=0.0)
    md = modes.car_body_modes(car)
    k, c, mc = car.secondary_stiffness, car.secondary_damping, car.car_body_mass
    zeta = c / math.sqrt(k * mc)
    assert 0 < zeta < 1
    assert md["bounce"].damping_ratio == pytest.approx(zeta, rel=1e-4)
    wn = math.sqrt(4 * k / mc)
    assert md["bounce"].damped_frequency_hz == pytest.approx(wn * math.sqrt(1 - zeta**2) / (2 * math.pi), rel=1e-4)


def test_flexible_primary_suspension_lowers_the_bounce_frequency():
    """Springs in series: the real car's bounce lies below the rigid-bogie value and above the series bound
    sqrt(4 k_e / M_c) / (2 pi), 1/k_e = 1/k_sz + 1/(2 k_pz) (two axle boxes per bogie side)."""
    car = _car(primary_damping=0.0, secondary_damping=0.0)
    f = modes.car_body_modes(car)["bounce"].frequency_hz
    k, kp, mc = car.secondary_stiffness, car.primary_stiffness, car.car_body_mass
    rigid = math.sqrt(4 * k / mc) / (2 * math.pi)
    ke = 1 / (1 / k + 1 / (2 * kp))
    series = math.sqrt(4 * ke / mc) / (2 * math.pi)
    assert series * 0.98 < f < rigid


def test_damped_modes_of_a_single_oscillator():
    m, k, c = 2.0, 800.0, 8.0
    (md,) = modes.damped_modes(np.array([m]), np.array([[c]]), np.array([[k]]))
    assert md.frequency_hz == pytest.approx(math.sqrt(k / m) / (2 * math.pi), rel=1e-12)
    assert md.damping_ratio == pytest.approx(c / (2 * math.sqrt(k * m)), rel=1e-12)


def test_girder_first_frequency_matches_the_beam_formula(wuhan):
    rp = load_project(wuhan)
    rows = modes.girder_frequency_rows(rp)
    assert {r.id for r in rows} == {"pc_box_24m", "pc_box_32m"}
    for r in rows:
        g = library.load("girders", r.id)
        f1 = math.pi / (2 * g.span**2) * math.sqrt(g.bending_stiffness / g.mass_per_length)
        assert r.frequencies_hz[0] == pytest.approx(f1, rel=1e-12)
        assert r.frequencies_hz[1] == pytest.approx(4 * f1, rel=1e-12)  # f_n = n^2 f_1
        assert len(r.frequencies_hz) == g.modes
        assert r.frequencies_hz[0] == pytest.approx(r.stored_f1_hz, rel=0.01)  # data sheet value


def test_vehicle_tables_show_the_values_and_sources(wuhan):
    rp = load_project(wuhan)
    tables = sections.vehicle_tables(rp)
    assert [t["id"] for t in tables] == ["crh2c", "crh3", "crh380a", "crh380b"]
    t = next(t for t in tables if t["id"] == "crh380a")
    car = next(iter(library.load("vehicles", "crh380a").cars.values()))
    mass = next(r for r in t["rows"] if r["label"].startswith("car-body mass"))
    assert mass["values"] == [f"{car.car_body_mass:,.0f}"]
    assert t["source"] and t["evidence"]
    freq = modes.vehicle_frequency_rows(rp)
    assert {r.train for r in freq} == {"CRH2C", "CRH3", "CRH380A", "CRH380B"}
    for r in freq:
        assert 0.3 < r.bounce_hz < 2.0 and 0.3 < r.pitch_hz < 3.0  # car-body modes of passenger coaches
        assert 0 < r.bounce_zeta < 1


def test_load_cases(wuhan):
    rp = load_project(wuhan)
    lc = sections.load_cases(rp, 1)
    assert lc["groups"] == 4 * 3 * 2
    assert lc["lines"][0]["range_mm"] == [0.0, 30.0]


def test_decimation_keeps_every_peak_and_the_ends():
    from settlecheck.report.figures import decimate

    rng = np.random.default_rng(1)
    x = np.linspace(0.0, 10.0, 5321)  # not a multiple of the bucket count
    y = rng.standard_normal(len(x))
    xd, yd = decimate(x, y, 770)
    assert len(xd) <= 2 * 770 + 3 and np.all(np.diff(xd) >= 0)
    assert yd.max() == y.max() and yd.min() == y.min()
    assert xd[0] == x[0] or xd[0] - x[0] < 10 / 770  # first bucket starts at the first sample
    assert xd[-1] == x[-1]
    gaps = np.diff(xd)
    assert gaps.max() < 2.5 * (x[-1] - x[0]) / 770  # no long straight segment anywhere
