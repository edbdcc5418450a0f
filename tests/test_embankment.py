"""The embankment at the abutment (docs/embankment.md): the rail over a settled bed against the closed form of a
beam on an elastic foundation with a step of the foundation, the bed shapes, graded transition sections, the input
errors, and a zero embankment settlement equal to the study's own transition run."""

from __future__ import annotations

import numpy as np
import pytest
import tomli_w
from click.testing import CliRunner

from settlecheck.analysis import transition
from settlecheck.analysis.cases import Case, run_case
from settlecheck.analysis.context import build_context
from settlecheck.cli import main
from settlecheck.config import project
from settlecheck.errors import InputError
from settlecheck.excitation import embankment, mapping
from tests.conftest import SAMPLES

EI = 6.6e6
"""Bending stiffness of a rail of the order of CHN60 [N m^2] (any value: the closed form takes it)."""


def boef_step(x, e, k1, k2, ei):
    """Infinite beam on a Winkler foundation k1 (x < 0, its base settled by e) and k2 (x > 0, base fixed)
    [N/m^2]: w = e + exp(b1 x)(A cos b1 x + B sin b1 x) for x < 0, exp(-b2 x)(C cos b2 x + D sin b2 x) for
    x > 0, b = (k / 4EI)^(1/4); A..D from the continuity of w, w', w'', w''' at x = 0 [m]."""
    b1, b2 = (k1 / (4 * ei)) ** 0.25, (k2 / (4 * ei)) ** 0.25
    left = np.array([[1, 0], [b1, b1], [0, 2 * b1**2], [-2 * b1**3, 2 * b1**3]])
    right = np.array([[1, 0], [-b2, b2], [0, -2 * b2**2], [2 * b2**3, 2 * b2**3]])
    a, b, c, d = np.linalg.solve(np.hstack([left, -right]), [-e, 0.0, 0.0, 0.0])
    return np.where(
        x < 0,
        e + np.exp(b1 * x) * (a * np.cos(b1 * x) + b * np.sin(b1 * x)),
        np.exp(-b2 * x) * (c * np.cos(b2 * x) + d * np.sin(b2 * x)),
    )


def test_rail_over_a_settled_bed_with_a_foundation_step_matches_the_beam_on_elastic_foundation():
    """Seats 0.1 m apart (the discrete supports then act as the continuous foundation); the embankment's stack
    (28.1 MN/m per 0.6 m seat) before the abutment, the deck's (42.2 MN/m) after it."""
    lf, e = 0.1, 5e-3
    k1, k2 = 28.13e6 / 0.6, 42.16e6 / 0.6
    x = (np.arange(-300, 300) + 0.5) * lf
    k = np.where(x < 0, k1 * lf, k2 * lf)
    z_b = np.where(x < 0, e, 0.0)
    dom = mapping.seat_domain(x)
    xo = np.linspace(-10.0, 10.0, 201)
    w = mapping.rail_on_base(dom, z_b, (e, 0.0), k, EI, xo)
    assert np.max(np.abs(w - boef_step(xo, e, k1, k2, EI))) < 5e-4 * e
    # static equilibrium: no external load, so the seat forces sum to zero (the pinned ends carry nothing)
    forces = mapping.fastener_forces(dom, z_b - np.interp(x, [dom.x_left, dom.x_right], [e, 0.0]), k, EI)
    assert abs(forces.sum()) < 1e-9 * np.abs(forces).max()
    # far from the step the rail lies on its bed
    assert mapping.rail_on_base(dom, z_b, (e, 0.0), k, EI, np.array([-50.0, 50.0])) == pytest.approx([e, 0.0], abs=1e-9)


def test_without_a_step_the_rail_on_a_uniformly_settled_bed_moves_rigidly():
    x = (np.arange(-300, 300) + 0.5) * 0.6
    dom = mapping.seat_domain(x)
    w = mapping.rail_on_base(dom, np.full(x.shape, 7e-3), (7e-3, 7e-3), 28e6, EI, np.linspace(-100, 100, 51))
    assert w == pytest.approx(7e-3, abs=1e-12)


