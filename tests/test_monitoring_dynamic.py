"""Dynamic screening of a monitored line: superposition against full runs, the CLI gate, speed restrictions.

A trimmed line (7 supports, the last span 24 m: six window types; a 3-car train at one speed, one irregularity
realization) keeps the runs short; the window types of the sample line are of the same kind.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from settlecheck.analysis.superposition import CHANNELS
from settlecheck.analysis.sweep import context_for
from settlecheck.cli import main
from settlecheck.monitoring import dynamic as dyn
from settlecheck.monitoring import groups as grp
from settlecheck.monitoring.lines import load_line
from settlecheck.monitoring.run import run_monitoring
from settlecheck.monitoring.screening import location_windows
from settlecheck.monitoring.surveys import load_surveys
from settlecheck.report.monitor import render_monitor_html

N_SPANS = 6
SHORT = 5  # the last span is a 24 m girder
SETTLED = "P003"
LINE = """[line]
name = "trimmed test line (SYNTHETIC data)"
synthetic = true
piers_csv = "piers.csv"
surveys_csv = "surveys.csv"

[[fleet]]
train = "crh380a"
label = "CRH380A"
cars = 3
speeds_kmh = [350]

[track.irregularity]
spectrum = "tbt3352_vertical"
realizations = 1

[rules]
sets = ["tb10621-2014"]
{overrides}
[analysis]
run_in_m = 60.0

