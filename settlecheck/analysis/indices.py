"""Dynamic indices from simulation time histories (docs/theory.md, "Indices").

The Sperling index follows the harmonic form of GB/T 5599-2019 (Specification for dynamic performance assessment
and testing verification of rolling stock); the wheel unloading rate is the static-load form used by Chen, Zhai,
Cai et al. 2015 (DOI 10.1007/s11431-014-5692-2).

Every index is computed over the evaluation zone only: a car counts while its centre is in the zone, a
wheel while it is in the zone. Filters are zero-phase Butterworth (``scipy.signal.sosfiltfilt``) with the
order and corners given by the rule; they act on the whole history before the zone is cut, so the
filter's start-up never enters the statistic. All indices are in SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.analysis import statistics as st
from settlecheck.analysis.deck import deck_acceleration_along
from settlecheck.analysis.statistics import PEAK, Practice
from settlecheck.units import to_kn, to_mm


@dataclass(frozen=True)
class FilterSpec:
    """Zero-phase Butterworth filter.

    Attributes
    ----------
    kind : {"none", "lowpass", "highpass", "bandpass"}
    order : int
        Order of the underlying Butterworth design (sosfiltfilt doubles the effective order).
    low_hz, high_hz : float
        Corner frequencies [Hz] (low for highpass/bandpass, high for lowpass/bandpass).
    """

    kind: str = "none"
    order: int = 4
    low_hz: float = 0.0
    high_hz: float = 0.0


def apply_filter(x: np.ndarray, fs: float, spec: FilterSpec) -> np.ndarray:
    """Filter the columns of ``x`` (axis 0 = time) zero-phase; ``fs`` is the sample rate [Hz]."""
    if spec.kind == "none":
        return x
    nyq = 0.5 * fs
    if spec.kind == "lowpass":
        wn, btype = min(spec.high_hz / nyq, 0.99), "lowpass"
    elif spec.kind == "highpass":
        wn, btype = spec.low_hz / nyq, "highpass"
    else:
        wn, btype = [spec.low_hz / nyq, min(spec.high_hz / nyq, 0.99)], "bandpass"
    import scipy.signal  # here: scipy.signal takes a second to import, and validate never filters

    sos = scipy.signal.butter(spec.order, wn, btype=btype, output="sos")
    return scipy.signal.sosfiltfilt(sos, x, axis=0)


def filtered(res, channel: str, spec: FilterSpec) -> np.ndarray:
    """Channel ``channel`` of ``res`` filtered by ``spec`` along time [channel unit].

    A superposed result (:class:`settlecheck.analysis.superposition.Combined`) filters r0 and g once and
    returns filter(r0) + d filter(g), equal to filter(r0 + d g) because the filter is linear.
    """
    if spec.kind == "none":
        return getattr(res, channel)
    own = getattr(res, "filtered", None)
    if own is not None:
        return own(channel, spec)
    return apply_filter(getattr(res, channel), sample_rate(res.t), spec)


def zone_masks(res, zone: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(wheel mask (n_t, n_wheels), car mask (n_t, n_cars)): in the evaluation zone ``zone`` [m]."""
    own = getattr(res, "zone_masks", None)
    if own is not None:
        return own(zone)
    return _zone_mask(res.wheel_x(), zone), _zone_mask(res.car_x(), zone)


def contact_loss_duration(res, zone: tuple[float, float]) -> float:
    """Longest continuous time any wheel carries no contact force inside the evaluation zone [s].

    Read from the stored (block-averaged) wheel forces: a sample is a loss of contact when its force is zero,
    i.e. the wheel was off the rail over the whole output interval.
    """
    wheel_mask, _ = zone_masks(res, zone)
    lost = (np.asarray(res.wheel_force) <= 0.0) & wheel_mask
    longest = 0
    for col in lost.T:
        if not col.any():
            continue
        # lengths of the runs of True: differences of the edges of the padded column
        edges = np.flatnonzero(np.diff(np.concatenate(([0], col.astype(np.int8), [0]))))
        longest = max(longest, int(np.max(edges[1::2] - edges[::2])))
    return longest / sample_rate(res.t)


