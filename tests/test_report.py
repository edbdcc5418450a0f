"""Report (HTML, PDF), the check gate and JUnit, end to end on quick.toml."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from settlecheck.cli import main

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    text = (ROOT / "sample_projects" / "quick.toml").read_text()
    text = text.replace(
        'name = "Quick check: 24 m girders, CRH380A at 350 km/h"', 'name = "Quick <script>alert(1)</script> & check"'
    )
    text += (
        '\n[report]\ndocument_number = "SC-T-0042"\nrevision = "C"\nprepared_by = "P. Preparer"\n'
        'checked_by = "Q. Checker"\napproved_by = "R. Approver"\n'
    )
    (d / "quick.toml").write_text(text)
    r = CliRunner(env={"SOURCE_DATE_EPOCH": "1700000000"}).invoke(
        main, ["report", str(d / "quick.toml"), "-o", str(d / "out")], catch_exceptions=False
    )
    assert r.exit_code == 0, r.output
    return d


class _Cells(HTMLParser):
    def __init__(self):
        super().__init__()
        self.cells = {}
        self.ids = set()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "data-key" in a:
            self.cells[a["data-key"]] = a.get("data-mm")
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "span" and a.get("id") == "governing-mm":
            self.cells["governing"] = a.get("data-mm")


def test_report_files_and_sections(report_dir):
    out = report_dir / "out"
    for f in ("report.html", "report.pdf", "results.json"):
        assert (out / f).stat().st_size > 1000
    html = (out / "report.html").read_text()
    for sec in (
        "headline",
        "critical",
        "index-figures",
        "excitation",
        "history",
        "inputs",
        "rules",
        "numerics",
        "reproducibility",
        "static-checks",
        "provenance",
        "verification",
    ):
        assert f'id="{sec}"' in html, sec
    assert "<script>" not in html and "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert not re.search(r'(src|href)="(https?:)?//', html) and "<link" not in html  # self-contained
    ids = re.findall(r'id="([^"]+)"', html)
    assert len(ids) == len(set(ids))  # figures' element ids do not collide
    assert html.count("<svg") >= 4  # deformation, irregularity, one index grid per train, governing history
    assert "2023-11-14T22:13:20+00:00" in html  # SOURCE_DATE_EPOCH


def test_numbers_in_html_equal_results_json(report_dir):
    out = report_dir / "out"
    res = json.loads((out / "results.json").read_text())
    p = _Cells()
    p.feed((out / "report.html").read_text())
    assert float(p.cells["governing"]) == pytest.approx(res["governing"]["critical_settlement_mm"], rel=1e-12)
    n = 0
    for c in res["characteristic"]:
        key = f"{c['train']}|{c['girder']}|{c['speed_kmh']}|{c['rule_id']}"
        shown = p.cells[key]
        if c["status"] == "reached":
            assert float(shown) == pytest.approx(c["critical_settlement_mm"], rel=1e-12)
        else:
            assert shown in ("", "0")
        n += 1
    assert n >= 3
    html = (out / "report.html").read_text()
    assert f"{res['governing']['critical_settlement_mm']:.2f} mm" in html
    assert res["input_sha256"] in html


def test_reproducible_html(report_dir, tmp_path):
    r = CliRunner(env={"SOURCE_DATE_EPOCH": "1700000000"}).invoke(
        main, ["report", str(report_dir / "quick.toml"), "-o", str(tmp_path / "again"), "--no-pdf"]
    )
    assert r.exit_code == 0
    again = (tmp_path / "again" / "report.html").read_text()
    first = (report_dir / "out" / "report.html").read_text()
    cache = re.compile(r'<td class="l" id="cache-reuse">(\d+) task\(s\), (\d+) reused')
    assert cache.search(first).group(2) == "0" and cache.search(again).group(2) == cache.search(again).group(1)
    strip = re.compile(r'<td class="l" id="cache-reuse">.*?</td>')  # the only line that states the cache use
    assert strip.sub("", again) == strip.sub("", first)


def test_pdf_pages_and_text(report_dir):
    pypdf = pytest.importorskip("pypdf")
    res = json.loads((report_dir / "out" / "results.json").read_text())
    reader = pypdf.PdfReader(str(report_dir / "out" / "report.pdf"))
    assert len(reader.pages) >= 5
    text = " ".join(page.extract_text() for page in reader.pages)
    assert f"{res['governing']['critical_settlement_mm']:.2f} mm" in text
    assert "page 1 of" in text and "Admissible settlement" in text and "for the evaluated criteria" in text
    from tests.test_traceability import assert_draft_mark

    html = (report_dir / "out" / "report.html").read_text()
    assert_draft_mark(html, report_dir / "out" / "report.pdf", draft=False)  # checked and approved: no mark


def test_html_opens_in_headless_browser(report_dir):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("Debian chromium not installed (.ci/run installs it)")
    shot = report_dir / "shot.png"
    cmd = [
        chromium,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={report_dir / 'chrome'}",
        "--enable-logging=stderr",
        "--v=0",
        "--window-size=1200,2400",
        f"--screenshot={shot}",
        (report_dir / "out" / "report.html").as_uri(),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert shot.exists() and shot.stat().st_size > 10000
    console = [ln for ln in r.stderr.splitlines() if "CONSOLE" in ln or "Failed to load resource" in ln]
    assert console == []


def _check(project, *args):
    return CliRunner().invoke(main, ["check", str(project), *args])


def test_check_passes_and_writes_junit(report_dir, tmp_path):
    r = _check(report_dir / "quick.toml", "--junit", str(tmp_path / "j.xml"), "--json", str(tmp_path / "r.json"))
    assert r.exit_code == 0, r.output
    assert "RESULT: PASS" in r.output and "CN.TB10621.CB_AZ" in r.output
    # the summary says what page 1 says: the admissible settlement, its governing check, lambda* of it (item 11)
    vd = json.loads((tmp_path / "r.json").read_text())["verdict"]
    adm = vd["admissible_settlement_mm"]
    assert (
        f"admissible settlement: {adm:.2f} mm, governed by the {vd['governed_by']} check {vd['governing_rule']}"
        in r.output
    )
    assert f"margin factor lambda* = admissible / design = {adm / 5.0:.2f}" in r.output
    assert "governing threshold" not in r.output
    suite = ET.parse(tmp_path / "j.xml").getroot()
    cases = suite.findall("testcase")
    assert int(suite.get("tests")) == len(cases) and int(suite.get("failures")) == 0
    names = {(c.get("classname"), c.get("name")) for c in cases}
    assert ("CRH380A.24 m.350kmh", "CN.TB10621.CB_AZ") in names
    assert json.loads((tmp_path / "r.json").read_text())["design_check"]["passed"] is True


def test_check_fails_for_a_failing_design(report_dir, tmp_path):
    text = (report_dir / "quick.toml").read_text().replace("design_settlement_mm = 5.0", "design_settlement_mm = 28.0")
    f = tmp_path / "fail.toml"
    f.write_text(text)
    r = _check(f, "--junit", str(tmp_path / "j.xml"))
    assert r.exit_code == 1, r.output
    assert "RESULT: FAIL" in r.output
    suite = ET.parse(tmp_path / "j.xml").getroot()
    failures = [c for c in suite.findall("testcase") if c.find("failure") is not None]
    assert {c.get("name") for c in failures} >= {"CN.TB10621.CB_AZ", "CN.TB10621.SETTLE_DIFF_SLAB"}
    msg = next(c for c in failures if c.get("name") == "CN.TB10621.CB_AZ").find("failure").get("message")
    assert re.search(r"value [\d.]+ g > limit 0\.13 g \(clause: ", msg)


def test_check_target_threshold(report_dir, tmp_path):
    text = (
        (report_dir / "quick.toml")
        .read_text()
        .replace("design_settlement_mm = 5.0", "design_settlement_mm = 1.0\ntarget_threshold_mm = 28.0")
    )
    f = tmp_path / "t.toml"
    f.write_text(text)
    r = _check(f)
    assert r.exit_code == 1 and "target threshold 28.00 mm: FAIL" in r.output


def test_check_exit_2_on_bad_input_and_missing_design(tmp_path, report_dir):
    (tmp_path / "bad.toml").write_text("schema_version = 1\n[project\n")
    assert _check(tmp_path / "bad.toml").exit_code == 2
    text = (report_dir / "quick.toml").read_text().replace("design_settlement_mm = 5.0\n", "")
    (tmp_path / "nodesign.toml").write_text(text)
    r = _check(tmp_path / "nodesign.toml")
    assert r.exit_code == 2 and "design_settlement_mm" in r.output


def test_check_exit_3_on_numerical_error(report_dir, tmp_path):
    # a 60 mm step up in the track: the wheel force diverges; the error names the case
    text = (report_dir / "quick.toml").read_text() + (
        '[[track.defects]]\nkind = "step"\nheight_mm = -60.0\nposition_m = 10.0\nramp_length_m = 0.0\n'
    )
    f = tmp_path / "step.toml"
    f.write_text(text)
    r = _check(f, "--no-cache")
    assert r.exit_code == 3, r.output
    assert "diverged" in r.output and "CRH380A" in r.output


def test_missing_weasyprint_gives_message_and_html(report_dir, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "weasyprint", None)  # import fails as with a missing system library
    # --no-cache: the report cache would hand out the PDF rendered earlier (the same report)
    r = CliRunner().invoke(main, ["report", str(report_dir / "quick.toml"), "-o", str(tmp_path / "o"), "--no-cache"])
    assert r.exit_code == 0
    assert "PDF not written" in r.output and (tmp_path / "o" / "report.html").exists()
    assert not (tmp_path / "o" / "report.pdf").exists()
    assert "PDF not written" in (tmp_path / "o" / "report.html").read_text()


def test_python_api_simulate(report_dir):
    from settlecheck import load_project, simulate

    res = simulate(load_project(report_dir / "quick.toml"), "CRH380A", 350.0, 10.0, None)
    assert res.carbody_acc.shape[1:] == (3, 3) and np.isfinite(res.wheel_force).all()


class _Doc(HTMLParser):
    """Elements with ids (tag, classes), links with their text, captions with their text."""

    def __init__(self):
        super().__init__()
        self.ids, self.links, self.captions, self.fields = {}, [], {}, {}
        self._a = self._cap = self._field = self._fig = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids[a["id"]] = (tag, a.get("class", ""))
        if tag == "a":
            self._a = [a.get("href", ""), a.get("class", ""), ""]
        if tag == "figure" and a.get("id", "").startswith("fig-"):
            self._fig = a["id"]
        if tag == "figcaption" and self._fig:
            self._cap = [self._fig, ""]
        if tag == "p" and a.get("id", "").startswith("tab-"):
            self._cap = [a["id"], ""]
        if "data-field" in a:
            self._field = [a["data-field"], ""]

    def handle_endtag(self, tag):
        if tag == "a" and self._a:
            self.links.append(tuple(self._a))
            self._a = None
        if tag in ("figcaption", "p") and self._cap:
            self.captions[self._cap[0]] = self._cap[1].strip()
            self._cap = None
        if tag == "td" and self._field:
            self.fields[self._field[0]] = self._field[1].strip()
            self._field = None

    def handle_data(self, data):
        for cur in (self._a, self._cap):
            if cur:
                cur[-1] += data
        if self._field:
            self._field[1] += data


def test_cover_contents_and_numbered_figures_and_tables(report_dir):
    html = (report_dir / "out" / "report.html").read_text()
    res = json.loads((report_dir / "out" / "results.json").read_text())
    doc = _Doc()
    doc.feed(html)
    # cover sheet from the [report] keys
    assert doc.fields["document_number"] == "SC-T-0042" and doc.fields["revision"] == "C"
    assert doc.fields["date"] == res["generated"][:10]
    # page 1 carries the conclusion of Section 1 (review item 12) and the time the report was written (item 20)
    cover = html[html.index('id="cover"') : html.index("</section>", html.index('id="cover"'))]
    vd = res["verdict"]
    assert f'id="cover-verdict" data-mm="{vd["admissible_settlement_mm"]}"' in cover
    assert (
        f"Admissible settlement: {vd['admissible_settlement_mm']:.2f} mm, governed by the {vd['governed_by']}" in cover
    )
    assert (
        vd["statement"] in cover and "Report written " in cover and f"from the results of {res['generated']}" in cover
    )
    assert (doc.fields["prepared_by"], doc.fields["checked_by"], doc.fields["approved_by"]) == (
        "P. Preparer",
        "Q. Checker",
        "R. Approver",
    )
    assert html.index('id="cover"') < html.index('id="toc"') < html.index('id="headline"')
    # contents: numbered sections in document order, every entry points at an existing element
    toc = [(h, t) for h, c, t in doc.links if c == "toc-entry"]
    sections = [(h, t) for h, t in toc if not h.startswith(("#fig-", "#tab-"))]
    assert len(sections) >= 10
    for i, (href, text) in enumerate(sections, start=1):
        assert text.split()[0] == str(i) and href[1:] in doc.ids and doc.ids[href[1:]][0] == "section"
    for name in ("Admissible settlement", "Model description", "Load cases", "Evaluation criteria", "Reproducibility"):
        assert any(name in t for _, t in sections), name
    positions = [html.index(f'<section id="{h[1:]}"') for h, _ in sections]
    assert positions == sorted(positions)
    # figures and tables numbered 1..n in order of appearance, listed in the contents, captions "Figure n: ..."
    for kind, prefix in (("Figure", "fig-"), ("Table", "tab-")):
        anchors = re.findall(rf'id="({prefix}\d+)"', html)
        assert anchors == [f"{prefix}{i}" for i in range(1, len(anchors) + 1)]
        assert [h for h, _ in toc if h.startswith("#" + prefix)] == ["#" + a for a in anchors]
        for i, a in enumerate(anchors, start=1):
            assert doc.captions[a].startswith(f"{kind} {i}:"), doc.captions[a][:40]
    assert len(re.findall(r'id="fig-\d+"', html)) >= 4 and len(re.findall(r'id="tab-\d+"', html)) >= 12
    assert all(doc.ids[f"fig-{i}"][0] == "figure" for i in range(1, 5))
    # cross-references: each names its target's number
    xrefs = [(h, t) for h, c, t in doc.links if c == "xref"]
    assert len(xrefs) >= 5
    for href, text in xrefs:
        assert doc.captions[href[1:]].startswith(text + ":")


def test_report_sections_and_labels(report_dir):
    html = (report_dir / "out" / "report.html").read_text()
    res = json.loads((report_dir / "out" / "results.json").read_text())
    # natural frequencies, vehicle parameters, load cases, damping
    for tid in ("girder-frequencies", "vehicle-frequencies", "vehicle-crh380a", "damping-table", "loadcases-table"):
        assert f'id="{tid}"' in html, tid
    # the governing history names its channel and the exact d*
    gov = res["governing"]
    d_star = min(
        c["critical_settlement_mm"] for c in res["critical"] if c["train"] == gov["train"] and c["status"] == "reached"
    )
    cap = re.search(
        r'<figure id="fig-\d+" class="numbered-figure">.*?<figcaption>(.*?)</figcaption>',
        html[html.index('id="history"') :],
        re.S,
    )
    assert f"d* = {d_star:.4f} mm" in cap.group(1)
    assert re.search(r"governing channel, car \d+, (over the (front|rear) bogie|car-body centre)", cap.group(1))
    # rules: evidence labels, static rules without the dynamic processing text, print units
    found = re.findall(
        r"<tr><td class=\"l\">([A-Z][A-Z0-9_.<>wbr]+)</td>(.*?)</tr>", html[html.index('id="rules-table"') :], re.S
    )
    # rule ids break only between their dot-separated tokens (review item 13): a <wbr> after every dot
    assert found and all(raw.replace("<wbr>", "").count(".") == raw.count(".<wbr>") for raw, _ in found)
    rows = {raw.replace("<wbr>", ""): row for raw, row in found}
    for r in res["rules"]:
        row = rows[r["rule_id"]]
        if r["evidence"] == "V":
            assert "V: read in a public source" in row and "unverified" not in row
        if r["evidence"] == "R":
            assert "R: recalled, unverified" in row
        if r["kind"] == "static":
            assert "filter" not in row and "evaluation zone" not in row
    assert "0.60 –" in rows["CN.TB10621.DPP"] and "0.600 1" not in html
    assert "m/s²" in rows["CN.TB10621.DECK_AZ_SLAB"] and "m/s2" not in rows["CN.TB10621.DECK_AZ_SLAB"]
    assert "350 km/h" in html[html.index('id="design-outcomes"') :]
    assert re.search(r'id="cache-reuse">\d+ task\(s\), \d+ reused from the result cache', html)


def test_unchanged_report_is_copied_from_the_report_cache(report_dir, tmp_path, monkeypatch):
    """Same results, templates and settings: report.html, report.pdf and the governing histories come from the
    report cache (nothing is rendered); results.json is written fresh."""
    from settlecheck.report import files

    def no_render(*args, **kwargs):
        raise AssertionError("rendered although the report cache holds this report")

    monkeypatch.setattr(files, "_render_report", no_render)
    r = CliRunner(env={"SOURCE_DATE_EPOCH": "1700000000"}).invoke(
        main, ["report", str(report_dir / "quick.toml"), "-o", str(tmp_path / "cached")], catch_exceptions=False
    )
    assert r.exit_code == 0, r.output
    first, again = report_dir / "out", tmp_path / "cached"
    for name in ("report.html", "report.pdf", "governing_CRH380A.npz"):
        assert (again / name).read_bytes() == (first / name).read_bytes(), name
    assert json.loads((again / "results.json").read_text())["execution"]["from_cache"] >= 1


SIMULATION_ENTRY_POINTS = {
    "settlecheck.analysis.cases": ("run_case", "run_cases", "run_spatial_case"),
    "settlecheck.analysis.simulate": ("run", "run_lanes"),
    "settlecheck.analysis.spatial_simulate": ("run_spatial",),
}
"""Every function through which settlecheck simulates (the case runners and the kernel drivers)."""
DERIVATIONS = {
    "settlecheck.analysis.indices": "*",
    "settlecheck.model.girder": ("girder_modes",),
    "settlecheck.model.vehicle": ("half_car",),
    "settlecheck.study.modes": ("damped_modes", "car_body_modes", "girder_frequency_rows", "vehicle_frequency_rows"),
    "settlecheck.study.channels": "*",
    "settlecheck.study.histories": "*",
    "settlecheck.study.refinement": "*",
    "settlecheck.study.report_data": ("report_data", "governing_runs"),
    "settlecheck.rules.evaluate": ("active_rules",),
    "settlecheck.analysis.excitation_study": ("excitation_data",),
    "settlecheck.study.axle_load": "*",
}
"""The index functions, the eigen-analysis and the study's report-data steps."""


