"""Issue: non-physical results past contact loss. The superposition is used only where the wheels keep a share
of their load; beyond, full runs give the values, loss of contact is its own failing outcome, and cases outside
the model's stated validity are flagged."""

from __future__ import annotations

import numpy as np
import pytest

from settlecheck.analysis.indices import contact_loss_duration
from settlecheck.config.project import load_project
from settlecheck.study import run_study
from tests.conftest import one_car_project

SEVERE = one_car_project(name="severe", design_mm=150.0, range_mm=150.0, speeds="450")


@pytest.fixture(scope="module")
def severe(tmp_path_factory):
    f = tmp_path_factory.mktemp("sev") / "sev.toml"
    f.write_text(SEVERE)
    return run_study(load_project(f), jobs=1, use_cache=False, progress=False)


def test_design_values_past_contact_loss_come_from_full_runs(severe):
    dpp = [o for o in severe.design_check.outcomes if o.rule_id == "CN.TB10621.DPP"]
    assert dpp and all(o.value <= 1.0 + 1e-9 for o in dpp)  # an unloading rate above 1 is not physical
    block = severe.groups[0].realizations[0]
    assert block.design_from_full_run
    kinds = {f.kind for f in severe.validity}
    assert {"speed-above-validated", "design-from-full-runs", "grid-outside-superposition"} <= kinds


def test_contact_loss_is_its_own_failing_outcome(severe):
    block = severe.groups[0].realizations[0]
    # the precondition: at 150 mm and 450 km/h a wheel lifts for at least the 1 ms that makes a loss of contact
    assert block.design_contact_loss >= 1e-3, f"precondition: contact lost for {block.design_contact_loss} s"
    assert severe.design_check.contact_loss and not severe.design_check.passed
    flag = next(f for f in severe.validity if f.kind == "contact-loss")
    assert flag.fails and "ms" in flag.detail
    js = severe.to_json()
    assert js["design_check"]["contact_loss"] == list(severe.design_check.contact_loss)
    assert any(v["kind"] == "contact-loss" for v in js["validity"])


def test_grid_rows_outside_the_superposition_are_marked(severe):
    rows = severe.to_json()["cases"]
    outside = [r for r in rows if not r["within_superposition_validity"]]
    assert outside and all(r["min_force_ratio"] < 0.1 for r in outside)
    inside = [r for r in rows if r["within_superposition_validity"]]
    assert inside and inside[0]["settlement_mm"] == 0.0


class _Res:
    def __init__(self, force):
        self.wheel_force = force
        self.t = np.arange(force.shape[0]) * 5e-4
        self.x_lead = np.arange(force.shape[0]) * 0.05
        self.wheel_offset = np.zeros(force.shape[1])
        self.car_centre_offset = np.zeros(1)

    def wheel_x(self):
        return self.x_lead[:, None] - self.wheel_offset[None, :]

    def car_x(self):
        return self.x_lead[:, None] - self.car_centre_offset[None, :]


def test_contact_loss_duration_is_the_longest_zero_run_in_the_zone():
    f = np.full((100, 2), 60e3)
    f[10:13, 0] = 0.0  # 3 samples = 1.5 ms
    f[40:48, 1] = 0.0  # 8 samples = 4 ms, but partly outside the zone below
    res = _Res(f)
    assert contact_loss_duration(res, (0.0, 5.0)) == pytest.approx(8 * 5e-4)
    assert contact_loss_duration(res, (0.0, 2.15)) == pytest.approx(4 * 5e-4)  # x <= 2.15 m: samples 40..43
    assert contact_loss_duration(_Res(np.full((50, 2), 1.0)), (0.0, 5.0)) == 0.0


def test_check_gate_on_the_severe_case(tmp_path):
    """The issue's reproduction on the command line: check exits 1, results.json has no unloading rate above 1,
    the loss of contact and the validity flags are named."""
    import json
    import os
    import subprocess
    import sys

    f = tmp_path / "sev.toml"
    f.write_text(SEVERE)
    out = tmp_path / "r.json"
    r = subprocess.run(
        [sys.executable, "-m", "settlecheck", "check", str(f), "--json", str(out), "--no-cache", "--jobs", "1"],
        capture_output=True,
        text=True,
        env={**os.environ, "SETTLECHECK_DEBUG": ""},
        timeout=600,
    )
    assert r.returncode == 1, (r.stdout, r.stderr)
    res = json.loads(out.read_text())
    dpp = [o for o in res["design_check"]["outcomes"] if o["rule_id"] == "CN.TB10621.DPP"]
    assert dpp and all(o["value"] <= 1.0 + 1e-9 for o in dpp)
    kinds = {v["kind"] for v in res["validity"]}
    assert "speed-above-validated" in kinds and "design-from-full-runs" in kinds
    assert res["design_check"]["passed"] is False
    assert "above the model's validated 400 km/h" in r.stdout and "RESULT: FAIL" in r.stdout


def test_page_one_names_the_cases_outside_the_validity(severe, tmp_path):
    import settlecheck

    files = settlecheck.write_report(severe, tmp_path, pdf=False)
    html = files.html.read_text(encoding="utf-8")
    box = html[html.index('id="validity"') : html.index('id="validity"') + 3000]
    assert "above the model&#39;s validated 400 km/h" in box or "above the model's validated 400 km/h" in box
    assert html.index('id="validity"') < html.index('id="summary"')  # on page 1, before the summary table