[monitor]
verify_margin = {margin}
restriction_step_kmh = 25.0
restriction_min_kmh = {restriction_min}
verify_worst = {verify_worst}
{monitor_extra}"""


def write_line(d, overrides="", margin=0.8, settled_mm=24.0, restriction_min=250.0, verify_worst=3, monitor_extra=""):
    """A trimmed line with three surveys: a ``settled_mm`` settlement of P003 (24 mm: a static failure), small
    ones elsewhere."""
    d.mkdir(parents=True, exist_ok=True)
    rows = ["pier_id,chainage_m,span_back,span_ahead"]
    ch, ids = 2000.0, []
    for i in range(N_SPANS + 1):
        pid = f"A{i:03d}" if i in (0, N_SPANS) else f"P{i:03d}"
        ids.append(pid)
        back = "" if i == 0 else ("pc_box_24m" if i - 1 == SHORT else "pc_box_32m")
        ahead = "" if i == N_SPANS else ("pc_box_24m" if i == SHORT else "pc_box_32m")
        rows.append(f"{pid},{ch:.3f},{back},{ahead}")
        ch += 24.7 if i == SHORT else 32.7
    (d / "piers.csv").write_text("\n".join(rows) + "\n")
    srows = ["survey,pier_id,date,left_mm,right_mm"]
    for lab, date, f in (("S0", "2024-01-01", 0.0), ("S1", "2024-07-01", 0.6), ("S2", "2025-01-01", 1.0)):
        for k, pid in enumerate(ids):
            s = f * (0.3 * (k % 3) + (settled_mm if pid == SETTLED else 0.0))
            srows.append(f"{lab},{pid},{date},{s:.2f},{s + 0.4 * f:.2f}")
    (d / "surveys.csv").write_text("\n".join(srows) + "\n")
    text = LINE.format(
        overrides=overrides,
        margin=margin,
        restriction_min=restriction_min,
        verify_worst=verify_worst,
        monitor_extra=monitor_extra,
    )
    (d / "line.toml").write_text(text)
    return d / "line.toml"


@pytest.fixture(scope="module")
def trimmed(tmp_path_factory):
    return write_line(tmp_path_factory.mktemp("monitor"))


@pytest.fixture(scope="module")
def setup_and_responses(trimmed):
    line = load_line(trimmed)
    setup = dyn.load_dynamic(line, location_windows(line, 2))
    ctx = context_for(setup.rp)
    k = line.index(SETTLED)
    t = int(setup.type_index[k])
    name = setup.type_names[t]
    ur = dyn.compute_unit_responses(setup.rp, name, "CRH380A", 350 / 3.6)
    return line, setup, ctx, k, t, name, ur


def test_uniform_settlement_of_a_window_is_a_rigid_shift(setup_and_responses):
    """Beyond the window the track follows the outer supports: settling every support by s lowers the whole rail
    by s (no kink at the window ends), a superposition invariant of the unit deformations."""
    _line, setup, ctx, _k, t, name, _ur = setup_and_responses
    u = dyn.unit_deformations(ctx.lines[name])
    assert u.shape[1] == setup.n_window_supports[t]
    np.testing.assert_allclose(u.sum(axis=1), 1.0, atol=1e-12)


def test_vectorised_screening_equals_the_superposed_result(setup_and_responses):
    """The matrix form of the screening and the index functions on r0 + sum s_j g_j give the same values."""
    _line, setup, ctx, _k, t, name, ur = setup_and_responses
    zone = dyn.location_zone(ctx.lines[name], setup.pier_position[t])
    S = np.random.default_rng(1).uniform(0.0, 0.02, (6, setup.n_window_supports[t]))
    for c in dyn.criteria_of(setup, ctx, name):
        fast = dyn.screen_values(c, ur, zone, S)[0]
        slow = [c.value(dyn.Superposed(ur.r0[0], ur.g, s), zone) for s in S]
        np.testing.assert_allclose(fast, slow, rtol=1e-10, err_msg=c.id)


def test_stored_group_holds_what_the_screening_reads_and_screens_identically(setup_and_responses, tmp_path):
    """A group stores the car-body and wheel channels at the zone samples and the girder accelerations in full
    (float32, as the former store of every channel): the screened values are bit for bit those of the full
    store, in a fraction of its size; every sample not stored is NaN and another zone is refused."""
    _line, setup, ctx, _k, t, name, ur = setup_and_responses
    zone = dyn.location_zone(ctx.lines[name], setup.pier_position[t])
    crit = [c for c in dyn.criteria_of(setup, ctx, name) if c.applies(350 / 3.6, "ballastless")]
    plan = grp.storage_plan(crit)
    assert plan == {"carbody_acc": "zone", "girder_acc": "full", "wheel_force": "zone"}
    path = tmp_path / "group.npz"
    grp.save(grp.compact(ur, zone, plan), path)
    stored = grp.load(path)

    def f32(res):
        return replace(res, **{c: getattr(res, c).astype(np.float32).astype(float) for c in CHANNELS})

    full = dyn.UnitResponses(ur.smooth, [f32(r) for r in ur.r0], [f32(g) for g in ur.g])
    S = np.random.default_rng(3).uniform(-0.005, 0.03, (40, setup.n_window_supports[t]))
    for c in crit:
        np.testing.assert_array_equal(dyn.screen_values(c, stored, zone, S), dyn.screen_values(c, full, zone, S))
    full_bytes = sum(getattr(r, c).astype(np.float32).nbytes for r in (*ur.r0, *ur.g, ur.smooth) for c in CHANNELS)
    assert path.stat().st_size < 0.3 * full_bytes, (path.stat().st_size, full_bytes)
    assert np.isnan(stored.g[0].rail_disp).all() and np.isnan(stored.r0[0].wheel_force).any()
    with pytest.raises(ValueError, match="zone"):
        dyn.screen_values(crit[0], stored, (zone[0] + 1.0, zone[1]), S)
    # an index screened on a superposed result (a plugin's) needs every channel of the whole run
    plugin = replace(crit[0], index_fn=lambda res, z, rule, c: 0.0)
    assert grp.storage_plan([*crit, plugin]) == {c: "full" for c in CHANNELS}


def test_screening_error_against_full_runs(setup_and_responses, trimmed):
    """Screened values of measured-like profiles of three locations against full runs of the same window: the
    relative error is below the study's verification tolerance (0.5 %, analysis.sweep.VERIFY_TOLERANCE)."""
    line, setup, ctx, _k, _t, _name, _ur = setup_and_responses
    surveys = load_surveys(trimmed.parent / "surveys.csv", line)
    worst = 0.0
    for pid in ("P002", SETTLED, "P004"):
        k = line.index(pid)
        t = int(setup.type_index[k])
        name = setup.type_names[t]
        ur = dyn.compute_unit_responses(setup.rp, name, "CRH380A", 350 / 3.6)
        zone = dyn.location_zone(ctx.lines[name], setup.pier_position[t])
        s = surveys.right[-1, setup.supports(k)]
        crit = dyn.criteria_of(setup, ctx, name)
        full = dyn.full_values(setup.rp, name, "CRH380A", 350 / 3.6, s, crit)["values"]
        for c in crit:
            screened = dyn.screen_values(c, ur, zone, s[None, :])[0, 0]
            err = abs(screened - full[c.id][0]) / full[c.id][0]
            worst = max(worst, err)
            assert err < 0.005, (pid, c.id, screened, full[c.id][0])
    assert worst > 0.0  # the comparison is not trivial: the contact is nonlinear