def test_parametric_bed_shapes_and_their_slopes():
    shape = embankment.BedShape("cosine", ("approach", "exit"), 4e-3, 20.0)
    end = 98.0
    u = embankment.bed_settlement(shape, np.array([-40.0, -20.0, -10.0, 0.0, 50.0, end, end + 10.0, end + 30.0]), end)
    assert u == pytest.approx([1.0, 1.0, 0.5, 0.0, 0.0, 0.0, 0.5, 1.0])
    for smp in embankment.bed_samples(shape, end):
        assert np.max(np.abs(smp.slope)) == pytest.approx(np.pi / (2 * 20.0), rel=1e-12)  # at r = L/2
        # the slope is dw/dx: the bed falls away from the abutment on both sides
        assert np.sign(smp.slope[np.argmax(np.abs(smp.slope))]) == (-1 if smp.side == "approach" else 1)
    lin = embankment.BedShape("linear", ("exit",), 4e-3, 8.0)
    assert [s.side for s in embankment.bed_samples(lin, end)] == ["exit"]
    assert embankment.bed_settlement(lin, np.array([-5.0, end + 2.0]), end) == pytest.approx([0.0, 0.25])


def test_measured_bed_profile(tmp_path):
    csv = tmp_path / "bed.csv"
    csv.write_text("x_m,z_mm\n-30,6\n-10,4\n-2,1\n0,0\n")
    spec = project.EmbankmentSpec(shape="csv", path="bed.csv")
    shape = embankment.bed_shape(spec, tmp_path, 98.0)
    assert shape.design == pytest.approx(6e-3)
    assert embankment.bed_settlement(shape, np.array([-40.0, -20.0, 10.0]), 98.0) == pytest.approx([1.0, 5 / 6, 0.0])
    (smp,) = embankment.bed_samples(shape, 98.0)
    assert smp.slope * 6e-3 == pytest.approx([-2e-3 / 20, -3e-3 / 8])  # chord slopes dw/dx
    csv.write_text("x_m,z_mm\n10,3\n20,4\n")
    with pytest.raises(InputError, match="no settlement off the bridge") as err:
        embankment.bed_shape(spec, tmp_path, 98.0)
    assert err.value.file.endswith("bed.csv")


def _with_embankment(text: str, table: str) -> str:
    return text.replace("[track.irregularity]", table + "\n[track.irregularity]")


@pytest.mark.parametrize(
    "table, key, message",
    [
        ('[track.embankment]\nshape = "linear"\nsettlement_mm = 3.0\n', "track.embankment.length_m", "missing"),
        ('[track.embankment]\nshape = "cosine"\nlength_m = 0\nsettlement_mm = 3.0\n', "track.embankment.length_m", "0"),
        (
            '[track.embankment]\nshape = "csv"\npath = "x.csv"\nlength_m = 5.0\n',
            "track.embankment.length_m",
            "not used",
        ),
        ('[track.embankment]\nshape = "ramp"\n', "track.embankment.shape", "ramp"),
        ("NO_SECTIONS", "track.embankment", "needs the track sections"),
        (
            '[track.embankment]\nshape = "linear"\nsettlement_mm = 3.0\nlength_m = 9.0\nsettlement_range_mm = [2, 9]\n',
            "track.embankment.settlement_range_mm",
            "must be [0, max]",
        ),
        ('[track.embankment]\nshape = "csv"\npath = "bed.csv"\n', "track.embankment.path", "line 3"),
        ('[track.embankment]\nshape = "csv"\npath = "deck.csv"\n', "deck.csv", "no settlement off the bridge"),
        (
            '[track.embankment]\nshape = "csv"\npath = "deck.csv"\n',
            'p.toml: track.embankment.path = "deck.csv"',
            "x > ",
        ),
        (
            '[track.embankment]\nshape = "csv"\npath = "bed.csv"\nside = "exit"\n',
            "track.embankment.side",
            "not used with shape 'csv' (a CSV's chainage says which embankment settles",
        ),
        (
            '[track.embankment]\nshape = "linear"\nsettlement_mm = 12.0\nlength_m = 9.0\n'
            "settlement_range_mm = [0, 10]\n",
            "track.embankment.settlement_mm",
            "value 12 lies outside track.embankment.settlement_range_mm [0.0, 10.0]",
        ),
    ],
)
def test_bad_embankment_input_names_the_key_and_exits_2(tmp_path, table, key, message):
    p = tmp_path / "p.toml"
    (tmp_path / "bed.csv").write_text("x_m,z_mm\n-20,3\n-10,x\n")
    (tmp_path / "deck.csv").write_text("x_m,z_mm\n10,3\n20,4\n")
    text = (SAMPLES / "transition.toml").read_text()
    if table == "NO_SECTIONS":
        text = text[: text.index("\n[[track.section]]\nregion")] + "\n" + text[text.index("[track.irregularity]") :]
        table = '[track.embankment]\nshape = "linear"\nsettlement_mm = 3.0\nlength_m = 10.0\n'
    p.write_text(_with_embankment(text, table))
    r = CliRunner().invoke(main, ["validate", str(p)])
    assert r.exit_code == 2, r.output
    assert key in r.output and message in r.output and "Traceback" not in r.output


