"""Track irregularity: seeded samples, ramp, measured profiles and defects (docs/theory.md, "Track irregularity").

The RMS and PSD checks against the published spectra are in tests/validation/test_spectra_rms.py."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from settlecheck.config import library
from settlecheck.errors import InputError
from settlecheck.excitation import defects
from settlecheck.excitation import irregularity as irr


def test_seeds_reproducible_and_realizations_independent():
    s = library.load("spectra", "tbt3352_vertical")
    a = irr.generate_sample(s, (2, 120), -100, 500, 0.05, 5, 0)
    b = irr.generate_sample(s, (2, 120), -100, 500, 0.05, 5, 0)
    c = irr.generate_sample(s, (2, 120), -100, 500, 0.05, 5, 1)
    assert np.array_equal(a.z, b.z)
    assert np.corrcoef(a.z, c.z)[0, 1] < 0.5
    assert a.seed == (5, 0)


def test_ramp_in_starts_at_zero():
    s = library.load("spectra", "tbt3352_vertical")
    a = irr.generate_sample(s, (2, 120), 0, 500, 0.05, 5, 0, ramp=50.0)
    assert a.z[0] == 0.0 and abs(a.z[100]) < abs(a.z).max()


def test_cosine_dip_definition():
    x = np.linspace(0, 20, 2001)
    z = defects.cosine_dip(x, 0.004, 10.0, 10.0)
    assert z.max() == pytest.approx(0.004) and x[np.argmax(z)] == pytest.approx(10.0)
    assert z[x < 5].max() == 0 and z[x > 15].max() == 0
    assert np.interp(7.5, x, z) == pytest.approx(0.002)


def test_step_ramp_definition():
    x = np.linspace(0, 10, 101)
    z = defects.step(x, 0.002, 4.0, 2.0)
    assert np.interp(5.0, x, z) == pytest.approx(0.001) and z[-1] == pytest.approx(0.002) and z[0] == 0


def test_csv_profile_reproduces_definition(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("x_m,z_mm\n0,0\n10,2.0\n20,0\n")
    x, z = irr.read_profile_csv(f)
    assert z[1] == pytest.approx(0.002)
    assert defects.csv_defect(np.array([5.0, 30.0]), f) == pytest.approx([0.001, 0.0])


@pytest.mark.parametrize(
    "text,line",
    [
        ("x,z\n0,0\n", "line 1"),
        ("x_m,z_mm\n0,0\n1,abc\n", "line 3"),
        ("x_m,z_mm\n0,0\n2,1\n1,1\n", "line 4"),
        ("x_m,z_mm\n0,0,1\n", "line 2"),
        ("x_m,z_mm\n0,0\n1,nan\n", "line 3"),
    ],
)
def test_malformed_csv_names_file_and_line(tmp_path, text, line):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(InputError) as e:
        irr.read_profile_csv(f)
    assert e.value.key == line and str(f) in str(e.value)


def test_malformed_csv_gives_exit_2_through_cli(tmp_path, quick):
    from settlecheck.cli import main

    (tmp_path / "bad.csv").write_text("x_m,z_mm\n0,0\n1,oops\n")
    text = quick.read_text().replace('spectrum = "tbt3352_vertical"', 'spectrum = "none"\nprofile_csv = "bad.csv"')
    (tmp_path / "p.toml").write_text(text)
    r = CliRunner().invoke(main, ["excitation", str(tmp_path / "p.toml"), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2 and "bad.csv" in r.output and "line 3" in r.output


def test_random_amplitudes_keep_the_mean_square_and_scatter_as_predicted():
    """Mean square of Gaussian samples over 1500 m: mean = target, std = (1/L) int S^2 df (Bendat & Piersol)."""
    from settlecheck.excitation.irregularity import band_rms_in_zone, generate_sample, rms_scatter, target_rms

    sp = library.load("spectra", "tbt3352_vertical")
    band, length = (2.0, 120.0), 1500.0
    ms = np.array(
        [
            band_rms_in_zone(
                generate_sample(sp, band, 0.0, length + 400, 0.5, 7, i, amplitudes="random", ramp=0),
                band,
                (200.0, 200.0 + length),
            )
            ** 2
            for i in range(300)
        ]
    )
    target = target_rms(sp, band) ** 2
    assert ms.mean() == pytest.approx(target, rel=0.06)  # 300 samples: std of the mean ~1.3 %
    assert ms.std() / ms.mean() == pytest.approx(2 * rms_scatter(sp, band, length), rel=0.15)


def test_rms_scatter_over_a_short_zone_is_the_exact_finite_length_one():
    """Over 160 m (about one 120 m wavelength) the long-record form (1/L) int S^2 df overstates the scatter of the
    RMS by half; the exact finite-length variance (4/L) int (1 - tau/L) R^2 dtau matches Gaussian samples."""
    from settlecheck.excitation.irregularity import band_rms_in_zone, generate_sample, rms_scatter, target_rms

    sp = library.load("spectra", "tbt3352_vertical")
    band, length = (2.0, 120.0), 160.0
    ms = np.array(
        [
            band_rms_in_zone(
                generate_sample(sp, band, 0.0, length + 400, 0.5, 11, i, amplitudes="random", ramp=0),
                band,
                (200.0, 200.0 + length),
            )
            ** 2
            for i in range(200)
        ]
    )
    predicted = rms_scatter(sp, band, length)
    # the formula's claim is the variance of the mean square (exact); the RMS's half of it is first order
    assert ms.std() / target_rms(sp, band) ** 2 == pytest.approx(2 * predicted, rel=0.2)
    f = np.geomspace(1 / 120, 0.5, 4001)
    first_order = np.sqrt(np.trapezoid(irr.psd(sp, f) ** 2, f) / length) / (2 * np.trapezoid(irr.psd(sp, f), f))
    assert first_order > 1.25 * predicted


def test_rms_check_fails_a_sample_at_0_7_of_its_target_where_the_length_can_tell():
    """The tolerance follows from the length and band (two-sided 95 %): over 1000 m of TB/T 3352 (2-120 m) it is
    0.25, so a sample at 0.7 of the target RMS fails and one at 0.85 passes; over 160 m it is 0.5."""
    from settlecheck.excitation.irregularity import rms_tolerance, target_rms
    from settlecheck.results import IrregularityCheck

    sp = library.load("spectra", "tbt3352_vertical")
    band = (2.0, 120.0)
    target = target_rms(sp, band)
    tol = rms_tolerance(sp, band, 1000.0)
    assert 0.2 < tol < 0.3
    assert not IrregularityCheck("l", 0, 0.7 * target, target, 1000.0, tol).within
    assert IrregularityCheck("l", 0, 0.85 * target, target, 1000.0, tol).within
    assert rms_tolerance(sp, band, 160.0) > 0.3  # one realization over one long wavelength cannot tell 0.7 from 1


def test_deterministic_amplitudes_scatter_less_than_random_ones():
    from settlecheck.excitation.irregularity import band_rms_in_zone, generate_sample

    sp = library.load("spectra", "tbt3352_vertical")
    band = (2.0, 120.0)

    def spread(kind):
        r = [
            band_rms_in_zone(
                generate_sample(sp, band, 0.0, 900.0, 0.5, 3, i, amplitudes=kind, ramp=0), band, (300.0, 600.0)
            )
            for i in range(120)
        ]
        return np.std(r) / np.mean(r)

    assert spread("deterministic") < spread("random")
    with pytest.raises(ValueError, match="amplitudes"):
        generate_sample(sp, band, 0.0, 100.0, 0.5, 3, 0, amplitudes="gaussian")


def test_target_rms_quadrature_matches_adaptive_quadrature_on_every_shipped_spectrum():
    """Gauss-Legendre on geometric panels (numpy only, for start-up) against scipy's adaptive quad."""
    import pathlib

    import numpy as np
    import scipy.integrate

    from settlecheck.config import library
    from settlecheck.excitation import irregularity as irr

    folder = pathlib.Path(irr.__file__).parents[1] / "data" / "spectra"
    for path in sorted(folder.glob("*.toml")):
        sp = library.load("spectra", path.stem)
        for band in ((2.0, 120.0), (1.0, 50.0), (0.5, 300.0)):
            lo, hi = 1 / band[1], 1 / band[0]
            edges = [lo, *[b for b in sp.breaks if lo < b < hi], hi]
            ref = np.sqrt(
                sum(
                    scipy.integrate.quad(
                        lambda f, sp=sp: float(irr.psd(sp, np.array([f]))[0]), a, b, limit=200, epsabs=0.0, epsrel=1e-13
                    )[0]
                    for a, b in zip(edges[:-1], edges[1:])
                )
            )
            assert irr.target_rms(sp, band) == pytest.approx(ref, rel=1e-12), (path.stem, band)


@pytest.mark.parametrize("n,dx", [(5000, 0.25), (4097, 0.25), (3001, 0.5), (700, 1.0), (333, 2.0)])
def test_welch_psd_is_scipys_welch(n, dx):
    """The numpy Welch estimate (no scipy.signal import at start-up) against scipy.signal.welch's defaults:
    even and odd segments, several segments and a sample shorter than one segment."""
    import scipy.signal

    from settlecheck.excitation.irregularity import ProfileSample, welch_psd

    z = 1e-3 * np.cumsum(np.random.default_rng(n).standard_normal(n)) * np.sqrt(dx)
    sample = ProfileSample(0.0, dx, z, float("nan"), float("nan"), (0,))
    f, s = welch_psd(sample)
    f_ref, s_ref = scipy.signal.welch(z, fs=1.0 / dx, nperseg=min(n, int(512.0 / dx)), detrend="constant")
    np.testing.assert_allclose(f, f_ref, rtol=1e-14, atol=0)
    np.testing.assert_allclose(s, s_ref, rtol=0, atol=1e-12 * s_ref.max())
    assert np.all(np.abs(s - s_ref) <= 1e-12 * s_ref)  # relative on every line
