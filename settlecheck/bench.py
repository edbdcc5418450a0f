"""Benchmark of the coupled model (README, "Performance").

Case: 8-car train (CRH380A), 10 x 32 m girders, 350 km/h, 5 s simulated, with 2 and 1 rail elements per
fastener bay, at dt = 1e-4 s (trapezoidal rail, the former default) and at the default step; then the same
case as 8 lanes of one kernel call. Prints the median seconds per run after a warm-up, the DOFs and steps, the
cold compile time, the per-case Python set-up time, the numba/llvmlite versions and the load average; the
last lines are ``seconds_per_run_2epb_dt1e-4=``, ``seconds_per_run_2epb=``, ``seconds_per_run_1epb=`` (default
step), ``seconds_per_lane_run_2epb=`` (8 lanes, default step), ``seconds_per_run_stack_2epb=`` (the sleeper
layer on the deck, ``sleeper_on_deck_zhai2004``, with its pad alone off the bridge; timed interleaved with the
one-layer run; the ratio printed is the median of the per-pair ratios), ``spatial_to_vertical_ratio=`` and
``seconds_per_run_spatial=`` (the same case on the spatial model, default step, with interleaved vertical runs),
``spatial_lane_to_vertical_lane_ratio=`` and ``seconds_per_lane_run_spatial=`` (4 spatial lanes of one call against
8 vertical lanes, each model's largest group, calls interleaved, the median of the per-pair ratios; wall and CPU
time printed);
then the command-line figures of :mod:`settlecheck.bench_cli` (``cli_validate_seconds=``, ``cli_simulate_seconds=``,
``report_fresh_seconds=``, ``report_cached_seconds=``).
"""

from __future__ import annotations

import os
import platform
import statistics
import time

import numpy as np

from settlecheck.units import from_kmh, to_ms


def _case():
    """The benchmark case: (vehicle, track, structure, profile x0 [m], profile [m])."""
    from settlecheck.analysis.context import PROFILE_DX
    from settlecheck.config import library
    from settlecheck.excitation import geometry as G
    from settlecheck.excitation import irregularity as irr
    from settlecheck.excitation import mapping as M
    from settlecheck.model.coupled import fastener_positions, structure_on_grid, track_model
    from settlecheck.model.vehicle import train_model

    g = library.load("girders", "pc_box_32m")
    girders = (g,) * 10
    rail, fast = library.load("rails", "chn60"), library.load("fasteners", "double_block_default")
    veh = train_model(library.load("vehicles", "crh380a").car_sequence(8), "worn")
    geom = G.line_geometry(girders, 0.1)
    x_min, x_max = -120 - veh.length - 60, geom.end + 400
    st = structure_on_grid(geom, girders, fastener_positions(fast.spacing, x_min, x_max))
    x = np.arange(x_min, x_max, PROFILE_DX)
    dom = M.rail_domain(geom, fast.spacing, 40.0)
    settle = M.rail_deformation_closed_form(
        dom, geom, G.unit_settlement(10, 5) * 0.01, fast.stiffness, rail.bending_stiffness, x
    )
    sample = irr.generate_sample(
        library.load("spectra", "tbt3352_vertical"), (2, 120), x[0], x[-1] - x[0], PROFILE_DX, 1, 0
    )
    profile = settle + sample.z[: len(x)]
    return veh, track_model(rail, fast), st, x[0], profile


_COLD = """
import time
from settlecheck.bench import _case
from settlecheck.analysis.simulate import run, Numerics
veh, track, st, px0, prof = _case()
t = time.perf_counter()
run(veh, track, st, px0, 0.025, prof, 97.2, -100.0, 0.001, Numerics(dt=1e-4), "cold")
print(time.perf_counter() - t)
"""


def cold_compile_seconds() -> float:
    """JIT compile time of the kernels with an empty cache (a fresh process and cache directory) [s]."""
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        env = {**os.environ, "NUMBA_CACHE_DIR": d}
        out = subprocess.run([sys.executable, "-c", _COLD], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def _median_run(veh, track, st, px0, profiles, speed, duration, num, repeats, supports=None):
    from settlecheck.analysis.simulate import run_lanes

    run_lanes(veh, track, st, px0, 0.025, profiles, speed, -100.0, 0.01, num, None, supports)  # compile/cache load
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = run_lanes(veh, track, st, px0, 0.025, profiles, speed, -100.0, duration, num, None, supports)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), res[0]


