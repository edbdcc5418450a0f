"""The governing channel of a run: where (car and measuring point, wheel, wheelset or girder) the governing
rule's peak occurs inside the evaluation zone, with the signal the report's time-history figure plots, and the
lateral rule of highest utilisation in the same run (spatial model).

The indices are derived here, once, as the rules evaluate them: the wheel unloading rate (P0 - P) / P0, the
derailment coefficient |Y/Q|, the wheelset lateral force |Y_L + Y_R| (or its ratio to a limit of the form
constant + factor x P0), the car-body and deck accelerations, and the worst-segment Sperling index of every
car-body channel (:func:`settlecheck.analysis.indices.sperling_channels`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from settlecheck.analysis.cases import evaluation_zone
from settlecheck.analysis.catalogue import CATALOGUE
from settlecheck.analysis.indices import carbody_signals, sperling_channels
from settlecheck.rules.model import UNIT_TO_SI

LATERAL_INDICES = CATALOGUE.keys(lambda e: e.lateral)
"""Indices of the lateral rules (spatial model) that get a time-history figure of their own channel."""

PRINT_UNIT = {"m/s2": "m/s²", "1": "–"}
"""A rule unit as the figure labels print it (others as they are)."""

_LOCATION = {0: "car-body centre", 1: "over the front bogie", 2: "over the rear bogie"}
_SHORT = {0: "centre", 1: "front bogie", 2: "rear bogie"}


@dataclass(frozen=True)
class GoverningChannel:
    """The channel of a rule's peak in one run and what its time-history figure shows.

    Attributes
    ----------
    rule_id : str
        The rule.
    unit : str
        Printed unit of ``signal``, ``peak`` and ``limit``: the rule's unit, m/s² for a ride index (the plotted
        signal is the acceleration W is computed from).
    limit : float
        The rule's limit [the rule's unit].
    zone : tuple of float
        Evaluation zone [m].
    supports_x : tuple of float
        Support positions [m].
    settled_x : float or None
        Position of the settled support [m] (None for a settlement profile).
    filtered : bool
        Whether the rule filters (the peak is located on the unfiltered signal).
    channel : str
        The channel in words ("car 2, over the rear bogie").
    x : ndarray
        Position along the line of the channel's car, wheel or the leading wheel [m].
    xlabel, signal_label, ylabel, title : str
        Figure labels.
    signal : ndarray
        The governing signal [``unit``].
    limit_signs : tuple of int
        Signs of the limit lines (empty: no limit line, a ride-index limit is not on the signal).
    peak, peak_x, peak_abs : float
        The peak [``unit``], its position [m] and its magnitude [``unit``].
    other, other_label, other_text, other_peak
        Car-body rules: the other measuring point of the same car (signal [``unit``], labels, peak |value| in the
        zone [``unit``]); None and "" otherwise.
    ride_index : float or None
        Sperling W of the channel [-] (ride-index rules).
    utilisation : float or None
        Value / limit [-] (set for the lateral rule of highest utilisation).
    wheel_x, wheel_force : dict of str to ndarray
        Per wheel of the channel's car: position [m] and wheel-rail force [N].
    static_wheel_load : float
        P0 of the car's first wheel [N].
    girder_disp : dict of str to ndarray
        Girder mid-span displacement [m] per girder, against ``x``.
    """

    rule_id: str
    unit: str
    limit: float
    zone: tuple[float, float]
    supports_x: tuple[float, ...]
    settled_x: float | None
    filtered: bool
    channel: str
    x: np.ndarray
    xlabel: str
    signal: np.ndarray
    signal_label: str
    ylabel: str
    limit_signs: tuple[int, ...]
    peak: float
    peak_x: float
    peak_abs: float
    wheel_x: dict
    wheel_force: dict
    static_wheel_load: float
    girder_disp: dict
    title: str
    other: np.ndarray | None = None
    other_label: str = ""
    other_text: str = ""
    other_peak: float | None = None
    ride_index: float | None = None
    utilisation: float | None = None


def worst_lateral_channel(study, case, res) -> GoverningChannel | None:
    """The channel (as :func:`governing_channel`) of the lateral rule of highest utilisation in the governing run,
    with ``utilisation`` [-] (value / limit; W / limit for a ride index); None without a lateral dynamic rule or
    when the governing rule is itself lateral (its figure is the governing one)."""
    gov = study.governing.rule_id
    if gov is not None and any(a.id == gov and a.rule.index in LATERAL_INDICES for a in study.rules):
        return None
    best = None
    for a in study.rules:
        if a.kind != "dynamic" or a.rule.index not in LATERAL_INDICES:
            continue
        h = governing_channel(study, case, res, rule_id=a.id)
        value = h.ride_index if h.ride_index is not None else h.peak_abs
        h = replace(h, utilisation=value / a.to_unit(a.limit_si))
        if best is None or h.utilisation > best.utilisation:
            best = h
    return best


def governing_channel(study, case, res, rule_id: str | None = None) -> GoverningChannel | None:
    """The channel of the governing rule's peak in the governing run, with what its figure shows.

    Finds the car and measuring point (car-body rules), the wheel (wheel unloading, Y/Q), the wheelset (H) or
    the girder (deck acceleration) where the governing peak occurs inside the evaluation zone, on the
    unfiltered signal.

    Parameters
    ----------
    study : StudyResult
        The finished study (its governing rule and the active rules).
    case : Case
        The governing case (train, speed [m/s], line, settlement [m], realization).
    res : SimulationResult
        Its full run.
    rule_id : str, optional
        Show this rule's channel instead of the governing rule's.

    Returns
    -------
    GoverningChannel or None
        None without a governing rule.
    """
    rid = rule_id if rule_id is not None else study.governing.rule_id
    active = next((a for a in study.rules if a.id == rid), None)
    if active is None:
        return None
    rule = active.rule
    lc = study.context.lines[case.line]
    zone = evaluation_zone(lc)
    base = dict(
        rule_id=rule.id,
        unit=PRINT_UNIT.get(rule.unit, rule.unit),
        limit=active.to_unit(active.limit_si),
        zone=zone,
        supports_x=tuple(lc.geom.support_x.tolist()),
        settled_x=None if lc.line.spec.settled_pier is None else float(lc.geom.support_x[lc.line.spec.settled_pier]),
        filtered=rule.filter.kind != "none",
    )
    entry = CATALOGUE.get(rule.index)
    figure = "" if entry is None else entry.figure  # the catalogue's figure of the index
    if figure == "wheel_unloading":
        fields, car = _unloading_channel(res, zone)
    elif figure in ("derailment", "wheelset_force", "wheelset_ratio"):  # spatial
        fields, car = _lateral_force_channel(res, zone, rule, base["unit"], figure)
    elif figure == "girder":
        fields, car = _deck_channel(res, rule, base["unit"])
    else:  # car-body rules: acceleration (largest |a| in the zone) or ride index (worst W)
        fields, car = _carbody_channel(res, zone, rule, base["unit"], entry, figure)
    return _with_car(res, car, base | fields)


def _with_car(res, car: int, fields: dict) -> GoverningChannel:
    """The channel record with the wheel forces of car ``car`` and the girder displacements added."""
    n_cars = res.carbody_acc.shape[1]
    per_car = res.wheel_force.shape[1] // n_cars
    wheel_x = res.wheel_x()
    wheels = range(car * per_car, (car + 1) * per_car)
    title = f"{fields['rule_id']}: {fields['channel']}" + (
        f", W = {fields['ride_index']:.3f}" if fields.get("ride_index") is not None else ""
    )
    return GoverningChannel(
        **fields,
        peak_abs=abs(fields["peak"]),
        wheel_force={f"wheel {w + 1}": res.wheel_force[:, w] for w in wheels},
        wheel_x={f"wheel {w + 1}": wheel_x[:, w] for w in wheels},
        static_wheel_load=float(res.static_load[car * per_car]),
        girder_disp={f"girder {g + 1}": res.girder_disp[:, g] for g in range(res.girder_disp.shape[1])},
        title=title,
    )


def _unloading_channel(res, zone) -> tuple[dict, int]:
    """The wheel of the largest unloading rate (P0 - P) / P0 [-] in the zone, and its car."""
    per_car = res.wheel_force.shape[1] // res.carbody_acc.shape[1]
    wheel_x = res.wheel_x()
    rate = (res.static_load[None, :] - res.wheel_force) / res.static_load[None, :]
    masked = np.where((wheel_x >= zone[0]) & (wheel_x <= zone[1]), rate, -np.inf)
    it, w = np.unravel_index(np.argmax(masked), masked.shape)
    car = w // per_car
    return dict(
        channel=f"wheel {w % per_car + 1} of car {car + 1} (wheel {w + 1} of the train)",
        x=wheel_x[:, w],
        xlabel=f"position of wheel {w + 1} along the line [m]",
        signal=rate[:, w],
        signal_label=f"wheel {w + 1}",
        ylabel="wheel unloading rate ΔP/P₀ [–]",
        limit_signs=(1,),
        peak=float(rate[it, w]),
        peak_x=float(wheel_x[it, w]),
    ), int(car)


def _lateral_force_channel(res, zone, rule, unit: str, figure: str) -> tuple[dict, int]:
    """The wheel of the largest |Y/Q| (Q >= 0.1 P0), or the wheelset of the largest |Y_L + Y_R| [rule's unit] or
    of its ratio to the axle-load limit constant + factor x P0 [-], in the zone, and its car."""
    per_car = res.wheel_force.shape[1] // res.carbody_acc.shape[1]
    wheel_x = res.wheel_x()
    y, q = res.wheel_lateral_force, res.wheel_force
    if figure == "derailment":
        ok = q >= 0.1 * res.static_load[None, :]
        sig, label, ylabel = np.abs(y) / np.where(ok, q, 1.0) * ok, "wheel", "derailment coefficient |Y/Q| [–]"
        xs = wheel_x
    elif figure == "wheelset_ratio":
        p0 = res.static_load[0::2] + res.static_load[1::2]
        lim = rule.limit_constant + rule.limit_axle_load_factor * p0
        sig = np.abs(y[:, 0::2] + y[:, 1::2]) / lim[None, :]
        label, ylabel = "wheelset", f"wheelset lateral force H / ({rule.limit_form or 'its limit'}) [–]"
        xs = wheel_x[:, 0::2]
    else:
        sig = np.abs(y[:, 0::2] + y[:, 1::2]) * (1.0 / UNIT_TO_SI[rule.unit])
        label, ylabel = "wheelset", f"wheelset lateral force [{unit}]"
        xs = wheel_x[:, 0::2]
    masked = np.where((xs >= zone[0]) & (xs <= zone[1]), sig, -np.inf)
    it, w = np.unravel_index(np.argmax(masked), masked.shape)
    wheel = w if label == "wheel" else 2 * w
    car = wheel // per_car
    return dict(
        channel=f"{label} {w + 1} of the train (car {car + 1})",
        x=xs[:, w],
        xlabel=f"position of {label} {w + 1} along the line [m]",
        signal=sig[:, w],
        signal_label=f"{label} {w + 1}",
        ylabel=ylabel,
        limit_signs=(1,),
        peak=float(sig[it, w]),
        peak_x=float(xs[it, w]),
    ), int(car)


def _deck_channel(res, rule, unit: str) -> tuple[dict, int]:
    """The girder of the largest |mid-span acceleration| [rule's unit] (figure shown with the first car)."""
    acc = res.girder_acc * (1.0 / UNIT_TO_SI[rule.unit])
    it, g = np.unravel_index(np.argmax(np.abs(acc)), acc.shape)
    return dict(
        channel=f"mid-span of girder {g + 1}",
        x=res.x_lead,
        xlabel="position of the leading wheel along the line [m]",
        signal=acc[:, g],
        signal_label=f"girder {g + 1}",
        ylabel=f"deck acceleration [{unit}]",
        limit_signs=(1, -1),
        peak=float(acc[it, g]),
        peak_x=float(res.x_lead[it]),
    ), 0


def _carbody_channel(res, zone, rule, unit: str, entry, figure: str) -> tuple[dict, int]:
    """The car and measuring point of the largest |car-body acceleration| [rule's unit] in the zone, or of the
    worst Sperling W (the signal then the acceleration W is computed from [m/s^2]), with the other point; the
    channel and whether the index is a ride index come from its catalogue ``entry``."""
    loc = rule.location if rule.location in ("bogie", "centre", "worst") else "bogie"
    channel = entry.channel if figure == "carbody" else "carbody_acc"
    lateral = channel == "carbody_lat_acc"  # spatial model
    ride = figure == "carbody" and entry.segments
    to_unit = 1.0 / UNIT_TO_SI[rule.unit]
    out: dict = {}
    if ride:  # the signal is the acceleration W is computed from [m/s^2], not in the rule's unit
        to_unit = 1.0
        unit = out["unit"] = "m/s²"
    car_x = res.car_x()
    sig = carbody_signals(res, loc, channel=channel) * to_unit
    reps = {"centre": 1, "bogie": 2, "worst": 3}[loc]
    inside = np.repeat((car_x >= zone[0]) & (car_x <= zone[1]), reps, axis=1)
    if ride:
        direction = "lateral" if lateral else "vertical"
        w_ch = sperling_channels(res, zone, loc, rule.segment_s, rule.overlap, rule.window, direction)
        ch = int(np.argmax(w_ch))
        it = int(np.argmax(np.where(inside[:, ch], np.abs(sig[:, ch]), -np.inf)))
        out["ride_index"] = float(w_ch[ch])
    else:
        it, ch = np.unravel_index(np.argmax(np.where(inside, np.abs(sig), -np.inf)), sig.shape)
    car = ch // reps
    point = {"centre": 0, "bogie": 1 + ch % 2, "worst": ch % 3}[loc]
    acc = getattr(res, channel)[:, car, :] * to_unit
    other_point = 0 if point > 0 else 1 + int(np.argmax(np.max(np.abs(acc[:, 1:]), axis=0)))
    in_zone = (car_x[:, car] >= zone[0]) & (car_x[:, car] <= zone[1])
    return out | dict(
        channel=f"car {car + 1}, {_LOCATION[point]}",
        x=car_x[:, car],
        xlabel=f"position of the centre of car {car + 1} along the line [m]",
        signal=acc[:, point],
        signal_label=f"car {car + 1}, {_SHORT[point]}",
        ylabel=f"car-body {'lateral ' if lateral else ''}acceleration [{unit}]",
        limit_signs=() if ride else (1, -1),  # a ride-index limit is not an acceleration
        peak=float(acc[it, point]),
        peak_x=float(car_x[it, car]),
        other=acc[:, other_point],
        other_label=f"car {car + 1}, {_SHORT[other_point]}",
        other_text=f"car {car + 1}, {_LOCATION[other_point]}",
        other_peak=float(np.max(np.abs(acc[in_zone, other_point]), initial=0.0)),
    ), int(car)
