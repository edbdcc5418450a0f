"""Moving constant force on a simply supported beam (Fryba; Olsson 1991).

Source: L. Fryba, *Vibration of Solids and Structures under Moving Loads*, 3rd ed., Thomas Telford, London, 1999
(1st ed. Noordhoff, Groningen, 1972), chapter 1 (modal series solution); M. Olsson, "On the fundamental moving load
problem", *Journal of Sound and Vibration* 145(2), 299-307, 1991 (reference data for numerical codes).

Problem: an Euler-Bernoulli simply supported beam at rest; a constant force P enters at x = 0 and crosses at speed v;
speed parameter alpha = v / (2 f_1 L); dynamic amplification DAF = max w(L/2, t) / (P L^3 / 48 EI) over the crossing
plus three free periods 3 / f_1; modal damping ratio zeta = 2 % in every mode. Reference DAF of the modal series
solution (49 modes, converged): alpha = 0.1: 1.068, 0.3: 1.381, 0.5: 1.659, 0.615: 1.682, 1.0: 1.501 (the undamped
peak is 1.7317 at alpha = 0.615, the classical "about 1.74 at alpha = 0.6" of the one-mode solution).

Here the force is a heavy body on a 0.1 Hz spring over a 50 kg wheel on the production coupled model (rail on
fasteners on one 32 m girder, 9 modes). Asserted: DAF within 0.5 % of the table; the wheel force on the span is
constant to 2.5 % (std) with mean P. See docs/theory.md, "Validation".
"""

from __future__ import annotations

import numpy as np
import pytest

from settlecheck.analysis.simulate import Numerics, run
from settlecheck.model.girder import PER_RAIL_SHARE
from settlecheck.model.vehicle import sprung_mass_model
from tests.conftest import chn60_track, girder, structure

FRYBA_DAF_DAMPED_2PCT = [(0.1, 1.068), (0.3, 1.381), (0.5, 1.659), (0.615, 1.682), (1.0, 1.501)]


def _moving_force_daf(alpha, zeta=0.02):
    g = girder(damping_ratio=zeta, modes=9)
    st = structure([g], 0.6)
    f1 = st.modes.frequencies[0, 0]
    v = alpha * 2 * f1 * g.span
    mass = 6500.0
    # a 'constant force': a heavy body on a very soft spring (0.1 Hz) over a light wheel
    veh = sprung_mass_model(mass, mass * (2 * np.pi * 0.1) ** 2, 0.0, 50.0)
    res = run(
        veh,
        chn60_track(),
        st,
        -500,
        100.0,
        np.zeros(10),
        v,
        g.bearing_offset,
        g.span / v + 3 / f1,
        Numerics(dt=5e-5, window_margin=20, output_rate=2e4),
        "fryba moving force",
    )
    p = veh.static_load[0]
    static = p * g.span**3 / (48 * PER_RAIL_SHARE * g.bending_stiffness)
    return res.girder_disp[:, 0].max() / static, res


@pytest.mark.parametrize("alpha,ref", FRYBA_DAF_DAMPED_2PCT)
def test_fryba_moving_force_daf_table_at_2pct_damping(alpha, ref):
    daf, res = _moving_force_daf(alpha)
    assert daf == pytest.approx(ref, rel=0.005)
    g = girder()
    on_span = (res.x_lead > g.bearing_offset + 2) & (res.x_lead < g.bearing_offset + g.span - 2)
    p = res.wheel_force[on_span, 0] / res.static_load[0]
    assert abs(p.mean() - 1) < 1e-4 and p.std() < 0.025  # a constant force, up to the wheel's inertia