def _forbid(monkeypatch, targets: dict) -> int:
    """Replace every function of ``targets`` ({module: names or "*" for its public functions}) wherever a loaded
    settlecheck module holds it by name, by one that raises; returns the number of bindings replaced."""
    import importlib
    import types

    forbidden = {}
    for mod, names in targets.items():
        m = importlib.import_module(mod)
        if names == "*":
            names = [n for n, f in vars(m).items() if isinstance(f, types.FunctionType) and f.__module__ == mod]
        forbidden |= {id(getattr(m, n)): f"{mod}.{n}" for n in names if not n.startswith("_")}

    def raiser(name):
        def call(*args, **kwargs):
            raise AssertionError(f"the report called {name}")

        return call

    count = 0
    for name, m in list(sys.modules.items()):
        if name.split(".")[0] != "settlecheck" or m is None:
            continue
        for attr, f in list(vars(m).items()):
            if id(f) in forbidden and callable(f):
                monkeypatch.setattr(m, attr, raiser(forbidden[id(f)]))
                count += 1
    return count


def test_report_of_a_finished_study_only_reads(report_dir, monkeypatch):
    """The study computes what the report shows (governing runs and channels, refinement runs, natural
    frequencies, excitation study), cached with it: the quick sample's study from the cache with its report data
    needs no simulation, and its report renders with every simulation entry point, index function, eigen-analysis
    and excitation study replaced by one that raises - the same report.html as the command line wrote, apart from
    the cache statistics."""
    import settlecheck
    from settlecheck.analysis.threads import one_blas_thread
    from settlecheck.report.context import build_context
    from settlecheck.report.render import render_html
    from settlecheck.study import with_report_data

    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    rp = settlecheck.load_project(report_dir / "quick.toml")
    assert _forbid(monkeypatch, SIMULATION_ENTRY_POINTS) >= 6
    with one_blas_thread():  # as settlecheck.write_report: the same rounding in the excitation study
        study = with_report_data(settlecheck.run_study(rp, jobs=1, progress=False))  # every run from the cache
    assert study.report.history is not None and len(study.report.refinement) == 3
    assert study.report.girder_frequencies and study.report.vehicle_frequencies
    assert _forbid(monkeypatch, DERIVATIONS) >= 20
    html = render_html(build_context(study))
    written = (report_dir / "out" / "report.html").read_text()
    # the report cites the typed channel and the refinement rows, and otherwise equals the first report
    assert study.report.history.channel in html and "Time-step halving and element refinement" in html
    strip = re.compile(r'<td class="l" id="cache-reuse">[^<]*</td>')  # the cache statistics of this invocation
    assert strip.sub("", html) == strip.sub("", written)