def sample_rate(t: np.ndarray) -> float:
    """Sample rate of a uniform time axis [Hz]."""
    return 1.0 / float(t[1] - t[0])


def _zone_mask(x: np.ndarray, zone: tuple[float, float]) -> np.ndarray:
    return (x >= zone[0]) & (x <= zone[1])


def _location_columns(a: np.ndarray, location: str) -> np.ndarray:
    """Car-body channels (n_t, n_channels) of a car-body array (n_t, n_cars, 3) at ``location``."""
    if location == "centre":
        return a[:, :, 0]
    if location == "bogie":
        return a[:, :, 1:].reshape(a.shape[0], -1)
    return a.reshape(a.shape[0], -1)


def carbody_signals(res, location: str, filt: FilterSpec = FilterSpec(), channel: str = "carbody_acc") -> np.ndarray:
    """Car-body floor acceleration (n_t, n_channels) [m/s^2] at ``location``, filtered by ``filt``.

    ``"bogie"``: over the front and rear bogie centres (2 channels per car, GB/T 5599 accelerometer
    position); ``"centre"``: car-body centre; ``"worst"``: all three. ``channel``: ``"carbody_acc"``
    (vertical) or ``"carbody_lat_acc"`` (lateral, spatial model).
    """
    return _location_columns(filtered(res, channel, filt), location)


def _car_mask(res, zone, location: str) -> np.ndarray:
    m = zone_masks(res, zone)[1]
    reps = {"centre": 1, "bogie": 2, "worst": 3}[location]
    return np.repeat(m, reps, axis=1)


def select_zone(res, values: np.ndarray, channel: str, zone, location: str = "bogie") -> tuple[np.ndarray, np.ndarray]:
    """The samples of ``values`` (a ``carbody_acc`` or ``wheel_force`` array of ``res``, possibly filtered)
    inside the evaluation zone, flattened, and the column of each (car-body channel or wheel).

    The selection is linear, so the samples of r0 + d g are those of r0 plus d times those of g.
    """
    if channel == "carbody_acc":
        sig, mask = _location_columns(values, location), _car_mask(res, zone, location)
    elif channel == "wheel_force":
        sig, mask = values, zone_masks(res, zone)[0]
    else:
        raise ValueError(f"no zone selection for channel {channel!r}")
    return sig[mask], np.nonzero(mask)[1]


def zone_samples(res, channel: str, zone, filt: FilterSpec = FilterSpec(), location: str = "bogie", keep: str = "all"):
    """(samples, columns) of the filtered ``channel`` inside the evaluation zone (see :func:`select_zone`),
    in the channel's unit. A superposed result selects r0 and g once and returns r0 + d g of the selection.

    ``keep`` = "max" or "maxabs" says the caller reads only the largest value or magnitude: a superposed
    result may then return just the samples that can hold it (exact pruning); "all" returns every sample.
    """
    own = getattr(res, "zone_samples", None)
    if own is not None:
        return own(channel, zone, filt, location, keep)
    return select_zone(res, filtered(res, channel, filt), channel, zone, location)


def carbody_positions(res, location: str) -> np.ndarray:
    """Track position [m] of every car-body channel of :func:`carbody_signals` (n_t, n_channels): the car-body
    centre's, the position by which the evaluation zone counts a car."""
    reps = {"centre": 1, "bogie": 2, "worst": 3}[location]
    return np.repeat(res.car_x(), reps, axis=1)


def _practice_value(res, key, values_of, x, zone, p: Practice, magnitude: bool) -> float:
    """The largest over the channels of the statistic of ``p`` of ``values_of(res)`` (n_t, n_channels) sampled at
    positions ``x`` [m] inside ``zone``; ``magnitude``: of |value| (a two-sided index)."""
    if p.linear_sampling:
        samples = st.linear_samples(res, key, values_of, x, zone, p)
        if magnitude:
            samples = np.abs(samples)
    else:
        samples = st.take_samples(x, values_of(res), zone, p)
    return st.channel_value(samples, p)


