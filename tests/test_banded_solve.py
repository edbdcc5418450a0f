"""The numpy banded Cholesky solve of the rail window (model.rail.solve_banded_spd) against LAPACK's."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from settlecheck.model import rail as railmod


def _random_spd_band(rng, n: int) -> np.ndarray:
    band = np.zeros((4, n))
    band[1:] = rng.standard_normal((3, n))
    band[0] = 8.0 + rng.random(n)  # diagonally dominant: SPD
    for d in range(1, 4):
        band[d, n - d :] = 0.0  # outside the matrix
    return band


@pytest.mark.parametrize("n", [1, 4, 9, 300])
def test_random_banded_spd_systems_match_lapack(n):
    rng = np.random.default_rng(n)
    band = _random_spd_band(rng, n)
    rhs = rng.standard_normal((n, 5))
    got = railmod.solve_banded_spd(band, rhs)
    want = scipy.linalg.solveh_banded(railmod.to_scipy_upper(band), rhs)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * np.abs(want).max())
    np.testing.assert_allclose(railmod.solve_banded_spd(band, rhs[:, 2]), got[:, 2], rtol=0, atol=0)


def test_rail_window_effective_matrix_matches_lapack():
    win = railmod.rail_window(6.4e6, 60.64, 6e7, 5e4, 0.6, 2, 40)
    eff = win.stiffness + win.mass / (0.25 * 2.5e-4**2)
    rhs = np.zeros((win.n_dof, 3))
    rhs[[10, 41, 90], [0, 1, 2]] = 1.0
    got = railmod.solve_banded_spd(eff, rhs)
    want = scipy.linalg.solveh_banded(railmod.to_scipy_upper(eff), rhs)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * np.abs(want).max())


def test_not_positive_definite_names_the_row():
    band = _random_spd_band(np.random.default_rng(0), 12)
    band[0, 7] = -1.0
    with pytest.raises(np.linalg.LinAlgError, match="row 7"):
        railmod.solve_banded_spd(band, np.ones(12))
