"""Pier deformation as a vector (docs/pier-deformation.md): per-rail vertical and lateral rail deformation against
an FE rail to 1e-9, the lateral rail against the beam on elastic foundation, tilt -> cross level, and the
symmetric input (no lateral displacement, no tilt) equal to the vertical-only excitation."""

from __future__ import annotations

import numpy as np
import pytest

from settlecheck.config import library
from settlecheck.config.project import AnalysisSpec
from settlecheck.excitation import geometry as G
from settlecheck.excitation import mapping as M
from settlecheck.excitation.deformation import (
    RAIL_CENTRE_SPACING,
    SupportDeformation,
    cross_from_tilt,
    cross_level,
    rail_deformations,
)

RAIL = library.load("rails", "chn60")
FAST = library.load("fasteners", "double_block_default")
G32 = library.load("girders", "pc_box_32m")
EI, KP, LF = RAIL.bending_stiffness, FAST.stiffness, FAST.spacing
A = AnalysisSpec()
EI_Z, K_Y = A.rail_lateral_bending_stiffness, A.fastener_lateral_stiffness


def line(n=3, gap=0.1):
    geom = G.line_geometry([G32] * n, gap)
    return geom, M.rail_domain(geom, LF, 40.0)


def test_lateral_data_are_the_spatial_models():
    # CHN60 E I_z = 2.059e11 x 5.24e-6 N m^2, lateral pad 30 MN/m per rail seat (docs/spatial.md)
    assert EI_Z == pytest.approx(2.059e11 * 5.24e-6, rel=1e-3)
    assert K_Y == pytest.approx(30e6)


def test_per_rail_vertical_and_lateral_equal_fe():
    geom, dom = line(3)
    s = np.array([0.0, 0.004, 0.0, 0.0])
    c = cross_from_tilt(np.array([0.0, 1.5e-3, 0.0, 0.0]))
    y = np.array([0.0, 0.0, 0.006, 0.0])
    for epb in (2,):
        xn, w_left = M.rail_deformation_fe(dom, geom, s + c / 2, KP, EI, epb)
        _, w_right = M.rail_deformation_fe(dom, geom, s - c / 2, KP, EI, epb)
        _, w_lat = M.rail_deformation_fe(dom, geom, y, K_Y, EI_Z, epb)
        r = rail_deformations(dom, geom, SupportDeformation(s, y, c), KP, EI, K_Y, EI_Z, xn)
        assert np.max(np.abs(r[:, 0] - w_left)) < 1e-9 * 0.004
        assert np.max(np.abs(r[:, 1] - w_right)) < 1e-9 * 0.004
        assert np.max(np.abs(r[:, 2] - w_lat)) < 1e-9 * 0.006
        assert np.array_equal(r[:, 2], r[:, 3])  # both rails on the same laterally rigid girder


def test_tilt_maps_to_cross_level_of_the_rail_spacing():
    geom, dom = line(3)
    tilt = 1e-3  # left side up
    c = cross_from_tilt(np.array([0.0, tilt, tilt, 0.0]))
    assert c[1] == pytest.approx(-tilt * RAIL_CENTRE_SPACING)
    x = np.linspace(-10, geom.end + 10, 900)
    r = rail_deformations(dom, geom, SupportDeformation(np.zeros(4), np.zeros(4), c), KP, EI, K_Y, EI_Z, x)
    # antisymmetric across the track, the mean vertical profile is zero
    assert np.max(np.abs(r[:, 0] + r[:, 1])) < 1e-15
    # on the middle girder (both bearings tilted) the rails follow: cross level -tilt * spacing
    mid = (x > geom.starts[1] + 8) & (x < geom.starts[1] + geom.lengths[1] - 8)
    assert np.allclose(cross_level(r)[mid], -tilt * RAIL_CENTRE_SPACING, rtol=0, atol=1e-3 * tilt)
    assert np.max(r[mid, 0]) < 0 < np.min(r[mid, 1])  # the left rail is lifted (z down)


def boef_kink(x, kink, beta):
    """Deflection minus foundation displacement of an infinite beam on a Winkler foundation whose displacement
    has a slope change ``kink`` at x = 0 [m]: kink / (4 beta) e^(-beta|x|) (cos beta|x| - sin beta|x|)."""
    b = beta * np.abs(x)
    return kink / (4 * beta) * np.exp(-b) * (np.cos(b) - np.sin(b))


@pytest.mark.parametrize("spacing", [0.2, 0.1])
def test_lateral_rail_follows_a_kink_like_a_beam_on_elastic_foundation(spacing):
    # the lateral pads smeared over the fastener spacing: k = K_Y / LF per metre; finer seats of the same
    # smeared stiffness converge to the continuous beam (error ~ (beta * spacing)^2)
    k_line = K_Y / LF
    beta = (k_line / (4 * EI_Z)) ** 0.25
    n = int(round(60 / spacing))
    dom = M.RailDomain(-30.0, 30.0, -30.0 + (np.arange(n) + 0.5) * spacing)
    kink = 1e-3
    u = kink * np.maximum(dom.x_fasteners, 0.0)  # foundation (girder) displacement with a kink at x = 0
    forces = M.fastener_forces(dom, u, k_line * spacing, EI_Z)
    xs = dom.x_fasteners - dom.x_left
    w = M.influence(xs, xs, dom.length, EI_Z) @ forces
    near = np.abs(dom.x_fasteners) < 8.0
    err = np.max(np.abs((w - u)[near] - boef_kink(dom.x_fasteners[near], kink, beta)))
    peak = kink / (4 * beta)
    assert err < 0.2 * (beta * spacing) ** 2 * peak  # measured 1.1 % (0.2 m), 0.28 % (0.1 m): second order
    assert err > 0.05 * (beta * spacing) ** 2 * peak  # the discrete seats are not the continuum: a real error