def carbody_acceleration(
    res, zone, location: str = "bogie", filt: FilterSpec = FilterSpec(), practice: Practice = PEAK
) -> float:
    """Car-body floor vertical acceleration over the evaluation zone by ``practice`` (default the peak |a_z|)
    [m/s^2]."""
    if practice.is_plain_peak:
        sig, _ = zone_samples(res, "carbody_acc", zone, filt, location, keep="maxabs")
        return float(np.max(np.abs(sig), initial=0.0))
    return _practice_value(
        res,
        ("carbody_acc", location, filt, practice, tuple(zone)),
        lambda r: carbody_signals(r, location, filt),
        carbody_positions(res, location),
        zone,
        practice,
        magnitude=True,
    )


def unloading_samples(res, zone, filt: FilterSpec = FilterSpec(), keep: str = "all") -> np.ndarray:
    """(P0 - P) / P0 of every wheel-force sample inside the evaluation zone [-]. A superposed result gives
    it as one affine combination (the ratio is affine in P, so it is r0's ratio plus d times g's); ``keep``
    as in :func:`zone_samples`."""
    own = getattr(res, "unloading_samples", None)
    if own is not None:
        return own(zone, filt, keep)
    p, wheel = zone_samples(res, "wheel_force", zone, filt)
    p0 = res.static_load[wheel]
    return (p0 - p) / p0


def _force_samples(res, zone, filt: FilterSpec, practice: Practice) -> np.ndarray:
    """Samples of ``practice`` of every wheel's force P (n_samples, n_wheels) [N]."""
    return st.linear_samples(
        res,
        ("wheel_force", filt, practice, tuple(zone)),
        lambda r: filtered(r, "wheel_force", filt),
        res.wheel_x(),
        zone,
        practice,
    )


def wheel_unloading_rate(res, zone, filt: FilterSpec = FilterSpec(), practice: Practice = PEAK) -> float:
    """Wheel unloading rate (P0 - P(t)) / P0 by ``practice`` (default the peak over wheels and time), positive part
    only (static-load form), Eq. (I1) of docs/theory.md, "Indices" [-].

    References
    ----------
    Zhai, W., Wang, K., Cai, C. (2009). Fundamentals of vehicle-track coupled dynamics. *Vehicle System
    Dynamics* 47(11), 1349-1376. DOI 10.1080/00423110802621561.
    GB/T 5599-2019. *Specification for dynamic performance assessment and testing verification of rolling
    stock*. Standardization Administration of China, Beijing, 2019.
    """
    if practice.is_plain_peak:
        return float(max(0.0, np.max(unloading_samples(res, zone, filt, keep="max"), initial=0.0)))
    p0 = res.static_load[None, :]
    ratio = (p0 - _force_samples(res, zone, filt, practice)) / p0
    return max(0.0, st.channel_value(ratio, practice))


def wheel_rail_force(res, zone, filt: FilterSpec = FilterSpec(), practice: Practice = PEAK) -> float:
    """Wheel-rail vertical force P(t) over the zone by ``practice`` (default the peak) [N]."""
    if practice.is_plain_peak:
        p, _ = zone_samples(res, "wheel_force", zone, filt, keep="max")
        return float(np.max(p, initial=0.0))
    return st.channel_value(_force_samples(res, zone, filt, practice), practice)


def sperling_frequency_factor(f: np.ndarray, direction: str = "vertical") -> np.ndarray:
    """GB/T 5599-2019 frequency correction F(f) of the Sperling index at frequencies ``f`` [Hz], the F of Eq. (I2)
    (docs/theory.md, "Indices") [-]."""
    f = np.asarray(f, dtype=float)
    if direction == "vertical":
        return np.where(f < 5.9, 0.325 * f**2, np.where(f < 20.0, 400.0 / f**2, 1.0))
    return np.where(f < 5.4, 0.8 * f**2, np.where(f < 26.0, 650.0 / f**2, 1.0))