def test_cli_monitor_gate_junit_results_and_resume(trimmed, tmp_path):
    out = tmp_path / "out"
    junit = tmp_path / "junit.xml"
    args = ["monitor", str(trimmed), "-o", str(out), "--junit", str(junit), "--jobs", "1", "--no-pdf"]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 1, r.output  # P003 exceeds the static limits
    assert f"FAIL {SETTLED}" in r.output
    res = json.loads((out / "results.json").read_text())
    assert res["kind"] == "monitoring" and res["synthetic"] and res["gate_survey"] == "S2"
    assert set(res["input_sha256"]) == {"line", "piers", "surveys"}
    assert res["seeds"]["realizations"] == 1 and "irregularity_seed" in res["seeds"]
    failing = {v["pier"] for v in res["locations"] if v["status"] == "fail"}
    assert SETTLED in failing
    # every location has a dynamic utilisation, the settled one is verified by a full run
    assert all(v["dynamic_utilisation"] is not None for v in res["locations"])
    suite = ET.parse(junit).getroot()
    assert int(suite.get("tests")) == N_SPANS + 1
    assert int(suite.get("failures")) == len(failing)
    failed_cases = {c.get("name").split()[0] for c in suite if c.find("failure") is not None}
    assert failed_cases == failing
    html = (out / "monitor.html").read_text()
    assert "SYNTHETIC DATA" in html and "Worst locations" in html and "Speed restrictions" in html
    assert "Hot spots and actions" in html and "Caveats" in html and 'id="signature-block"' in html
    assert 'id="window-checks"' in html and "Window of the dynamic values" in html
    assert res["window_checks"] and all(h["window_spans"] >= 2 for h in res["hot_spots"])
    # the gate survey by date, and a rerun reads every group from the cache
    r2 = CliRunner().invoke(main, args[:-1] + ["--survey", "2024-07-01", "--no-pdf"])
    assert r2.exit_code in (0, 1), r2.output
    res2 = json.loads((out / "results.json").read_text())
    assert res2["gate_survey"] == "S1"
    # the 6 groups of the 2-span windows come from the cache; the windows widened for this gate survey's hot spots
    # may need groups of their own
    assert res2["execution"]["groups_from_cache"] >= 6
    assert res2["execution"]["groups"] - res2["execution"]["groups_from_cache"] <= 3
    # the first gate survey again: every group and every run of the window checks comes from the cache
    r3 = CliRunner().invoke(main, args)
    assert r3.exit_code == 1, r3.output
    ex3 = json.loads((out / "results.json").read_text())["execution"]
    assert ex3["window_check_runs"] > 0 and ex3["window_check_runs_from_cache"] == ex3["window_check_runs"]
    assert ex3["groups_from_cache"] == ex3["groups"]


