"""Rail on discrete fasteners as Hermite (Euler-Bernoulli) beam elements in banded storage.

The moving window is a uniform rail of ``n_bays`` fastener bays with ``elements_per_bay`` elements per
bay; fasteners sit on the bay nodes, both window ends are free and rest on a fastener. Because the
window is uniform, the matrices do not change when it shifts: the effective Newmark matrix is factorised
once. Banded storage: ``band[d, i] = A[i, i + d]`` for d = 0..3 (symmetric, half-bandwidth 3).

The rail equation is Eq. (R1) of docs/theory.md, "Rail and fasteners"; lengths [m], EI [N m^2], masses per
length [kg/m], fastener stiffness [N/m] and damping [N s/m].

References
----------
Zhai, W. (2020). *Vehicle-Track Coupled Dynamics: Theory and Applications*. Springer, Singapore.
DOI 10.1007/978-981-32-9283-3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

HALF_BANDWIDTH = 3


def element_stiffness(ei: float, le: float) -> np.ndarray:
    """Hermite beam element stiffness [N/m, N, N m] for DOFs (w1, theta1, w2, theta2)."""
    return (
        ei
        / le**3
        * np.array(
            [
                [12, 6 * le, -12, 6 * le],
                [6 * le, 4 * le**2, -6 * le, 2 * le**2],
                [-12, -6 * le, 12, -6 * le],
                [6 * le, 2 * le**2, -6 * le, 4 * le**2],
            ]
        )
    )


def element_mass(m: float, le: float) -> np.ndarray:
    """Consistent Hermite beam element mass [kg, kg m, kg m^2]."""
    return (
        m
        * le
        / 420
        * np.array(
            [
                [156, 22 * le, 54, -13 * le],
                [22 * le, 4 * le**2, 13 * le, -3 * le**2],
                [54, 13 * le, 156, -22 * le],
                [-13 * le, -3 * le**2, -22 * le, 4 * le**2],
            ]
        )
    )


def assemble_banded(element: np.ndarray, n_el: int) -> np.ndarray:
    """Banded upper storage of n_el identical elements in a row (vectorised)."""
    n_dof = 2 * (n_el + 1)
    band = np.zeros((HALF_BANDWIDTH + 1, n_dof))
    starts = 2 * np.arange(n_el)
    for i in range(4):
        for j in range(i, 4):
            np.add.at(band[j - i], starts + i, element[i, j])
    return band


@dataclass(frozen=True)
class RailWindow:
    """Banded matrices of the rail window (one rail).

    Attributes
    ----------
    stiffness, mass : ndarray, shape (4, n_dof)
        Banded K (bending + fastener springs) and consistent M.
    damping_diag : ndarray, shape (n_dof,)
        Fastener dampers on the fastener w DOFs [N s/m].
    element_length : float
        l_e [m].
    elements_per_bay, n_bays : int
    spacing : float
        Fastener spacing l_f [m].
    """

    stiffness: np.ndarray
    mass: np.ndarray
    damping_diag: np.ndarray
    element_length: float
    elements_per_bay: int
    n_bays: int
    spacing: float
    fastener_stiffness: float
    fastener_damping: float

    @property
    def n_dof(self) -> int:
        """Number of rail DOFs [-]."""
        return self.stiffness.shape[1]

    @property
    def fastener_dofs(self) -> np.ndarray:
        """w DOF of every window fastener (n_bays + 1 of them)."""
        return 2 * self.elements_per_bay * np.arange(self.n_bays + 1)


def rail_window(
    ei: float, mass_per_length: float, k_p: float, c_p: float, spacing: float, elements_per_bay: int, n_bays: int
) -> RailWindow:
    """Assemble the rail window matrices."""
    le = spacing / elements_per_bay
    n_el = n_bays * elements_per_bay
    k = assemble_banded(element_stiffness(ei, le), n_el)
    m = assemble_banded(element_mass(mass_per_length, le), n_el)
    fd = 2 * elements_per_bay * np.arange(n_bays + 1)
    k[0, fd] += k_p
    c = np.zeros(k.shape[1])
    c[fd] = c_p
    return RailWindow(k, m, c, le, elements_per_bay, n_bays, spacing, k_p, c_p)


def to_scipy_upper(band: np.ndarray) -> np.ndarray:
    """Convert ``band[d, i] = A[i, i+d]`` to scipy's upper form ``ab[u + i - j, j] = A[i, j]``."""
    u = band.shape[0] - 1
    ab = np.zeros_like(band)
    for d in range(u + 1):
        ab[u - d, d:] = band[d, : band.shape[1] - d]
    return ab