def sperling_segment(
    a: np.ndarray, fs: float, window: str = "hann", f_band=(0.5, 40.0), direction: str = "vertical"
) -> float:
    """Sperling W of one segment ``a`` [m/s^2] sampled at ``fs`` [Hz], GB/T 5599-2019 harmonic form with A in m/s^2
    (constant 3.57) [-].

    W = (sum_i W_i^10)^(1/10), W_i = 3.57 [(A_i^3 / f_i) F(f_i)]^(1/10), Eq. (I2) of docs/theory.md, "Indices",
    A_i the single-sided peak amplitude of harmonic i (window with coherent-gain correction), f_i in ``f_band``
    [Hz].

    References
    ----------
    GB/T 5599-2019. *Specification for dynamic performance assessment and testing verification of rolling
    stock*. Standardization Administration of China, Beijing, 2019.
    Zhang, Z., Zhou, J., et al. (2023). *J. Tongji Univ. (Nat. Sci.)*. DOI 10.11908/j.issn.0253-374x.22146
    (W depends on the segment length: 5 s in the 2019 edition, 18-20 s in the 1985 edition).
    """
    n = len(a)
    x = a - np.mean(a)
    win = np.hanning(n) if window == "hann" else np.ones(n)
    cg = np.sum(win) / n
    spec = np.fft.rfft(x * win)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    amp = 2.0 * np.abs(spec) / (n * cg)
    keep = (f >= f_band[0]) & (f <= f_band[1])
    fi, ai = f[keep], amp[keep]
    wi10 = (3.57**10) * (ai**3 / fi) * sperling_frequency_factor(fi, direction)
    return float(np.sum(wi10) ** 0.1)


def sperling_index(
    res,
    zone,
    location: str = "bogie",
    segment_s: float = 5.0,
    overlap: float = 0.5,
    window: str = "hann",
    direction: str = "vertical",
) -> float:
    """Worst-segment Sperling index over the evaluation zone [-] (``direction`` "vertical", or "lateral" on the
    spatial model's lateral car-body acceleration with the lateral frequency factor).

    Segments of ``segment_s`` seconds with fractional ``overlap`` are cut from the part of each channel
    inside the zone, symmetric about its centre (:func:`segment_starts`); a channel whose zone passage is shorter
    than one segment gives one segment of that length (W then depends on the length: the study extends the zone to
    a whole segment, :meth:`settlecheck.rules.criteria.Criterion.record_zone`, and lists a case it cannot extend as
    not evaluable).
    """
    return float(np.max(sperling_channels(res, zone, location, segment_s, overlap, window, direction), initial=0.0))


def sperling_channels(
    res,
    zone,
    location: str = "bogie",
    segment_s: float = 5.0,
    overlap: float = 0.5,
    window: str = "hann",
    direction: str = "vertical",
) -> np.ndarray:
    """Worst-segment Sperling index of every car-body channel of :func:`carbody_signals` [-] (0 for a channel
    with fewer than 16 samples in the zone); :func:`sperling_index` is their maximum."""
    fs = sample_rate(res.t)
    sig = carbody_signals(res, location, channel="carbody_acc" if direction == "vertical" else "carbody_lat_acc")
    mask = _car_mask(res, zone, location)
    n_seg = int(round(segment_s * fs))
    step = max(1, int(round(n_seg * (1 - overlap))))
    out = np.zeros(sig.shape[1])
    for c in range(sig.shape[1]):
        idx = np.nonzero(mask[:, c])[0]
        if len(idx) < 16:
            continue
        x = sig[idx[0] : idx[-1] + 1, c]
        for s in segment_starts(len(x), n_seg, step):
            out[c] = max(out[c], sperling_segment(x[s : s + n_seg], fs, window, direction=direction))
    return out


def segment_starts(n: int, n_seg: int, step: int) -> list[int]:
    """First samples of the whole segments of ``n_seg`` samples, ``step`` apart, in a record of ``n`` samples,
    placed symmetrically about the record's centre (one segment centred on it) [-]; ``[0]`` (one segment of the
    record's length) for a record shorter than a segment.

    The record is the zone passage, centred on the bridge: anchoring the segments there puts the settlement in the
    middle of one segment whatever the record's length, so a longer record adds segments of plain track at its ends
    instead of moving the segment boundaries across the settlement (W of the worst segment would then depend on the
    evaluation margin).
    """
    if n < n_seg:
        return [0]
    centred = (n - n_seg) // 2
    k = centred // step
    return [centred + j * step for j in range(-k, k + 1)]


