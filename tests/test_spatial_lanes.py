"""Spatial lanes: several spatial runs of one group advanced by one kernel call equal the single run, lane by lane
(docs/kernels.md, 'Lanes')."""

from __future__ import annotations

import numpy as np
import pytest

from settlecheck.analysis.simulate import Numerics
from settlecheck.analysis.spatial_simulate import LateralTrack, run_spatial, run_spatial_lanes
from settlecheck.config import library
from settlecheck.config.library import G_ACCEL
from settlecheck.contact.geometry import contact_table
from settlecheck.contact.profiles import profile
from settlecheck.excitation import geometry as G
from settlecheck.excitation import irregularity as irr
from settlecheck.excitation.rails import rail_excitation
from settlecheck.model.coupled import fastener_positions, structure_on_grid, track_model
from settlecheck.model.spatial_coupled import (
    FASTENER_LATERAL_DAMPING,
    FASTENER_LATERAL_STIFFNESS,
    RAIL_LATERAL_BENDING_STIFFNESS,
    contact_arrays,
    lane_stack,
    spatial_train_model,
)
from settlecheck.model.spatial_vehicle import spatial_car

DX = 0.025
CHANNELS = (
    "carbody_acc",
    "bogie_acc",
    "wheel_force",
    "girder_disp",
    "girder_acc",
    "rail_disp",
    "wheel_lateral_force",
    "carbody_lat_acc",
    "wheelset_shift",
    "girder_modal_acc",
)


@pytest.fixture(scope="module")
def case():
    sp = library.load("spatial_vehicles", "crh380a_spatial")
    cars = library.load("vehicles", "crh380a").car_sequence(1)
    table = contact_table(
        profile(sp.wheel_profile),
        profile(sp.rail_profile),
        nominal_radius=cars[0].wheel_radius,
        rolling_circle_spacing=sp.rolling_circle_spacing,
        y_max=0.012,
        dy=1e-4,
    )
    train = spatial_train_model(tuple(spatial_car(c, sp.car) for c in cars), cars, sp.rolling_circle_spacing / 2)
    rail, fast = library.load("rails", "chn60"), library.load("fasteners", "double_block_default")
    g = library.load("girders", "pc_box_32m")
    girders = (g,) * 3
    geom = G.line_geometry(girders, 0.1)
    x = np.arange(-150.0, 400.0, DX)
    st = structure_on_grid(geom, girders, fastener_positions(fast.spacing, -150.0, 400.0))
    lateral = LateralTrack(RAIL_LATERAL_BENDING_STIFFNESS, FASTENER_LATERAL_STIFFNESS, FASTENER_LATERAL_DAMPING)
    return dict(train=train, contact=contact_arrays(table), track=track_model(rail, fast), lateral=lateral, st=st, x=x)


def _sample(spectrum, x, realization):
    s = irr.generate_sample(library.load("spectra", spectrum), (2.0, 120.0), x[0], x[-1] - x[0], DX, 7, realization)
    ramp = np.clip(x / 30.0, 0.0, 1.0)
    return s.z[: len(x)] * 0.5 * (1 - np.cos(np.pi * ramp))


def _excitations(x):
    """Four runs of one group: a settlement-like dip of the left rail only, two irregularity realizations on
    every component, and one realization four times rougher than the others (the lane that differs most)."""
    dip = 4e-3 * np.where((x > 30) & (x < 60), 0.5 * (1 - np.cos(2 * np.pi * (x - 30) / 30)), 0.0)
    zero = np.zeros_like(x)
    out = [rail_excitation(zero, zero, zero, zero)]
    out[0][:, 0] += dip
    for k, scale in ((0, 1.0), (1, 1.0), (2, 4.0)):
        comps = [scale * _sample(f"tbt3352_{c}", x, 10 * k + i) for i, c in enumerate(("vertical", "alignment"))]
        comps += [scale * _sample(f"tbt3352_{c}", x, 10 * k + 2 + i) for i, c in enumerate(("cross_level", "gauge"))]
        out.append(rail_excitation(*comps))
    out[1][:, 1] += 0.5 * dip  # a settlement under one rail more than the other, on top of the irregularity
    return out


