"""Sweep, critical settlement, governing threshold, cache/resume and distributed execution."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from settlecheck.analysis import sweep
from settlecheck.analysis.cache import ResultCache, task_key
from settlecheck.analysis.execution import Task, run_tasks
from settlecheck.analysis.results import CriticalSettlement, GroupResult
from settlecheck.analysis.threshold import FAILS_WITHOUT, NOT_REACHED, REACHED, first_crossing, secant_on_runs
from settlecheck.config.project import load_project
from settlecheck.study import run_study
from tests.conftest import one_car_project


def small_project(tmp_path, speeds="350", extra=""):
    f = tmp_path / "small.toml"
    f.write_text(one_car_project(speeds=speeds, extra=extra))
    return f


def test_first_crossing_statuses():
    assert first_crossing(lambda d: 2 * d, 1.0, 0.0, 1.0).settlement == pytest.approx(0.5, abs=1e-7)
    assert first_crossing(lambda d: 2 * d, 5.0, 0.0, 1.0).status == NOT_REACHED
    assert first_crossing(lambda d: 2 + d, 1.0, 0.0, 1.0).status == FAILS_WITHOUT
    # not monotonic: the first crossing counts
    c = first_crossing(lambda d: abs(np.sin(6 * d)), 0.9, 0.0, 1.0)
    assert c.status == REACHED and c.settlement == pytest.approx(np.arcsin(0.9) / 6, abs=1e-6)


def test_secant_on_runs():
    d, v, n = secant_on_runs(lambda d: d**1.1, 2.0, 1.0, 1.1)
    assert v == pytest.approx(2.0, rel=0.005) and n < 8


def test_characteristic_over_realizations():
    def c(status, d):
        return CriticalSettlement(status, d, 1.0)

    r = [c(REACHED, 0.02), c(REACHED, 0.01)]
    assert sweep.characteristic(r, "min").settlement == 0.01
    assert sweep.characteristic(r, "mean").settlement == pytest.approx(0.015)
    assert sweep.characteristic(r + [c(NOT_REACHED, None)], "min").settlement == 0.01
    assert sweep.characteristic(r + [c(NOT_REACHED, None)], "mean").settlement == 0.01  # mean needs all reached
    assert sweep.characteristic([c(NOT_REACHED, None)], "min").status == NOT_REACHED
    f = sweep.characteristic(r + [c(FAILS_WITHOUT, None)], "min")
    assert f.status == FAILS_WITHOUT and f.settlement == 0.0


def test_superposition_and_brute_force_agree(tmp_path):
    rp = load_project(small_project(tmp_path))
    sup = run_study(rp, jobs=1, use_cache=False, progress=False)
    bru = run_study(rp, jobs=1, use_cache=False, progress=False, method="brute-force")
    g1, g2 = sup.results["governing"], bru.results["governing"]
    assert g1["status"] == REACHED and g1["rule_id"] == g2["rule_id"] == "CN.TB10621.CB_AZ"
    assert g1["critical_settlement_mm"] == pytest.approx(g2["critical_settlement_mm"], rel=0.01)
    v = sup.results["verification"]
    assert len(v) == 1 and abs(v[0]["relative_error"]) < 0.005 and not v[0]["contact_lost"]
    # every critical settlement of both methods
    for a in sup.results["critical"]:
        b = next(b for b in bru.results["critical"] if b["rule_id"] == a["rule_id"])
        assert a["status"] == b["status"]
        if a["status"] == REACHED:
            assert a["critical_settlement_mm"] == pytest.approx(b["critical_settlement_mm"], rel=0.01)
    # the check at the design settlement and the margin factor
    dc = sup.results["design_check"]
    assert dc["margin_factor"] == pytest.approx(g1["critical_settlement_mm"] / 5.0)
    assert dc["passed"] is True


def test_results_json_interface(tmp_path):
    rp = load_project(small_project(tmp_path))
    r = run_study(rp, jobs=1, cache_dir=str(tmp_path / "c"), progress=False).results
    for key in (
        "schema_version",
        "settlecheck_version",
        "input_sha256",
        "method",
        "governing",
        "critical",
        "cases",
        "verification",
        "seeds",
    ):
        assert key in r
    assert set(r["governing"]) >= {"critical_settlement_mm", "train", "speed_kmh", "girder", "rule_id", "realization"}
    assert set(r["critical"][0]) >= {
        "train",
        "speed_kmh",
        "girder",
        "rule_id",
        "realization",
        "critical_settlement_mm",
        "status",
    }
    assert set(r["cases"][0]) >= {"train", "speed_kmh", "girder", "realization", "settlement_mm", "indices"}
    assert [c["settlement_mm"] for c in r["cases"]] == pytest.approx([0, 10, 20, 30, 40])
    assert set(r["verification"][0]) >= {
        "train",
        "speed_kmh",
        "girder",
        "rule_id",
        "settlement_mm",
        "surrogate_value",
        "full_value",
        "relative_error",
    }
    json.dumps(r)  # JSON-serialisable


def test_deterministic_and_cached(tmp_path, monkeypatch):
    from settlecheck.analysis import execution

    rp = load_project(small_project(tmp_path))
    a = run_study(rp, jobs=1, cache_dir=str(tmp_path / "c"), progress=False).results
    dispatched = []  # tasks handed to a runner while the study reads the cache (work, not wall time: load-proof)
    original = execution._dispatch
    monkeypatch.setattr(execution, "_dispatch", lambda todo, *args: (dispatched.extend(todo), original(todo, *args)))
    b = run_study(rp, jobs=1, cache_dir=str(tmp_path / "c"), progress=False).results
    monkeypatch.undo()
    c = run_study(rp, jobs=1, use_cache=False, progress=False).results
    assert b["execution"]["from_cache"] == b["execution"]["tasks"] and a["execution"]["from_cache"] == 0
    assert dispatched == []
    for r in (b, c):
        assert r["governing"] == a["governing"]
        assert r["critical"] == a["critical"]


def test_typed_results_round_trip_the_cache(tmp_path):
    rp = load_project(small_project(tmp_path))
    study = run_study(rp, jobs=1, cache_dir=str(tmp_path / "c"), progress=False)
    entries = [json.loads(p.read_text())["value"] for p in (tmp_path / "c").rglob("*.json")]
    groups = [e for e in entries if "realizations" in e]
    assert groups and len(entries) == study.execution.tasks
    for e in groups:
        g = GroupResult.from_json(e)
        assert g.to_json() == e
        assert all(isinstance(c, CriticalSettlement) for b in g.realizations for c in b.critical.values())
    # the typed result holds SI values; to_json holds the display units
    gov = study.governing
    assert gov.status == REACHED and gov.case.settlement == gov.settlement
    assert study.to_json()["governing"]["critical_settlement_mm"] == pytest.approx(gov.settlement * 1e3)
    assert study.to_json()["governing"]["speed_kmh"] == pytest.approx(gov.case.speed * 3.6)
    row = study.governing_of(gov.case.train)
    assert row.case == gov.case  # the governing case of the train, as simulated by governing_time_history
    # its speed is the group's own speed [m/s], not one rebuilt from the rounded km/h of results.json
    assert any(g.speed == row.case.speed for g in study.groups if g.train == row.train and g.line == row.line)


def test_cache_key_and_atomic_write(tmp_path):
    cache = ResultCache(tmp_path)
    k1, k2 = task_key({"a": 1.0}), task_key({"a": 1.0 + 1e-12})
    assert k1 != k2 and k1 == task_key({"a": 1.0})
    cache.put(k1, {"x": 1})
    assert cache.get(k1) == {"x": 1} and not list(tmp_path.rglob("*.tmp"))
    assert cache.clear() == (1, 0) and cache.get(k1) is None


def _square(x):
    return {"x": x * x}


def test_process_pool_runs_tasks(tmp_path):
    tasks = [Task(task_key({"x": i}), f"t{i}", _square, (i,)) for i in range(6)]
    stats = {}
    out = run_tasks(tasks, ResultCache(tmp_path), jobs=2, progress=False, stats=stats)
    assert [out[t.key]["x"] for t in tasks] == [i * i for i in range(6)] and stats["from_cache"] == 0
    stats = {}
    run_tasks(tasks, ResultCache(tmp_path), jobs=2, progress=False, stats=stats)
    assert stats["from_cache"] == 6


def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    rp = load_project(small_project(tmp_path, "300, 350"))
    local = run_study(rp, jobs=1, use_cache=False, progress=False).results
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = run_study(rp, scheduler=client, use_cache=False, progress=False).results
    assert remote["governing"] == local["governing"] and remote["critical"] == local["critical"]


def test_interrupted_run_resumes(tmp_path):
    f = small_project(tmp_path, "250, 270, 290, 310, 330, 350")
    cache = tmp_path / ".settlecheck-cache"
    env = {**os.environ, "CI": "1"}
    cmd = [sys.executable, "-m", "settlecheck", "run", str(f), "-o", str(tmp_path / "out"), "--jobs", "1"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and len(list(cache.rglob("*.json"))) < 2:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = {p: p.stat().st_mtime_ns for p in cache.rglob("*.json")}
    assert 2 <= len(kept) < 6, "the run was not interrupted mid-sweep"
    assert not list(cache.rglob("*.tmp"))
    done = subprocess.run(cmd + ["-o", str(tmp_path / "out2")], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    res = json.loads((tmp_path / "out2" / "results.json").read_text())
    assert res["execution"]["from_cache"] >= len(kept)
    for p, t in kept.items():
        assert p.stat().st_mtime_ns == t  # finished cases were not recomputed
    # the fresh run as a command too: the same process set-up (one BLAS thread from the start) to the last bit
    fresh = subprocess.run(cmd[:5] + ["-o", str(tmp_path / "out3"), "--jobs", "1", "--no-cache"], env=env)
    assert fresh.returncode == 0
    full = json.loads((tmp_path / "out3" / "results.json").read_text())
    assert res["governing"] == full["governing"]


def test_check_a_settlement_profile_at_several_piers(tmp_path):
    text = one_car_project().replace("settled_pier = 1", "settlement_profile_mm = [0.0, 4.0, 2.0, 0.0]")
    f = tmp_path / "p.toml"
    f.write_text(text.replace("design_settlement_mm = 5.0", "design_settlement_mm = 4.0"))
    r = run_study(load_project(f), jobs=1, use_cache=False, progress=False).results
    dc = r["design_check"]
    static = {s["rule_id"]: s for s in r["static_checks"]}
    assert static["CN.TB10621.SETTLE_DIFF_SLAB"]["value"] == pytest.approx(4.0)
    assert dc["margin_factor"] == pytest.approx(r["governing"]["critical_settlement_mm"] / 4.0)


def test_trains_with_identical_data_are_simulated_once(tmp_path):
    text = one_car_project() + '[[fleet]]\ntrain = "crh380a"\nlabel = "CRH380A-again"\ncars = 1\nspeeds_kmh = [350]\n'
    f = tmp_path / "twice.toml"
    f.write_text(text)
    r = run_study(load_project(f), jobs=1, use_cache=False, progress=False).results
    assert r["execution"]["groups_sharing_identical_inputs"] == 1 and r["execution"]["tasks"] >= 1
    a = [c for c in r["critical"] if c["train"] == "CRH380A"]
    b = [c for c in r["critical"] if c["train"] == "CRH380A-again"]
    assert [x["critical_settlement_mm"] for x in a] == [x["critical_settlement_mm"] for x in b]


def test_a_governing_run_reads_back_from_the_cache_bit_for_bit():
    """The cache entry of a governing run (study.histories) holds every channel's bytes: the run read back equals
    the run, field by field and bit for bit, and keeps its type (vertical or spatial)."""
    import dataclasses

    from settlecheck.analysis.spatial_simulate import SpatialResult
    from settlecheck.study.histories import result_from_json, result_to_json

    rng = np.random.default_rng(7)
    res = SpatialResult(
        *(rng.standard_normal(s) for s in ((5,), (5,), (5, 2, 3), (5, 2, 2), (5, 8), (5, 3), (5, 3), (5,), (8,))),
        wheel_offset=rng.standard_normal(8),
        car_centre_offset=rng.standard_normal(2),
        speed=350 / 3.6,
        label="case",
        wheel_lateral_force=rng.standard_normal((5, 8)) * 1e4,
        flange_clearance=float("inf"),
    )
    back = result_from_json(json.loads(json.dumps(result_to_json(res))))
    assert type(back) is SpatialResult
    for f in dataclasses.fields(res):
        a, b = getattr(res, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), f.name
        else:
            assert a == b, f.name
