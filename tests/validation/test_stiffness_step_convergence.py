"""Time-step and mesh convergence of the wheel-force extremes at a stiffness step (docs/theory.md, 'Support stacks').

Problem: one CRH380A car at 300 km/h on smooth track over two 32 m girders: the ballasted embankment stack
(series stiffness 28.1 MN/m) before and after the bridge, the sleeper layer on the deck (42.2 MN/m) on it
(stacks of W.M. Zhai, K.Y. Wang, J.H. Lin, J. Sound Vib. 270:673-683, 2004, DOI 10.1016/S0022-460X(03)00186-X).
The only excitations are the stiffness steps at the abutments, the discrete supports and the girders. Extremes
of P - P0 over the wheels within 10 m of the entry abutment, outputs block-averaged at 2000 Hz for every step.

Asserted: the extremes at dt = 2.5e-4 s (the default) lie within 1e-3 P0 of a dt = 2.5e-5 s reference (7.9e-4
measured; 7.4e-4 at 2e-4 s) and from 2e-4 s the error falls at least by 3 per halving twice (second order; 4.1
and 3.3 measured); 2 and 4 rail elements per bay agree within 5e-3 P0,
closer than 1 and 2 do (mesh convergence).
"""

from __future__ import annotations

import numpy as np
import pytest

from settlecheck.analysis.simulate import Numerics, run_lanes
from settlecheck.config import library
from settlecheck.excitation import geometry as G
from settlecheck.model import coupled as C
from settlecheck.model.vehicle import train_model
from tests.conftest import chn60_track, girder, structure

EMB = library.load("stacks", "ballasted_embankment_zhai2004")
DECK = library.load("stacks", "sleeper_on_deck_zhai2004")


@pytest.fixture(scope="module")
def step_case():
    line = [girder()] * 2
    st = structure(line, 0.6, x_min=-300.0, x_max=300.0)
    geom = G.line_geometry(line, 0.1)
    sup = C.support_stacks((EMB, DECK), np.where((st.fast_x >= 0) & (st.fast_x < geom.end), 1, 0))
    veh = train_model(library.load("vehicles", "crh380a").car_sequence(1), "worn")
    x = np.arange(-300, 300, 0.025)
    trk = chn60_track(k_p=EMB.layers[0].stiffness, c_p=EMB.layers[0].damping)

    def extremes(dt, epb):
        num = Numerics(dt=dt, elements_per_bay=epb, output_rate=2000.0)
        r = run_lanes(veh, trk, st, x[0], 0.025, [np.zeros_like(x)], 300 / 3.6, -60.0, 1.5, num, ["step"], sup)[0]
        dp = (r.wheel_force - veh.static_load)[np.abs(r.wheel_x()) < 10.0]
        return np.array([dp.max(), dp.min()]) / veh.static_load[0]

    return extremes


def test_wheel_force_extremes_at_the_stiffness_step_converge_in_dt(step_case):
    ref = step_case(2.5e-5, 2)
    default = Numerics().dt
    assert default == 2.5e-4
    assert np.max(np.abs(step_case(default, 2) - ref)) < 1e-3
    # the order, on steps whose output blocks line up (2, 4, 8 steps per 2000 Hz sample)
    err = [np.max(np.abs(step_case(dt, 2) - ref)) for dt in (2e-4, 1e-4, 5e-5)]
    assert err[0] > 3 * err[1] and err[1] > 3 * err[2]
    # the step is felt: the wheel unloads by several kN where the stiffness changes
    assert ref[1] < -0.05


def test_wheel_force_extremes_at_the_stiffness_step_converge_with_the_mesh(step_case):
    e1, e2, e4 = (step_case(5e-5, epb) for epb in (1, 2, 4))
    assert np.max(np.abs(e2 - e4)) < 5e-3
    assert np.max(np.abs(e2 - e4)) < np.max(np.abs(e1 - e2))
