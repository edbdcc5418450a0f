"""Limits a checker can trace: verification records of limits, the SHA-256 of every input file and the software in
results.json, ``settlecheck reproduce``, the DRAFT mark and revision history, and the wheelset lateral force in kN
(docs/verification.md, docs/reproducibility.md)."""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import settlecheck
from settlecheck.analysis.provenance import combined_sha256, input_files, source_checkout
from settlecheck.cli import main
from settlecheck.config.project import load_project, parse_project
from settlecheck.config.verification import EXAMPLE_LABEL, load_verification
from settlecheck.errors import InputError
from settlecheck.rules.evaluate import active_rules
from settlecheck.rules.registry import RuleRegistry
from tests.conftest import MINIMAL_PROJECT, ROOT, SAMPLES, one_car_project

TB = ROOT / "rules" / "tb10621-2014.toml"
VEHICLE = ROOT / "settlecheck" / "data" / "vehicles" / "crh380a.toml"
DRAFT = "DRAFT — not checked"


def record(rule_id: str, value: float, unit: str, **changes) -> str:
    """One [[record]] of a verification file (TOML text)."""
    fields = {
        "rule_id": rule_id,
        "code": "TB 10621",
        "edition": "2014",
        "clause": "7.3.4",
        "page_or_table": "p. 87, Table 7.3.4",
        "value": value,
        "unit": unit,
        "verified_by": "V. Checker",
        "date": "2026-12-01",
        "note": "read in the office copy",
    } | changes
    body = "".join(f"{k} = {json.dumps(v)}\n" for k, v in fields.items())
    return f"[[record]]\n{body}"


def verification_text(*records: str, example: bool = False) -> str:
    head = f'[verification]\ntitle = "office records"\nexample = {str(example).lower()}\n'
    return head + "".join(records)


def write_project(d: Path, records: str, overrides: str = "") -> Path:
    """A one-car study in ``d`` with a local copy of the TB 10621 rule set and of the CRH380A vehicle file."""
    shutil.copyfile(TB, d / "rules_tb.toml")
    shutil.copyfile(VEHICLE, d / "veh.toml")
    (d / "ver.toml").write_text(records)
    rules = f'[rules]\nsets = ["rules_tb.toml"]\nverification = "ver.toml"\n{overrides}'
    f = d / "p.toml"
    f.write_text(one_car_project(speeds="350", trains=(("veh.toml", "CRH380A"),), extra=rules))
    return f