def graded_project(tmp_path):
    """The transition sample with a graded approach: a stiffer stack over the 10 m before the abutment (a test
    stack: the embankment's layers with its subgrade twice as stiff, not a data set of the library)."""
    stack = {
        "id": "graded_test",
        "name": "test stack between the embankment and the deck",
        "context": "test",
        "spacing_m": 0.6,
        "provenance": {"source": "test: ballasted_embankment_zhai2004 with the subgrade doubled", "date": "2026"}
        | {"evidence": "computed"},
        "layer": [
            {"name": "pad", "stiffness_MN_per_m": 65, "damping_kNs_per_m": 75, "mass_below_kg": 125.5},
            {"name": "ballast", "stiffness_MN_per_m": 137.75, "damping_kNs_per_m": 58.8, "mass_below_kg": 531.4},
            {"name": "subgrade", "stiffness_MN_per_m": 155.0, "damping_kNs_per_m": 31.15},
        ],
    }
    (tmp_path / "graded.toml").write_text(tomli_w.dumps(stack))
    text = (SAMPLES / "transition.toml").read_text()
    approach = '[[track.section]]\nregion = "approach"\nstack = "ballasted_embankment_zhai2004"\n'
    assert approach in text
    graded = (
        '[[track.section]]\nto_m = -10.0\nstack = "ballasted_embankment_zhai2004"\n\n'
        '[[track.section]]\nfrom_m = -10.0\nto_m = 0.0\nstack = "graded.toml"\n'
    )
    text = text.replace(approach, graded)
    p = tmp_path / "graded_project.toml"
    p.write_text(text)
    return project.load_project(p)


def test_graded_transition_sections_step_the_stiffness(tmp_path):
    rp = graded_project(tmp_path)
    lc = build_context(rp).lines["32 m"]
    bounds = transition.line_boundaries(lc)
    assert [round(b.x, 1) for b in bounds] == [-10.2, 0.0, 97.8]  # midway between rail seats at (j + 0.5) 0.6 m
    k = [b.from_stiffness for b in bounds] + [bounds[-1].to_stiffness]
    assert k[0] < k[1] < k[2] and k[3] == k[0]  # embankment < graded < deck > exit embankment
    # the pier pattern's static rail deformation on the graded stacks: at the settled pier, 32 m from the steps,
    # that of the deck's stack everywhere (the step's influence decays over a few metres); near the abutment the
    # stacks matter
    pier, emb = transition.unit_deformations(lc)
    assert not emb.any()
    x = lc.profile_x
    deck = transition.unit_deformations(lc, bounds[1].to_stack)[0]
    i = np.argmin(np.abs(x - lc.geom.support_x[1]))
    assert pier[i] == pytest.approx(deck[i], rel=1e-6)
    j = np.argmin(np.abs(x + 0.3))
    assert abs(pier[j] - deck[j]) > 0.05 * abs(deck[j])


