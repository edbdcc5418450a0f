"""Support stacks in the time integration (docs/theory.md, 'Support stacks').

Problem: one or two CRH380A cars on CHN60 at 0.6 m; the stacks of the library (W.M. Zhai, K.Y. Wang, J.H. Lin,
Modelling and experiment of railway ballast vibrations, J. Sound Vib. 270:673-683, 2004,
DOI 10.1016/S0022-460X(03)00186-X): ballasted embankment (pad - half sleeper - ballast - ballast mass -
subgrade) and the sleeper layer on the deck (pad - half sleeper - pad under sleeper).

Asserted:
* a stack whose lower layers are rigid reproduces the one-layer run of its pad: exactly when they are given as
  rigid (k = inf, merged at assembly), to 1e-9 of every channel's peak with a finite 1e18 N/m layer through the
  layered kernel stages, and to 1e-12 through the layered stages where the window holds one-layer seats only;
* static deflection: a car crawling at 2 m/s over the embankment stack deflects the rail under its leading
  wheel as springs in series on a beam on discrete supports (closed form with the influence function of a
  simply supported beam, docs/theory.md 'Settlement to rail deformation'), within 1e-3;
* receptance: a harmonic point load over a support of a 120 m rail on the stacks, integrated by the kernel's
  stages (support step, rail step, update) at dt = 1e-4 s to steady state, gives the complex receptance of the
  frequency-domain FE solution of the same stacks (settlecheck.model.receptance.discrete_receptance) within 1 %
  from 10 to 150 Hz, with the rail-sleeper-on-ballast resonance (52 Hz for the embankment) in the same place;
The refusals (pads that differ, support masses beyond the explicit-coupling limit), the lanes and the cache key are
in tests/test_model_checks.py.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from settlecheck._kernels.girder import Seats, support_step
from settlecheck._kernels.rail import newmark_coefficients, rail_free_step, rail_update
from settlecheck.analysis.simulate import Numerics, rail_factor, run_lanes
from settlecheck.config import library
from settlecheck.config.library import G_ACCEL
from settlecheck.excitation import geometry as G
from settlecheck.excitation import mapping as M
from settlecheck.model import coupled as C
from settlecheck.model import kernel_records as kr
from settlecheck.model import receptance as R
from settlecheck.model.vehicle import train_model
from tests.conftest import chn60_track, girder, structure

EMB = library.load("stacks", "ballasted_embankment_zhai2004")
DECK = library.load("stacks", "sleeper_on_deck_zhai2004")
CHANNELS = ("carbody_acc", "bogie_acc", "wheel_force", "girder_disp", "girder_acc", "rail_disp")
PAD_K, PAD_C = EMB.layers[0].stiffness, EMB.layers[0].damping


def _with_lower(stack, k):
    """``stack`` with every layer below the pad of stiffness ``k`` [N/m]."""
    layers = (stack.layers[0],) + tuple(dataclasses.replace(la, stiffness=k) for la in stack.layers[1:])
    return dataclasses.replace(stack, layers=layers)


def _case(n_cars=1):
    line = [girder()] * 2
    st = structure(line, 0.6, x_min=-300.0, x_max=300.0)
    geom = G.line_geometry(line, 0.1)
    x = np.arange(-300, 300, 0.025)
    unit = M.rail_deformation_closed_form(
        M.rail_domain(geom, 0.6, 40.0), geom, G.unit_settlement(2, 1), PAD_K, 6.624e6, x
    )
    prof = 0.005 * unit + 2e-4 * np.sin(2 * np.pi * x / 7.3)
    veh = train_model(library.load("vehicles", "crh380a").car_sequence(n_cars), "worn")
    return veh, st, geom, x, prof


def _run(veh, st, x, prof, supports, speed=300 / 3.6, x0=-60.0, dur=1.2, num=Numerics()):
    trk = chn60_track(k_p=PAD_K, c_p=PAD_C)
    return run_lanes(veh, trk, st, x[0], 0.025, [prof], speed, x0, dur, num, ["t"], supports)[0]


def _close(a, b, tol):
    for c in CHANNELS:
        p, q = getattr(a, c), getattr(b, c)
        scale = max(np.max(np.abs(q)), G_ACCEL if c.endswith("_acc") else 0.0)
        assert np.max(np.abs(p - q)) <= tol * scale, c


def test_rigid_lower_layers_reproduce_the_one_layer_run():
    veh, st, geom, x, prof = _case()
    ref = _run(veh, st, x, prof, None)
    on_bridge = np.where((st.fast_x >= 0) & (st.fast_x < geom.end), 1, 0)
    # rigid layers given as such are merged at assembly: the one-layer stack of the pad, bit for bit
    rigid = C.support_stacks((_with_lower(EMB, math.inf), _with_lower(DECK, math.inf)), on_bridge)
    assert not rigid.layered and rigid.series_stiffness == pytest.approx([PAD_K, PAD_K], rel=1e-15)
    _close(_run(veh, st, x, prof, rigid), ref, 0.0)
    # a one-layer seat through the layered stages: the window never reaches the layered stack far ahead
    far = C.support_stacks((_with_lower(EMB, math.inf), EMB), np.where(st.fast_x > 250.0, 1, 0))
    assert far.layered
    _close(_run(veh, st, x, prof, far), ref, 1e-12)


def test_stiff_lower_layers_on_the_ground_reproduce_the_one_layer_run():
    veh, _, geom, x, prof = _case()
    ground = structure([girder()] * 2, 0.6, x_min=-300.0, x_max=300.0, ground_only=True)
    ref = _run(veh, ground, x, prof, None)
    stiff = C.support_stacks((_with_lower(EMB, 1e18),), np.zeros(len(ground.fast_x), dtype=np.int64))
    assert stiff.layered and list(stiff.n_masses) == [2]
    _close(_run(veh, ground, x, prof, stiff), ref, 1e-9)


def _static_under_lead(veh, x_lead, k_seat, half=90.0):
    """Rail deflection under the leading wheel [m]: springs in series (k_seat [N/m]) at (j + 1/2) 0.6 m on a
    simply supported beam of 2 * half [m] around the train, under the static wheel loads."""
    lf = 0.6
    a = math.floor((x_lead - half) / lf) * lf
    xs = a + (np.arange(int(2 * half / lf)) + 0.5) * lf
    length = xs[-1] + 0.5 * lf - a
    xw = x_lead - veh.wheel_offset
    ei = chn60_track().ei
    a_ss = M.influence(xs - a, xs - a, length, ei)
    a_sw = M.influence(xs - a, xw - a, length, ei)
    forces = np.linalg.solve(np.eye(len(xs)) + k_seat * a_ss, k_seat * a_sw @ veh.static_load)
    a_0w = M.influence(np.array([x_lead - a]), xw - a, length, ei)[0]
    a_0s = M.influence(np.array([x_lead - a]), xs - a, length, ei)[0]
    return a_0w @ veh.static_load - a_0s @ forces


def test_crawling_car_deflects_the_rail_as_springs_in_series():
    veh, _, _, x, _ = _case()
    ground = structure([girder()] * 2, 0.6, x_min=-300.0, x_max=300.0, ground_only=True)
    sup = C.support_stacks((EMB,), np.zeros(len(ground.fast_x), dtype=np.int64))
    res = _run(veh, ground, x, np.zeros_like(x), sup, speed=2.0, x0=-120.0, dur=1.5)
    for i in (0, len(res.t) // 2, len(res.t) - 1):
        want = _static_under_lead(veh, res.x_lead[i], EMB.series_stiffness)
        assert res.rail_disp[i] == pytest.approx(want, rel=1e-3)
    # the layered track is softer than its pad alone: the series stiffness governs
    assert res.rail_disp[0] > 1.3 * _static_under_lead(veh, res.x_lead[0], PAD_K)
    assert np.max(np.abs(res.wheel_force - veh.static_load)) < 1e-3 * veh.static_load[0]


def _time_domain_receptance(stack, f_hz, dt=1e-4, epb=2, n_bays=200, gamma=0.505, periods=60):
    """Receptance [m/N] over the middle support from the kernel stages: unit load sin(2 pi f t), steady state
    fitted over the last 20 periods (u = Im(alpha e^{i w t}))."""
    beta = (gamma + 0.5) ** 2 / 4
    tr = chn60_track()
    kp, cp = stack.layers[0].stiffness, stack.layers[0].damping
    win, factor = rail_factor(tr.ei, tr.mass_per_length, kp, cp, 0.6, epb, n_bays, dt, gamma, beta)
    n, sd, nf = win.n_dof, 2 * epb, n_bays + 1
    sup = C.support_stacks((stack,), np.zeros(nf, dtype=np.int64))
    inv = C.support_newmark_inverse(sup, dt, gamma, beta)
    supports = kr.Supports(
        fast_stack=sup.fast_stack, n_masses=sup.n_masses, mass=sup.mass, k=sup.k, c=sup.c, newmark_inverse=inv
    )
    sup_state = kr.SupportState(z=np.zeros(2 * nf), zd=np.zeros(2 * nf), zdd=np.zeros(2 * nf))
    rail = kr.Rail(
        factor=factor, elements_per_bay=epb, element_length=win.element_length, spacing=0.6, k_p=kp, c_p=cp,
        gamma=gamma, beta=beta,
    )  # fmt: skip
    nm = newmark_coefficients(dt, gamma, beta)
    rs = kr.RailState(u=np.zeros(n), ud=np.zeros(n), udd=np.zeros(n))
    y, wb, fext = (np.zeros(n) for _ in range(3))
    seats = Seats(zb=np.zeros(nf), zbd=np.zeros(nf), force=np.zeros(nf), modal_f=np.zeros(1))  # on rigid ground
    u = rs.u
    load = (n_bays // 2) * sd
    w = 2 * np.pi * f_hz
    t = (np.arange(int(round(periods / f_hz / dt))) + 1) * dt
    hist = np.empty(len(t))
    for s, ts in enumerate(t):
        support_step((0,), rail, supports, sup_state, 0, nm, dt, rs, seats, fext)
        fext[load] += math.sin(w * ts)
        rail_free_step((0,), factor, nm, rs, wb, y, fext)
        rail_update((0,), rs, y, dt, gamma, nm)
        hist[s] = u[load]
    m = t > t[-1] - 20 / f_hz
    c = np.linalg.lstsq(np.stack([np.sin(w * t[m]), np.cos(w * t[m])], 1), hist[m], rcond=None)[0]
    return c[0] + 1j * c[1]


@pytest.mark.parametrize("stack, freqs", [(EMB, (10.0, 30.0, 52.0, 80.0, 150.0)), (DECK, (30.0, 80.0))])
def test_time_domain_receptance_equals_the_frequency_domain_solution(stack, freqs):
    tr = chn60_track()
    td = np.array([_time_domain_receptance(stack, f) for f in freqs])
    fd = R.discrete_receptance(
        tr.ei,
        tr.mass_per_length,
        stack,
        0.6,
        2 * np.pi * np.array(freqs),
        position="support",
        n_bays=200,
        elements_per_bay=2,
    )
    assert np.max(np.abs(td - fd) / np.abs(fd)) < 1e-2
    if stack is EMB:  # the rail-sleeper-on-ballast resonance
        assert abs(td[2]) > 2 * max(abs(td[1]), abs(td[3]))