def _channel_errors(a, b):
    for c in CHANNELS:
        x, y = getattr(a, c), getattr(b, c)
        assert x.shape == y.shape, c
        # accelerations are force balances of order m g: their rounding scales with g, not the dynamic peak
        scale = max(np.max(np.abs(y)), G_ACCEL if c.endswith("_acc") else 0.0)
        yield c, np.max(np.abs(x - y)) / scale if scale > 0 else np.max(np.abs(x - y))


def test_each_spatial_lane_equals_the_single_run(case):
    exc = _excitations(case["x"])
    args = (case["train"], case["contact"], case["track"], case["lateral"], case["st"], case["x"][0], DX)
    speed, x0, dur = 300 / 3.6, -40.0, 1.2
    lanes = run_spatial_lanes(*args, exc, speed, x0, dur, Numerics(), [f"p{k}" for k in range(len(exc))])
    assert [r.label for r in lanes] == ["p0", "p1", "p2", "p3"]
    pair = run_spatial_lanes(*args, [exc[3], exc[0]], speed, x0, dur, Numerics(), ["p3", "p0"])  # two lanes
    for k, e in enumerate(exc):
        single = run_spatial(*args, e, speed, x0, dur, Numerics(), "single")
        for c, err in _channel_errors(lanes[k], single):
            assert err <= 1e-12, (k, c, err)
        if k in (0, 3):
            for c, err in _channel_errors(pair[0 if k == 3 else 1], single):
                assert err <= 1e-12, ("pair", k, c, err)
    # the lanes really differ: the rough lane's lateral forces are far above the smooth lane's
    y_smooth = np.abs(lanes[0].wheel_lateral_force - lanes[0].wheel_lateral_force[-1]).max()
    y_rough = np.abs(lanes[3].wheel_lateral_force - lanes[3].wheel_lateral_force[-1]).max()
    assert y_rough > 10 * y_smooth > 0
    assert np.abs(lanes[1].wheel_force - lanes[2].wheel_force).max() > 1e3  # [N]


def test_lane_stack_puts_the_lanes_innermost():
    a, b = np.arange(6.0), 10 + np.arange(6.0)
    assert np.array_equal(lane_stack([a, b], 2), [0, 1, 10, 11, 2, 3, 12, 13, 4, 5, 14, 15])
    assert np.array_equal(lane_stack([a, b], 1)[:4], [0, 10, 1, 11])


def test_excitations_of_other_grids_are_refused(case):
    args = (case["train"], case["contact"], case["track"], case["lateral"], case["st"], case["x"][0], DX)
    exc = np.zeros((len(case["x"]), 4))
    with pytest.raises(ValueError, match="same grid"):
        run_spatial_lanes(*args, [exc, exc[:-1]], 80.0, -40.0, 0.1, Numerics())
    with pytest.raises(ValueError, match="one label per excitation"):
        run_spatial_lanes(*args, [exc, exc], 80.0, -40.0, 0.1, Numerics(), ["only one"])
    assert run_spatial_lanes(*args, [], 80.0, -40.0, 0.1, Numerics()) == []


def test_spatial_lane_chunks_cover_every_run_once():
    from settlecheck.analysis.simulate import lane_chunks
    from settlecheck.analysis.spatial_simulate import SPATIAL_LANE_COUNTS

    for n in range(1, 14):
        chunks = lane_chunks(n, SPATIAL_LANE_COUNTS)
        assert all(c in SPATIAL_LANE_COUNTS for _, c in chunks)
        assert [first + k for first, c in chunks for k in range(c) if first + k < n] == list(range(n))
        assert sum(c for _, c in chunks) - n < SPATIAL_LANE_COUNTS[-1]  # padding below one call


def test_a_diverging_lane_names_its_own_case(case):
    """A lane whose excitation is far outside the model's range (a 60 mm bump over 0.4 m under both rails) stops
    the call with the error of that lane's case, not of the lane beside it."""
    from settlecheck.errors import NumericalError

    x = case["x"]
    args = (case["train"], case["contact"], case["track"], case["lateral"], case["st"], x[0], DX)
    smooth = np.zeros((len(x), 4))
    bump = smooth.copy()
    bump[:, :2] = -0.06 * ((x > 5.0) & (x < 5.4))[:, None]  # z positive down: a bump rises 60 mm
    with pytest.raises(NumericalError, match=r"^rough: simulation diverged"):
        run_spatial_lanes(*args, [smooth, bump, smooth], 300 / 3.6, -40.0, 0.8, Numerics(), ["a", "rough", "b"])