def _deck_stack_case(track, st):
    """The benchmark track with the sleeper layer on the deck: (track with the stack's pad, support stacks)."""
    import dataclasses

    from settlecheck.config import library
    from settlecheck.model.coupled import support_stacks

    deck = library.load("stacks", "sleeper_on_deck_zhai2004")
    pad = dataclasses.replace(deck, id="pad", layers=(dataclasses.replace(deck.layers[0], mass_below=None),))
    trk = dataclasses.replace(track, k_p=deck.layers[0].stiffness, c_p=deck.layers[0].damping)
    return trk, support_stacks((pad, deck), np.where(st.fast_girder >= 0, 1, 0))


def run_benchmark(repeats: int = 3, echo=print) -> dict:
    """Run the benchmark and print its figures; returns them (seconds per run, per lane-run)."""
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    import llvmlite
    import numba

    from settlecheck.analysis.simulate import LANE_COUNTS, Numerics, run

    t0 = time.perf_counter()
    veh, track, st, px0, profile = _case()
    t_setup_case = time.perf_counter() - t0
    speed, duration = from_kmh(350), 5.0
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    echo(
        f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numba {numba.__version__}, llvmlite {llvmlite.__version__}, "
        f"load average {load:.2f}"
    )
    echo(f"cold JIT compile (empty cache, one lane): {cold_compile_seconds():.2f} s")
    out = {}
    default = Numerics()
    for epb in (2, 1):
        for dt, gamma in ((1e-4, 0.5), (default.dt, default.rail_gamma)):
            num = Numerics(dt=dt, elements_per_bay=epb, rail_gamma=gamma, rail_beta=(gamma + 0.5) ** 2 / 4)
            med, best, res = _median_run(veh, track, st, px0, [profile], speed, duration, num, repeats)
            t0 = time.perf_counter()
            run(veh, track, st, px0, 0.025, profile, speed, -100.0, dt, num, "setup")
            setup = time.perf_counter() - t0
            n_bays = int(np.ceil((veh.length + 2 * num.window_margin) / track.spacing))
            n_rail = 2 * (n_bays * epb + 1)
            dofs = n_rail + veh.mass.size + st.modes.modal_mass.size
            echo(
                f"{epb} element(s)/bay, dt = {dt:g} s, gamma = {gamma:g}: {dofs} DOFs ({n_rail} rail), "
                f"{int(round(duration / dt))} steps, median {med:.3f} s/run over {repeats} (min {best:.3f}), "
                f"per-run set-up {to_ms(setup):.1f} ms, case set-up {to_ms(t_setup_case):.0f} ms; "
                f"peak car-body acc {np.abs(res.carbody_acc).max():.3f} m/s^2"
            )
            out[(epb, dt)] = med
    n_lanes = LANE_COUNTS[-1]
    profiles = [profile * (1.0 + 0.05 * k) for k in range(n_lanes)]
    med, best, _ = _median_run(veh, track, st, px0, profiles, speed, duration, default, repeats)
    echo(
        f"{n_lanes} lanes, 2 elements/bay, dt = {default.dt:g} s: median {med:.3f} s per call over {repeats} "
        f"(min {best:.3f}) = {med / n_lanes:.3f} s per lane-run"
    )
    out["lane"] = med / n_lanes
    trk_s, sup = _deck_stack_case(track, st)
    t_one, t_stack = [], []
    for _ in range(repeats):  # interleaved: the load of a shared machine hits both alike
        t_one.append(_median_run(veh, trk_s, st, px0, [profile], speed, duration, default, 1)[0])
        t_stack.append(_median_run(veh, trk_s, st, px0, [profile], speed, duration, default, 1, sup)[0])
    one, stk = statistics.median(t_one), statistics.median(t_stack)
    pair_ratios = [b / a for a, b in zip(t_one, t_stack)]
    ratio = statistics.median(pair_ratios)  # each pair shares the machine's phase; the ratio of medians does not
    echo(
        f"sleeper layer on the deck (sleeper_on_deck_zhai2004), 2 elements/bay, dt = {default.dt:g} s: median "
        f"{stk:.3f} s/run against {one:.3f} s/run for its pad alone, interleaved over {repeats}: ratio "
        f"{ratio:.2f} (median of the per-pair ratios {', '.join(f'{r:.2f}' for r in pair_ratios)})"
    )
    out["stack"] = stk
    out["stack_ratio"] = ratio
    from settlecheck._kernels import NOALIAS

    echo(f"numba={numba.__version__} llvmlite={llvmlite.__version__} noalias={NOALIAS}")
    echo(f"seconds_per_run_2epb_dt1e-4={out[(2, 1e-4)]:.4f}")
    echo(f"seconds_per_run_2epb={out[(2, default.dt)]:.4f}")
    echo(f"seconds_per_run_1epb={out[(1, default.dt)]:.4f}")
    echo(f"seconds_per_lane_run_2epb={out['lane']:.4f}")
    echo(f"seconds_per_run_stack_2epb={out['stack']:.4f}")
    med, best, med_v, res = spatial_median_run(veh, profile, st, track, px0, speed, duration, default, repeats)
    out["spatial"] = med
    out["spatial_ratio"] = med / med_v
    echo(
        f"spatial model (35-DOF cars, two rails, vertical + lateral), 2 elements/bay, dt = {default.dt:g} s: median "
        f"{med:.3f} s/run over {repeats} (min {best:.3f}); vertical runs interleaved with them: median {med_v:.3f} "
        f"s/run, ratio {out['spatial_ratio']:.2f}; peak car-body lateral acc {np.abs(res.carbody_lat_acc).max():.3f} "
        "m/s^2"
    )
    echo(f"spatial_to_vertical_ratio={out['spatial_ratio']:.3f}")
    echo(f"seconds_per_run_spatial={out['spatial']:.4f}")
    lanes = spatial_lane_median_run(veh, profile, st, track, px0, speed, duration, default, repeats)
    out["spatial_lane"] = lanes["spatial"]
    out["spatial_lane_ratio"] = lanes["ratio"]
    echo(
        f"spatial model, {lanes['lanes']} lanes of one call, 2 elements/bay, dt = {default.dt:g} s: median "
        f"{lanes['spatial']:.3f} s per lane-run ({lanes['spatial_cpu']:.3f} s CPU) against {lanes['vertical']:.3f} "
        f"s ({lanes['vertical_cpu']:.3f} s CPU) per vertical lane-run ({lanes['vertical_lanes']} lanes), interleaved "
        f"over {repeats}: ratio "
        f"{lanes['ratio']:.2f} (CPU {lanes['ratio_cpu']:.2f}; medians of the per-pair ratios)"
    )
    echo(f"spatial_lane_to_vertical_lane_ratio={lanes['ratio']:.3f}")
    echo(f"seconds_per_lane_run_spatial={lanes['spatial']:.4f}")
    from settlecheck.bench_cli import cli_benchmark

    out["cli"] = cli_benchmark(repeats, echo)
    return out