def deck_acceleration(res, filt: FilterSpec = FilterSpec()) -> float:
    """Peak girder mid-span acceleration [m/s^2] (over the whole run, all girders)."""
    return float(np.max(np.abs(filtered(res, "girder_acc", filt))))


def girder_displacement(res) -> float:
    """Peak girder mid-span displacement [m]."""
    return float(np.max(np.abs(res.girder_disp)))


def rail_displacement(res) -> float:
    """Peak rail displacement under the leading wheel [m]."""
    return float(np.max(np.abs(res.rail_disp)))


def deck_index(res, zone=None, filt: FilterSpec = FilterSpec(), along=None) -> float:
    """Deck vertical acceleration [m/s^2]: the peak girder mid-span acceleration filtered by ``filt``
    (:func:`deck_acceleration`), or with ``along`` = (deck points, highest mode frequency per girder [Hz] or None)
    the peak along the deck (:func:`settlecheck.analysis.deck.deck_acceleration_along`). ``zone`` is not used: the
    deck is evaluated over the whole passage."""
    if along is None:
        return deck_acceleration(res, filt)
    return deck_acceleration_along(res, *along)


def differential_settlement(settlements) -> float:
    """Largest settlement difference of adjacent supports max |s_(k+1) - s_k| [m] (``settlements`` [m])."""
    s = np.asarray(settlements, dtype=float)
    return float(np.max(np.abs(np.diff(s)))) if len(s) > 1 else 0.0


def uniform_settlement(settlements) -> float:
    """Largest support settlement max |s_k| [m] (``settlements`` [m])."""
    return float(np.max(np.abs(np.asarray(settlements, dtype=float))))


DERAILMENT_MIN_LOAD = 0.1
"""Q/P is evaluated where the wheel carries at least this share of its static load [-]: towards loss of
contact the ratio is undefined, and the loss of contact is reported on its own (:func:`contact_loss_duration`)."""


def carbody_lateral_acceleration(
    res, zone, location: str = "bogie", filt: FilterSpec = FilterSpec(), practice: Practice = PEAK
) -> float:
    """Car-body lateral acceleration over the evaluation zone by ``practice`` (default the peak |a_y|) (spatial
    model; at the car-body centre-of-gravity height, over the bogie centres with the yaw term, or at the centre;
    the roll term of a floor point is not included, docs/spatial.md, 'Indices') [m/s^2]."""
    if practice.is_plain_peak:
        sig = carbody_signals(res, location, filt, channel="carbody_lat_acc")
        mask = _car_mask(res, zone, location)
        return float(np.max(np.abs(sig), where=mask, initial=0.0))
    return _practice_value(
        res,
        ("carbody_lat_acc", location, filt, practice, tuple(zone)),
        lambda r: carbody_signals(r, location, filt, channel="carbody_lat_acc"),
        carbody_positions(res, location),
        zone,
        practice,
        magnitude=True,
    )


def derailment_coefficient(res, zone, filt: FilterSpec = FilterSpec(), practice: Practice = PEAK) -> float:
    """|Y / Q| in the evaluation zone by ``practice`` (default the peak over wheels and time) (spatial model) [-];
    Y, Q the lateral and vertical wheel-rail forces in track axes, both filtered by ``filt``; samples with Q below
    :data:`DERAILMENT_MIN_LOAD` P0 are left out (the ratio is not linear in the settlement: sampled per d)."""
    y = filtered(res, "wheel_lateral_force", filt)
    q = filtered(res, "wheel_force", filt)
    loaded = q >= DERAILMENT_MIN_LOAD * res.static_load[None, :]
    if practice.is_plain_peak:
        ok = zone_masks(res, zone)[0] & loaded
        ratio = np.abs(y) / np.where(ok, q, 1.0)
        return float(np.max(ratio, where=ok, initial=0.0))
    ratio = np.where(loaded, np.abs(y) / np.where(loaded, q, 1.0), np.nan)
    return st.channel_value(st.take_samples(res.wheel_x(), ratio, zone, practice), practice)


