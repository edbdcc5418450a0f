"""Pier settlement -> static rail deformation (docs/theory.md, "Settlement to rail deformation").

Chen, Zhai, Cai et al., Safety threshold of high-speed railway pier settlement based on train-track-bridge
dynamic interaction, Sci China Tech Sci 58(2):202-210, 2015, DOI 10.1007/s11431-014-5692-2, section 3, corrected.

The rail (E_r I_r) is a simply supported beam of length l over the whole modelled domain, on linear
fasteners k_p at x_j. With the influence matrix A (deflection at x_i from a unit force at x_j) and the
girder displacement Z_b under each fastener, the fastener forces solve (I + k_p A) F = k_p Z_b and the rail
deformation is z_r(x) = sum_j A(x, x_j) F_j. Everything is linear in the settlement vector.

The printed eq. (1)/(2) of the paper has a sign typo (a minus before (2 l x_j - x_j^2) x_i) in the x_i >= x_j
branch; the form used here is the textbook one and satisfies Maxwell-Betti (A symmetric), which the tests check.
The paper's eq. (10) measures the second span from the wrong origin; the girder displacement here uses the local
coordinate of each girder (:func:`settlecheck.excitation.geometry.girder_displacement`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.model.geometry import LineGeometry, girder_displacement
from settlecheck.model.rail import element_stiffness


def influence(x: np.ndarray, xj: np.ndarray, length: float, ei: float) -> np.ndarray:
    """Deflection at ``x`` from unit forces at ``xj`` of a simply supported beam [m/N].

    The corrected eqs. (1)-(2) of Chen et al. 2015 (docs/theory.md, "Settlement to rail deformation").

    Parameters
    ----------
    x : ndarray, shape (m,)
        Observation points, 0 <= x <= length [m].
    xj : ndarray, shape (n,)
        Load points [m].
    length : float
        Beam length l [m].
    ei : float
        Bending stiffness E I [N m^2].

    Returns
    -------
    ndarray, shape (m, n)
        A(x_i, x_j) = b x (l^2 - b^2 - x^2) / (6 EI l) for x <= x_j, b = l - x_j, and the mirror image
        (a = x_j, x measured from the other end) for x >= x_j.
    """
    x = np.asarray(x, dtype=float)[:, None]
    xj = np.asarray(xj, dtype=float)[None, :]
    b = length - xj
    left = b * x * (length**2 - b**2 - x**2)
    xr = length - x  # mirror: a = xj loaded from the right end
    right = xj * xr * (length**2 - xj**2 - xr**2)
    return np.where(x <= xj, left, right) / (6.0 * ei * length)


@dataclass(frozen=True)
class RailDomain:
    """The modelled rail: a simply supported beam over [x_left, x_right] with fasteners at x_fasteners.

    Fasteners sit at (j - 0.5) l_f from the left rail end, as in the paper.
    """

    x_left: float
    x_right: float
    x_fasteners: np.ndarray

    @property
    def length(self) -> float:
        """Rail length l [m]."""
        return self.x_right - self.x_left


def rail_domain(geom: LineGeometry, spacing: float, extension: float) -> RailDomain:
    """Rail domain covering the line plus ``extension`` [m] of rigid ground at each end."""
    n = int(np.ceil((geom.end + 2 * extension) / spacing - 1e-9))
    x_left = -extension
    xf = x_left + (np.arange(n) + 0.5) * spacing
    return RailDomain(x_left, x_left + n * spacing, xf)


def fastener_forces(dom: RailDomain, z_b: np.ndarray, k_p, ei: float) -> np.ndarray:
    """Fastener forces F = k_p (Z_b - Z_r) from (I + K A) F = K Z_b [N].

    ``k_p`` [N/m] is one stiffness for every rail seat or an array with one per rail seat (the static series
    stiffness of each support stack, :func:`series_stiffness`). With K = diag(k_p) the system is solved in the
    symmetric form (K^-1 + A) F = Z_b (Cholesky: A is SPD); for one stiffness both forms are the same system.
    The system is ill-conditioned (condition number about 1e8 on the samples), so its solver is kept: another
    algorithm moves the results by about 1e-9 relative.
    """
    import scipy.linalg  # here, not at the top: a run without settlement needs no scipy (docs/performance.md)

    xs = dom.x_fasteners - dom.x_left
    a = influence(xs, xs, dom.length, ei)
    if np.ndim(k_p) == 0:
        lhs = np.eye(len(xs)) + k_p * a
        return scipy.linalg.solve(lhs, k_p * np.asarray(z_b), assume_a="pos")
    k = np.asarray(k_p, dtype=float)
    if k.shape != xs.shape:
        raise ValueError(f"k_p has shape {k.shape}, the rail domain has {len(xs)} rail seats")
    lhs = a + np.diag(1.0 / k)
    return scipy.linalg.solve(lhs, np.asarray(z_b, dtype=float), assume_a="pos")


def series_stiffness(k_layers: np.ndarray) -> np.ndarray:
    """Static stiffness of support stacks, springs in series: 1/k = sum_i 1/k_i [N/m].

    Parameters
    ----------
    k_layers : ndarray, shape (n, L)
        Layer stiffnesses per rail seat from the rail down [N/m]; ``inf`` marks a rigid (or absent) layer.

    Returns
    -------
    ndarray, shape (n,)
        Series stiffness per rail seat [N/m].
    """
    k = np.atleast_2d(np.asarray(k_layers, dtype=float))
    flex = np.sum(1.0 / k, axis=1)
    if np.any(flex <= 0):
        raise ValueError("a support stack with every layer rigid has no finite stiffness")
    return 1.0 / flex


def rail_deformation_closed_form(
    dom: RailDomain, geom: LineGeometry, settlements: np.ndarray, k_p, ei: float, x: np.ndarray
) -> np.ndarray:
    """Static rail deformation z_r(x) [m] under support ``settlements`` [m] (closed form, eq. 14).

    ``k_p`` [N/m]: one fastener stiffness, or one static series stiffness per rail seat of ``dom`` (layered
    support stacks, :func:`series_stiffness`): in the static state the lumped masses carry no inertia, so a stack
    acts on the rail as its springs in series.
    """
    z_b = girder_displacement(geom, settlements, dom.x_fasteners)
    forces = fastener_forces(dom, z_b, k_p, ei)
    x = np.asarray(x, dtype=float)
    inside = (x >= dom.x_left) & (x <= dom.x_right)
    out = np.zeros_like(x)
    xs = dom.x_fasteners - dom.x_left
    xi = x[inside] - dom.x_left
    # chunked to bound memory for long query grids
    res = np.empty_like(xi)
    for s in range(0, len(xi), 4096):
        res[s : s + 4096] = influence(xi[s : s + 4096], xs, dom.length, ei) @ forces
    out[inside] = res
    return out


def rail_deformation_fe(
    dom: RailDomain, geom: LineGeometry, settlements: np.ndarray, k_p: float, ei: float, elements_per_bay: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """Independent FE solution: Hermite beam elements on discrete springs, banded solve.

    The beam is pinned (w = 0) at both rail ends; springs k_p connect the fastener nodes to the girder
    displacement. Returns node positions [m] and deflections [m].
    """
    spacing = dom.x_fasteners[1] - dom.x_fasteners[0]
    le = spacing / (2 * elements_per_bay)  # half-bay elements at both rail ends, so nodes hit fasteners
    n_el = int(round(dom.length / le))
    x_nodes = dom.x_left + le * np.arange(n_el + 1)
    n_dof = 2 * (n_el + 1)
    ke = element_stiffness(ei, le)
    ab = np.zeros((4, n_dof))  # upper banded storage, half-bandwidth 3
    for e in range(n_el):
        d0 = 2 * e
        for i in range(4):
            for j in range(i, 4):
                ab[3 - (j - i), d0 + j] += ke[i, j]
    rhs = np.zeros(n_dof)
    fast_nodes = np.rint((dom.x_fasteners - dom.x_left) / le).astype(int)
    ab[3, 2 * fast_nodes] += k_p
    rhs[2 * fast_nodes] = k_p * girder_displacement(geom, settlements, dom.x_fasteners)
    # pinned ends: w = 0 at both end nodes (large diagonal would spoil conditioning; eliminate instead)
    for node in (0, n_el):
        dof = 2 * node
        for d in range(1, 4):
            if dof - d >= 0:
                ab[3 - d, dof] = 0.0
            if dof + d < n_dof:
                ab[3 - d, dof + d] = 0.0
        ab[3, dof] = 1.0
        rhs[dof] = 0.0
    import scipy.linalg  # the verification's FE solution only: a run needs no scipy

    u = scipy.linalg.solveh_banded(ab, rhs)
    return x_nodes, u[0::2]


def deformation_length(x: np.ndarray, z: np.ndarray, threshold: float) -> float:
    """Length of the deformation area: extent of x where |z| >= threshold [m] (0 if nowhere)."""
    hit = np.nonzero(np.abs(z) >= threshold)[0]
    if len(hit) == 0:
        return 0.0
    return float(x[hit[-1]] - x[hit[0]])


def rail_deformation_fe_layered(
    dom: RailDomain,
    geom: LineGeometry,
    settlements: np.ndarray,
    k_layers: np.ndarray,
    ei: float,
    elements_per_bay: int = 2,
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Independent FE solution with the support stacks modelled layer by layer.

    Hermite beam elements for the rail, pinned (w = 0) at both rail ends; at every rail seat a chain of springs
    k_1 .. k_L from the rail node through intermediate nodes (the lumped masses of the stack, no inertia in the
    static state) to the girder displacement under the seat (0 off the bridge). A rigid layer (``inf``) ties its
    two nodes together (the layer is dropped from the chain). Sparse direct solve.

    Parameters
    ----------
    dom : RailDomain
        Rail domain; rail seats at ``dom.x_fasteners`` [m].
    settlements : ndarray
        Support settlements [m].
    k_layers : ndarray, shape (n_seats, L)
        Layer stiffnesses per rail seat from the rail down [N/m], ``inf`` for rigid or absent layers.
    ei : float
        Rail bending stiffness [N m^2].

    Returns
    -------
    x_nodes : ndarray
        Rail node positions [m].
    w : ndarray
        Rail deflections at the nodes [m].
    w_layers : list of ndarray
        Per rail seat, the displacements of the intermediate nodes from the rail down [m] (rigid layers
        collapsed: only the nodes between finite layers).
    """
    import scipy.sparse
    import scipy.sparse.linalg

    k_layers = np.atleast_2d(np.asarray(k_layers, dtype=float))
    n_seat = len(dom.x_fasteners)
    if k_layers.shape[0] != n_seat:
        raise ValueError(f"k_layers has {k_layers.shape[0]} rows, the rail domain has {n_seat} rail seats")
    spacing = dom.x_fasteners[1] - dom.x_fasteners[0]
    le = spacing / (2 * elements_per_bay)
    n_el = int(round(dom.length / le))
    x_nodes = dom.x_left + le * np.arange(n_el + 1)
    n_rail = 2 * (n_el + 1)
    ke = element_stiffness(ei, le)
    rows, cols, vals = [], [], []
    for e in range(n_el):
        d = 2 * e + np.arange(4)
        rows.append(np.repeat(d, 4))
        cols.append(np.tile(d, 4))
        vals.append(ke.ravel())
    seat_nodes = np.rint((dom.x_fasteners - dom.x_left) / le).astype(int)
    z_b = girder_displacement(geom, settlements, dom.x_fasteners)
    rhs_extra: dict[int, float] = {}
    chains = []
    n_dof = n_rail
    for j in range(n_seat):
        ks = [k for k in k_layers[j] if np.isfinite(k)]
        if not ks:
            raise ValueError(f"rail seat {j}: every layer is rigid")
        # nodes of the chain: rail dof, then one node per finite layer boundary, the last spring to the foundation
        nodes = [2 * seat_nodes[j]] + list(range(n_dof, n_dof + len(ks) - 1))
        n_dof += len(ks) - 1
        chains.append(nodes[1:])
        for i, k in enumerate(ks):
            top = nodes[i]
            if i < len(ks) - 1:
                bot = nodes[i + 1]
                rows.append(np.array([top, top, bot, bot]))
                cols.append(np.array([top, bot, top, bot]))
                vals.append(np.array([k, -k, -k, k]))
            else:  # lowest spring on the girder (z_b) or the ground (0)
                rows.append(np.array([top]))
                cols.append(np.array([top]))
                vals.append(np.array([k]))
                rhs_extra[top] = rhs_extra.get(top, 0.0) + k * z_b[j]
    mat = scipy.sparse.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_dof, n_dof)
    ).tocsr()
    rhs = np.zeros(n_dof)
    for dof, v in rhs_extra.items():
        rhs[dof] += v
    # pinned rail ends: eliminate w at both end nodes
    keep = np.ones(n_dof, dtype=bool)
    keep[[0, 2 * n_el]] = False
    u = np.zeros(n_dof)
    u[keep] = scipy.sparse.linalg.spsolve(mat[keep][:, keep].tocsc(), rhs[keep])
    return x_nodes, u[0:n_rail:2], [u[np.array(c, dtype=int)] for c in chains]