DPP = record("CN.TB10621.DPP", 0.6, "1")
SETTLE = record("CN.TB10621.SETTLE_DIFF_SLAB", 5.0, "mm", clause="7.2.1", page_or_table="p. 80")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The study of the one-car project with two verified limits, its results.json and report.html (no PDF)."""
    d = tmp_path_factory.mktemp("trace")
    f = write_project(d, verification_text(DPP, SETTLE))
    st = settlecheck.run_study(load_project(f), jobs=1, use_cache=False, progress=False)
    settlecheck.write_report(st, d / "out", pdf=False)
    return st, d


def _inproc(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


# --- verification records -------------------------------------------------------------------------------------------


def test_a_record_marks_its_rule_verified_and_normative_and_nothing_else(study):
    st, d = study
    by_id = {a.id: a for a in st.rules}
    assert by_id["CN.TB10621.DPP"].verified and by_id["CN.TB10621.DPP"].normative
    assert not by_id["CN.TB10621.DPP"].rule.normative  # the rule file still says not normative
    unverified = [a for a in st.rules if a.id not in ("CN.TB10621.DPP", "CN.TB10621.SETTLE_DIFF_SLAB")]
    assert all(a.verification is None and not a.normative for a in unverified)
    vd = st.to_json()["verdict"]
    assert set(vd["verified"]) == {"CN.TB10621.DPP", "CN.TB10621.SETTLE_DIFF_SLAB"}
    assert not set(vd["verified"]) & set(vd["non_normative"])
    assert vd["non_normative_share"] == pytest.approx(len(vd["non_normative"]) / len(vd["evaluated"]))
    assert len(vd["non_normative"]) == len(vd["evaluated"]) - 2


def test_the_report_shows_who_verified_what_against_which_clause(study):
    _, d = study
    html = (d / "out" / "report.html").read_text()
    cover = html[html.index('id="cover"') : html.index('id="cover-limits"') + 400]
    assert "Limits verified by V. Checker (2 of" in cover
    cell = re.search(r'data-verified="CN.TB10621.DPP">(.*?)</span>', html).group(1)
    assert "verified by V. Checker on 2026-12-01 against TB 10621 2014 clause 7.3.4, p. 87, Table 7.3.4" in cell
    assert "EXAMPLE" not in cell
    rules = html[html.index('id="rules-table"') : html.index("</table>", html.index('id="rules-table"'))]
    assert "&lt;= 0.13 g" in rules and "&lt;= 5.0 m/s²" in rules  # the code's form: g stays g, m/s² stays m/s²
    share = re.sub(r"<[^>]+>", "", re.search(r'<p id="non-normative">.*?</p>', html, re.S).group(0))
    assert "Verified by a record (counted as normative): CN.TB10621.DPP, CN.TB10621.SETTLE_DIFF_SLAB" in share


def test_the_example_file_renders_as_example_records_not_a_verification():
    rp = load_project(SAMPLES / "quick_verified.toml")
    active = active_rules(RuleRegistry.discover(), rp)
    verified = [a for a in active if a.verified]
    assert len(verified) == 3 and all(a.verification.example for a in verified)
    assert all(a.verification.statement.startswith(EXAMPLE_LABEL) for a in verified)
    ex = load_verification(SAMPLES / "verification.example.toml")
    assert ex.data.verification.example and all("EXAMPLE" in r.note for r in ex.data.record)
    no_file = active_rules(RuleRegistry.discover(), load_project(SAMPLES / "quick.toml"))
    assert not any(a.verified for a in no_file)  # nothing is verified without a record


@pytest.mark.parametrize(
    "records, overrides, needles",
    [
        (record("CN.TB10621.CB_AZ", 0.15, "g"), "", ["record[0].value", "0.15 g", "0.13 g", "CN.TB10621.CB_AZ"]),
        (DPP, '[rules.overrides]\n"CN.TB10621.DPP" = 0.55\n', ["the value read 0.6 ", "0.55", "overrides of"]),
        (record("CN.TB10621.CB_AZ", 1.275, "m/s2"), "", ["record[0].unit", "'g'"]),
        (record("CN.TB10621.DPP", 0.6, "1", edition="2009"), "", ["record[0].code", "TB 10621 2009"]),
        (record("CN.TB10621.DPP", 0.6, "1", date="1.12.2026"), "", ["record[0].date", "YYYY-MM-DD"]),
        (DPP + DPP, "", ["more than one record", "CN.TB10621.DPP"]),
    ],
)
def test_a_record_that_disagrees_is_an_input_error(tmp_path, records, overrides, needles):
    f = write_project(tmp_path, verification_text(records), overrides)
    r = _inproc("validate", f)
    assert r.exit_code == 2 and "Traceback" not in r.output, r.output
    assert "ver.toml" in r.output
    for n in needles:
        assert n in r.output, (n, r.output)


def test_an_example_file_holds_only_example_records(tmp_path):
    (tmp_path / "v.toml").write_text(verification_text(DPP, example=True))
    with pytest.raises(InputError, match=r"record\[0\].example"):
        load_verification(tmp_path / "v.toml")


def test_rules_commands_show_the_verification_state(tmp_path):
    (tmp_path / "v.toml").write_text(verification_text(DPP))
    r = _inproc("rules", "show", "tb10621-2014", "--verification", tmp_path / "v.toml")
    assert r.exit_code == 0, r.output
    dpp = r.output[r.output.index("CN.TB10621.DPP:") :]
    assert "verification: verified by V. Checker on 2026-12-01 against TB 10621 2014 clause 7.3.4" in dpp
    assert "(not normative: unverified)" not in dpp.split("\n")[2]
    assert "verification: no verification record (not verified)" in r.output
    r = _inproc("validate", SAMPLES / "quick_verified.toml")
    assert r.exit_code == 0 and re.search(r"\d+ rules \(3 verified by records \(EXAMPLE records, not a", r.output)
    r = _inproc("rules", "--project", SAMPLES / "quick_verified.toml")
    assert r.exit_code == 0 and re.search(r"3 of \d+ verified", r.output) and "EXAMPLE file, not a" in r.output
    r = _inproc("rules", "show", "tb10621-2014", "--verification", tmp_path / "missing.toml")
    assert r.exit_code == 2 and "missing.toml" in r.output


# --- reproducible archives ------------------------------------------------------------------------------------------


def test_results_record_every_input_file_and_the_software(study):
    st, d = study
    res = st.to_json()
    files = {f["role"]: f for f in res["inputs"]["files"]}
    assert {"project", "rule set", "verification", "rail", "fastener", "girder", "vehicle"} <= set(files)
    for role, name in (("project", "p.toml"), ("rule set", "rules_tb.toml"), ("vehicle", "veh.toml")):
        assert Path(files[role]["path"]) == (d / name).resolve()
        assert files[role]["sha256"] == __import__("hashlib").sha256((d / name).read_bytes()).hexdigest()
    assert res["inputs"]["sha256"] == combined_sha256(st.inputs) != res["input_sha256"] == files["project"]["sha256"]
    env = res["environment"]
    assert env["numpy"] == np.__version__ and env["settlecheck"] == settlecheck.__version__
    assert {"python", "scipy", "numba", "platform", "git"} <= set(env)
    html = (d / "out" / "report.html").read_text()
    assert res["inputs"]["sha256"] in html and files["vehicle"]["sha256"] in html and env["numba"] in html


def test_one_byte_in_a_rule_file_or_a_vehicle_file_changes_its_recorded_hash(tmp_path):
    f = write_project(tmp_path, verification_text(DPP))
    rule_files = (("rules_tb.toml", tmp_path / "rules_tb.toml"),)
    before = input_files(load_project(f), rule_files)
    for name in ("rules_tb.toml", "veh.toml"):
        p = tmp_path / name
        p.write_bytes(p.read_bytes() + b" ")  # one byte, the numbers unchanged
        after = input_files(load_project(f), rule_files)
        changed = [a.name for a, b in zip(before, after) if a.sha256 != b.sha256]
        assert changed == [name] and combined_sha256(after) != combined_sha256(before)
        before = after


def test_the_spatial_model_hashes_its_lateral_spectra_vehicle_sets_and_profiles(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(one_car_project(realizations=1, extra='model = "spatial"\n'))
    roles = [x.role for x in input_files(load_project(f))]
    assert roles.count("lateral spectrum") == 3 and "spatial vehicle" in roles and roles.count("profile") == 2
    assert "spectrum" in roles and roles[0] == "project"


def test_git_absent_gives_unknown(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    state = source_checkout()
    assert state["commit"] == "unknown" and state["dirty"] is None


def test_reproduce_confirms_an_unchanged_installation_and_names_what_a_rule_change_alters(study, tmp_path):
    st, d = study
    archive = tmp_path / "results.json"
    archive.write_text(json.dumps(st.to_json()))
    r = _inproc("reproduce", archive)
    assert r.exit_code == 0, r.output
    assert re.search(r"identical: all \d+ values of the archive are reproduced exactly", r.output)
    rules = d / "rules_tb.toml"
    original = rules.read_text()
    try:
        rules.write_text(original.replace("limit = 0.13\n", "limit = 0.12\n", 1))  # CN.TB10621.CB_AZ
        r = _inproc("reproduce", archive, "-o", tmp_path / "again")
        assert r.exit_code == 1, r.output
        assert "input changed since the archive: rule set rules_tb.toml" in r.output
        assert "rules[0].limit: 0.13, 0.12" in r.output
        diffs = json.loads((tmp_path / "again" / "reproduction.json").read_text())["differences"]
        paths = {x["path"] for x in diffs}
        assert any(p.startswith("critical[") and p.endswith("critical_settlement_mm") for p in paths)
        assert not any(p.startswith(("generated", "execution", "environment")) for p in paths)
    finally:
        rules.write_text(original)


def test_reproduce_refuses_a_changed_project_file(study, tmp_path):
    st, d = study
    res = st.to_json()
    res["inputs"]["files"][0]["sha256"] = "0" * 64
    archive = tmp_path / "results.json"
    archive.write_text(json.dumps(res))
    r = _inproc("reproduce", archive)
    assert r.exit_code == 2 and "inputs.files[0].sha256" in r.output and "0" * 64 in r.output, r.output
    (tmp_path / "old.json").write_text(json.dumps({"governing": {}}))
    r = _inproc("reproduce", tmp_path / "old.json")
    assert r.exit_code == 2 and "inputs.files" in r.output


# --- document control -----------------------------------------------------------------------------------------------


def assert_draft_mark(html: str, pdf: Path | None, draft: bool) -> None:
    """The DRAFT mark: in the HTML (a fixed banner and the cover note) and on every PDF page, or nowhere."""
    assert ('id="draft-mark"' in html) is draft and ('id="draft-note"' in html) is draft
    assert (DRAFT in html) is draft
    if pdf is not None:
        pypdf = pytest.importorskip("pypdf")
        pages = [p.extract_text() for p in pypdf.PdfReader(str(pdf)).pages]
        assert [DRAFT in t for t in pages] == [draft] * len(pages)


def test_draft_mark_until_checked_and_approved_and_the_revision_history(study, tmp_path):
    st, _ = study
    rp = st.context.rp
    assert_draft_mark((study[1] / "out" / "report.html").read_text(), None, True)
    rev = (
        '[[report.revision]]\nrevision = "A"\ndate = "2026-11-02"\ndescription = "first issue"\nby = "P. Preparer"\n'
        '[[report.revision]]\nrevision = "B"\ndate = "2026-12-20"\ndescription = "limits verified"\nby = "P. P."\n'
    )
    assert parse_project(MINIMAL_PROJECT + '[report]\nchecked_by = "Q. Checker"\n' + rev).report.draft
    report = parse_project(MINIMAL_PROJECT + '[report]\nchecked_by = "Q"\napproved_by = "R"\n' + rev).report
    assert not report.draft and report.revision == "B"
    p = dataclasses.replace(rp.project, report=report)
    st2 = dataclasses.replace(st, context=dataclasses.replace(st.context, rp=dataclasses.replace(rp, project=p)))
    html = Path(settlecheck.write_report(st2, tmp_path, pdf=False).html).read_text()
    assert_draft_mark(html, None, False)
    table = html[html.index('id="revision-history"') : html.index("</table>", html.index('id="revision-history"'))]
    assert "first issue" in table and "limits verified" in table and table.index(">A<") < table.index(">B<")
    assert 'data-field="revision">B<' in html


def test_revision_shorthand_and_bad_revision_dates():
    assert parse_project(MINIMAL_PROJECT + '[report]\nrevision = "C"\n').report.revision == "C"
    assert parse_project(MINIMAL_PROJECT).report.revisions == ()
    bad = MINIMAL_PROJECT + '[[report.revision]]\nrevision = "A"\ndate = "soon"\ndescription = "x"\nby = "y"\n'
    with pytest.raises(InputError, match=r"report.revision\[0\].date.*YYYY-MM-DD"):
        parse_project(bad, "p.toml")


# --- wheelset lateral force -----------------------------------------------------------------------------------------


def test_wheelset_lateral_force_in_kn_beside_its_limit_in_kn():
    """GB/T 5599: H <= 15 + P0/3 kN; CRH380A P0 = 2 x 65.00 kN = 130.0 kN -> 58.33 kN; a ratio 0.5 is H = 29.2 kN."""
    from types import SimpleNamespace

    from settlecheck.report.axle_load import add_forces
    from settlecheck.rules.model import load_ruleset_file
    from settlecheck.study.axle_load import axle_load_limits

    rp = load_project(SAMPLES / "quick.toml")
    h = next(r for r in load_ruleset_file(ROOT / "rules" / "gbt5599-2019.toml").rule if r.id == "CN.GB5599_2019.H")
    assert h.limit_form == "15 + P0/3 kN" and h.axle_load_limit(130e3) == pytest.approx(58.333e3, rel=1e-4)
    assert "10 + P0/3 kN" in h.disputed and "xuerudai/gbt5599-dynamics" in h.disputed
    axle = {"constant_kN": 15.0, "axle_load_factor": 1 / 3, "form": h.limit_form}
    out = {"train": "CRH380A", "rule_id": h.id, "value": 0.5, "limit": 1.0}
    res = {"rules": [{"rule_id": h.id, "axle_load_limit": axle}], "design_check": {"outcomes": [out]}}
    study = SimpleNamespace(context=SimpleNamespace(rp=rp, spatial={}), rules=(SimpleNamespace(id=h.id, rule=h),))
    (limit,) = axle_load_limits(study)  # the study's: P0 and the limit in N
    assert limit.train == "CRH380A" and limit.uniform and limit.limit[1] == pytest.approx(58.333e3, rel=1e-4)
    add_forces(res, (limit,))
    row = res["rules"][0]["axle_limits"][0]
    assert row["uniform"] and row["p0_kN"][0] == pytest.approx(130.0, rel=1e-3)
    assert out["force_kN"] == pytest.approx(29.17, rel=1e-3) and out["force_limit_kN"] == pytest.approx(58.33, rel=1e-3)


def test_the_ratio_index_takes_its_limit_form_from_the_rule(tmp_path, monkeypatch):
    from settlecheck.analysis.catalogue import CATALOGUE
    from settlecheck.rules import registry
    from settlecheck.rules.model import load_ruleset_file

    text = (ROOT / "rules" / "gbt5599-2019.toml").read_text()
    h = next(r for r in load_ruleset_file(ROOT / "rules" / "gbt5599-2019.toml").rule if r.id == "CN.GB5599_2019.H")
    seen = {}
    entry = dataclasses.replace(
        CATALOGUE["wheelset_lateral_force_ratio"],
        function=lambda res, zone, filt, practice, constant, factor: seen.update(c=constant, f=factor),
    )
    monkeypatch.setattr(registry, "rule_filter", lambda rule, ctx: None)
    registry.CatalogueIndex(entry)(None, None, dataclasses.replace(h, limit_constant=10e3), {})
    assert seen == {"c": 10e3, "f": pytest.approx(1 / 3)}
    (tmp_path / "g.toml").write_text(text.replace("limit_constant_kN = 15.0\n", ""))
    with pytest.raises(InputError, match=r"rule\[\d+\].limit_constant_kN.*15 and 0.3333"):
        load_ruleset_file(tmp_path / "g.toml")


def test_an_axle_load_record_reads_the_form(tmp_path):
    from settlecheck.rules.verification import verified_records

    reg = RuleRegistry.discover()
    rs = reg.load("gbt5599-2019")
    base = {"code": "GB/T 5599", "edition": "2019", "clause": "9", "page_or_table": "Table 3"}
    ok = record("CN.GB5599_2019.H", 15.0, "kN", axle_load_factor=1 / 3, **base)
    (tmp_path / "v.toml").write_text(verification_text(ok))
    recs = verified_records(rs, "gbt.toml", load_verification(tmp_path / "v.toml"))
    assert recs["CN.GB5599_2019.H"].value_text == "15 + 0.3333 x P0 kN"
    (tmp_path / "v.toml").write_text(verification_text(ok.replace("value = 15.0", "value = 10.0")))
    with pytest.raises(InputError, match=r"10 \+ 0.333333 x P0 kN differs .* 15 \+ 0.333333 x P0 kN"):
        verified_records(rs, "gbt.toml", load_verification(tmp_path / "v.toml"))


def test_a_line_file_refuses_verification_records_it_would_not_show(tmp_path):
    from types import SimpleNamespace

    from settlecheck.monitoring.run import _static_rules_of

    f = tmp_path / "line.toml"
    f.write_text('[rules]\nsets = ["tb10621-2014"]\nverification = "v.toml"\n')
    with pytest.raises(InputError, match=r"rules.verification.*not by settlecheck monitor"):
        _static_rules_of(SimpleNamespace(line_file=str(f)))