def _spatial_case(profile, st, track, px0):
    """The benchmark case on the spatial model (docs/spatial.md): the 8-car CRH380A with its spatial data, the
    vertical ``profile`` [m] on both rails plus TB/T 3352 alignment, cross-level and gauge samples. Returns the
    leading arguments of :func:`settlecheck.analysis.spatial_simulate.run_spatial` up to the profile spacing, and
    the (n_x, 4) excitation [m]."""
    from settlecheck.analysis.context import PROFILE_DX
    from settlecheck.analysis.spatial_simulate import LateralTrack
    from settlecheck.config import library
    from settlecheck.contact.geometry import contact_table
    from settlecheck.contact.profiles import profile as profile_of
    from settlecheck.excitation import irregularity as irr
    from settlecheck.excitation.rails import COMPONENTS, component_seed, rail_excitation
    from settlecheck.model.spatial_coupled import (
        FASTENER_LATERAL_DAMPING,
        FASTENER_LATERAL_STIFFNESS,
        RAIL_LATERAL_BENDING_STIFFNESS,
        contact_arrays,
        spatial_train_model,
    )
    from settlecheck.model.spatial_vehicle import spatial_car

    sp = library.load("spatial_vehicles", "crh380a_spatial")
    cars = library.load("vehicles", "crh380a").car_sequence(8)
    built: dict = {}
    scars = tuple(built.setdefault(id(c), spatial_car(c, sp.car)) for c in cars)
    train = spatial_train_model(scars, cars, sp.rolling_circle_spacing / 2)
    table = contact_table(
        profile_of(sp.wheel_profile),
        profile_of(sp.rail_profile),
        nominal_radius=cars[0].wheel_radius,
        rolling_circle_spacing=sp.rolling_circle_spacing,
        y_max=0.012,
        dy=1e-4,
    )
    n = len(profile)
    lateral = [
        irr.generate_sample(
            library.load("spectra", f"tbt3352_{c}"), (2, 120), px0, (n - 1) * PROFILE_DX, PROFILE_DX,
            component_seed(1, c), 0,
        ).z[:n]
        for c in COMPONENTS[1:]
    ]  # fmt: skip
    lat = LateralTrack(RAIL_LATERAL_BENDING_STIFFNESS, FASTENER_LATERAL_STIFFNESS, FASTENER_LATERAL_DAMPING)
    return (train, contact_arrays(table), track, lat, st, px0, PROFILE_DX), rail_excitation(profile, *lateral)