def seat_domain(x_seats: np.ndarray) -> RailDomain:
    """Rail domain whose rail seats are ``x_seats`` (equally spaced) [m]: the rail ends half a spacing beyond the
    first and the last seat."""
    x_seats = np.asarray(x_seats, dtype=float)
    half = 0.5 * (x_seats[1] - x_seats[0])
    return RailDomain(float(x_seats[0] - half), float(x_seats[-1] + half), x_seats)


def rail_on_base(dom: RailDomain, z_b: np.ndarray, end_values: tuple[float, float], k_p, ei: float, x: np.ndarray):
    """Static rail deformation [m] over support bases displaced by ``z_b`` [m] (one per rail seat of ``dom``).

    The rail is pinned at its ends at ``end_values`` [m] (the bed displacement there: a settled embankment that
    reaches the rail end carries the rail with it). A straight line between the end values bends nothing, so the
    rail is that line plus the closed form of a rail pinned at zero over the bases less the line:
    (K^-1 + A) F = Z_b - z_line (docs/embankment.md). Points of ``x`` outside the domain get the nearer end value.

    Parameters
    ----------
    dom : RailDomain
    z_b : ndarray, shape (n_seats,)
        Base displacement under every rail seat [m], positive down.
    end_values : (float, float)
        Rail displacement at ``dom.x_left`` and ``dom.x_right`` [m].
    k_p : float or ndarray
        Static support stiffness, one or per rail seat [N/m].
    ei : float
        Rail bending stiffness [N m^2].
    x : ndarray
        Output points [m].
    """

    def line_of(xx):  # the rigid-body line between the end values
        return np.interp(xx, [dom.x_left, dom.x_right], end_values)

    forces = fastener_forces(dom, np.asarray(z_b, dtype=float) - line_of(dom.x_fasteners), k_p, ei)
    x = np.asarray(x, dtype=float)
    out = line_of(x)
    inside = (x >= dom.x_left) & (x <= dom.x_right)
    xs = dom.x_fasteners - dom.x_left
    xi = x[inside] - dom.x_left
    res = np.empty_like(xi)
    for s in range(0, len(xi), 4096):
        res[s : s + 4096] = influence(xi[s : s + 4096], xs, dom.length, ei) @ forces
    out[inside] += res
    return out
