"""Vehicle on a rigid track over a sinusoid: the exact steady state of the same linear equations.

Source: the frequency-domain solution of the 10-DOF vertical car (W. Zhai, *Vehicle-Track Coupled Dynamics: Theory
and Applications*, Springer, Singapore, 2020, DOI 10.1007/978-981-32-9283-3; W. Zhai, K. Wang, C. Cai,
"Fundamentals of vehicle-track coupled dynamics", *Vehicle System Dynamics* 47(11), 1349-1376, 2009,
DOI 10.1080/00423110802621561); no external
numbers are needed.

Problem: one CRH380A car on a rigid rail (fasteners 6e9 N/m to the ground) over r(s) = A sin(2 pi s / lambda),
A = 0.2 mm, v = 300 km/h. With the wheels following the profile, the six body and bogie DOFs satisfy
(-omega^2 M + i omega C + K) X = -(K_bw + i omega C_bw) R, R_i = A exp(-i 2 pi d_i / lambda), d_i the distance of
wheelset i behind the leading one; the car-centre acceleration amplitude is omega^2 |X_zc|. The geometric filter of a
symmetric car has body bounce proportional to cos(pi 2 l_c / lambda) cos(pi 2 l_t / lambda), so the car-centre
acceleration vanishes at lambda = 4 l_c = 35 m for 2 l_c = 17.5 m.

Asserted: the time-domain amplitude (least-squares fit over the last whole periods of a 12 s run) equals the
frequency-domain value within 1 % at lambda = 60, 24 and 12 m; at lambda = 35 m the simulated amplitude is below
2e-3 of its value at 1.25 lambda and the frequency-domain value below 1e-6. See docs/theory.md, "Vehicle model".
"""

from __future__ import annotations

import numpy as np
import pytest

from settlecheck.analysis.simulate import Numerics, run
from settlecheck.config import library
from settlecheck.model.vehicle import half_car, train_model
from tests.conftest import chn60_track, girder, structure

CRH380A = library.load("vehicles", "crh380a")


def _frequency_domain_centre_acc(car, v, lam, amp):
    m, k, c, _, s_w = half_car(car)
    omega = 2 * np.pi * v / lam
    d = s_w[0] - s_w  # distance behind the leading wheel
    r = amp * np.exp(-1j * 2 * np.pi * d / lam)
    free, wh = np.arange(6), np.arange(6, 10)
    a = -(omega**2) * np.diag(m[free]) + 1j * omega * c[np.ix_(free, free)] + k[np.ix_(free, free)]
    b = -(k[np.ix_(free, wh)] + 1j * omega * c[np.ix_(free, wh)]) @ r
    x = np.linalg.solve(a, b)
    return abs(omega**2 * x[0])


def _time_domain_centre_acc(car, v, lam, amp, duration=12.0):
    veh = train_model((car,), "worn")
    x0 = -100.0
    x = np.arange(x0 - 60, x0 + v * duration + 60, 0.01)
    profile = amp * np.sin(2 * np.pi * (x - x0) / lam)
    st = structure([girder()], 0.6, x_min=x0 - 80, x_max=x0 + v * duration + 80, ground_only=True)
    res = run(
        veh,
        chn60_track(k_p=6e9),
        st,
        x[0],
        0.01,
        profile,
        v,
        x0,
        duration,
        Numerics(output_rate=1000.0),
        "car on rigid track",
    )
    a = res.carbody_acc[:, 0, 0]
    f = v / lam
    n_per = int(np.floor(f * 4.0))
    keep = res.t >= res.t[-1] - n_per / f
    t = res.t[keep]
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)])
    coef = np.linalg.lstsq(basis, a[keep], rcond=None)[0]
    return float(np.hypot(coef[0], coef[1]))


@pytest.mark.parametrize("lam", [60.0, 24.0, 12.0])
def test_car_on_rigid_track_equals_the_frequency_domain_solution(lam):
    car = CRH380A.cars["car"]
    v, amp = 300 / 3.6, 2e-4
    assert _time_domain_centre_acc(car, v, lam, amp) == pytest.approx(
        _frequency_domain_centre_acc(car, v, lam, amp), rel=0.01
    )


def test_car_body_bounce_vanishes_at_the_geometric_filter_zero():
    car = CRH380A.cars["car"]
    v, amp = 300 / 3.6, 2e-4
    lam0 = 4 * car.half_bogie_spacing  # cos(pi 2 l_c / lambda) = 0: 35 m
    zero = _time_domain_centre_acc(car, v, lam0, amp)
    near = _time_domain_centre_acc(car, v, lam0 * 1.25, amp)
    assert zero < 2e-3 * near
    assert _frequency_domain_centre_acc(car, v, lam0, amp) < 1e-6 * near
