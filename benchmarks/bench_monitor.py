"""End-to-end benchmark of the monitoring gate (README, "Line monitoring").

A seeded line of ``--piers`` supports (32 m spans, about 6 % 24 m) with 8 surveys over three years (settlement
histories of a few mm; one differential hot spot over its limit, one soft stretch approaching the uniform limit),
a fleet of ``--trains`` 8-car trains (of CRH380A, CRH2C, CRH3, CRH380B) at each of ``--speeds`` on the TB 10621
rules with one irregularity realization, and a fastener adjustment range. The whole gate runs as
``settlecheck monitor`` does (:func:`settlecheck.monitoring.run.run_monitoring`): static screening and forecasts of
every survey, the unit-response groups of every window type, train and speed on ``--workers`` local worker
processes, the screening of every location and survey, the full-run verification, speed restrictions, the failure
modes, classes, hot spots and the fastener adjustment with its dynamic check -- from an empty cache. Printed:

* ``monitor_seconds_<piers>_piers=``: the wall time of the gate;
* ``cache_mb_per_group=``: the stored unit responses per (window type, train, speed) group;
* the window convergence checks (window used per hot spot) and the number of screening passes;
* the load average of the machine before and after (the machine may be shared: say so with the number).

Usage: python benchmarks/bench_monitor.py [--piers 1000] [--trains 4] [--speeds 250 300 350] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from settlecheck.monitoring.run import run_monitoring

TRAINS = ("crh380a", "crh2c", "crh3", "crh380b")
LINE = """[line]
name = "benchmark line (SYNTHETIC)"
synthetic = true
piers_csv = "piers.csv"
surveys_csv = "surveys.csv"

{fleet}
[track.irregularity]
spectrum = "tbt3352_vertical"
realizations = 1

[rules]
sets = ["tb10621-2014"]

[analysis]
run_in_m = 60.0

[compute]
cache_dir = "cache"

[fastener_adjustment]
up_mm = 26.0
down_mm = 4.0
source = "benchmark value"
"""
DAYS = np.array([0, 60, 180, 365, 545, 730, 910, 1095])


def write_line(d: Path, n_piers: int, trains: tuple[str, ...], speeds: tuple[float, ...], seed: int = 7) -> Path:
    """Line, pier and survey files of the benchmark line in ``d`` (seeded)."""
    rng = np.random.default_rng(seed)
    kinds = np.where(rng.random(n_piers - 1) < 0.06, "pc_box_24m", "pc_box_32m")
    length = {"pc_box_24m": 24.6, "pc_box_32m": 32.6}
    ids = [f"S{k:05d}" for k in range(n_piers)]
    rows = ["pier_id,chainage_m,span_back,span_ahead"]
    ch = 1_000_000.0
    for k in range(n_piers):
        back = kinds[k - 1] if k > 0 else ""
        ahead = kinds[k] if k < n_piers - 1 else ""
        rows.append(f"{ids[k]},{ch:.3f},{back},{ahead}")
        if k < n_piers - 1:
            ch += length[kinds[k]] + 0.1
    ultimate = rng.uniform(1.0, 4.0, n_piers)
    ultimate[n_piers // 3] = 11.0  # a differential hot spot
    soft = slice(2 * n_piers // 3, 2 * n_piers // 3 + 4)
    ultimate[soft] = 22.0  # a soft stretch approaching the uniform limit
    tau = rng.uniform(250.0, 600.0, n_piers)
    srows = ["survey,pier_id,date,settlement_mm"]
    origin = np.datetime64("2022-01-01")
    for j, t in enumerate(DAYS):
        s = ultimate * (1 - np.exp(-t / tau)) + (rng.normal(0.0, 0.05, n_piers) if j else 0.0)
        srows += [f"B{j},{pid},{origin + int(t)},{v:.2f}" for pid, v in zip(ids, s)]
    (d / "piers.csv").write_text("\n".join(rows) + "\n")
    (d / "surveys.csv").write_text("\n".join(srows) + "\n")
    fleet = "".join(
        f'[[fleet]]\ntrain = "{t}"\ncars = 8\nspeeds_kmh = [{", ".join(f"{v:g}" for v in speeds)}]\n\n' for t in trains
    )
    (d / "line.toml").write_text(LINE.format(fleet=fleet))
    return d / "line.toml"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--piers", type=int, default=1000)
    ap.add_argument("--trains", type=int, default=4, choices=range(1, len(TRAINS) + 1))
    ap.add_argument("--speeds", type=float, nargs="+", default=[250.0, 300.0, 350.0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder (line files and cache)")
    a = ap.parse_args()
    d = Path(tempfile.mkdtemp(prefix="bench-monitor-"))
    path = write_line(d, a.piers, TRAINS[: a.trains], tuple(a.speeds))
    load0 = os.getloadavg()
    print(f"line: {a.piers} supports, {a.trains} trains x {len(a.speeds)} speeds, {a.workers} workers, folder {d}")
    print(f"load average before: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} ({os.cpu_count()} cores)", flush=True)
    t0 = time.perf_counter()
    res = run_monitoring(path, jobs=a.workers, progress=True)
    wall = time.perf_counter() - t0
    load1 = os.getloadavg()
    npz = list((d / "cache" / "monitor").rglob("*.npz"))
    size = sum(p.stat().st_size for p in npz)
    ex = res.execution
    js = res.to_json()
    print(f"groups: {ex['groups']} (unit-response groups computed: {len(npz)}), tasks {ex['tasks']}")
    print(f"dynamic screening (groups + superposition): {ex['dynamic_screening_s']:.1f} s")
    print(f"hot spots: {len(js['hot_spots'])}; verified cases: {js['screening_error']['verified_cases']}")
    for c in res.window_choices:
        print(f"window check: {c.text()}")
    print(f"window passes: {ex.get('window_passes')}")
    print(f"load average after: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    print(f"cache_mb_per_group={size / max(len(npz), 1) / 1e6:.2f}")
    print(f"monitor_seconds_{a.piers}_piers={wall:.1f}")
    if not a.keep:
        shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    main()
