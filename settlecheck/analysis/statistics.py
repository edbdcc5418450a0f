"""Statistics of the evaluation practice of the codes (docs/evaluation.md).

A rule's value is taken in three steps: the signal of every channel (wheel, wheelset or car-body measuring point)
is filtered, samples are taken from it along the track (:func:`distance_samples`, :func:`sliding_means`,
:func:`window_peaks`, or every output sample), and the samples of each channel are reduced to one number
(:func:`reduce_channels`: peak, percentile, mean + k sigma, rms); the rule's value is the largest over the
channels. Sampling along the track is by each channel's own position, over the evaluation zone only.

Point samples and sliding means are linear in the signal, so for a superposed result r0 + d g they are those of
r0 plus d times those of g (:func:`linear_samples` computes them once); window peaks and every reduction are
not, and are taken per settlement.

References
----------
GB/T 5599-2019. *Specification for dynamic performance assessment and testing verification of rolling stock*.
Standardization Administration of China, Beijing, 2019 (the 99.85th percentile of point samples and the mean +
k sigma of window peaks of its rules; docs/evaluation.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Practice:
    """How samples are taken from a channel and reduced (the analysis side of a rule's ``evaluation``).

    Attributes
    ----------
    statistic : {"peak", "percentile", "mean-k-sigma", "rms"}
    sampling : {"time", "distance", "sliding-mean", "window-peaks"}
    spacing : float
        Point-sample spacing along the track [m] (``distance``).
    window : float
        Sliding-mean or peak window length [m].
    step : float
        Sliding-mean step [m].
    percentile : float
        Percentile [%] (``percentile``).
    k_sigma : float
        k of mean + k sigma (``mean-k-sigma``) [-].
    """

    statistic: str = "peak"
    sampling: str = "time"
    spacing: float = 2.0
    window: float = 2.0
    step: float = 0.5
    percentile: float = 99.85
    k_sigma: float = 2.2

    @property
    def is_plain_peak(self) -> bool:
        """The peak of every output sample (the superposition's exact peak pruning applies)."""
        return self.statistic == "peak" and self.sampling == "time"

    @property
    def linear_sampling(self) -> bool:
        """Samples linear in the signal (point samples, sliding means, every output sample)."""
        return self.sampling in ("time", "distance", "sliding-mean")


PEAK = Practice()
"""The raw peak of every output sample over the evaluation zone."""


def _grid(zone: tuple[float, float], spacing: float) -> np.ndarray:
    """Positions zone[0] + k spacing inside the zone [m]."""
    n = int(np.floor((zone[1] - zone[0]) / spacing + 1e-9))
    return zone[0] + spacing * np.arange(n + 1)


def distance_samples(x: np.ndarray, v: np.ndarray, zone: tuple[float, float], spacing: float) -> np.ndarray:
    """Point samples of every channel every ``spacing`` [m] along the track inside ``zone`` (n_points, n_channels),
    linear interpolation of the channel's samples at its positions; NaN where the channel did not pass.

    ``x`` (n_t, n_channels) positions [m], increasing in time; ``v`` (n_t, n_channels) values.
    """
    grid = _grid(zone, spacing)
    out = np.full((len(grid), v.shape[1]), np.nan)
    for c in range(v.shape[1]):
        xc = x[:, c]
        ok = (grid >= xc[0]) & (grid <= xc[-1])
        out[ok, c] = np.interp(grid[ok], xc, v[:, c])
    return out


def sliding_means(x: np.ndarray, v: np.ndarray, zone: tuple[float, float], window: float, step: float) -> np.ndarray:
    """Mean of every channel over ``window`` [m] of track, the window moved by ``step`` [m] inside ``zone``
    (n_windows, n_channels): (1 / window) times the integral of the linearly interpolated signal over the window;
    NaN where the channel did not pass the whole window."""
    starts = _grid((zone[0], zone[1] - window), step) if zone[1] - zone[0] >= window else np.zeros(0)
    out = np.full((len(starts), v.shape[1]), np.nan)
    for c in range(v.shape[1]):
        xc, vc = x[:, c], v[:, c]
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (vc[1:] + vc[:-1]) * np.diff(xc))))
        ok = (starts >= xc[0]) & (starts + window <= xc[-1])
        out[ok, c] = (_integral(xc, vc, cum, starts[ok] + window) - _integral(xc, vc, cum, starts[ok])) / window
    return out


