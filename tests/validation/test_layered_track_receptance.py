"""Receptance of the layered track (rail on support stacks) in the frequency domain.

Sources: the infinite Euler-Bernoulli beam on a continuous foundation, point receptance 1 / (2 sqrt(2) EI c^(3/4)),
c = (s(omega) - mu omega^2) / EI, the static case being w(0) = P beta / (2k), beta = (k / 4EI)^(1/4) (M. Hetenyi,
Beams on Elastic Foundation, 1946); rail-sleeper-on-ballast and pinned-pinned resonances (K. Knothe, S.L. Grassie,
Modelling of railway track and vehicle/track interaction at high frequencies, Veh. Syst. Dyn. 22:209-262, 1993,
DOI 10.1080/00423119308969027). Stack values: Zhai, Wang & Lin, J. Sound Vib. 270:673-683, 2004,
DOI 10.1016/S0022-460X(03)00186-X (library stacks).

Problem: CHN60 (EI = 6.624e6 N m^2, 60.64 kg/m) at 0.6 m on the ballasted embankment stack (pad 65 MN/m, half
sleeper 125.5 kg, ballast 137.75 MN/m, ballast 531.4 kg, subgrade 77.5 MN/m) and on the sleeper layer on the deck.

Asserted: the seat dynamic stiffness at 0 Hz is the series stiffness (1e-12); the continuous closed form equals a
numerical quadrature of the wavenumber integral (1e-7) and the static Winkler formula (1e-12); with light damping
its peaks sit at the rigid-rail natural frequencies of the stack (52.2, 157.1, 262.7 Hz for the embankment; 0.5 %);
the discrete-support FE solution at 0 Hz equals the static closed form of springs in series on a beam on discrete
supports (1e-9); at low frequency it is within 2 % of the continuous model and has the rail-sleeper-on-ballast
resonance at the same frequency (2 %); at mid-span it peaks at the pinned-pinned frequency pi/(2 l^2) sqrt(EI/mu)
(1442 Hz; 1 %) where the receptance over a support is more than 5x lower.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.integrate
from scipy.signal import find_peaks

from settlecheck.config import library
from settlecheck.excitation import mapping as M
from settlecheck.model import receptance as R

RAIL = library.load("rails", "chn60")
EI, MU = RAIL.bending_stiffness, RAIL.mass_per_length
LF = 0.6
EMB = library.load("stacks", "ballasted_embankment_zhai2004")
DECK = library.load("stacks", "sleeper_on_deck_zhai2004")


def _light(stack, factor=0.01):
    return dataclasses.replace(
        stack, layers=tuple(dataclasses.replace(la, damping=la.damping * factor) for la in stack.layers)
    )


def test_seat_stiffness_static_is_series_stiffness_and_high_frequency_is_pad():
    for st in (EMB, DECK):
        assert R.seat_dynamic_stiffness(st, 0.0) == pytest.approx(st.series_stiffness, rel=1e-12)
    # far above the sleeper resonance the sleeper is at rest: the seat sees the pad alone (k + i omega c)
    w = 2 * np.pi * 2e5
    kp = EMB.layers[0].stiffness + 1j * w * EMB.layers[0].damping
    assert abs(R.seat_dynamic_stiffness(EMB, w) / kp - 1) < 1e-2


def test_continuous_closed_form_static_winkler():
    k = EMB.series_stiffness / LF
    beta = (k / (4 * EI)) ** 0.25
    assert R.continuous_receptance(EI, MU, EMB, LF, 0.0) == pytest.approx(beta / (2 * k), rel=1e-12)


@pytest.mark.parametrize("f_hz", [20.0, 52.0, 150.0, 400.0, 1500.0])
def test_continuous_closed_form_equals_wavenumber_integral(f_hz):
    w = 2 * np.pi * f_hz
    eta = 0.02
    eic = EI * (1 + 1j * eta)
    q = R.seat_dynamic_stiffness(EMB, w) / LF - MU * w**2

    def g(xi):
        return 1.0 / (eic * xi**4 + q)

    scale = abs(q / EI) ** 0.25
    pts = [scale * f for f in (0.5, 1.0, 1.5)]
    re = scipy.integrate.quad(lambda x: g(x).real, 0, 50 * scale, points=pts, limit=400, epsabs=0, epsrel=1e-11)[0]
    im = scipy.integrate.quad(lambda x: g(x).imag, 0, 50 * scale, points=pts, limit=400, epsabs=0, epsrel=1e-11)[0]
    tail = 1.0 / (3 * eic * (50 * scale) ** 3)  # int_X^inf 1/(EI xi^4) d xi
    numeric = (re + 1j * im + tail) / np.pi  # (1 / 2 pi) * 2 * int_0^inf
    closed = R.continuous_receptance(EI, MU, EMB, LF, w, rail_loss_factor=eta)
    assert abs(closed / numeric - 1) < 1e-7


def test_continuous_peaks_at_rigid_rail_natural_frequencies():
    fn = R.cut_on_frequencies(MU, EMB, LF)
    assert fn == pytest.approx([52.2, 157.1, 262.7], abs=0.1)
    f = np.arange(10.0, 400.0, 0.05)
    a = np.abs(R.continuous_receptance(EI, MU, _light(EMB), LF, 2 * np.pi * f))
    pk, _ = find_peaks(a)
    assert len(pk) == 3
    assert f[pk] == pytest.approx(fn, rel=5e-3)


def _static_closed_form(stack, position, n_bays):
    """Springs in series on a pinned beam on discrete supports: w(x0) under a unit load at x0 [m/N]."""
    length = n_bays * LF
    xs = (np.arange(n_bays) + 0.5) * LF
    x0 = length / 2 + (0.5 * LF if position == "support" else 0.0)
    a_ss = M.influence(xs, xs, length, EI)
    a_s0 = M.influence(xs, np.array([x0]), length, EI)[:, 0]
    k = stack.series_stiffness
    forces = np.linalg.solve(np.eye(n_bays) + k * a_ss, k * a_s0)
    return M.influence(np.array([x0]), np.array([x0]), length, EI)[0, 0] - a_s0 @ forces


@pytest.mark.parametrize("position", ["support", "midspan"])
def test_discrete_static_equals_springs_in_series_closed_form(position):
    for st in (EMB, DECK):
        got = R.discrete_receptance(EI, MU, st, LF, 0.0, position=position, n_bays=60, elements_per_bay=2)[0]
        assert abs(got.imag) < 1e-20
        assert got.real == pytest.approx(_static_closed_form(st, position, 60), rel=1e-9)


def test_discrete_low_frequency_and_ballast_resonance_match_continuous():
    f = np.arange(5.0, 120.0, 0.25)
    w = 2 * np.pi * f
    ac = R.continuous_receptance(EI, MU, EMB, LF, w)
    for pos in ("support", "midspan"):
        ad = R.discrete_receptance(EI, MU, EMB, LF, w, position=pos, n_bays=120, elements_per_bay=2)
        low = f <= 30
        assert np.max(np.abs(ad[low] / ac[low] - 1)) < 0.02
        assert f[np.argmax(np.abs(ad))] == pytest.approx(f[np.argmax(np.abs(ac))], rel=0.02)
        assert f[np.argmax(np.abs(ad))] == pytest.approx(R.cut_on_frequencies(MU, EMB, LF)[0], rel=0.05)


def test_pinned_pinned_resonance_at_midspan():
    fpp = R.pinned_pinned_frequency(EI, MU, LF)
    assert fpp == pytest.approx(1442.1, abs=0.1)
    f = np.arange(1200.0, 1700.0, 2.0)
    w = 2 * np.pi * f
    kw = dict(n_bays=60, elements_per_bay=8, rail_loss_factor=0.01)
    for st in (EMB, DECK):
        am = np.abs(R.discrete_receptance(EI, MU, st, LF, w, position="midspan", **kw))
        asu = np.abs(R.discrete_receptance(EI, MU, st, LF, w, position="support", **kw))
        i = int(np.argmax(am))
        assert f[i] == pytest.approx(fpp, rel=0.01)
        assert am[i] > 5 * asu[i]
    # the continuous model knows no pinned-pinned mode: no peak in the band
    ac = np.abs(R.continuous_receptance(EI, MU, EMB, LF, w, rail_loss_factor=0.01))
    assert len(find_peaks(ac)[0]) == 0