def project_text(line_extra: str = "", extra: str = "", model: str = "spatial") -> str:
    from tests.conftest import one_car_project

    text = one_car_project(name="deform", speeds="300", realizations=1, extra=f'model = "{model}"\n' + extra)
    return text.replace("settled_pier = 1\n", "settled_pier = 1\n" + line_extra)


def write(tmp_path, text):
    f = tmp_path / "p.toml"
    f.write_text(text)
    return f


def line_context(tmp_path, line_extra=""):
    """The line context of the small project (no spatial train built: the excitation needs none)."""
    from settlecheck.analysis.context import LineContext
    from settlecheck.config.project import load_project

    rp = load_project(write(tmp_path, project_text(line_extra)))
    return LineContext(rp, rp.lines[0], 26.0)


def test_zero_lateral_and_zero_tilt_give_the_vertical_only_excitation_bit_for_bit(tmp_path):
    plain = line_context(tmp_path)
    zero = line_context(tmp_path, "lateral_profile_mm = [0, 0, 0, 0]\ntilt_profile_mrad = [0, 0, 0, 0]\n")
    for d, real in ((0.0, None), (0.004, 0)):
        assert np.array_equal(plain.rail_excitation(d, real), zero.rail_excitation(d, real))


def test_a_given_lateral_displacement_and_tilt_reach_the_rails(tmp_path):
    plain = line_context(tmp_path)
    lc = line_context(tmp_path, "lateral_profile_mm = [0, 5, 0, 0]\ntilt_profile_mrad = [0, 1, 0, 0]\n")
    diff = lc.rail_excitation(0.0, None) - plain.rail_excitation(0.0, None)
    x_pier = lc.geom.support_x[1]
    at = np.argmin(np.abs(lc.profile_x - x_pier))
    l_ratio = 1 + G.line_geometry(lc.line.girders, 0.1).offsets[0] / lc.line.girders[0].span
    # lateral: the girder ends over the pier move by 5 mm (1 + l_b1 / l_b0); the rail follows within its pads
    assert diff[at, 2] == pytest.approx(0.005 * l_ratio, rel=0.02) and diff[at, 3] == diff[at, 2]
    # tilt 1 mrad, left side up: cross level -1.51 mm at the pier, the mean vertical unchanged
    assert diff[at, 0] - diff[at, 1] == pytest.approx(-1e-3 * RAIL_CENTRE_SPACING * l_ratio, rel=0.02)
    assert np.max(np.abs(diff[:, 0] + diff[:, 1])) < 1e-15


@pytest.mark.parametrize(
    ("line_extra", "extra", "model", "key"),
    [
        ("lateral_profile_mm = [0, 5, 0]\n", "", "spatial", "line[0].lateral_profile_mm"),
        ("tilt_profile_mrad = [0, 25, 0, 0]\n", "", "spatial", "line[0].tilt_profile_mrad"),
        (
            "tilt_profile_mrad = [0, 1, 0, 0]\ncross_settlement_profile_mm = [0, 1, 0, 0]\n",
            "",
            "spatial",
            "line[0].cross_settlement_profile_mm",
        ),
        ("lateral_profile_mm = [0, 5, 0, 0]\n", "", "vertical", "line[0].lateral_profile_mm"),
        ("", '[deformation]\ncomponents = ["lateral", "twist"]\n', "spatial", "deformation.components"),
        (
            "",
            '[deformation]\ncomponents = ["tilt"]\ntilt_range_mrad = [2, 1]\n',
            "spatial",
            "deformation.tilt_range_mrad",
        ),
        ("", '[deformation]\ncomponents = ["lateral"]\n', "vertical", "deformation"),
    ],
)
def test_bad_deformation_input_is_exit_2_naming_the_key(tmp_path, line_extra, extra, model, key):
    from click.testing import CliRunner

    from settlecheck.cli import main

    f = write(tmp_path, project_text(line_extra, extra, model))
    r = CliRunner().invoke(main, ["validate", str(f)])
    assert r.exit_code == 2, r.output
    assert key in r.output and "Traceback" not in r.output


def test_a_lateral_displacement_in_metres_or_a_tilt_in_radians_gets_a_plausibility_note(tmp_path):
    from click.testing import CliRunner

    from settlecheck.cli import main

    small = "lateral_profile_mm = [0, 0.003, 0, 0]\ntilt_profile_mrad = [0, 0, 0.0005, 0]\n"
    r = CliRunner().invoke(main, ["validate", str(write(tmp_path, project_text(small, "")))])
    assert r.exit_code == 0, r.output
    assert "line[0].lateral_profile_mm: value 0.003 mm is below 0.01 mm" in r.stderr and "3 mm?" in r.stderr
    assert "line[0].tilt_profile_mrad: value 0.0005 mrad is below 0.01 mrad" in r.stderr and "0.5 mrad?" in r.stderr
    meant = "lateral_profile_mm = [0, 3, 0, 0]\ntilt_profile_mrad = [0, 0, 0.5, 0]\n"
    (tmp_path / "ok").mkdir()
    r = CliRunner().invoke(main, ["validate", str(write(tmp_path / "ok", project_text(meant, "")))])
    assert r.exit_code == 0 and "note:" not in r.stderr
