"""Benchmark of the dynamic screening of a monitored line (README, "Line monitoring").

A seeded line of ``--piers`` supports (32 m spans, about 6 % 24 m), one survey with settlements of a few mm, an
8-car CRH380A at 350 km/h on the TB 10621 rules with one irregularity realization. Measured, in this process
(one worker):

* the unit-response groups of every window type of the line (one kernel call each: 1 + n_supports + 1 lanes);
* the screening of every location (both rails) from the unit responses: ``screening_locations_per_second``;
* full-run verifications of a few locations: ``verification_runs_per_second_per_worker`` (one run = one
  realization of one window).

It then prints the estimate for ``--piers`` x 4 trains x 3 speeds on ``--workers`` workers (groups and verification
runs spread over the workers, the screening in one process). Usage:
python benchmarks/bench_monitor.py [--piers 1000] [--verify 4] [--workers 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from settlecheck.analysis.sweep import WORKER_CONTEXTS, context_for
from settlecheck.monitoring import dynamic as dyn
from settlecheck.monitoring.lines import load_line
from settlecheck.monitoring.run import _window_settlements
from settlecheck.monitoring.screening import location_windows
from settlecheck.monitoring.surveys import load_surveys

LINE = """[line]
name = "benchmark line (SYNTHETIC)"
synthetic = true
piers_csv = "piers.csv"

[[fleet]]
train = "crh380a"
cars = 8
speeds_kmh = [350]

[track.irregularity]
spectrum = "tbt3352_vertical"
realizations = 1

[rules]
sets = ["tb10621-2014"]

[analysis]
run_in_m = 60.0
"""


def write_line(d: Path, n_piers: int, seed: int = 7) -> Path:
    rng = np.random.default_rng(seed)
    kinds = np.where(rng.random(n_piers - 1) < 0.06, "pc_box_24m", "pc_box_32m")
    length = {"pc_box_24m": 24.6, "pc_box_32m": 32.6}
    rows, srows = ["pier_id,chainage_m,span_back,span_ahead"], ["pier_id,date,settlement_mm"]
    ch = 0.0
    for k in range(n_piers):
        back = kinds[k - 1] if k > 0 else ""
        ahead = kinds[k] if k < n_piers - 1 else ""
        rows.append(f"S{k:05d},{ch:.3f},{back},{ahead}")
        srows.append(f"S{k:05d},2025-01-01,{rng.uniform(0.0, 8.0):.2f}")
        if k < n_piers - 1:
            ch += length[kinds[k]] + 0.1
    (d / "piers.csv").write_text("\n".join(rows) + "\n")
    (d / "surveys.csv").write_text("\n".join(srows) + "\n")
    (d / "line.toml").write_text(LINE)
    return d / "line.toml"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--piers", type=int, default=1000)
    ap.add_argument("--verify", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    d = Path(tempfile.mkdtemp(prefix="bench-monitor-"))
    line = load_line(write_line(d, a.piers))
    surveys = load_surveys(d / "surveys.csv", line)
    wins = location_windows(line, 2)
    setup = dyn.load_dynamic(line, wins)
    ctx = context_for(setup.rp)
    WORKER_CONTEXTS.put(ctx)
    speed = 350 / 3.6
    # warm-up: compile / load the kernel, so the timings below are steady state
    dyn.compute_unit_responses(setup.rp, setup.type_names[0], "crh380a", speed)
    keys, urs = {}, {}
    t0 = time.perf_counter()
    for t, name in enumerate(setup.type_names):
        key = tuple(wins.types[t][0])  # the unit responses do not depend on the pier position
        if key not in keys:
            keys[key] = dyn.compute_unit_responses(setup.rp, name, "crh380a", speed)
        urs[t] = keys[key]
    t_groups = time.perf_counter() - t0
    n_groups = len(keys)
    t0 = time.perf_counter()
    n_loc = 0
    for t, name in enumerate(setup.type_names):
        ks = np.nonzero(setup.type_index == t)[0]
        zone = dyn.location_zone(ctx.lines[name], setup.pier_position[t])
        S = _window_settlements(setup, surveys, ks, setup.n_window_supports[t]).reshape(-1, setup.n_window_supports[t])
        for c in dyn.criteria_of(setup, ctx, name):
            if c.applies(speed, "ballastless"):
                dyn.screen_values(c, urs[t], zone, S)
        n_loc += len(ks)
    t_screen = time.perf_counter() - t0
    lps = n_loc / t_screen
    verify = np.linspace(2, a.piers - 3, a.verify).astype(int)
    t0 = time.perf_counter()
    for k in verify:
        t = int(setup.type_index[k])
        name = setup.type_names[t]
        crit = [c for c in dyn.criteria_of(setup, ctx, name) if c.applies(speed, "ballastless")]
        dyn.full_values(setup.rp, name, "crh380a", speed, surveys.right[0, setup.supports(k)], crit)
    t_verify = time.perf_counter() - t0
    vps = len(verify) / t_verify
    combos = 4 * 3
    est_groups = n_groups * combos * (t_groups / n_groups) / a.workers
    est_screen = a.piers * combos / lps
    print(f"line: {a.piers} supports, {len(setup.type_names)} window types, {n_groups} unit-response groups")
    print(f"unit-response groups: {t_groups:.1f} s for {n_groups} ({t_groups / n_groups:.2f} s per group, 1 worker)")
    print(f"screening: {n_loc} locations x 2 rails in {t_screen:.3f} s (one train and speed)")
    print(f"verification: {len(verify)} full runs in {t_verify:.2f} s (1 worker)")
    print(
        f"estimate {a.piers} piers x 4 trains x 3 speeds on {a.workers} workers: unit responses {est_groups / 60:.1f} "
        f"min + screening {est_screen:.1f} s (+ the verification runs of the locations near a limit, at the rate below)"
    )
    print(f"screening_locations_per_second={lps:.1f}")
    print(f"verification_runs_per_second_per_worker={vps:.3f}")


if __name__ == "__main__":
    main()