def _integral(x: np.ndarray, v: np.ndarray, cum: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Integral of the piecewise-linear signal (x, v) from x[0] to s (cumulative trapezoid ``cum``)."""
    i = np.clip(np.searchsorted(x, s, side="right") - 1, 0, len(x) - 2)
    h = s - x[i]
    slope = (v[i + 1] - v[i]) / (x[i + 1] - x[i])
    return cum[i] + h * (v[i] + 0.5 * slope * h)


def window_peaks(x: np.ndarray, v: np.ndarray, zone: tuple[float, float], window: float) -> np.ndarray:
    """Peak |v| of every channel in consecutive windows of ``window`` [m] from zone[0] (n_windows, n_channels);
    only windows that lie wholly inside the zone and that the channel passed wholly count, others are NaN."""
    n_win = int(np.floor((zone[1] - zone[0]) / window + 1e-9))
    out = np.full((n_win, v.shape[1]), np.nan)
    for c in range(v.shape[1]):
        xc = x[:, c]
        k = np.floor((xc - zone[0]) / window).astype(np.int64)
        inside = (k >= 0) & (k < n_win)
        if not inside.any():
            continue
        np.fmax.at(out[:, c], k[inside], np.abs(v[inside, c]))
        # a window the channel entered late or left early is incomplete
        first = zone[0] + window * np.arange(n_win)
        incomplete = (first < xc[0]) | (first + window > xc[-1])
        out[incomplete, c] = np.nan
    return out


def time_samples(x: np.ndarray, v: np.ndarray, zone: tuple[float, float]) -> np.ndarray:
    """Every output sample of every channel inside ``zone`` (n_t, n_channels), NaN outside."""
    return np.where((x >= zone[0]) & (x <= zone[1]), v, np.nan)


def take_samples(x: np.ndarray, v: np.ndarray, zone: tuple[float, float], p: Practice) -> np.ndarray:
    """The samples of ``p.sampling`` (n_samples, n_channels), NaN where a channel has none."""
    if p.sampling == "distance":
        return distance_samples(x, v, zone, p.spacing)
    if p.sampling == "sliding-mean":
        return sliding_means(x, v, zone, p.window, p.step)
    if p.sampling == "window-peaks":
        return window_peaks(x, v, zone, p.window)
    return time_samples(x, v, zone)


def reduce_channels(samples: np.ndarray, p: Practice) -> np.ndarray:
    """Statistic ``p.statistic`` of every channel's samples (n_channels,); NaN for a channel without samples.

    ``percentile``: linear interpolation between order statistics (numpy's default); ``mean-k-sigma``: the mean
    plus k times the sample standard deviation (ddof 1; the peak when a channel has one sample); ``rms``: the root
    mean square.
    """
    n = np.sum(~np.isnan(samples), axis=0)
    out = np.full(samples.shape[1], np.nan)
    has = n > 0
    s = samples[:, has]
    if not has.any():
        return out
    if p.statistic == "percentile":
        out[has] = np.nanpercentile(s, p.percentile, axis=0)
    elif p.statistic == "mean-k-sigma":
        mean = np.nanmean(s, axis=0)
        sd = np.sqrt(np.nansum((s - mean) ** 2, axis=0) / np.maximum(n[has] - 1, 1))
        out[has] = mean + p.k_sigma * sd
    elif p.statistic == "rms":
        out[has] = np.sqrt(np.nanmean(s**2, axis=0))
    else:
        out[has] = np.nanmax(s, axis=0)
    return out


def channel_value(samples: np.ndarray, p: Practice) -> float:
    """The largest statistic over the channels (0 when no channel has samples)."""
    vals = reduce_channels(samples, p)
    return float(np.nanmax(vals)) if np.any(~np.isnan(vals)) else 0.0


def linear_samples(res, key, values_of, x: np.ndarray, zone, p: Practice) -> np.ndarray:
    """Samples of ``p`` (linear sampling only) of the channel array ``values_of(r)`` of ``res``.

    A superposed result with a unit response (:class:`settlecheck.analysis.superposition.Combined`) samples r0 and
    g once (cached under ``key``) and returns S(r0) + d S(g); any other result is sampled directly.
    """
    pair = getattr(res, "linear_pair", None)
    if pair is not None:
        a_b = pair(key, lambda r: take_samples(x, values_of(r), zone, p))
        if a_b is not None:
            return a_b[0] + res.settlement * a_b[1]
    return take_samples(x, values_of(res), zone, p)
