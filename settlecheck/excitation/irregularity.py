"""Track random irregularity: spectra, seeded samples, measured profiles (docs/theory.md, "Track irregularity").

Spectra: TB/T 3352-2014 (PSD of ballastless track irregularities of high-speed railway), the German high-speed
and the US FRA spectra in the form of Zhai, Vehicle-Track Coupled Dynamics, Springer 2020,
DOI 10.1007/978-981-32-9283-3. Samples by spectral representation (Shinozuka & Jan, J. Sound Vib. 25(1):111-128,
1972, DOI 10.1016/0022-460X(72)90600-1), as a periodic IFFT or a harmonic sum.

All spectra are evaluated as a one-sided PSD S(f) in m^2/(1/m) of the spatial frequency f [1/m];
conversions from the native unit and frequency variable happen once, in :func:`psd`.
"""

from __future__ import annotations

import csv
import functools
import io
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from settlecheck.config.library import SpectrumData
from settlecheck.config.textfile import read_user_text
from settlecheck.errors import InputError
from settlecheck.units import from_mm

_UNIT_TO_M2 = {
    "mm2_per_cycle_per_m": 1e-6,
    "m2_per_rad_per_m": 1.0,
    "rad2_per_rad_per_m": 1.0,
    "cm2_per_rad_per_m": 1e-4,
}


def psd(spectrum: SpectrumData, f: np.ndarray) -> np.ndarray:
    """One-sided PSD S(f) [m^2/(1/m)] at spatial frequencies ``f`` [1/m].

    For spectra given in Omega [rad/m]: S_f(f) = 2 pi S_Omega(2 pi f). The German cross-level spectrum is
    an angle spectrum and is converted to the rail height difference with (2b)^2.
    """
    f = np.asarray(f, dtype=float)
    scale = _UNIT_TO_M2[spectrum.psd_unit]
    if spectrum.form == "power_law_segments":
        edges = np.asarray(spectrum.breaks)
        seg = np.searchsorted(edges, f, side="right")  # left-closed segments
        a = np.asarray(spectrum.coefficients)[seg]
        n = np.asarray(spectrum.exponents)[seg]
        return scale * a / f**n
    p = spectrum.params
    om = 2 * np.pi * f
    o2 = om**2
    if spectrum.form == "german":
        base = p["A"] * p["Omega_c"] ** 2 / ((o2 + p["Omega_r"] ** 2) * (o2 + p["Omega_c"] ** 2))
        if spectrum.component in ("vertical", "alignment"):
            s_om = base
        elif spectrum.component == "cross_level":
            s_om = (2 * p["b"]) ** 2 * base / p["b"] ** 2 * o2 / (o2 + p["Omega_s"] ** 2)
        else:
            s_om = base * o2 / (o2 + p["Omega_s"] ** 2)
    else:  # fra
        if spectrum.component == "vertical":
            s_om = p["k"] * p["A"] * p["Omega_c"] ** 2 / (o2 * (o2 + p["Omega_c"] ** 2))
        else:
            s_om = 4 * p["k"] * p["A"] * p["Omega_c"] ** 2 / ((o2 + p["Omega_c"] ** 2) * (o2 + p["Omega_s"] ** 2))
    return 2 * np.pi * scale * s_om


GAUSS_NODES = 16
"""Gauss-Legendre nodes per panel of :func:`target_rms` [-]."""
GAUSS_PANELS = 32
"""Geometric panels between two breaks of :func:`target_rms` [-] (within 1e-12 of adaptive quadrature on every
shipped spectrum, tests/test_irregularity.py; numpy alone, so a run does not import scipy.integrate)."""