def banded_cholesky(band: np.ndarray) -> list[list[float]]:
    """Cholesky factor A = U^T U of a symmetric positive definite banded matrix of half-bandwidth 3,
    ``band[d, i] = A[i, i + d]`` (the rail window's storage).

    Returns ``u[d][i] = U[i, i + d]`` (lists: the factor is a few thousand scalar updates, which plain Python
    floats do faster than numpy element access), padded with three zero columns. The order of operations is
    that of LAPACK's unblocked band factor (``dpbtf2``: a reciprocal pivot, then the rank-one update of the
    trailing band). Raises ``numpy.linalg.LinAlgError`` naming the row where the matrix is not positive
    definite."""
    if band.shape[0] != HALF_BANDWIDTH + 1:
        raise ValueError(f"banded_cholesky: half-bandwidth {band.shape[0] - 1}, expected {HALF_BANDWIDTH}")
    n = band.shape[1]
    a0, a1, a2, a3 = ([*row[: n - d].tolist(), *([0.0] * (d + 3))] for d, row in enumerate(band))
    for j in range(n):
        ajj = a0[j]
        if not ajj > 0.0:  # also NaN
            raise np.linalg.LinAlgError(f"banded matrix not positive definite at row {j} (pivot {ajj!r})")
        ajj = math.sqrt(ajj)
        a0[j] = ajj
        inv = 1.0 / ajj
        a1[j] = x1 = a1[j] * inv  # zero beyond the matrix: the updates below then change nothing there
        a2[j] = x2 = a2[j] * inv
        a3[j] = x3 = a3[j] * inv
        a0[j + 1] -= x1 * x1
        a1[j + 1] -= x1 * x2
        a2[j + 1] -= x1 * x3
        a0[j + 2] -= x2 * x2
        a1[j + 2] -= x2 * x3
        a0[j + 3] -= x3 * x3
    return [a0, a1, a2, a3]


def banded_cholesky_solve(u: list[list[float]], rhs: np.ndarray) -> np.ndarray:
    """Solve U^T U x = rhs with the factor of :func:`banded_cholesky`; ``rhs`` (n,) or (n, m), units of the
    system (x has the units of rhs divided by those of A)."""
    rhs = np.asarray(rhs, dtype=float)
    n = rhs.shape[0]
    d, u1, u2, u3 = (row[:n] for row in u)
    pad = [0.0, 0.0, 0.0]
    f1, f2, f3 = pad[:1] + u1[: n - 1], pad[:2] + u2[: n - 2], pad + u3[: n - 3]  # U[i-p, i] on row i
    cols = []
    for f in rhs.reshape(n, -1).T.tolist():
        y, y1, y2, y3 = [], 0.0, 0.0, 0.0
        for fi, di, c1, c2, c3 in zip(f, d, f1, f2, f3):  # U^T y = f
            y3, y2, y1 = y2, y1, (fi - c1 * y1 - c2 * y2 - c3 * y3) / di
            y.append(y1)
        x, x1, x2, x3 = [], 0.0, 0.0, 0.0
        for yi, di, c1, c2, c3 in zip(reversed(y), reversed(d), reversed(u1), reversed(u2), reversed(u3)):  # U x = y
            x3, x2, x1 = x2, x1, (yi - c1 * x1 - c2 * x2 - c3 * x3) / di
            x.append(x1)
        cols.append(x[::-1])
    return np.array(cols).T.reshape(rhs.shape)


def solve_banded_spd(band: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve A x = rhs for a symmetric positive definite banded A (``band[d, i] = A[i, i + d]``) by
    :func:`banded_cholesky`; numpy only, so a run needs no scipy (start-up, docs/performance.md)."""
    return banded_cholesky_solve(banded_cholesky(band), rhs)


def hermite(xi: float, le: float) -> np.ndarray:
    """Hermite shape functions at local coordinate xi in [0, 1] (w1, theta1, w2, theta2)."""
    return np.array(
        [1 - 3 * xi**2 + 2 * xi**3, le * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, le * (-(xi**2) + xi**3)]
    )
