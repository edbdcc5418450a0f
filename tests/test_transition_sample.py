"""The transition sample (ballasted embankment approach and exit, sleeper layer on the deck) end to end, and the
evaluation zone that covers the track-section boundaries (docs/track-structure.md)."""

from __future__ import annotations

import json
import re

import pytest
from click.testing import CliRunner

from settlecheck.analysis.cases import evaluation_zone
from settlecheck.analysis.context import build_context
from settlecheck.cli import main
from settlecheck.config import project
from settlecheck.errors import InputError
from tests.conftest import SAMPLES


def test_transition_sample_runs_end_to_end_with_the_wheel_forces_across_the_transitions(tmp_path):
    text = (SAMPLES / "transition.toml").read_text()
    assert re.search(r"^cars = 3$", text, flags=re.M)
    short = tmp_path / "transition.toml"
    short.write_text(text.replace("cars = 3", "cars = 1"))  # one car keeps the test short
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["report", str(short), "-o", str(out)])
    assert r.exit_code in (0, 1), r.output
    html = (out / "report.html").read_text()
    assert "track-section boundaries (0.0 m (ballasted_embankment_zhai2004 to sleeper_on_deck_zhai2004)" in html
    assert (out / "report.pdf").stat().st_size > 10_000
    from tests.test_traceability import assert_draft_mark

    assert_draft_mark(html, out / "report.pdf", draft=True)  # no checked_by, approved_by: every page marked
    res = json.loads((out / "results.json").read_text())
    assert res["rules"]
    # the rules table: the ballasted-track static rules are not checked on this ballastless-deck study
    rules = html[html.index('id="rules-table"') :]
    rules = rules[: rules.index("</table>")]
    status = {}
    for r in rules.split("<tr>")[2:]:
        cells = [re.sub(r"<[^>]+>", "", c) for c in re.findall(r"<td[^>]*>(.*?)</td>", r, flags=re.S)]
        status[cells[0]] = cells[-1]
    assert status["CN.TB10621.SETTLE_DIFF_BAL"] == "not applicable to this study's speeds or track type"
    assert status["CN.TB10621.SETTLE_DIFF_SLAB"].startswith("static check (Section 1, Table")
    # the extremes at each boundary and level, from results.json: the stiffness step unloads the wheels more than
    # the baseline without it (the same irregular track with the stack the train comes from everywhere)
    tr = res["transition"]
    rows = tr["lines"][0]["boundaries"]
    assert sorted({round(r["x_m"], 1) for r in rows}) == [0.0, 97.8]
    assert sorted({r["pier_settlement_mm"] for r in rows}) == [0.0, 5.0, 15.0, 30.0]  # range ends, middle, design
    for r in rows:
        assert r["at"]["unloading_rate"] > r["baseline"]["unloading_rate"] > 0.0
        assert r["at"]["max_force_kN"] > 65.0 > r["at"]["min_force_kN"]  # max P above, min P below the static 65 kN
    assert tr["critical_embankment"] is None and tr["embankment"] is None
    assert {n["rule_id"] for n in tr["not_evaluated"]} == {"CN.TB10621.TRANS_DIFF_SLAB", "CN.TB10621.TRANS_ANGLE_SLAB"}
    table = html[html.index('id="transition-extremes"') :]
    table = table[: table.index("</table>")]
    assert table.count('<tr class="at">') == table.count('<tr class="baseline">') == len(rows)


def test_evaluation_zone_covers_the_section_boundaries(tmp_path):
    text = (SAMPLES / "transition.toml").read_text()
    # a 20 m transition stretch before the abutment: boundaries at -20 m and 0 m
    text = text.replace(
        '[[track.section]]\nregion = "approach"',
        '[[track.section]]\nto_m = -20.0\nstack = "ballasted_embankment_zhai2004"\n\n'
        "[[track.section]]\nfrom_m = -20.0\nto_m = 0.0",
    )
    rp = project.resolve(project.parse_project(text, "t.toml"), "t.toml", SAMPLES, "0")
    lc = build_context(rp).lines["32 m"]
    m = rp.project.analysis.evaluation_margin
    assert evaluation_zone(lc) == pytest.approx((-20.0 - m, lc.geom.end + m))
    bridge = text.replace('evaluation_zone = "transitions"', 'evaluation_zone = "bridge"')
    rp_b = project.resolve(project.parse_project(bridge, "t.toml"), "t.toml", SAMPLES, "0")
    assert evaluation_zone(build_context(rp_b).lines["32 m"]) == pytest.approx((-m, lc.geom.end + m))
    short_run_in = text.replace("run_in_m = 60.0", "run_in_m = 40.0")
    rp_s = project.resolve(project.parse_project(short_run_in, "t.toml"), "t.toml", SAMPLES, "0")
    with pytest.raises(InputError, match="run_in_m >= 50") as e:
        build_context(rp_s)
    assert e.value.key == "analysis.run_in_m"