def target_rms(spectrum: SpectrumData, band_m: tuple[float, float]) -> float:
    """Target RMS sigma = sqrt(integral of S df) over the wavelength band ``band_m`` [m], Eq. (E1)
    (docs/theory.md, "Track irregularity") [m] (Gauss-Legendre on geometric panels between the breaks of the
    spectrum, where it is smooth).

    References
    ----------
    TB/T 3352-2014. *PSD of ballastless track irregularities of high-speed railway*. National Railway
    Administration of China, Beijing, 2014.
    Zhai, W. (2020). *Vehicle-Track Coupled Dynamics: Theory and Applications*. Springer, Singapore.
    DOI 10.1007/978-981-32-9283-3.
    """
    f_lo, f_hi = 1.0 / band_m[1], 1.0 / band_m[0]
    pts = [b for b in spectrum.breaks if f_lo < b < f_hi]
    edges = [f_lo, *pts, f_hi]
    nodes, weights = np.polynomial.legendre.leggauss(GAUSS_NODES)
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        p = np.geomspace(a, b, GAUSS_PANELS + 1)
        mid, half = 0.5 * (p[1:] + p[:-1]), 0.5 * (p[1:] - p[:-1])
        f = mid[:, None] + half[:, None] * nodes[None, :]
        total += float(np.sum(half[:, None] * weights[None, :] * psd(spectrum, f.ravel()).reshape(f.shape)))
    return float(np.sqrt(total))


@dataclass(frozen=True)
class ProfileSample:
    """A profile on a uniform grid.

    Attributes
    ----------
    x0, dx : float
        First grid point and spacing [m].
    z : ndarray
        Profile [m], positive = rail lower than nominal.
    discrete_rms, target_rms : float
        sqrt(sum S df) over the generated bins and sqrt(int S df) over the band [m] (nan for CSV input).
    seed : tuple
        The seed sequence used, for the record.
    """

    x0: float
    dx: float
    z: np.ndarray
    discrete_rms: float = float("nan")
    target_rms: float = float("nan")
    seed: tuple = ()

    @property
    def x(self) -> np.ndarray:
        """Grid positions [m]."""
        return self.x0 + self.dx * np.arange(len(self.z))


def _ramp(x: np.ndarray, x_start: float, ramp: float) -> np.ndarray:
    """Half-cosine ramp from 0 at x_start to 1 at x_start + ramp [-] (smooth, distance based)."""
    if ramp <= 0:
        return np.ones_like(x)
    u = np.clip((x - x_start) / ramp, 0.0, 1.0)
    return 0.5 * (1 - np.cos(np.pi * u))


