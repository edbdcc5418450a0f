"""Page 1 of the report (admissible settlement and what governs it, qualified verdict, measuring point, data
caveats, verdict basis, admissible speeds) and the sensitivity and refinement tables, on a small project with a
variant, two realizations and two fleet labels on one proxy data set."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser

import pytest
from click.testing import CliRunner

from settlecheck.cli import main
from tests.conftest import one_car_project

PROJECT = one_car_project(
    name="verdict",
    speeds="300, 350",
    trains=(("crh3", "CRH3"), ("crh3", "CRH3 twin")),
    realizations=2,
    extra='[[variants]]\nname = "c_sz x2"\nreason = "secondary damping doubled"\n'
    "vehicle_factors = { secondary_damping_Ns_per_m = 2.0 }\n",
)


class _Doc(HTMLParser):
    """Text of every element with an id (nested ids get their own text too) and table rows by table id."""

    def __init__(self):
        super().__init__()
        self.stack: list[str | None] = []
        self.text: dict[str, str] = {}
        self.attrs: dict[str, dict] = {}
        self.rows: dict[str, list[list[str]]] = {}
        self.table: list[str] = []
        self.cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in ("br", "img", "meta", "link", "hr", "input"):
            return
        self.stack.append(a.get("id"))
        if a.get("id"):
            self.text.setdefault(a["id"], "")
            self.attrs[a["id"]] = a
        if tag == "table":
            self.table.append(a.get("id") or "")
            self.rows.setdefault(self.table[-1], [])
        elif tag == "tr" and self.table:
            self.rows[self.table[-1]].append([])
        elif tag in ("td", "th") and self.table:
            self.cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self.cell is not None and self.table:
            self.rows[self.table[-1]][-1].append(" ".join("".join(self.cell).split()))
            self.cell = None
        if tag == "table" and self.table:
            self.table.pop()
        if self.stack:
            self.stack.pop()

    def handle_data(self, data):
        for i in self.stack:
            if i:
                self.text[i] += data
        if self.cell is not None:
            self.cell.append(data)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("verdict")
    (d / "p.toml").write_text(PROJECT)
    r = CliRunner(env={"SOURCE_DATE_EPOCH": "1700000000"}).invoke(
        main, ["report", str(d / "p.toml"), "-o", str(d / "out"), "--no-pdf", "--no-cache"], catch_exceptions=False
    )
    assert r.exit_code == 0, r.output
    html = (d / "out" / "report.html").read_text()
    doc = _Doc()
    doc.feed(html)
    return html, doc, json.loads((d / "out" / "results.json").read_text())


def _text(doc, key):
    return " ".join(doc.text[key].split())


def test_verdict_in_results_json_combines_static_and_dynamic(report):
    _, _, res = report
    vd = res["verdict"]
    static = [s["critical_settlement_mm"] for s in res["static_checks"] if s["critical_settlement_mm"] is not None]
    g = res["governing"]
    dyn = g["critical_settlement_mm"] if g["status"] == "reached" else None
    assert vd["admissible_settlement_mm"] == pytest.approx(min([*static, *([dyn] if dyn is not None else [])]))
    assert vd["governed_by"] == ("static" if dyn is None or min(static) <= dyn else "dynamic")
    assert vd["static"]["margin_factor"] == pytest.approx(min(static) / 5.0)
    assert vd["dynamic"]["margin_factor"] == pytest.approx(res["design_check"]["margin_factor"])
    utils = [o["utilisation"] for o in res["design_check"]["outcomes"] if o["utilisation"] is not None]
    assert vd["dynamic"]["max_utilisation"] == pytest.approx(max(utils))
    assert vd["status"] == ("pass" if res["design_check"]["passed"] else "fail")
    not_eval = {r["rule_id"] for r in res["rules"] if r["kind"] == "not-evaluated"}
    # criteria not evaluated and non-normative limits: a qualified PASS, never a bare one, with every gap in its notes
    qualified = "PASS for the evaluated criteria \N{EM DASH} not a compliance verdict"
    assert vd["statement"] == (qualified if vd["status"] == "pass" else "FAIL") and not vd["complete"]
    blocking = [n["text"] for n in vd["notes"] if n["blocks_compliance"]]
    assert all(any(t.startswith(rid + " ") for t in blocking) for rid in not_eval)
    assert any(n["kind"] == "non-normative" for n in vd["notes"])
    assert {r["rule_id"] for r in vd["not_evaluated"]} == not_eval and "CN.TB10621.QP" in not_eval
    kinds = {r["rule_id"]: r for r in res["rules"]}
    assert not set(vd["evaluated"]) & not_eval
    assert vd["non_normative"] == [i for i in vd["evaluated"] if not kinds[i]["normative"]]
    assert vd["non_normative_share"] == pytest.approx(len(vd["non_normative"]) / len(vd["evaluated"]))
    # the proxy data of the governing train and the two labels on one data set are named
    assert any(c.startswith(f"proxy vehicle data for {g['train']} (crh3") for c in vd["caveats"])
    assert any(c.startswith("estimated girder data on line 24 m (pc_box_24m") for c in vd["caveats"])
    assert res["identical_inputs"] == [["CRH3", "CRH3 twin"]]
    assert vd["identical_inputs"] == [t for t in ("CRH3", "CRH3 twin") if t != g["train"]]
    assert vd["measuring_point"]["rule_id"] == g["rule_id"] == "CN.TB10621.CB_AZ"


def test_page_one_states_the_conclusion_with_its_conditions(report):
    html, doc, res = report
    vd, g = res["verdict"], res["governing"]
    head = html[html.index('<section id="headline"') : html.index("</section>", html.index('<section id="headline"'))]
    adm = doc.attrs["admissible"]
    assert float(adm["data-mm"]) == pytest.approx(vd["admissible_settlement_mm"], rel=1e-12)
    assert adm["data-governed-by"] == vd["governed_by"]
    text = _text(doc, "admissible")
    assert f"{vd['admissible_settlement_mm']:.2f} mm" in text and vd["governing_rule"] in text
    assert vd["governed_by"] in text
    verdict = _text(doc, "verdict")
    assert f"{vd['statement']} at the design settlement 5.00 mm" in verdict
    for r in vd["not_evaluated"]:
        assert r["rule_id"] in _text(doc, "not-evaluated")
    # page 1 itself lists what is missing for a compliance verdict
    cover = html[html.index('<section id="cover"') : html.index("</section>", html.index('<section id="cover"'))]
    assert vd["statement"] in cover and 'id="cover-missing"' in cover
    for r in vd["not_evaluated"]:
        assert r["rule_id"] in cover
    assert f"{len(vd['non_normative'])} of {len(vd['evaluated'])} evaluated rules" in _text(doc, "non-normative")
    assert "Verdict basis: base" in _text(doc, "verdict-basis")
    mp = _text(doc, "measuring-point")
    assert "over the bogie centres" in mp and "at the car-body centre" in mp
    assert f"d* = {vd['measuring_point']['critical_settlement_mm']:.2f} mm" in mp
    cav = _text(doc, "caveats")
    assert f"The governing case rests on proxy vehicle data for {g['train']}" in cav and "CRH3 ≡ CRH3 twin" in cav
    assert _text(doc, "lambda-static") == f"{vd['static']['margin_factor']:.2f}"
    assert _text(doc, "lambda-dynamic") == f"{vd['dynamic']['margin_factor']:.2f}"
    assert _text(doc, "max-utilisation") == f"{vd['dynamic']['max_utilisation']:.2f}"
    # the admissible-speed table is on the first pages (in the headline section), one row per train x line
    assert 'id="admissible-speeds"' in head
    rows = doc.rows["admissible-speeds"][1:]
    assert len(rows) == len(res["admissible_speeds"]) == 2
    for row, a in zip(rows, res["admissible_speeds"]):
        assert row[0].startswith(a["train"]) and f"{a['admissible_speed_kmh']:g} km/h" in row[3]
    # the static table has a utilisation column that equals results.json
    hdr = doc.rows["static-checks"][0]
    col = hdr.index("utilisation")
    for row, s in zip(doc.rows["static-checks"][1:], res["static_checks"]):
        assert row[col] == f"{s['utilisation']:.2f}"
    # the static rules' notes (the model's limitation, e.g. torsion-free girders) are printed under the table
    noted = {r["rule_id"] for r in res["rules"] if r["notes"]} & {s["rule_id"] for s in res["static_checks"]}
    assert noted and all(f'data-notes="{rid}"' in head for rid in noted)
    assert g["rule_id"] in head


def test_identical_inputs_marked_in_tables(report):
    _, doc, res = report
    for table in ("design-all", "variant-band", "locations", "spread"):
        trains = {r[0] for r in doc.rows[table][1:]}
        assert trains == {"CRH3 (≡ CRH3 twin)", "CRH3 twin (≡ CRH3)"}, table


def test_variant_band_tornado_and_location_tables(report):
    html, doc, res = report
    band = [b for b in res["variants"]["band"] if b["variants"]]
    rows = doc.rows["variant-band"]
    assert rows[0][4:7] == ["base", "V1", "band"]  # V1 = the first declared variant (its name in the key table)
    assert "c_sz x2" in html
    shown = {tuple(r[:4]) for r in rows[1:]}
    gov = res["governing"]
    b = next(
        b
        for b in band
        if (b["train"], b["speed_kmh"], b["girder"], b["rule_id"])
        == (gov["train"], gov["speed_kmh"], gov["girder"], gov["rule_id"])
    )
    r = next(
        r
        for r in rows[1:]
        if r[0].startswith(gov["train"] + " (") and r[1] == f"{gov['speed_kmh']:g} km/h" and r[3] == gov["rule_id"]
    )
    assert r[4] == f"{b['base']['critical_settlement_mm']:.2f}"
    assert r[5] == f"{b['variants']['c_sz x2']['critical_settlement_mm']:.2f}"
    assert r[7] == b["governing_variant"]
    assert len(shown) == len(rows) - 1
    # tornado: a numbered figure in the sensitivity section, bar labelled with the variant's d* and the difference
    sens = html[html.index('<section id="sensitivity"') :]
    fig = re.search(r'<figure id="fig-\d+" class="numbered-figure">(.*?)</figure>', sens, re.S).group(1)
    assert "Tornado chart of the governing case" in fig and "c_sz x2" in fig
    v, base = b["variants"]["c_sz x2"]["critical_settlement_mm"], b["base"]["critical_settlement_mm"]
    assert f"{v:.1f} mm ({v - base:+.1f})" in fig.replace("−", "-")
    # both measuring points side by side
    loc = doc.rows["locations"]
    assert len(loc) - 1 == len(res["measuring_points"])
    for row, m in zip(loc[1:], res["measuring_points"]):
        assert row[4] == "over bogies" and row[6] == "car-body centre"
        assert row[5] == f"{m['critical_settlement_mm']:.2f}"
    # critical settlement against speed: one figure; irregularity RMS and spread tables
    assert "Critical settlement against speed per train" in sens
    rms = doc.rows["irregularity-rms"][1:]
    assert len(rms) == len(res["irregularity_checks"]) == 2
    for row, c in zip(rms, res["irregularity_checks"]):
        assert row[1] == f"vertical{c['spectrum']}" and row[5] == f"{c['ratio']:.3f}"  # component, spectrum
        assert row[8] == ("yes" if c["within_tolerance"] else "no")
    spread = doc.rows["spread"][1:]
    assert spread and all(r[3] == "2 (2)" for r in spread)
    assert "minimum over the samples" in sens


def test_refinement_runs_of_the_governing_case(report):
    _, doc, res = report
    rows = doc.rows["refinement"]
    assert [r[0] for r in rows[1:]] == ["project settings", "time step halved", "elements per bay doubled"]
    dt = float(res["verdict"] and rows[1][1])
    assert float(rows[2][1]) == pytest.approx(dt / 2) and int(rows[3][2]) == 2 * int(rows[1][2])
    # at d* the governing index is at its limit with the project settings (0.13 g), and the refined runs
    # stay within 1 % of it (the scheme has converged at the project's step and mesh)
    limit = next(r["limit"] for r in res["rules"] if r["rule_id"] == res["governing"]["rule_id"])
    assert float(rows[1][3]) == pytest.approx(limit, rel=2e-2)
    for r in rows[2:]:
        assert abs(float(r[4])) < 1e-2


def test_conclusions_name_what_governs_and_what_is_not_evaluated(report):
    _, doc, res = report
    vd = res["verdict"]
    c = _text(doc, "conclusions-list")
    assert f"The admissible settlement is {vd['admissible_settlement_mm']:.2f} mm" in c and vd["governing_rule"] in c
    assert "Static λ* =" in c and "Dynamic λ* =" in c and "Over the 1 declared variant(s) the governing d*" in c
    assert "time step halved and with the elements per bay doubled" in c
    lim = _text(doc, "limitations-list")
    assert "CN.TB10621.QP" in lim and "proxy" in lim and "CRH3 and CRH3 twin share identical physical inputs" in lim
    assert "irregularity sample(s)" in lim
    assert "spatial" in _text(doc, "recommendations-list")


def test_envelope_basis_and_dynamic_not_reached(tmp_path):
    from settlecheck.config.project import load_project
    from settlecheck.study import run_study

    text = PROJECT.replace("settlement_range_mm = [0.0, 40.0]", "settlement_range_mm = [0.0, 10.0]")
    text = text.replace('name = "verdict"', 'name = "verdict"\nverdict_basis = "envelope"')
    (tmp_path / "p.toml").write_text(text)
    s = run_study(load_project(tmp_path / "p.toml"), jobs=1, use_cache=False, progress=False)
    vd = s.verdict
    assert vd.basis == "envelope" and vd.dynamic_status == "not-reached" and vd.dynamic_settlement is None
    # no dynamic rule reached within 10 mm: the static differential limit (5 mm) governs alone
    assert vd.governed_by == "static" and vd.admissible_settlement == pytest.approx(5e-3)
    assert vd.dynamic_margin_factor is None and vd.measuring_point is None
    js = s.to_json()["verdict"]
    assert js["basis"] == "envelope" and js["admissible_settlement_mm"] == pytest.approx(5.0)
    # the API names the two apart: the admissible settlement (static limit here) and the dynamic threshold
    assert s.admissible_settlement == pytest.approx(5e-3)
    assert s.dynamic_threshold is s.governing and s.dynamic_threshold.status == "not-reached"


def test_cover_flags_failing_model_validity():
    """Review items 4/12: page 1 says when a case lies outside the model's validity (details in Section 1)."""
    from types import SimpleNamespace

    from settlecheck.report.render import environment

    vd = {"admissible_settlement_mm": 5.0, "governed_by": "static", "governing_rule": "R.S", "governing_girder": "24 m"}
    ctx = {
        "cover": {"title": "t", "project": "t", "description": "", "document_number": "", "revision": "", "date": "d"}
        | {"prepared_by": "", "checked_by": "", "approved_by": "", "report_written": "w", "revisions": []},
        "draft": True,
        "verdict": {**vd, "status": "fail", "statement": "FAIL for the evaluated criteria"}
        | {"evaluated": ["R.S"], "non_normative": ["R.S"]},
        "governing": {"status": "not-reached"},
        "design": {"design_settlement_mm": 5.0, "target_threshold_mm": None},
        "sec": {"headline": SimpleNamespace(number=1), "reproducibility": SimpleNamespace(number=14)}
        | {"rules": SimpleNamespace(number=5)},
        "version": "v",
        "model_version": "m",
        "author": "",
    }
    tpl = environment().get_template("partials/cover.html")
    results = {"generated": "g", "input_sha256": "0" * 64, "inputs": {"sha256": None, "files": []}}
    results |= {"limit_verification": None}
    bad = [{"kind": "speed-above-validated", "case": "c", "detail": "d", "fails": True}]
    html = tpl.render(**ctx, results={**results, "validity": bad})
    assert 'id="cover-validity" class="fail"' in html and "1 note(s), 1 FAILING (Section 1)" in html
    assert "Admissible settlement: 5.00 mm, governed by the static check R.S (girder line 24 m)" in html
    assert 'id="cover-validity"' not in tpl.render(**ctx, results={**results, "validity": []})