def test_validate_refuses_a_support_mass_beyond_the_coupling_limit(tmp_path):
    import tomli_w

    light = {
        "id": "light",
        "name": "light",
        "context": "c",
        "spacing_m": 0.6,
        "provenance": {"source": "x", "date": "2024", "evidence": "computed"},
        "layer": [
            {"name": "pad", "stiffness_MN_per_m": 65, "damping_kNs_per_m": 75, "mass_below_kg": 10.0},
            {"name": "base", "stiffness_MN_per_m": 120, "damping_kNs_per_m": 60},
        ],
    }
    (tmp_path / "light.toml").write_text(tomli_w.dumps(light))
    text = (SAMPLES / "transition.toml").read_text().replace('"sleeper_on_deck_zhai2004"', '"light.toml"')
    text = text.replace("run_in_m = 60.0", "run_in_m = 60.0\ndt_s = 5e-4")
    (tmp_path / "p.toml").write_text(text)
    r = CliRunner().invoke(main, ["validate", str(tmp_path / "p.toml")])
    assert r.exit_code == 2, r.output
    assert "analysis.dt_s" in r.output and "dt*sqrt(k/m) = 1.27 > 1" in r.output


def test_report_tables_name_the_support_stacks_not_the_replaced_fastener():
    """Review item 9: with track sections the provenance, model, damping and project text show the stacks (all
    layer dampings, the caveat of the deck stack's source) and say the fastener gives the rail-seat spacing only."""
    from settlecheck.report.context import provenance_rows
    from settlecheck.report.sections import damping_assumptions, model_description, project_description

    rp = project.load_project(SAMPLES / "transition.toml")
    rows = provenance_rows(rp)
    stacks = {r["id"]: r for r in rows if r["kind"] == "support stack"}
    assert set(stacks) == {"ballasted_embankment_zhai2004", "sleeper_on_deck_zhai2004"}
    deck = stacks["sleeper_on_deck_zhai2004"]["notes"]
    assert "pad under sleeper on the deck 120 MN/m, 600 kN s/m" in deck and "rail pad 65 MN/m, 75 kN s/m" in deck
    assert "not a value of the paper" in deck and "125.5 kg" in deck
    fast = next(r for r in rows if r["kind"] == "fastener")
    assert fast["notes"].startswith("Used for the rail-seat spacing only")
    damping = {d["part"]: d["assumption"] for d in damping_assumptions(rp)}
    assert not any(k.startswith("fastener") for k in damping)
    assert "c = 600 kN s/m" in damping["support stack sleeper_on_deck_zhai2004"]
    support = next(r for r in model_description(rp) if r["component"] == "rail supports")
    assert "600 kN s/m" in support["data"] and "masses implicit" not in support["model"]
    assert "60 MN/m" not in project_description(rp)["fastener"]


def test_without_sections_the_fastener_rows_stay():
    from settlecheck.report.context import provenance_rows
    from settlecheck.report.sections import damping_assumptions

    rp = project.load_project(SAMPLES / "quick.toml")
    assert [r["kind"] for r in provenance_rows(rp)][:2] == ["rail", "fastener"]
    assert not any(r["kind"] == "support stack" for r in provenance_rows(rp))
    assert any(d["part"].startswith("fastener") for d in damping_assumptions(rp))


def test_numerical_settings_list_spatial_keys_only_for_the_spatial_model_and_method_once():
    """Review item 15: the vertical model's table has no spatial-only keys; ``method`` appears once, as run."""
    from settlecheck.config.project import SPATIAL_ONLY_ANALYSIS_KEYS
    from settlecheck.report.context import numerical_settings

    vertical = project.load_project(SAMPLES / "quick.toml").project.analysis
    rows = dict(numerical_settings(vertical, "superposition"))
    assert [k for k, _ in numerical_settings(vertical, "superposition")].count("method") == 1
    assert not set(SPATIAL_ONLY_ANALYSIS_KEYS) & set(rows) and "dt_s" in rows
    assert rows["method"] == "superposition"
    over = dict(numerical_settings(vertical, "brute-force"))["method"]
    assert over == "brute-force (project file: superposition; set on the command line)"
    spatial = project.load_project(SAMPLES / "basis_spatial.toml").project.analysis
    assert set(SPATIAL_ONLY_ANALYSIS_KEYS) <= set(dict(numerical_settings(spatial, spatial.method)))


def test_irregularity_figure_legend_fits_and_the_caption_names_the_spectrum():
    """Review item 17: the legend column held "target tbt3352_vertical" and clipped it; the legend now says
    "target spectrum" and the id is in the caption."""
    import numpy as np

    from settlecheck.excitation.irregularity import ProfileSample
    from settlecheck.report import figures

    rp = project.load_project(SAMPLES / "quick.toml")
    x = np.arange(0.0, 600.0, 0.25)
    z = 1e-3 * np.sin(2 * np.pi * x / 20.0)
    svg = figures.irregularity_sample(ProfileSample(x0=0.0, dx=0.25, z=z), rp.spectrum, (2.0, 120.0), "t")
    assert "target spectrum" in svg and f"target {rp.spectrum.id}" not in svg
