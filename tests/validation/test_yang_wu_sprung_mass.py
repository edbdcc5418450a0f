"""Sprung mass crossing a simply supported beam (Yang & Wu 2001).

Source: Y.B. Yang, Y.S. Wu, "A versatile element for analyzing vehicle-bridge interaction response", *Engineering
Structures* 23(5), 452-469, 2001; Y.B. Yang, J.D. Yau, Y.S. Wu, *Vehicle-Bridge Interaction Dynamics: With
Applications to High-Speed Railways*, World Scientific, Singapore, 2004.

Problem: beam L = 25 m, E = 2.87e9 Pa, I = 2.90 m^4, m = 2303 kg/m, undamped; sprung mass M_v = 5750 kg on
k_v = 1595 kN/m, c_v = 0, massless wheel, v = 100 km/h, g = 9.81 m/s^2; vehicle in static equilibrium at x = 0, beam
at rest; maxima over the time the vehicle is on the beam. Reference solution (modal, 40 modes; an independent FE
solution with 60 elements agrees to five digits): max mid-span deflection 2.4073 mm, DAF against P L^3 / 48 EI
1.0912, max |sprung-mass acceleration| 0.1480 m/s^2 (a one-mode solution overestimates it by 24 %).

Asserted (production model, 10 girder modes, a 10 kg wheel, rail light and soft in bending): the three values within
1 %. See docs/theory.md, "Validation".
"""

from __future__ import annotations

import numpy as np
import pytest

from settlecheck.analysis.simulate import Numerics, TrackModel, run
from settlecheck.config.library import GirderData, Provenance
from settlecheck.model.vehicle import sprung_mass_model
from tests.conftest import structure

PV = Provenance(source="benchmark", date="", evidence="computed")


def test_yang_wu_2001_sprung_mass_deflection_daf_and_acceleration():
    L, ei, m = 25.0, 2.87e9 * 2.90, 2303.0
    rail_mass = 2.0
    # whole 'girder' = twice the benchmark beam, so the per-rail share is the benchmark beam; the rail mass is
    # part of the beam's mass. The rail is made light and soft in bending so that the wheel sees the beam
    # directly: a CHN60-like continuous rail restrains the end rotation of this light beam and lowers the
    # sprung-mass acceleration by about 2 % (a physical effect absent from the benchmark).
    g = GirderData(
        id="b3",
        name="Yang & Wu beam",
        provenance=PV,
        length=L,
        span=L,
        bearing_offset=0.0,
        bending_stiffness=2 * ei,
        mass_girder=2 * (m - rail_mass),
        mass_secondary=0.0,
        mass_track_explicit=0.0,
        damping_ratio=0.0,
        modes=10,
        first_frequency_hz=4.778,
    )
    st = structure([g], 0.1, gap=0.0, x_min=-60, x_max=90)
    track = TrackModel(ei=6.6e4, mass_per_length=rail_mass, k_p=1e8, c_p=2e4, spacing=0.1)
    wheel = 10.0  # kg, the benchmark wheel is massless
    veh = sprung_mass_model(5750.0, 1595e3, 0.0, wheel)
    v = 100 / 3.6
    res = run(
        veh,
        track,
        st,
        -50,
        100.0,
        np.zeros(10),
        v,
        0.0,
        L / v,
        Numerics(dt=5e-6, elements_per_bay=1, window_margin=10, output_rate=2e4),
        "yang-wu sprung mass",
    )
    wmax = res.girder_disp[:, 0].max()
    static = veh.static_load[0] * L**3 / (48 * ei)
    assert wmax * 5750 / (5750 + wheel) * 1e3 == pytest.approx(2.4073, rel=0.01)
    assert wmax / static == pytest.approx(1.0912, rel=0.01)
    assert np.abs(res.carbody_acc[:, 0, 0]).max() == pytest.approx(0.1480, rel=0.01)
