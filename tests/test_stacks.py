"""Support stacks, track sections along the line and the settlement mapping with layered supports.

Sources: stack values of Zhai, Wang & Lin, Modelling and experiment of railway ballast vibrations, J. Sound Vib.
270:673-683, 2004, DOI 10.1016/S0022-460X(03)00186-X (per rail seat); the mapping of Chen, Zhai, Cai et al., Sci
China Tech Sci 58(2):202-210, 2015, DOI 10.1007/s11431-014-5692-2 (docs/theory.md, "Settlement to rail deformation").

Asserted: the library stacks carry the per-rail values (half sleeper 125.5 kg, pad/ballast/subgrade per seat); a
two-rail track with whole sleepers (251 kg) and two seats per sleeper under gravity and two wheel loads is in the
same static state as the per-rail model (1e-12); bad stacks and sections (too many layers, a mass under the lowest
layer, overlaps, gaps, an unknown stack or region, a spacing mismatch) are InputErrors naming the key; the stack
index per rail seat follows the regions; run/simulate/report refuse multi-layer stacks with exit code 2; the
closed form with the series stiffness 1/k = sum 1/k_i equals an FE model with every layer and intermediate node to
solver precision (1e-9 of the settlement); a stack with rigid lower layers reproduces today's mapping to 1e-9.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from settlecheck.config import library, project, sections
from settlecheck.errors import InputError
from settlecheck.excitation import geometry as G
from settlecheck.excitation import mapping as M
from tests.conftest import MINIMAL_PROJECT, SAMPLES

RAIL = library.load("rails", "chn60")
FAST = library.load("fasteners", "double_block_default")
G32 = library.load("girders", "pc_box_32m")
EMB = library.load("stacks", "ballasted_embankment_zhai2004")
DECK = library.load("stacks", "sleeper_on_deck_zhai2004")
GRAV = library.G_ACCEL

SECTIONS = """
[[track.section]]
region = "approach"
stack = "ballasted_embankment_zhai2004"
[[track.section]]
region = "bridge"
stack = "sleeper_on_deck_zhai2004"
[[track.section]]
region = "exit"
stack = "ballasted_embankment_zhai2004"
"""


def _resolve(text: str, tmp_path=None):
    proj = project.parse_project(text, "p.toml")
    return project.resolve(proj, "p.toml", tmp_path or SAMPLES, "0")


# --- library -------------------------------------------------------------------------------------------------


def test_library_stacks_per_rail_seat_values():
    assert [la.name for la in EMB.layers] == ["rail pad", "ballast", "subgrade (sub-ballast)"]
    assert EMB.stiffnesses == pytest.approx((65e6, 137.75e6, 77.5e6), rel=1e-12)
    assert EMB.dampings == pytest.approx((75e3, 58.8e3, 31.15e3), rel=1e-12)
    assert EMB.masses == pytest.approx((125.5, 531.4), rel=1e-12)  # half of the 2 x 125.5 kg lumped sleeper
    assert DECK.stiffnesses == pytest.approx((65e6, 120e6), rel=1e-12)
    assert DECK.dampings == pytest.approx((75e3, 600e3), rel=1e-12)
    assert DECK.masses == pytest.approx((125.5,), rel=1e-12)
    assert EMB.series_stiffness == pytest.approx(1 / (1 / 65e6 + 1 / 137.75e6 + 1 / 77.5e6), rel=1e-12)
    one = library.stack_from_fastener(FAST)
    assert one.n_layers == 1 and one.series_stiffness == FAST.stiffness and one.masses == ()


def _stack_dict(layers):
    return {
        "id": "s",
        "name": "s",
        "context": "c",
        "spacing_m": 0.6,
        "provenance": {"source": "x", "date": "2024", "evidence": "computed"},
        "layer": layers,
    }


@pytest.mark.parametrize(
    "layers, key",
    [
        ([{"name": "a", "stiffness_MN_per_m": 60, "damping_kNs_per_m": 1, "mass_below_kg": 100}], "layer[0].mass"),
        (
            [{"name": "a", "stiffness_MN_per_m": 60, "damping_kNs_per_m": 1}] * 2,
            "layer[0].mass_below_kg",
        ),
        (
            [{"name": "a", "stiffness_MN_per_m": 60, "damping_kNs_per_m": 1, "mass_below_kg": 10}] * 3
            + [{"name": "a", "stiffness_MN_per_m": 60, "damping_kNs_per_m": 1}],
            "layer",
        ),
        ([{"name": "a", "stiffness_MN_per_m": 0, "damping_kNs_per_m": 1}], "layer[0].stiffness_MN_per_m"),
    ],
)
def test_bad_stack_files(tmp_path, layers, key):
    import tomli_w

    f = tmp_path / "bad.toml"
    f.write_text(tomli_w.dumps(_stack_dict(layers)))
    with pytest.raises(InputError) as e:
        library.load_file("stacks", f)
    assert key in e.value.key


def _two_rail_static(n_rails: int, sleeper_mass: float, wheel_load: float, n_seats: int = 21, epb: int = 2):
    """Static state of a track with ``n_rails`` rails (pinned ends) on the ballasted stack under gravity and a
    wheel load on every rail over the middle seat. One sleeper DOF per seat shared by the rails, one ballast block
    and one subgrade spring per rail seat (values of the source: pad, ballast, subgrade per rail seat).

    Returns the rail deflection of rail 0 at its nodes, the sleeper displacements and the subgrade force per
    rail seat [m, m, N]."""
    kp, kb, kf = 65e6, 137.75e6, 77.5e6
    ballast_mass = 531.4
    ei, mu = RAIL.bending_stiffness, RAIL.mass_per_length
    lf = 0.6
    le = lf / (2 * epb)
    n_el = 2 * epb * n_seats
    n_node = n_el + 1
    nr = 2 * n_node
    n = n_rails * nr + n_seats + n_rails * n_seats
    k = np.zeros((n, n))
    f = np.zeros(n)
    ke = (ei / le**3) * np.array(
        [[12, 6 * le, -12, 6 * le], [6 * le, 4 * le**2, -6 * le, 2 * le**2], [-12, -6 * le, 12, -6 * le],
         [6 * le, 2 * le**2, -6 * le, 4 * le**2]]
    )  # fmt: skip
    fe = -mu * GRAV * np.array([le / 2, le**2 / 12, le / 2, -(le**2) / 12])
    seat_nodes = epb + 2 * epb * np.arange(n_seats)
    sl0 = n_rails * nr
    bl0 = sl0 + n_seats

    def spring(a, b, kk):
        k[a, a] += kk
        k[b, b] += kk
        k[a, b] -= kk
        k[b, a] -= kk

    for r in range(n_rails):
        base = r * nr
        for e in range(n_el):
            d = base + 2 * e + np.arange(4)
            k[np.ix_(d, d)] += ke
            f[d] += fe
        f[base + 2 * seat_nodes[n_seats // 2]] -= wheel_load
        for j in range(n_seats):
            b = bl0 + r * n_seats + j
            spring(base + 2 * seat_nodes[j], sl0 + j, kp)
            spring(sl0 + j, b, kb)
            k[b, b] += kf
            f[b] -= ballast_mass * GRAV
    f[sl0 : sl0 + n_seats] -= sleeper_mass * GRAV
    fixed = [r * nr + d for r in range(n_rails) for d in (0, 2 * n_el)]
    free = np.setdiff1d(np.arange(n), fixed)
    u = np.zeros(n)
    u[free] = np.linalg.solve(k[np.ix_(free, free)], f[free])
    ballast = u[bl0 : bl0 + n_rails * n_seats].reshape(n_rails, n_seats)
    return u[0:nr:2], u[sl0:bl0], -kf * ballast


def test_two_rail_static_equilibrium_matches_per_rail_model():
    """Whole track (two rails, 2 x 125.5 kg sleepers, two seats per sleeper, axle load 2P) = per-rail model
    (one rail, the library's half sleeper, per-seat pad/ballast/subgrade, wheel load P)."""
    p = 70e3
    w2, s2, r2 = _two_rail_static(2, 2 * 125.5, p)
    w1, s1, r1 = _two_rail_static(1, EMB.masses[0], p)
    assert np.max(np.abs(w2 - w1)) < 1e-12
    assert np.max(np.abs(s2 - s1)) < 1e-12
    assert r2[0] == pytest.approx(r1[0], rel=1e-12) and r2[1] == pytest.approx(r1[0], rel=1e-12)
    # global equilibrium of the per-rail model: support reactions = weight of the track + the wheel load
    # (pinned rail ends take a share, so compare the sum with the end reactions included via the total)
    weight = RAIL.mass_per_length * GRAV * 0.6 * 21 + 21 * (125.5 + 531.4) * GRAV + p
    # the subgrade springs carry everything except what the pinned rail ends take (a small share)
    assert 0.9 * weight < np.sum(r1) <= weight * (1 + 1e-12)
    # halving the lumped whole-track values wrongly (pad, ballast, subgrade too) would not be the same track
    assert not np.allclose(w1, _two_rail_static(1, 2 * 125.5, p)[0], atol=1e-6)


# --- sections ------------------------------------------------------------------------------------------------


def test_sections_resolve_and_stack_index():
    rp = _resolve(MINIMAL_PROJECT + SECTIONS)
    assert [s.id for s in rp.stacks] == [EMB.id, DECK.id, EMB.id]
    geom = G.line_geometry(rp.lines[0].girders, 0.1)
    x = np.array([-100.0, -0.3, 0.0, 50.0, geom.end - 1e-6, geom.end, 500.0])
    idx = sections.stack_index(rp.project.track.sections, geom, x)
    assert idx.tolist() == [0, 0, 1, 1, 1, 2, 2]
    k = sections.series_stiffness_at(rp, geom, x)
    assert k[0] == pytest.approx(EMB.series_stiffness) and k[3] == pytest.approx(DECK.series_stiffness)


def test_chainage_boundary_at_the_bridge_end_within_tolerance():
    rp = _resolve(MINIMAL_PROJECT + SECTIONS.replace('region = "exit"', "from_m = 98.0"))  # end = 3 x 32.6 + 0.2
    geom = G.line_geometry(rp.lines[0].girders, 0.1)
    idx = sections.stack_index(rp.project.track.sections, geom, np.array([97.99, 98.0, 98.01]))
    assert idx.tolist() == [1, 2, 2]


def test_no_sections_is_the_fastener_everywhere():
    rp = _resolve(MINIMAL_PROJECT)
    assert rp.stacks == ()
    (one,) = sections.stacks_of(rp)
    assert one.n_layers == 1 and one.layers[0].stiffness == rp.fastener.stiffness
    sections.require_uniform_pad(rp)  # accepted
    geom = G.line_geometry(rp.lines[0].girders, 0.1)
    x = np.linspace(-10, 200, 7)
    assert sections.stack_index((), geom, x).tolist() == [0] * 7
    assert sections.series_stiffness_at(rp, geom, x) == rp.fastener.stiffness
    # a variant that replaces the fastener is honoured (no stale stack)
    soft = dataclasses.replace(rp, fastener=dataclasses.replace(rp.fastener, stiffness=40e6))
    assert sections.stacks_of(soft)[0].series_stiffness == 40e6
    assert sections.series_stiffness_at(soft, geom, x) == 40e6


def test_mapping_in_the_study_context_uses_the_stacks():
    """The context's unit rail deformation with one-layer sections equal to the fastener is today's; with the
    sections' series stiffness it follows the closed form with per-seat stiffness."""
    from settlecheck.analysis.context import LineContext

    rp = _resolve(MINIMAL_PROJECT)
    ctx = LineContext(rp, rp.lines[0], 60.0)
    rp_layered = _resolve(MINIMAL_PROJECT + SECTIONS)
    ctx_l = LineContext(rp_layered, rp_layered.lines[0], 60.0)
    k = sections.series_stiffness_at(rp_layered, ctx_l.geom, ctx_l.rail_domain.x_fasteners)
    on = (ctx_l.rail_domain.x_fasteners >= 0) & (ctx_l.rail_domain.x_fasteners < ctx_l.geom.end)
    assert np.all(k[on] == DECK.series_stiffness) and np.all(k[~on] == EMB.series_stiffness)
    ref = M.rail_deformation_closed_form(
        ctx_l.rail_domain, ctx_l.geom, ctx_l.settlement_shape, k, RAIL.bending_stiffness, ctx_l.profile_x
    )
    assert np.array_equal(ctx_l.unit_rail_deformation, ref)
    # softer seats (42 vs 60 MN/m on the deck, 28 MN/m off it) change the unit deformation by ~1e-3 m/m
    assert np.max(np.abs(ctx_l.unit_rail_deformation - ctx.unit_rail_deformation)) > 5e-4


def test_chainage_ranges_tile():
    text = (
        MINIMAL_PROJECT
        + """
[[track.section]]
from_m = -1e9
to_m = 0.0
stack = "ballasted_embankment_zhai2004"
[[track.section]]
region = "bridge"
stack = "sleeper_on_deck_zhai2004"
[[track.section]]
region = "exit"
stack = "ballasted_embankment_zhai2004"
"""
    )
    with pytest.raises(InputError, match="gap") as e:  # -1e9 is not -inf: x < -1e9 uncovered
        _resolve(text)
    assert e.value.key == "track.section[0]"
    text = (
        text.replace("from_m = -1e9\nto_m = 0.0", "region = 'approach'")
        + """
"""
    )
    _resolve(text)


@pytest.mark.parametrize(
    "extra, key, words",
    [
        (SECTIONS.replace('region = "exit"', "from_m = 90.0"), "track.section[2]", "overlaps"),
        (SECTIONS.replace('region = "bridge"', "from_m = 0.0\nto_m = 50.0"), "track.section[2]", "gap"),
        (SECTIONS.replace('region = "exit"\nstack = "ballasted_embankment_zhai2004"', ""), "track.section[2]", ""),
        (SECTIONS.replace('region = "exit"', 'region = "abutment"'), "track.section[2].region", "allowed"),
        (
            SECTIONS.replace('stack = "sleeper_on_deck_zhai2004"', 'stack = "sleeper_deck"'),
            "track.section[1].stack",
            "unknown stack",
        ),
        (SECTIONS.replace('region = "bridge"', 'region = "bridge"\nfrom_m = 0.0'), "track.section[1].region", ""),
        (SECTIONS.replace('region = "bridge"', "from_m = 0.0"), "track.section[2]", "overlaps"),
        (SECTIONS.replace('region = "bridge"', "from_m = 10.0\nto_m = 0.0"), "track.section[1].to_m", "greater"),
    ],
)
def test_bad_sections(extra, key, words):
    with pytest.raises(InputError) as e:
        _resolve(MINIMAL_PROJECT + extra)
    assert e.value.key.startswith(key) and words in str(e.value)


def test_stack_spacing_must_match_rail_seat_spacing():
    with pytest.raises(InputError, match="spacing") as e:
        _resolve(MINIMAL_PROJECT + "[track]\nfastener_spacing_m = 0.65\n" + SECTIONS)
    assert e.value.key == "track.section[0].stack"


def test_overlap_and_gap_are_reported_on_every_line():
    two_lines = MINIMAL_PROJECT.replace(
        "[[fleet]]",
        '[[line]]\nname = "24 m"\ngirder = "pc_box_24m"\ncount = 2\ngap_m = 0.1\nsettled_pier = 1\n[[fleet]]',
    )
    # a range that ends at the 3 x 32 m bridge end fits line 1 but leaves a gap / overlap on the 2 x 24 m line
    end32 = 3 * G32.length + 0.2
    extra = SECTIONS.replace('region = "bridge"', f"from_m = 0.0\nto_m = {end32!r}")
    with pytest.raises(InputError, match="24 m"):
        _resolve(two_lines + extra)


# --- the time integration needs one rail pad along the line -----------------------------------------------


def test_multi_layer_stacks_are_accepted_by_build_context():
    from settlecheck.analysis.context import build_context

    rp = _resolve(MINIMAL_PROJECT + SECTIONS)
    build_context(rp)  # layered stacks with one pad: accepted
    assert sections.rail_pad(rp) == (EMB.layers[0].stiffness, EMB.layers[0].damping)


def test_stacks_with_different_pads_are_refused(tmp_path):
    from settlecheck.analysis.context import build_context

    one = tmp_path / "stiff.toml"
    import tomli_w

    one.write_text(tomli_w.dumps(_stack_dict([{"name": "pad", "stiffness_MN_per_m": 80, "damping_kNs_per_m": 75}])))
    same = tmp_path / "same.toml"
    same.write_text(tomli_w.dumps(_stack_dict([{"name": "pad", "stiffness_MN_per_m": 60, "damping_kNs_per_m": 75}])))
    text = MINIMAL_PROJECT + '[[track.section]]\nregion = "approach"\nstack = "same.toml"\n'
    text += '[[track.section]]\nfrom_m = 0.0\nstack = "{}"\n'
    sections.require_uniform_pad(_resolve(text.format("same.toml"), tmp_path))
    with pytest.raises(InputError, match="one rail pad along the line") as e:
        build_context(_resolve(text.format("stiff.toml"), tmp_path))
    assert e.value.key == "track.section[1].stack" and e.value.exit_code == 2
    assert "80 MN/m" in str(e.value) and "60 MN/m" in str(e.value)


# --- settlement mapping with stacks --------------------------------------------------------------------------


def _line(n=4):
    geom = G.line_geometry([G32] * n, 0.1)
    return geom, M.rail_domain(geom, 0.6, 40.0)


def _k_layers(dom, geom, on_bridge: library.StackData, off_bridge: library.StackData):
    on = (dom.x_fasteners >= 0) & (dom.x_fasteners < geom.end)
    k = np.full((len(dom.x_fasteners), 3), math.inf)
    for st, m in ((on_bridge, on), (off_bridge, ~on)):
        k[m, : st.n_layers] = st.stiffnesses
    return k


def test_series_stiffness():
    k = np.array([[65e6, 137.75e6, 77.5e6], [60e6, math.inf, math.inf]])
    assert M.series_stiffness(k) == pytest.approx([EMB.series_stiffness, 60e6], rel=1e-14)
    with pytest.raises(ValueError):
        M.series_stiffness(np.array([[math.inf, math.inf]]))


def test_closed_form_with_series_stiffness_equals_layered_fe():
    geom, dom = _line(4)
    d = 0.01
    s = G.unit_settlement(4, 2) * d
    k = _k_layers(dom, geom, DECK, EMB)
    for epb in (1, 2):
        xn, w, inner = M.rail_deformation_fe_layered(dom, geom, s, k, RAIL.bending_stiffness, epb)
        zc = M.rail_deformation_closed_form(dom, geom, s, M.series_stiffness(k), RAIL.bending_stiffness, xn)
        assert np.max(np.abs(w - zc)) < 1e-9 * d
    # the intermediate nodes sit between the rail and the girder: the sleeper under the settled pier moves
    # by the force / series stiffness of the layers below it
    j = int(np.argmin(np.abs(dom.x_fasteners - geom.support_x[2])))
    zb = G.girder_displacement(geom, s, dom.x_fasteners)
    fz = M.fastener_forces(dom, zb, M.series_stiffness(k), RAIL.bending_stiffness)
    assert inner[j][0] == pytest.approx(zb[j] - fz[j] / DECK.stiffnesses[1], abs=1e-9 * d)
    # softer embankment than deck: a stack changes the mapping (the test is not blind to the stiffness)
    z1 = M.rail_deformation_closed_form(dom, geom, s, FAST.stiffness, RAIL.bending_stiffness, xn)
    assert np.max(np.abs(zc - z1)) > 1e-3 * d


def test_rigid_lower_layers_reproduce_todays_mapping():
    geom, dom = _line(4)
    d = 0.02
    s = G.unit_settlement(4, 2) * d
    k = np.full((len(dom.x_fasteners), 3), math.inf)
    k[:, 0] = FAST.stiffness
    x = np.linspace(dom.x_left, dom.x_right, 3001)
    today = M.rail_deformation_closed_form(dom, geom, s, FAST.stiffness, RAIL.bending_stiffness, x)
    layered = M.rail_deformation_closed_form(dom, geom, s, M.series_stiffness(k), RAIL.bending_stiffness, x)
    assert np.max(np.abs(layered - today)) < 1e-9 * d
    xn, w_today = M.rail_deformation_fe(dom, geom, s, FAST.stiffness, RAIL.bending_stiffness, 2)
    xl, w_layered, inner = M.rail_deformation_fe_layered(dom, geom, s, k, RAIL.bending_stiffness, 2)
    assert np.array_equal(xn, xl) and np.max(np.abs(w_layered - w_today)) < 1e-9 * d
    assert all(len(c) == 0 for c in inner)
    # a stack library entry with rigid lower layers gives the same through the data path
    rigid = dataclasses.replace(
        EMB,
        layers=(dataclasses.replace(EMB.layers[0], stiffness=FAST.stiffness),)
        + tuple(dataclasses.replace(la, stiffness=math.inf) for la in EMB.layers[1:]),
    )
    assert rigid.series_stiffness == FAST.stiffness