def test_fastener_adjustment_residual_and_its_dynamic_check(trimmed):
    """24 mm at P003 within a 26 mm range: re-levelled, the rail over P002-P004 is straight (residual below
    0.5 % of the settlement), the residual profile of the settled window is the irregularity's to that accuracy
    (no step), and the full runs on it give the irregularity-alone utilisation of the screening (within 2 %).
    Uses the cache of the CLI test's line (same directory: only the residual runs are new)."""
    from settlecheck.monitoring import adjustment as A

    text = trimmed.read_text() + '\n[fastener_adjustment]\nup_mm = 26.0\ndown_mm = 4.0\nsource = "test range"\n'
    path = trimmed.parent / "line_adjust.toml"
    path.write_text(text)
    res = run_monitoring(path, jobs=1, progress=False)
    a = res.assessment
    spot = a.spots[0]
    assert spot.label == "P002-P004" and spot.cls == "act-now"
    adj = a.adjustments[spot.label]
    assert adj.exhausted == 0 and adj.max_adjustment == pytest.approx(0.024 + 0.4e-3, abs=0.6e-3)
    assert adj.residual_peak < 0.005 * 0.024
    # the residual profile of P003's window on the irregular track is the irregularity plus a straight rail
    line, setup = res.line, dyn.load_dynamic(res.line, location_windows(res.line, 2))
    ctx = context_for(setup.rp)
    k = line.index(SETTLED)
    lc = ctx.lines[setup.type_names[setup.type_index[k]]]
    s_line = res.surveys.right[-1]
    ad = A.window_adjustment(line, setup, ctx, k, A.stretch_of(line, spot.supports), s_line, line.adjustment)
    prof = A.residual_profile(lc, s_line[setup.supports(k)], ad, 0)
    base = dyn.window_profile(lc, np.zeros(setup.n_window_supports[setup.type_index[k]]), 0)
    lo, hi = dyn.location_zone(lc, setup.pier_position[setup.type_index[k]])
    zone = (lc.profile_x >= lo) & (lc.profile_x <= hi)
    diff = prof - base
    assert np.ptp(diff[zone]) < 0.5e-3  # nearly a rigid offset over the pier's spans, not the 24 mm dip
    assert np.max(np.abs(np.diff(diff))) < 1e-4  # smooth everywhere (no step at the rail's ends)
    # P002's window ends at P004 while the re-levelled stretch runs on to P005: the adjustment continues beyond the
    # window as its track does, so no ramp appears at the end of the rail's domain
    for kk in (line.index("P002"), line.index("P004")):
        lk = ctx.lines[setup.type_names[setup.type_index[kk]]]
        ak = A.window_adjustment(line, setup, ctx, kk, A.stretch_of(line, spot.supports), s_line, line.adjustment)
        pk = A.residual_profile(lk, s_line[setup.supports(kk)], ak, None)
        assert np.max(np.abs(np.diff(pk))) < 1e-4 and np.ptp(pk) < 2e-3, line.ids[kk]
    # dynamic check: the full runs after the adjustment against the screened irregularity baseline
    base_u = max(np.nanmax([d.baseline[r][list(spot.supports)] for r in d.baseline]) for d in res.dynamic)
    assert adj.dynamic_after == pytest.approx(base_u, rel=0.02)
    assert adj.dynamic_before > adj.dynamic_after
    actions = {x.kind for x in a.actions[spot.label]}
    assert {"re-survey", "track-geometry check", "fastener adjustment", "structural measure"} <= actions
    # the hot spot's window was chosen by the convergence check, and its supports were screened on it
    # (on this line the 3-car train's response behind the 24 mm settlement keeps changing with the spans before
    # the zone: the check at P004 is not converged at the cap of 3 spans, and says so)
    w = res.window_choice_of(spot.supports)
    assert w is not None and w.pier in {"P002", SETTLED, "P004"} and w.steps
    assert w.converged or w.spans == res.monitor.window_max_spans
    assert all(int(res.window_spans[k]) == w.spans for k in spot.supports)
    assert all(int(res.window_spans[k]) == 2 for k in range(N_SPANS + 1) if k not in spot.supports)
    hs = res.to_json()["hot_spots"][0]
    assert hs["window_spans"] == w.spans and hs["window_check"]["converged"] is w.converged


def test_window_chosen_by_a_convergence_check(trimmed):
    """P003 (24 mm): the settlement's part of its wheel unloading rate (utilisation with minus without the
    settlement, on the same window) is 0.258 on the 2-span window and 0.231 on 3 spans (0.027 of the limit, 11 % of
    the part: on the 2-span window the train runs onto the bridge one span before the zone), so the window is
    widened to 3 spans, which agree with 4 (on this short line both are the whole line). P002's 2-span window
    already starts at the abutment and one span more ahead changes nothing: it stays at 2. At a cap of 3 spans
    P003's check is not converged and says so, naming the pier and the index."""
    from settlecheck.monitoring.window_check import FLOOR, TOLERANCE, SmoothRuns, choose_window

    line = load_line(trimmed)
    s = load_surveys(trimmed.parent / "surveys.csv", line).right[-1]
    runs = SmoothRuns(line)
    k = line.index(SETTLED)
    wide = choose_window(runs, "P002-P004", (2, 3, 4), k, "CRH380A", 350 / 3.6, s, "right", 2, 4)
    assert wide.spans == 3 and wide.converged and len(wide.steps) == 2
    first = wide.steps[0]
    rule = first.worst[0]
    assert rule.endswith("DPP") and first.worst[1] > 0.05 and first.absolute[rule] > FLOOR
    # the parts compared are the settlement's: below the utilisation with the settlement (the bridge's own response
    # and the train's run onto the window are taken out)
    assert all(first.narrow[r] < first.total_narrow[r] for r in first.narrow)
    assert max(wide.steps[1].absolute.values()) <= max(FLOOR, TOLERANCE * max(wide.steps[1].wide.values()))
    stay = choose_window(runs, "P002", (2,), line.index("P002"), "CRH380A", 350 / 3.6, s, "right", 2, 4)
    assert stay.spans == 2 and stay.converged and len(stay.steps) == 1
    capped = choose_window(runs, "P003", (3,), k, "CRH380A", 350 / 3.6, s, "right", 2, 3)
    assert capped.converged is False and capped.spans == 3
    assert "NOT CONVERGED" in capped.text() and SETTLED in capped.text() and capped.difference[0] in capped.text()
    assert capped.to_json()["converged"] is False and capped.to_json()["window_spans"] == 3


