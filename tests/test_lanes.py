"""Lanes: several runs of one group advanced by one kernel call equal the single-run kernel, lane by lane."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from settlecheck._kernels import slp_vectorize
from settlecheck.analysis.simulate import LANE_COUNTS, Numerics, lane_chunks, run, run_lanes
from settlecheck.config import library
from settlecheck.config.library import G_ACCEL
from settlecheck.excitation import geometry as G
from settlecheck.excitation import irregularity as irr
from settlecheck.excitation import mapping as M
from settlecheck.model.vehicle import train_model
from tests.conftest import chn60_track, girder, structure

CHANNELS = ("carbody_acc", "bogie_acc", "wheel_force", "girder_disp", "girder_acc", "rail_disp")


def _setup(n_profiles):
    g = girder()
    line = [g] * 3
    st = structure(line, 0.6)
    geom = G.line_geometry(line, 0.1)
    dom = M.rail_domain(geom, 0.6, 40.0)
    x = np.arange(-600, 900, 0.025)
    unit = M.rail_deformation_closed_form(dom, geom, G.unit_settlement(3, 1), 6e7, 6.624e6, x)
    spec = library.load("spectra", "tbt3352_vertical")
    profiles = []
    for k in range(n_profiles):  # settlements and realizations, as in a superposition group
        z = irr.generate_sample(spec, (2, 120), x[0], x[-1] - x[0], 0.025, 7, k).z[: len(x)]
        profiles.append(0.004 * k * unit + (z if k % 2 else 0.0))
    veh = train_model(library.load("vehicles", "crh380a").car_sequence(2), "worn")
    return veh, st, x, profiles


@pytest.mark.parametrize("n_profiles,margin", [(3, 15.0), (8, 15.0), (8, 7.5)])
def test_each_lane_equals_the_single_lane_kernel(n_profiles, margin):
    # lanes run the one-pass back substitution + contact + update, single runs the separate stages; at the
    # 7.5 m margin the response columns of the last wheels (5.4 m) reach within 2 m of the window's rear
    veh, st, x, profiles = _setup(n_profiles)
    v, x0, dur = 300 / 3.6, -80.0, 1.6
    num = Numerics(window_margin=margin)
    lanes = run_lanes(
        veh, chn60_track(), st, x[0], 0.025, profiles, v, x0, dur, num, [f"p{k}" for k in range(n_profiles)]
    )
    assert len(lanes) == n_profiles
    for k in (0, n_profiles - 1):
        single = run(veh, chn60_track(), st, x[0], 0.025, profiles[k], v, x0, dur, num, "single")
        for c in CHANNELS:
            a, b = getattr(lanes[k], c), getattr(single, c)
            # accelerations are force balances of order m g (suspension and gravity cancel to a small rest),
            # so their rounding scales with g, not with the (small) dynamic peak
            scale = max(np.max(np.abs(b)), G_ACCEL if c.endswith("_acc") else 0.0)
            assert np.max(np.abs(a - b)) <= 1e-12 * scale, c
    # the lanes really differ (no lane copies another's excitation)
    assert np.max(np.abs(lanes[0].wheel_force - lanes[-1].wheel_force)) > 1e3


def test_lane_chunks_cover_every_run_once():
    for n in range(1, 20):
        chunks = lane_chunks(n)
        assert all(c in LANE_COUNTS for _, c in chunks)
        covered = [first + k for first, c in chunks for k in range(c) if first + k < n]
        assert covered == list(range(n))


def test_slp_switch_restores_the_setting():
    import numba.core.config as cfg

    before = cfg.SLP_VECTORIZE
    with slp_vectorize() as on:
        assert on and cfg.SLP_VECTORIZE == 1
    assert cfg.SLP_VECTORIZE == before


def test_slp_switch_falls_back_without_the_setting(monkeypatch):
    import numba.core.config as cfg

    monkeypatch.delattr(cfg, "SLP_VECTORIZE")
    with slp_vectorize() as on:
        assert on is False


def test_lane_switch_turns_the_loop_vectoriser_off_for_lanes_only():
    import numba.core.config as cfg

    before = cfg.LOOP_VECTORIZE
    with slp_vectorize(1):
        assert cfg.LOOP_VECTORIZE == 1 and cfg.SLP_VECTORIZE == 1
    with slp_vectorize(8):
        assert cfg.LOOP_VECTORIZE == 0 and cfg.SLP_VECTORIZE == 1
    assert cfg.LOOP_VECTORIZE == before


def test_eight_lane_rail_step_packs_lanes_without_gathers():
    """The rail step of 8 lanes compiles to contiguous vector loads: a gather (the loop vectoriser packing rows
    instead of lanes) made the mass product two to eight times slower."""
    from settlecheck._kernels import jit_noalias
    from settlecheck._kernels.rail import banded_ldl_factor, newmark_coefficients, rail_free_step
    from settlecheck.model.kernel_records import RailFactor, RailState

    step = jit_noalias(rail_free_step.py_func, cache=False)  # uncached, so that its code can be inspected
    n_lanes, n = 8, 64
    band = np.zeros((4, n))
    band[0] = 4.0
    band[1, :-1] = -1.0
    lower, dinv = np.zeros((4, n)), np.zeros(n)
    assert banded_ldl_factor(band, lower, dinv) == 0
    mass = np.abs(band) * 0.1
    nm = newmark_coefficients(2e-4, 0.505, 0.25250625)
    u = np.linspace(0, 1, n * n_lanes)
    y = np.zeros(n * n_lanes)
    with slp_vectorize(n_lanes):
        factor = RailFactor(lower=lower, dinv=dinv, mass_band=mass, columns=None, half=0, twisted=None)
        rs = RailState(u=u, ud=u.copy(), udd=u.copy())
        step((0,) * n_lanes, factor, nm, rs, np.zeros_like(u), y, np.zeros_like(u))
    asm = step.inspect_asm(step.signatures[0])
    assert "vgather" not in asm and "vpgather" not in asm


@pytest.mark.parametrize("n_lanes", [1, 8])
def test_contact_newton_solves_the_hertz_equation_from_any_warm_start(n_lanes):
    """The lane Newton (on s = P^(1/3)) gives P = H(d0 - g P) to its tolerance for compressions, releases and
    warm starts far from the root, each lane independent of the others; P = 0 without compression."""
    from settlecheck._kernels.contact import hertz_newton_lanes

    rng = np.random.default_rng(11)
    g_h, g_c, p0 = 4.6e-8, 2.5e-10, 7e4  # Hertz constant [m/N^(2/3)], rail compliance [m/N], static load [N]
    tol = 1e-10 * p0
    for _ in range(300):
        d0 = rng.uniform(-3e-5, 3e-4, n_lanes)
        warm = rng.choice([0.0, p0, 5 * p0, 1e-3]) * rng.uniform(0.0, 2.0, n_lanes)
        work = np.zeros(8 * n_lanes)
        work[:n_lanes], work[2 * n_lanes : 3 * n_lanes] = d0, warm
        hertz_newton_lanes((0,) * n_lanes, work, g_c, g_h, tol)
        p = work[2 * n_lanes : 3 * n_lanes]
        delta = np.maximum(d0 - g_c * p, 0.0)
        assert np.all(np.abs(p - (delta / g_h) ** 1.5) <= 2 * tol)
        assert np.all(p[d0 <= 0] == 0.0) and np.all(p >= 0.0)
        if n_lanes > 1:  # lane 0 alone gives the same force
            one = np.zeros(8)
            one[0], one[2] = d0[0], warm[0]
            hertz_newton_lanes((0,), one, g_c, g_h, tol)
            assert one[2] == pytest.approx(p[0], rel=1e-13, abs=1e-9)


def test_wheels_out_of_order_are_refused():
    # the kernel meets the wheels front to rear (the lane pass solves each as the back substitution reaches it)
    veh, st, x, profiles = _setup(1)
    order = np.arange(veh.wheel_offset.size)[::-1]
    swapped = dataclasses.replace(veh, wheel_offset=veh.wheel_offset[order])
    with pytest.raises(ValueError, match="front to rear"):
        run_lanes(swapped, chn60_track(), st, x[0], 0.025, profiles, 300 / 3.6, -80.0, 0.1, Numerics())
