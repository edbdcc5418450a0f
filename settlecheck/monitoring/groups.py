"""Storage of the unit-response groups of the dynamic screening: only what the screening reads.

A group (window type, train, speed; :mod:`settlecheck.monitoring.dynamic`) is computed as full runs, but the
vectorised screening (:func:`~settlecheck.monitoring.dynamic.screen_values`) reads from every lane (r0 per
realization, g_j per window support) only

* the car-body acceleration ``carbody_acc`` at the samples where its car is in the location's zone (car-body
  indices without a filter),
* the wheel forces ``wheel_force`` at the samples where the wheel is in the zone (wheel unloading rate, wheel
  force without a filter),
* the girder accelerations ``girder_acc`` of the whole run (the deck index is the peak over every girder of the
  window),

and the positions (time, lead position, static loads, wheel and car offsets). The *storage plan* of a group says
per channel ``"zone"`` (these samples only), ``"full"`` (the whole history: a filtered index, whose filter reads
the whole signal) or nothing; an index screened per location on a superposed result (Sperling, plugins) needs
every channel in full. The plan and the zone are part of the group's cache key.

Exactness. The stored samples are the float32 values the former full store held (relative rounding 6e-8), and the
screening computes its entries from them exactly as before, so screened values are bit for bit those of a full
store. The samples not stored are NaN after loading: an index that read them would give NaN, never a silent value
(and :func:`check_zone` refuses a zone other than the stored one).

Size (8-car CRH380A, 350 km/h, window of 4 girders, one realization, 6 stored lanes): about 3.3 MB instead of
21.5 MB (docs/monitoring.md, "Size of a group").
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from settlecheck.analysis import indices as ix
from settlecheck.analysis.cache import ResultCache
from settlecheck.analysis.simulate import SimulationResult
from settlecheck.analysis.superposition import CHANNELS
from settlecheck.monitoring import dynamic as dyn
from settlecheck.rules import registry as reg

POSITIONS = ("t", "x_lead", "static_load", "wheel_offset", "car_centre_offset")
"""Position arrays of a group, stored in full precision (the same for every lane)."""
ZONE = "zone"
FULL = "full"


def storage_plan(crit) -> dict[str, str]:
    """Channel -> ``"zone"`` or ``"full"``: what the screening of criteria ``crit`` reads (module docstring)."""
    plan: dict[str, str] = {}
    for c in crit:
        if not dyn.vectorised(c):
            return {ch: FULL for ch in CHANNELS}
        kind = c.active.index_entry.screening
        if kind == "deck":
            plan["girder_acc"] = FULL
            continue
        channel = "carbody_acc" if kind == "carbody" else "wheel_force"
        filt = reg.rule_filter(c.active.rule, {"girder_frequencies": c.girder_frequencies})
        if plan.get(channel) != FULL:
            plan[channel] = ZONE if filt.kind == "none" else FULL
    return dict(sorted(plan.items()))


def _masks(res, zone) -> dict[str, np.ndarray]:
    """Boolean masks of the zone samples of the channels stored by zone (shapes of the channels)."""
    wheel, car = ix.zone_masks(res, zone)
    shape = res.carbody_acc.shape
    return {"wheel_force": wheel, "carbody_acc": np.broadcast_to(car[:, :, None], shape)}


def compact(ur: dyn.UnitResponses, zone: tuple[float, float], plan: dict[str, str]) -> dict[str, np.ndarray]:
    """The arrays stored for a group (module docstring): positions, zone, plan, and per lane the planned channels.

    Parameters
    ----------
    ur : UnitResponses
        Full runs of the group (:func:`~settlecheck.monitoring.dynamic.compute_unit_responses`).
    zone : tuple of float
        The location's zone [m] (:func:`~settlecheck.monitoring.dynamic.location_zone`).
    plan : dict
        :func:`storage_plan` of the group's criteria.
    """
    arrays = {k: getattr(ur.smooth, k) for k in POSITIONS}
    arrays["speed"] = np.array(ur.smooth.speed)
    arrays["zone"] = np.array(zone, dtype=float)
    arrays["plan"] = np.array([f"{ch}:{how}" for ch, how in plan.items()])
    for ch in CHANNELS:
        arrays[f"shape_{ch}"] = np.array(getattr(ur.smooth, ch).shape, dtype=np.int64)
    masks = _masks(ur.smooth, zone)
    for name, runs in (("r", ur.r0), ("g", ur.g)):
        for i, res in enumerate(runs):
            for ch, how in plan.items():
                a = getattr(res, ch).astype(np.float32)
                arrays[f"{name}{i}_{ch}"] = a[masks[ch]] if how == ZONE else a
    return arrays


def expand(arrays: dict[str, np.ndarray]) -> dyn.UnitResponses:
    """The unit responses of the stored ``arrays`` (:func:`compact`): planned channels as float64, zone samples at
    their places, every sample not stored NaN. ``smooth`` carries the positions (its channels are NaN)."""
    pos = {k: arrays[k] for k in POSITIONS}
    speed = float(arrays["speed"])
    zone = tuple(float(v) for v in arrays["zone"])
    plan = dict(str(p).split(":") for p in arrays["plan"])
    shapes = {ch: tuple(int(v) for v in arrays[f"shape_{ch}"]) for ch in CHANNELS}
    blank = SimulationResult(**pos, **{ch: np.full(shapes[ch], np.nan) for ch in CHANNELS}, speed=speed)
    masks = _masks(blank, zone)

    def lane(name: str, i: int) -> SimulationResult:
        channels = {}
        for ch in CHANNELS:
            how = plan.get(ch)
            a = np.full(shapes[ch], np.nan)
            if how == FULL:
                a = arrays[f"{name}{i}_{ch}"].astype(float)
            elif how == ZONE:
                a[masks[ch]] = arrays[f"{name}{i}_{ch}"]
            channels[ch] = a
        return SimulationResult(**pos, **channels, speed=speed)

    def count(name: str) -> int:
        first = next(iter(plan), None)
        return 0 if first is None else sum(1 for k in arrays if k.startswith(name) and k.endswith("_" + first))

    r0 = [lane("r", i) for i in range(count("r"))]
    return dyn.UnitResponses(blank, r0, [lane("g", i) for i in range(count("g"))], zone=zone, plan=plan)


def save(arrays: dict[str, np.ndarray], path: Path) -> None:
    """Write ``arrays`` as an uncompressed npz atomically (temporary file + rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npz")
    os.close(fd)
    try:
        np.savez(tmp, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load(path: Path) -> dyn.UnitResponses:
    """The unit responses stored at ``path``."""
    with np.load(path) as z:
        return expand({k: z[k] for k in z.files})


def unit_response_task(rp, type_name: str, train: str, speed: float, path: str, zone, plan) -> dict:
    """Worker function: compute a group's unit responses, store what the screening reads at ``path`` (npz);
    returns a small JSON record (what the result cache keeps). With Dask on several machines ``path`` must be on a
    shared filesystem."""
    save(compact(dyn.compute_unit_responses(rp, type_name, train, speed), tuple(zone), plan), Path(path))
    return {"npz": Path(path).name, "type": type_name, "train": train, "speed": speed}


def npz_path(cache: ResultCache, scratch: Path, key: str) -> Path:
    """Where the unit responses of ``key`` are stored: beside the cache entries, or in ``scratch`` without a cache."""
    base = cache.dir if cache.dir is not None else scratch
    return Path(base) / "monitor" / key[:2] / f"{key}.npz"


def load_unit_responses(rp, type_name: str, train: str, speed: float, path: Path, zone, plan) -> dyn.UnitResponses:
    """The stored unit responses at ``path``, recomputed (and stored) if missing or unreadable; either way in the
    stored form (:func:`expand`), so results do not depend on whether the group came from the cache."""
    try:
        return load(path)
    except (OSError, ValueError, KeyError):
        arrays = compact(dyn.compute_unit_responses(rp, type_name, train, speed), tuple(zone), plan)
        save(arrays, path)
        return expand(arrays)