def test_zero_embankment_settlement_equals_the_study_run_and_the_profile_its_closed_form():
    text = (SAMPLES / "transition.toml").read_text().replace("cars = 3", "cars = 1")
    text = _with_embankment(text, '[track.embankment]\nshape = "cosine"\nsettlement_mm = 3.0\nlength_m = 20.0\n')
    rp = project.resolve(project.parse_project(text, "t.toml"), "t.toml", SAMPLES, "0")
    ctx = build_context(rp)
    lc = ctx.lines["32 m"]
    pier, emb = transition.unit_deformations(lc)
    # the pier pattern on the long seat domain equals the study's closed form on its 40 m of ground
    assert np.max(np.abs(pier - lc.unit_rail_deformation)) < 1e-6 * np.max(np.abs(pier))
    far = np.abs(lc.profile_x - lc.geom.end / 2) > lc.geom.end / 2 + 40.0
    assert emb[far] == pytest.approx(1.0, abs=1e-6)  # the rail lies on the fully settled bed far out
    assert emb.max() < 1.001 and emb[np.abs(lc.profile_x - lc.geom.end / 2) < 10.0] == pytest.approx(0.0, abs=1e-9)
    t = rp.trains[0]
    speed = t.spec.speed_list[0]
    d = rp.project.project.design_settlement
    mine = transition.run_levels(ctx, t.spec.name, speed, "32 m", [(d, 0.0)], [0])[0][0]
    study = run_case(ctx, Case(t.spec.name, speed, "32 m", d, 0))
    scale = np.abs(study.wheel_force).max()
    assert np.max(np.abs(mine.wheel_force - study.wheel_force)) < 1e-6 * scale


def test_embankment_sample_check_fails_on_the_transition_rule_with_exit_1_and_junit(tmp_path, monkeypatch):
    """The sample with the embankment settled 6 mm (above the recalled 5 mm): ``check`` exits 1, the JUnit names the
    failing transition rule, results.json gives the critical embankment settlement 5 mm governed by it. The range
    ends at 10 mm, below the dynamic critical value, to keep the test short (no bisection runs)."""
    text = (SAMPLES / "embankment.toml").read_text()
    assert "settlement_mm = 4.0" in text and "settlement_range_mm = [0.0, 30.0]   # boundary" in text
    text = text.replace("settlement_mm = 4.0", "settlement_mm = 6.0")
    text = text.replace(
        "settlement_range_mm = [0.0, 30.0]   # boundary", "settlement_range_mm = [0.0, 10.0]   # boundary"
    )
    p = tmp_path / "embankment.toml"
    p.write_text(text)
    junit, out = tmp_path / "junit.xml", tmp_path / "results.json"
    args = ["check", str(p), "--junit", str(junit), "--json", str(out), "--jobs", "1"]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 1, r.output
    assert "critical embankment settlement: 5.00 mm (CN.TB10621.TRANS_DIFF_SLAB, static)" in r.output
    xml = junit.read_text()
    assert 'classname="transition.32 m" name="CN.TB10621.TRANS_DIFF_SLAB"' in xml
    assert "CN.TB10621.TRANS_DIFF_SLAB: 6 mm &gt; 5" in xml
    import json

    res = json.loads(out.read_text())
    tr = res["transition"]
    # page 1 and the conclusions: the failure is the embankment's, value against limit; the piers apart
    failing = "CN.TB10621.TRANS_DIFF_SLAB 6 mm > limit 5 mm (line 32 m, static)"
    assert f"embankment FAILS: {failing}" in r.output
    vd = res["verdict"]
    assert vd["status"] == "fail" and vd["pier_status"] == "pass"
    (note,) = [n for n in vd["notes"] if n["kind"] == "embankment-fail"]
    assert failing in note["text"] and "the pier verdict is computed without the embankment settlement" in note["text"]
    assert {"CN.TB10621.TRANS_DIFF_SLAB", "CN.TB10621.TRANS_ANGLE_SLAB"} <= set(vd["non_normative"])
    n = len(vd["evaluated"])  # every limit of the sample is recalled: the count names all, the transition ones too
    assert len(vd["non_normative"]) == n and {"CN.TB10621.TRANS_DIFF_SLAB"} <= set(vd["evaluated"])
    assert any(x["text"].startswith(f"{n} of {n} evaluated rules") for x in vd["notes"] if x["kind"] == "non-normative")
    from settlecheck.report.conclusions import conclusions

    text = " ".join(conclusions(res, [])["conclusions"])
    assert "FAIL — the embankment at the abutments fails (CN.TB10621.TRANS_DIFF_SLAB" in text
    assert "every evaluated pier rule holds" in text and "every evaluated rule holds" not in text
    assert tr["passed"] is False and tr["critical_embankment"]["settlement_mm"] == pytest.approx(5.0)
    assert tr["lines"][0]["dynamic_critical"]["status"] == "not-reached"
    levels = sorted({b["embankment_settlement_mm"] for b in tr["lines"][0]["boundaries"]})
    assert levels == pytest.approx([0.0, 5.0, 6.0, 10.0])
    assert {b["pier_settlement_mm"] for b in tr["lines"][0]["boundaries"]} == {2.0}
    # the transition runs are cached with the study: a second check reads them (none is computed again)
    import settlecheck.rules.transition as rules_transition

    def no_run(*args):
        raise AssertionError("the transition was computed again")

    monkeypatch.setattr(rules_transition, "line_transition", no_run)
    again = CliRunner().invoke(main, args)
    assert again.exit_code == 1, again.output
    assert json.loads(out.read_text())["transition"] == tr


