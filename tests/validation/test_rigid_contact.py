"""Rigid wheel-rail contact beside Hertz (docs/theory.md, 'Wheel–rail contact').

Problem: one CRH380A car at 300 km/h over two 32 m girders on the default track, smooth and with a 10 mm deep,
32 m long cosine dip; and crawling at 2 m/s.

Asserted: crawling, the rigid contact force equals the Hertz force and P0 (static: equal); at speed the car-body
acceleration, girder mid-span displacement and rail displacement of the two contacts agree within 0.5 % (the Hertz
compression, G P^(2/3) ~ 0.1 mm, hardly changes the response at these frequencies). Its wheel forces oscillate at
the element-passing frequency (the moving-mass problem on Hermite elements), so rigid contact is refused with
wheel-force rules (tests/test_model_checks.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from settlecheck.analysis.simulate import Numerics, run_lanes
from settlecheck.config import library
from settlecheck.model.vehicle import train_model
from tests.conftest import chn60_track, girder, structure


@pytest.fixture(scope="module")
def case():
    st = structure([girder()] * 2, 0.6, x_min=-300.0, x_max=300.0)
    veh = train_model(library.load("vehicles", "crh380a").car_sequence(1), "worn")
    x = np.arange(-300, 300, 0.025)

    def run(prof, contact, speed=300 / 3.6, dur=1.2):
        num = Numerics(contact=contact)
        return run_lanes(veh, chn60_track(), st, x[0], 0.025, [prof], speed, -60.0, dur, num, [contact])[0]

    return veh, x, run


def test_crawling_rigid_contact_force_equals_hertz_and_the_static_load(case):
    veh, x, run = case
    rigid, hertz = run(np.zeros_like(x), "rigid", 2.0, 1.0), run(np.zeros_like(x), "hertz", 2.0, 1.0)
    p0 = veh.static_load[None, :]
    assert np.max(np.abs(rigid.wheel_force - p0)) < 2e-2 * p0.max()
    assert np.max(np.abs(rigid.wheel_force - hertz.wheel_force)) < 2e-2 * p0.max()
    # rigid contact: the wheel sits on the rail, no Hertz compression between them
    assert np.max(np.abs(rigid.rail_disp - hertz.rail_disp)) < 1e-3 * np.max(np.abs(hertz.rail_disp))


@pytest.mark.parametrize("dip_mm", [0.0, 10.0])
def test_rigid_and_hertz_contact_give_the_same_car_body_and_girder_response(case, dip_mm):
    _, x, run = case
    prof = np.where(np.abs(x - 30) < 16, -0.5e-3 * dip_mm * (1 + np.cos(np.pi * (x - 30) / 16)), 0.0)
    rigid, hertz = run(prof, "rigid"), run(prof, "hertz")
    for ch in ("carbody_acc", "girder_disp", "rail_disp"):
        a, b = getattr(rigid, ch), getattr(hertz, ch)
        assert np.max(np.abs(a)) == pytest.approx(np.max(np.abs(b)), rel=5e-3), ch