def spatial_median_run(veh, profile, st, track, px0, speed, duration, num, repeats):
    """Median and best seconds of the benchmark case on the spatial model (:func:`_spatial_case`). Each spatial
    run alternates with a vertical run of the same case (``veh``, ``profile``), so that the ratio of the two is
    measured under the same machine load. Returns (median, min, median of the interleaved vertical runs, last
    spatial result)."""
    from settlecheck.analysis.context import PROFILE_DX
    from settlecheck.analysis.simulate import run
    from settlecheck.analysis.spatial_simulate import run_spatial

    lead, exc = _spatial_case(profile, st, track, px0)
    args = (*lead, exc, speed, -100.0)
    run_spatial(*args, 0.01, num)  # compile or cache load
    times, vertical = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = run_spatial(*args, duration, num)
        times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        run(veh, track, st, px0, PROFILE_DX, profile, speed, -100.0, duration, num)
        vertical.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), statistics.median(vertical), res


def spatial_lane_median_run(veh, profile, st, track, px0, speed, duration, num, repeats):
    """Seconds per lane-run of the benchmark case on the spatial model (:func:`_spatial_case`) as the largest
    group of one spatial kernel call (:data:`~settlecheck.analysis.spatial_simulate.SPATIAL_LANE_COUNTS`, the
    excitation scaled by 1 + 0.05 k in lane k), each call alternating with a call of the largest group of the
    vertical kernel (:data:`~settlecheck.analysis.simulate.LANE_COUNTS`) on the same case: the lane run each
    model's studies get.
    Returns a dict: the medians of the wall and the CPU seconds per lane-run of both models and the median of
    the per-pair ratios (spatial over vertical, wall and CPU)."""
    from settlecheck.analysis.context import PROFILE_DX
    from settlecheck.analysis.simulate import LANE_COUNTS, run_lanes
    from settlecheck.analysis.spatial_simulate import SPATIAL_LANE_COUNTS, run_spatial_lanes

    n_lanes, n_vertical = SPATIAL_LANE_COUNTS[-1], LANE_COUNTS[-1]
    lead, exc = _spatial_case(profile, st, track, px0)
    excs = [exc * (1.0 + 0.05 * k) for k in range(n_lanes)]
    profiles = [profile * (1.0 + 0.05 * k) for k in range(n_vertical)]

    def spatial(d):
        return run_spatial_lanes(*lead, excs, speed, -100.0, d, num)

    def vertical(d):
        return run_lanes(veh, track, st, px0, PROFILE_DX, profiles, speed, -100.0, d, num)

    spatial(0.01)  # compile or cache load
    vertical(0.01)
    wall: dict = {"spatial": [], "vertical": []}
    cpu: dict = {"spatial": [], "vertical": []}
    for _ in range(repeats):  # interleaved: the load of a shared machine hits both alike
        for name, fn, count in (("spatial", spatial, n_lanes), ("vertical", vertical, n_vertical)):
            t0, c0 = time.perf_counter(), time.process_time()
            fn(duration)
            wall[name].append((time.perf_counter() - t0) / count)
            cpu[name].append((time.process_time() - c0) / count)
    return {
        "lanes": n_lanes,
        "vertical_lanes": n_vertical,
        "spatial": statistics.median(wall["spatial"]),
        "vertical": statistics.median(wall["vertical"]),
        "spatial_cpu": statistics.median(cpu["spatial"]),
        "vertical_cpu": statistics.median(cpu["vertical"]),
        "ratio": statistics.median(a / b for a, b in zip(wall["spatial"], wall["vertical"])),
        "ratio_cpu": statistics.median(a / b for a, b in zip(cpu["spatial"], cpu["vertical"])),
    }