def test_boundary_extremes_take_the_first_car_within_the_stretch():
    """A synthetic run: one car (wheels 0, 2.5, 17.5, 20 m behind the leading wheel), the leading wheel from -50 to
    50 m; a force bump of +10 kN on wheel 3 at x = 1 m, a car-body spike over the rear bogie when its centre is at
    x = 5 m, and one far outside the stretch."""
    from settlecheck.analysis.simulate import SimulationResult

    x_lead = np.linspace(-50.0, 70.0, 1201)
    offsets = np.array([0.0, 2.5, 17.5, 20.0])
    xw = x_lead[:, None] - offsets[None, :]
    force = np.full(xw.shape, 65e3)
    force[np.argmin(np.abs(xw[:, 2] - 1.0)), 2] += 10e3
    force[np.argmin(np.abs(xw[:, 0] + 30.0)), 0] -= 40e3  # outside +-10 m of the boundary at 0
    acc = np.zeros((len(x_lead), 1, 3))
    rear = 0.5 * (xw[:, 2] + xw[:, 3])
    acc[np.argmin(np.abs(rear - 5.0)), 0, 2] = -0.7
    acc[np.argmin(np.abs(rear - 30.0)), 0, 2] = 2.0
    rail = 1e-3 * (1.0 + 0.1 * (np.abs(x_lead) < 1.0))
    res = SimulationResult(
        x_lead / 80.0, x_lead, acc, np.zeros((len(x_lead), 1, 2)), force, np.zeros((len(x_lead), 1)),
        np.zeros((len(x_lead), 1)), rail, np.full(4, 65e3), offsets, np.array([10.0]), 80.0,
    )  # fmt: skip
    at, before = transition.boundary_extremes([res], 0.0)
    assert at.max_force == pytest.approx(75e3) and at.min_force == pytest.approx(65e3)
    assert at.factor == pytest.approx(75 / 65) and at.unloading == pytest.approx(0.0)
    assert at.carbody_acc == pytest.approx(0.7) and at.rail_deflection == pytest.approx(1.1e-3)
    assert before.max_force == pytest.approx(65e3) and before.carbody_acc == 0.0
    assert transition.stretch_extremes([res], 200.0, 210.0) is None


def test_graded_transition_runs_every_boundary_against_its_baseline(tmp_path):
    """The graded approach on a smooth track at pier settlement 0: each boundary gets its rows, and on its
    baseline (the stack the train comes from everywhere) the wheel force stays at P0 away from the bridge, while the
    stiffness step itself moves it."""
    graded_project(tmp_path)
    text = (tmp_path / "graded_project.toml").read_text().replace("cars = 3", "cars = 1")
    text = text.replace('spectrum = "tbt3352_vertical"', 'spectrum = "none"')
    text = text.replace("settlement_range_mm = [0.0, 30.0]", "settlement_range_mm = [0.0, 1.0]")
    (tmp_path / "graded_project.toml").write_text(text)
    rp = project.load_project(tmp_path / "graded_project.toml")
    ctx = build_context(rp)
    t = rp.trains[0]
    rows, _ = transition.boundary_table(ctx, t.spec.name, t.spec.speed_list[0], "32 m", [None])
    assert len(rows) == 3 * 3  # levels 0, 0.5, 1 mm (the 5 mm design lies outside) x three boundaries
    first = next(r for r in rows if r.pier == 0.0 and r.boundary.x < -1.0)
    assert first.boundary.from_stack == "ballasted_embankment_zhai2004" and first.boundary.to_stack == "graded_test"
    p0 = 65e3
    # uniform track: P0 to the ripple of the discrete supports (the sleeper-passing frequency), as on the plain
    # stretch before the step in the run with it
    assert first.baseline.max_force == pytest.approx(p0, rel=1e-2) and first.baseline.min_force == pytest.approx(
        p0, rel=1e-2
    )
    assert first.before.max_force == pytest.approx(first.baseline.max_force, rel=1e-3)
    assert first.at.max_force - first.at.min_force > 3 * (first.baseline.max_force - first.baseline.min_force)