def generate_sample(
    spectrum: SpectrumData,
    band_m: tuple[float, float],
    x0: float,
    length: float,
    dx: float,
    seed: int,
    realization: int,
    method: str = "ifft",
    ramp: float = 50.0,
    amplitudes: str = "deterministic",
    frame: tuple[float, float] | None = None,
) -> ProfileSample:
    """Seeded random sample of the profile over [x0, x0 + length] [m].

    r(x) = sum_k a_k cos(2 pi f_k (x - x0) + phi_k), a_k = sqrt(2 S(f_k) df), phi_k ~ U(0, 2 pi), Eq. (E2)
    (spectral representation; docs/theory.md, "Track irregularity"); r [m], f_k [1/m], S [m^2/(1/m)].

    Parameters
    ----------
    band_m : (float, float)
        Wavelength band [m].
    dx : float
        Grid spacing [m]; must resolve the shortest wavelength (dx <= band_m[0] / 4).
    seed, realization : int
        Realization i draws from ``numpy.random.default_rng([seed, i])``: independent, reproducible.
    method : {"ifft", "harmonic"}
        Periodic IFFT (period = next power of two of the grid) or harmonic superposition with bins of
        width 1/period at their centres.
    ramp : float
        Ramp-in length at the start [m].
    amplitudes : {"deterministic", "random"}
        ``"deterministic"``: every bin has the amplitude sqrt(2 S df) and a uniform random phase, so the
        sample's mean square over one period equals the discrete target exactly. ``"random"``: the bin
        amplitudes are Rayleigh distributed with that mean square as well (a Gaussian process sample: the
        sample's RMS scatters like a measured track's).
    frame : (float, float), optional
        (x_ref, period) [m]: the sample is the periodic process of that period (a whole number of ``dx``, at least
        the grid's length) with its phase reference at x_ref, evaluated on [x0, x0 + length] (x0 - x_ref a whole
        number of ``dx``), so that a point of track gets the same value whatever stretch is sampled: a longer run-in
        or evaluation zone extends the track, it does not redraw it. None: x_ref = x0 and the period is the next
        power of two of the grid.

    References
    ----------
    Shinozuka, M., Jan, C.-M. (1972). Digital simulation of random processes and its applications. *J. Sound
    Vib.* 25(1), 111-128.
    Zhai, W. (2020). *Vehicle-Track Coupled Dynamics: Theory and Applications*. Springer, Singapore.
    DOI 10.1007/978-981-32-9283-3.
    """
    if dx > band_m[0] / 4:
        raise ValueError(f"dx = {dx} m does not resolve the {band_m[0]} m wavelength")
    n_grid = int(np.ceil(length / dx)) + 1
    n_fft = 1 << int(np.ceil(np.log2(n_grid)))
    x_ref, offset = x0, 0
    if frame is not None:
        x_ref, n_fft, offset = _frame_grid(frame, x0, dx, n_grid)
    period = n_fft * dx
    df = 1.0 / period
    rng = np.random.default_rng([seed, realization])
    f_lo, f_hi = 1.0 / band_m[1], 1.0 / band_m[0]
    x = x0 + dx * np.arange(n_grid)
    if amplitudes not in ("deterministic", "random"):
        raise ValueError(f"amplitudes must be 'deterministic' or 'random', got {amplitudes!r}")
    if method == "ifft":
        k = np.arange(n_fft // 2 + 1)
        f = k * df
        inband = (f >= f_lo) & (f <= f_hi) & (k > 0) & (k < n_fft // 2)
        amp = np.zeros(len(k))
        amp[inband] = np.sqrt(2 * psd(spectrum, f[inband]) * df)
        phase = rng.uniform(0, 2 * np.pi, len(k))
        if amplitudes == "random":
            amp = amp * _rayleigh_unit(rng, len(k))
        spec = 0.5 * n_fft * amp * np.exp(1j * phase)
        z = np.fft.irfft(spec, n=n_fft)[(offset + np.arange(n_grid)) % n_fft]
        disc = float(np.sqrt(np.sum(amp**2) / 2))
    else:
        n_bins = int(np.floor((f_hi - f_lo) / df))
        fk = f_lo + (np.arange(n_bins) + 0.5) * df
        amp = np.sqrt(2 * psd(spectrum, fk) * df)
        phase = rng.uniform(0, 2 * np.pi, n_bins)
        if amplitudes == "random":
            amp = amp * _rayleigh_unit(rng, n_bins)
        z = np.zeros(n_grid)
        for s in range(0, n_bins, 256):  # chunked outer product
            z += (
                amp[s : s + 256, None]
                * np.cos(2 * np.pi * fk[s : s + 256, None] * (x - x_ref)[None, :] + phase[s : s + 256, None])
            ).sum(axis=0)
        disc = float(np.sqrt(np.sum(amp**2) / 2))
    z = z * _ramp(x, x0, ramp)
    return ProfileSample(x0, dx, z, disc, target_rms(spectrum, band_m), (seed, realization))


def _frame_grid(frame: tuple[float, float], x0: float, dx: float, n_grid: int) -> tuple[float, int, int]:
    """(x_ref [m], points per period, index of x0 in the period) of a sampling frame (see :func:`generate_sample`)."""
    x_ref, period = frame
    n_period = int(round(period / dx))
    offset = int(round((x0 - x_ref) / dx))
    if abs(n_period * dx - period) > 1e-6 * dx or abs(offset * dx - (x0 - x_ref)) > 1e-6 * dx:
        raise ValueError(f"frame {frame} and x0 = {x0} m are not on the {dx} m grid")
    if n_period < n_grid:
        raise ValueError(f"frame period {period} m is shorter than the sampled {n_grid * dx} m")
    return x_ref, n_period, offset


def _rayleigh_unit(rng: np.random.Generator, n: int) -> np.ndarray:
    """Rayleigh factors with unit mean square [-]: sqrt(-ln U), U uniform on (0, 1]."""
    return np.sqrt(-np.log1p(-rng.uniform(0.0, 1.0, n)))


def band_rms_in_zone(sample: ProfileSample, band_m: tuple[float, float], zone: tuple[float, float]) -> float:
    """RMS of the sample's content in a wavelength band, over a stretch of track [m].

    The sample is band-passed with an ideal zero-phase filter (FFT of the whole sample, bins outside
    1/band_m[1] .. 1/band_m[0] removed) and its RMS taken over the grid points inside ``zone``.

    Parameters
    ----------
    band_m : (float, float)
        Wavelength band [m].
    zone : (float, float)
        Start and end of the stretch [m], in the sample's coordinate.
    """
    n = len(sample.z)
    f = np.fft.rfftfreq(n, sample.dx)
    spec = np.fft.rfft(sample.z)
    spec[(f < 1.0 / band_m[1]) | (f > 1.0 / band_m[0])] = 0.0
    zb = np.fft.irfft(spec, n=n)
    x = sample.x
    inside = (x >= zone[0]) & (x <= zone[1])
    if not inside.any():
        raise ValueError(f"zone {zone} lies outside the sample [{x[0]:g}, {x[-1]:g}] m")
    return float(np.sqrt(np.mean(zb[inside] ** 2)))


def rms_scatter(spectrum: SpectrumData, band_m: tuple[float, float], length: float) -> float:
    """Relative standard deviation of the RMS of a Gaussian sample over a length of track [-].

    For a stationary Gaussian process with autocovariance R(tau) = int S(f) cos(2 pi f tau) df (S one-sided over
    the band), the mean square over a length L has the exact variance (Bendat & Piersol, Random Data, 4th ed.,
    Wiley 2010, section 8.2: Var = (2 / L^2) int_0^L int_0^L R(s - s')^2 ds ds')

        Var(ms) = (4 / L) int_0^L (1 - tau / L) R(tau)^2 dtau,

    which tends to the long-record form (1 / L) int S^2 df once L exceeds the correlation length many times, and
    stays bounded (2 sigma^4) as L -> 0; the RMS has, to first order, half that relative scatter:
    std(rms) / rms = sqrt(Var(ms)) / (2 sigma^2), sigma^2 = int S df. Samples with deterministic bin amplitudes
    (random phases only) scatter less: for them this is an upper bound (docs/evaluation.md, "Irregularity RMS").

    Parameters
    ----------
    band_m : (float, float)
        Wavelength band [m].
    length : float
        Length of the stretch over which the RMS is taken [m].

    Notes
    -----
    Eq. (E3) of docs/theory.md, "Track irregularity".

    References
    ----------
    Bendat, J. S., Piersol, A. G. (2010). *Random Data: Analysis and Measurement Procedures*, 4th ed. Wiley,
    Hoboken, section 8.2.
    """
    f_lo, f_hi = 1.0 / band_m[1], 1.0 / band_m[0]
    df = 1.0 / (8.0 * length)  # resolves the phase 2 pi f tau over tau <= L in steps of pi / 4
    f = f_lo + df * (np.arange(int(np.ceil((f_hi - f_lo) / df)) + 1))
    f = f[f <= f_hi]
    s = psd(spectrum, f) * df
    var = float(np.sum(s))
    tau = np.linspace(0.0, length, 1025)
    r = np.cos(2 * np.pi * np.outer(tau, f)) @ s
    var_ms = 4.0 / length * float(np.trapezoid((1.0 - tau / length) * r**2, tau))
    return float(np.sqrt(var_ms) / (2 * var))


RMS_CONFIDENCE_Z = 1.96
"""Two-sided 95 % normal quantile of the RMS check's tolerance [-]."""


def rms_tolerance(spectrum: SpectrumData, band_m: tuple[float, float], length: float) -> float:
    """Relative tolerance of a sample's RMS over ``length`` [m] against the spectrum's [-]: the two-sided 95 %
    band :data:`RMS_CONFIDENCE_Z` times :func:`rms_scatter`; a sample outside it is not a plausible realization
    of the spectrum over that length and band."""
    return RMS_CONFIDENCE_Z * rms_scatter(spectrum, band_m, length)


MAX_PROFILE_CSV_BYTES = 16 * 1024**2
"""Largest accepted profile or defect CSV [B] (16 MiB, about 800 000 rows: 200 km at 0.25 m; read in about 2 s):
a simulated path is a few kilometres; a larger file is refused before it is parsed rather than read for minutes."""


def read_profile_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a measured profile CSV with header ``x_m,z_mm``; returns x [m] and z [m].

    A well-formed file is parsed by numpy in one pass; a file numpy refuses is read row by row to name the
    first bad line. The result is cached by path, size and modification time (pre-flight and the study read
    the same file several times).

    Raises
    ------
    InputError
        Naming the file and line for a missing header, a non-numeric or non-finite value, or x not
        strictly increasing; for a file above :data:`MAX_PROFILE_CSV_BYTES`.
    """
    path = Path(path)
    try:
        st = path.stat()
        key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    except OSError:
        key = None  # read_user_text names the problem
    if key is None:
        xs, zs = _parse_profile_csv(path)
    else:
        xs, zs = _cached_profile_csv(key)
    return xs.copy(), zs.copy()


@functools.lru_cache(maxsize=4)
def _cached_profile_csv(key: tuple) -> tuple[np.ndarray, np.ndarray]:
    return _parse_profile_csv(Path(key[0]))


def _parse_profile_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    text = read_user_text(path, "profile CSV", max_bytes=MAX_PROFILE_CSV_BYTES)
    header, _, body = text.partition("\n")
    cells = next(csv.reader([header.strip("\r")]), [])
    if [c.strip() for c in cells] != ["x_m", "z_mm"]:
        raise InputError(str(path), "line 1", f"header must be 'x_m,z_mm', got {','.join(cells)[:80]!r}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # an empty body warns; the row-by-row reader names it
            data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, dtype=float, comments=None)
    except (ValueError, UserWarning):
        data = None
    if data is not None and data.shape[1] == 2 and data.shape[0] >= 2:
        xs, zs = data[:, 0], data[:, 1]
        if np.all(np.isfinite(data)) and np.all(np.diff(xs) > 0):
            return np.ascontiguousarray(xs), from_mm(zs)
    return _parse_rows(path, text)


def _parse_rows(path: Path, text: str) -> tuple[np.ndarray, np.ndarray]:
    """Row-by-row reading that names the first bad line."""
    rows = list(csv.reader(text.splitlines()))
    xs, zs = [], []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 2:
            raise InputError(str(path), f"line {lineno}", f"expected 2 columns (x_m, z_mm), got {len(row)}")
        try:
            xv, zv = float(row[0]), float(row[1])
        except ValueError:
            raise InputError(str(path), f"line {lineno}", f"not a number: {','.join(row)[:80]!r}") from None
        if not (np.isfinite(xv) and np.isfinite(zv)):
            raise InputError(str(path), f"line {lineno}", f"value is not finite: {','.join(row)!r}")
        if xs and xv <= xs[-1]:
            raise InputError(str(path), f"line {lineno}", f"x_m = {xv} must be greater than the previous {xs[-1]}")
        xs.append(xv)
        zs.append(from_mm(zv))
    if len(xs) < 2:
        raise InputError(str(path), "", "needs at least two data rows")
    return np.array(xs), np.array(zs)


def welch_psd(sample: ProfileSample, segment_m: float = 512.0) -> tuple[np.ndarray, np.ndarray]:
    """Welch estimate of the one-sided PSD of a sample: f [1/m], S [m^2/(1/m)].

    Segments of ``segment_m`` [m] (at most the sample) overlapping by half, each less its mean and under a
    periodic Hann window; density scaling 1 / (fs sum w^2), the non-DC (and non-Nyquist) lines doubled, the
    segments averaged: ``scipy.signal.welch``'s defaults, in numpy (importing scipy.signal takes 0.7 s of CPU;
    ``tests/test_irregularity.py`` checks it against scipy to 1e-12)."""
    z = np.asarray(sample.z, dtype=float)
    fs = 1.0 / sample.dx
    nper = min(len(z), int(segment_m / sample.dx))
    step = nper - nper // 2
    n_seg = (len(z) - nper) // step + 1
    seg = z[np.arange(nper)[None, :] + step * np.arange(n_seg)[:, None]]
    seg = seg - seg.mean(axis=1, keepdims=True)
    w = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(nper) / nper)
    spec = np.abs(np.fft.rfft(seg * w, axis=1)) ** 2 / (fs * np.sum(w * w))
    spec[:, 1 : None if nper % 2 else -1] *= 2.0
    return np.fft.rfftfreq(nper, 1.0 / fs), spec.mean(axis=0)