WHEELSET_LATERAL_FORCE_BASE = 15e3
"""Constant term of the wheelset lateral force limit H <= 15 kN + P0/3 of GB/T 5599-2019 (P0 the static axle
load) [N]."""


def wheelset_lateral_force_ratio(
    res,
    zone,
    filt: FilterSpec = FilterSpec(),
    practice: Practice = PEAK,
    constant: float = WHEELSET_LATERAL_FORCE_BASE,
    factor: float = 1.0 / 3.0,
) -> float:
    """max over wheelsets and time of |Y_L + Y_R| / (constant + factor P0) in the evaluation zone (spatial model)
    [-]: the wheelset lateral force over its axle-load limit, P0 the wheelset's static axle load (the static loads
    of its two wheels) [N], so that one rule of limit 1 holds for every train (docs/spatial.md, 'Outputs and
    indices'). The defaults are GB/T 5599-2019's 15 kN + P0/3 (``constant`` [N], ``factor`` [-]); the rule passes
    its own. ``practice`` other than the peak: its statistic of the samples of Y_L + Y_R along the track (the sum
    is linear in the settlement, its magnitude taken after sampling)."""
    p0 = res.static_load[0::2] + res.static_load[1::2]
    limit = (constant + factor * p0)[None, :]
    if not practice.is_plain_peak:
        samples = st.linear_samples(
            res,
            ("wheelset_lateral_force", filt, practice, tuple(zone)),
            lambda r: _wheelset_sum(filtered(r, "wheel_lateral_force", filt)),
            res.wheel_x()[:, 0::2],
            zone,
            practice,
        )
        return st.channel_value(np.abs(samples) / limit, practice)
    y = filtered(res, "wheel_lateral_force", filt)
    h = np.abs(y[:, 0::2] + y[:, 1::2])
    mask = zone_masks(res, zone)[0][:, 0::2]
    return float(np.max(h / limit, where=mask, initial=0.0))


def _wheelset_sum(y: np.ndarray) -> np.ndarray:
    """Y_L + Y_R of every wheelset (n_t, n_wheelsets) from the wheel forces (n_t, n_wheels) [N]."""
    return y[:, 0::2] + y[:, 1::2]


def wheelset_lateral_force(res, zone, filt: FilterSpec = FilterSpec()) -> float:
    """max over wheelsets and time of |Y_L + Y_R| in the evaluation zone (spatial model; the signed forces of
    the two wheels summed first) [N]."""
    y = filtered(res, "wheel_lateral_force", filt)
    h = np.abs(y[:, 0::2] + y[:, 1::2])
    mask = zone_masks(res, zone)[0][:, 0::2]
    return float(np.max(h, where=mask, initial=0.0))


def summary(res, zone) -> dict[str, float]:
    """The indices every report shows (unfiltered), SI units; a spatial result adds its lateral indices."""
    lateral = {}
    if _is_spatial(res):
        lateral = {
            "derailment_coefficient": derailment_coefficient(res, zone),
            "wheelset_lateral_force_kN": to_kn(wheelset_lateral_force(res, zone)),
            "carbody_lat_acc_bogie_m_s2": carbody_lateral_acceleration(res, zone, "bogie"),
        }
    return {
        "carbody_acc_bogie_m_s2": carbody_acceleration(res, zone, "bogie"),
        "carbody_acc_centre_m_s2": carbody_acceleration(res, zone, "centre"),
        "wheel_unloading_rate": wheel_unloading_rate(res, zone),
        "wheel_force_max_kN": to_kn(wheel_rail_force(res, zone)),
        "deck_acc_m_s2": deck_acceleration(res),
        "girder_disp_mm": to_mm(girder_displacement(res)),
        "rail_disp_mm": to_mm(rail_displacement(res)),
    } | lateral


def _is_spatial(res) -> bool:
    """Whether ``res`` (a result or a superposed result) carries the spatial model's lateral channels."""
    g = getattr(res, "_g", None)
    if g is not None:
        return "wheel_lateral_force" in g
    return hasattr(res, "wheel_lateral_force")