def test_the_conclusions_name_the_critical_embankment_settlement():
    from settlecheck.report.transition import transition_conclusions

    fail = {"rule_id": "R.DIFF", "kind": "static", "girder": "32 m", "case": None, "value": 6.0, "limit": 5.0}
    tr = {
        "embankment": {"shape": "cosine", "design_settlement_mm": 6.0, "settlement_range_mm": [0.0, 10.0]},
        "critical_embankment": {"settlement_mm": 5.0, "kind": "static", "rule_id": "R.DIFF", "girder": "32 m"},
        "design_failures": [fail | {"unit": "mm"}],
        "max_utilisation": {"rule_id": "R.DIFF", "girder": "32 m", "utilisation": 1.2},
    }
    (text,) = transition_conclusions({"transition": tr})
    assert "is 5.00 mm, governed by the static rule R.DIFF (line 32 m)" in text
    assert "it fails: R.DIFF 6 mm > limit 5 mm (line 32 m, static)" in text
    assert "the pier verdict is computed without the embankment settlement" in text
    (text,) = transition_conclusions({"transition": tr | {"design_failures": []}})
    assert "every transition rule passes (highest utilisation 1.20, R.DIFF)" in text
    assert transition_conclusions({"transition": None}) == []


@pytest.mark.parametrize("kind", ["linear", "cosine"])
def test_angle_index_by_hand_for_linear_and_cosine_ramps(kind):
    """The angular change is the largest slope change between the deck and the settled bed (the envelope,
    docs/embankment.md): by hand, e = 4 mm over L = 20 m, pier 1 of three 32 m spans settled by d = 2 mm; the
    approach deck tilts by d / l, the exit deck not. Linear: e / L + d / l at the face; cosine: pi e / (2 L) + d / l
    with the bed slope at L / 2, where the bed at the face has no slope."""
    from settlecheck.rules import transition as rt

    e, L, d, span = 4e-3, 20.0, 2e-3, 32.0
    support_x, pattern = np.array([0.0, span, 2 * span, 3 * span]), np.array([0.0, 1.0, 0.0, 0.0])
    samples = embankment.bed_samples(embankment.BedShape(kind, ("approach", "exit"), e, L), 3 * span)
    terms = rt.index_terms("angle", samples, support_x, pattern)
    bed_max = e / L if kind == "linear" else np.pi * e / (2 * L)
    assert rt.index_value(terms, e, d) == pytest.approx(bed_max + d / span, rel=1e-9)
    parts = rt.index_parts(terms, rt.face_distances("angle", samples, 3 * span), e, d)
    assert parts.side == "approach" and parts.deck == pytest.approx(d / span)
    assert parts.bed == pytest.approx(-bed_max, rel=1e-9)  # dw/dx < 0: the approach bed falls away from the face
    assert abs(parts.bed - parts.deck) == pytest.approx(rt.index_value(terms, e, d))
    if kind == "linear":
        assert parts.bed_at_face == pytest.approx(-e / L)
    else:
        assert parts.distance == pytest.approx(L / 2) and abs(parts.bed_at_face) < 1e-2 * bed_max
    # the settlement index: the bed's amplitude against the (unsettled) abutment, at the ramp's end
    s_terms = rt.index_terms("settlement", samples, support_x, pattern)
    s_parts = rt.index_parts(s_terms, rt.face_distances("settlement", samples, 3 * span), e, d)
    assert rt.index_value(s_terms, e, d) == pytest.approx(e) and s_parts.deck == 0.0
    assert s_parts.distance == pytest.approx(L)