def test_window_agreement_relative_or_below_the_floor():
    """Consecutive windows agree when the settlement's parts differ by at most 1 % of the part or 0.01 of the
    limit: a small part may differ by half of itself, a large part by no more than 1 % of itself."""
    from settlecheck.monitoring.window_check import WindowStep

    small = WindowStep(2, {"r": 0.004}, {"r": 0.009})  # 0.005 of the limit, 56 % of the part
    assert small.converged and small.worst == ("r", pytest.approx(0.5 / 0.9))
    assert not WindowStep(2, {"r": 0.004}, {"r": 0.025}).converged  # 0.021 of the limit
    assert WindowStep(2, {"r": 0.500}, {"r": 0.508}).converged  # 0.008 of the limit, 1.6 % of the part
    assert not WindowStep(2, {"r": 2.00}, {"r": 2.03}).converged  # 1.5 % of the part, above the floor
    # the rule furthest from agreement is named, not the one of largest relative difference
    two = WindowStep(2, {"a": 0.004, "b": 0.30}, {"a": 0.009, "b": 0.33})
    assert not two.converged and two.worst[0] == "b"


def test_cli_monitor_bad_input_exits_2(trimmed, tmp_path):
    r = CliRunner().invoke(main, ["monitor", str(trimmed), "--survey", "1999-01-01", "-o", str(tmp_path)])
    assert r.exit_code == 2 and "--survey" in r.output
    bad = write_line(tmp_path)
    bad.write_text(bad.read_text().replace("speeds_kmh = [350]", "speeds_kmh = [900]"))
    r = CliRunner().invoke(main, ["monitor", str(bad), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2 and "fleet[0].speeds_kmh" in r.output, r.output
    good = bad.read_text().replace("speeds_kmh = [900]", "speeds_kmh = [350]")
    bad.write_text(good.replace("[monitor]\n", "[monitor]\nwindow_spans = 3\nwindow_max_spans = 2\n"))
    r = CliRunner().invoke(main, ["monitor", str(bad), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2 and "monitor.window_max_spans" in r.output and "3..6" in r.output, r.output
    bad.write_text(good.replace("[track.irregularity]", '[track]\nrail = "chn60"\n[track.irregularity]'))
    r = CliRunner().invoke(main, ["monitor", str(bad), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output


def test_speed_restriction_of_a_dynamic_failure(tmp_path):
    """With the car-body acceleration limit just below the settled location's value at 350 km/h (and its settlement
    within the static limits), the location fails dynamically and gets the highest speed of the 25 km/h search
    (down to 300 km/h) at which every dynamic rule holds, confirmed by full runs of both rails."""
    d = tmp_path / "a"
    # the window pinned at two spans: the lowered limit makes the window check's floor (0.01 of the limit) stricter,
    # and a wider window would change the value the limit was set from (tests/test_monitoring_dynamic.py tests
    # the window choice itself)
    pinned = "window_max_spans = 2\n"
    first = run_monitoring(write_line(d, settled_mm=4.5, verify_worst=0, margin=1.0, monitor_extra=pinned), jobs=1)
    k = first.line.index(SETTLED)
    assert first.verdicts[k].status == "pass"
    cb = first.dynamic[0].utilisation["CN.TB10621.CB_AZ"][-1]
    value = cb[k] * 0.13  # in g (the rule's unit)
    override = f"[rules.overrides]\n'CN.TB10621.CB_AZ' = {0.98 * value:.6f}\n"
    line = write_line(
        d, overrides=override, settled_mm=4.5, restriction_min=300.0, verify_worst=0, margin=1.0, monitor_extra=pinned
    )
    res = run_monitoring(line, jobs=1)
    assert res.verdicts[k].status == "fail"
    row = next(r for r in res.restrictions if r.pier == SETTLED)
    assert row.failing_rules == ("CN.TB10621.CB_AZ",)
    assert {r.pier for r in res.restrictions} == {res.line.ids[i] for i in np.nonzero(cb > 0.98 * cb[k])[0]}
    assert row.status == "restricted" and row.verified  # 325 km/h on this seeded line
    assert 300 / 3.6 - 1e-9 <= row.speed < row.operating_speed and row.utilisation <= 1.0
    html = render_monitor_html(res)  # the restriction table of the report
    assert f'<td class="l">{SETTLED}</td>' in html and "restricted" in html and ">325<" in html


def test_dask_local_cluster_and_resume_from_its_cache(tmp_path):
    """Groups and verification runs on a Dask cluster of two workers (both used); a local rerun reads all of them
    from the cache and agrees."""
    distributed = pytest.importorskip("dask.distributed")
    line = write_line(tmp_path / "d")
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        with distributed.get_task_stream(client) as stream:
            remote = run_monitoring(line, scheduler=client, progress=False)
    assert len({rec["worker"] for rec in stream.data}) == 2  # the groups were spread over both workers
    local = run_monitoring(line, jobs=1, progress=False)
    assert local.execution["groups_from_cache"] == local.execution["groups"] == remote.execution["groups"] >= 6
    assert local.execution["from_cache"] == local.execution["tasks"] > 0  # the verification runs too
    a, b = remote.to_json(), local.to_json()
    assert a["locations"] == b["locations"] and a["verification"] == b["verification"]


def test_static_only_line_file(tmp_path):
    """Without a [[fleet]] only the static screening runs; the gate and the outputs still work."""
    line = write_line(tmp_path / "s")
    line.write_text(line.read_text().split("[[fleet]]")[0])
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["monitor", str(line), "-o", str(out), "--no-pdf"])
    assert r.exit_code == 1, r.output
    res = json.loads((out / "results.json").read_text())
    assert res["dynamic"]["utilisation"] is None and res["verification"] == [] and res["speed_restrictions"] == []
    assert {v["pier"] for v in res["locations"] if v["status"] == "fail"} >= {SETTLED}
    assert "No dynamic screening" in (out / "monitor.html").read_text()


def test_killed_monitor_run_resumes_from_the_cache(tmp_path):
    """A monitor run killed after some groups were stored resumes: the stored groups are not recomputed."""
    line = write_line(tmp_path / "k")
    cache = tmp_path / "k" / ".settlecheck-cache"
    env = {**os.environ, "CI": "1"}
    cmd = [sys.executable, "-m", "settlecheck", "monitor", str(line), "-o", str(tmp_path / "o"), "--jobs", "1"]
    proc = subprocess.Popen(cmd + ["--no-pdf"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and len(list(cache.rglob("*.json"))) < 2:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    stored = {p.stem for p in cache.glob("??/*.json")}  # an .npz is stored once its cache entry is written
    kept = {p: p.stat().st_mtime_ns for p in cache.rglob("*.npz") if p.stem in stored}
    assert 2 <= len(kept) < 6, "the run was not interrupted mid-screening"
    assert not list(cache.rglob("*.tmp*"))
    done = subprocess.run(cmd + ["--no-pdf"], env=env, capture_output=True, text=True)
    assert done.returncode == 1, done.stderr  # P003 fails the static limits
    res = json.loads((tmp_path / "o" / "results.json").read_text())
    assert res["execution"]["groups"] >= 6 and res["execution"]["groups_from_cache"] >= 2  # 6 on 2 spans, more widened
    for p, t in kept.items():
        assert p.stat().st_mtime_ns == t  # stored groups were not recomputed


@pytest.mark.parametrize("how", ["max", "maxabs", "unloading"])
def test_pruning_keeps_the_maximum_of_a_single_profile(how):
    """With one profile the pruning bound equals the row itself up to rounding: the maximum is never cut."""
    rng = np.random.default_rng(5)
    for trial in range(20):
        f0 = rng.normal(size=5000)
        G = rng.normal(size=(5, 5000))
        S = rng.uniform(0.0, 0.02, (1, 5))
        keep = dyn._candidates(f0, G, S, how)
        full = dyn._reduce(f0[None, :] + S @ G, how)
        kept = dyn._reduce(f0[None, keep] + S @ G[:, keep], how)
        assert kept[0] == pytest.approx(full[0], rel=1e-12), trial