def test_an_embankment_settlement_that_looks_like_metres_is_noted(tmp_path):
    """4 mm written as 0.004 (metres in a key in millimetres): validate notes it on stderr and goes on."""
    p = tmp_path / "p.toml"
    table = '[track.embankment]\nshape = "linear"\nsettlement_mm = 0.004\nlength_m = 20.0\n'
    p.write_text(_with_embankment((SAMPLES / "transition.toml").read_text(), table))
    r = CliRunner().invoke(main, ["validate", str(p)])
    assert r.exit_code == 0, r.output + r.stderr
    assert "track.embankment.settlement_mm: value 0.004 mm is below 0.1 mm" in r.stderr


def test_page_one_states_a_passing_embankment_and_lists_the_unevaluated_transition_rules():
    """The verdict notes of the embankment: when it passes, its critical settlement, design and utilisation (not a
    blocking note); without [track.embankment], each transition rule as not evaluated with its reason."""
    from types import SimpleNamespace

    from settlecheck.results import transition_notes
    from settlecheck.rules.transition import CriticalEmbankment, TransitionCheck, TransitionResult

    rule = SimpleNamespace(normative=False, to_unit=lambda v: v * 1e3, rule=SimpleNamespace(title="diff", unit="mm"))
    check = TransitionCheck("32 m", "R.DIFF", "diff", "mm", 5e-3, 4e-3, "pass", 0.8, 5e-3)
    emb = {"shape": "cosine", "design_settlement_mm": 4.0}
    critical = CriticalEmbankment(5e-3, "R.DIFF", "static", "32 m", None)
    tr = TransitionResult((), (check,), critical, emb, (), {"R.DIFF": rule})
    (note,) = transition_notes(tr, True)
    assert note.kind == "embankment" and not note.blocks_compliance
    assert "critical settlement 5.00 mm (R.DIFF, static), design 4.00 mm, highest utilisation 0.80 (R.DIFF), PASS" in (
        note.text
    )
    assert tr.evaluated == tr.non_normative == ("R.DIFF",)
    missing = TransitionResult((), (), None, None, (("R.DIFF", "no [track.embankment] settlement"),), {"R.DIFF": rule})
    (note,) = transition_notes(missing, True)
    assert (
        note.kind == "not-evaluated" and note.text == "R.DIFF (diff): not evaluated - no [track.embankment] settlement"
    )


def test_boundary_table_rows_give_the_car_body_in_g_against_the_rules_and_mark_rows_over_a_limit():
    """A row's car body in g with its utilisation against the car-body rule, the unloading rate against its rule;
    a row over either limit names the rule (the table marks it)."""
    from types import SimpleNamespace

    from settlecheck.analysis.transition import Extremes
    from settlecheck.report.transition import _row

    g = 9.81
    cb = SimpleNamespace(id="R.CB", limit_si=0.13 * g)
    un = SimpleNamespace(id="R.DPP", limit_si=0.6)
    at = Extremes(80e3, 50e3, 1.2, 0.2, 0.2 * g, 1e-3)  # car body 0.2 g > 0.13 g
    base = Extremes(75e3, 55e3, 1.1, 0.7, 0.05 * g, 1e-3)  # unloading 0.7 > 0.6
    b = SimpleNamespace(x=0.0, from_stack="a", to_stack="b", from_stiffness=28e6, to_stiffness=42e6)
    r = SimpleNamespace(
        boundary=b, pier=2e-3, embankment=4e-3, extremes=lambda: {"at": at, "baseline": base, "before": None}
    )
    row = _row(r, {"carbody": cb, "unloading": un})
    assert row["at"]["carbody_g"] == pytest.approx(0.2, rel=1e-3)
    assert row["at"]["carbody_utilisation"] == pytest.approx(0.2 / 0.13, rel=1e-3) and row["at"]["over"] == ["R.CB"]
    assert row["baseline"]["unloading_utilisation"] == pytest.approx(0.7 / 0.6) and row["baseline"]["over"] == ["R.DPP"]
    assert row["before"] is None
    assert _row(r, {})["at"]["over"] == []
