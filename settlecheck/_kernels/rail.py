"""Rail stages of the kernels: the banded Newmark factor, the rail step without wheel loads, the Newmark update,
the moving window and the shape functions under the wheels (docs/theory.md, 'Rail and fasteners', 'Moving
window', 'Time integration').

The rail window is a Hermite-beam FE model on discrete fasteners, Eq. (R1); one Newmark step, Eqs. (T1)-(T3),
solves K_eff x = f + M (a0 u + a2 ud + a3 udd) + C (c1 u + c2 ud + c3 udd) with the constant effective matrix
K_eff = K + a0 M + a1 C, factorised once (banded LDL^T, reciprocal pivots). Flat per-run arrays hold the lane
index innermost (``a[i * L + l]``, ``L = len(lanes)`` a compile-time constant); lanes never mix.

References
----------
Newmark, N. M. (1959). A method of computation for structural dynamics. *J. Eng. Mech. Div. ASCE* 85(EM3),
67-94. DOI 10.1061/JMCEA3.0000098.
"""

from __future__ import annotations

import math

import numpy as np

from settlecheck._kernels import jit_noalias
from settlecheck.model.kernel_records import NewmarkCoefficients, TwistedFactor

U = np.uint64
"""Flat indices into lane arrays are cast to unsigned: they are never negative, and numba then drops the
negative-index wraparound that would hide the consecutive lane addresses from the vectoriser."""
_U = U
RAILS = (0, 0)
"""Lane tuple of the two-rail stages of one spatial run: two lanes, the left (0) and the right (1) rail (``L``
spatial runs have ``2 L`` rail lanes, lane ``2 l + s`` = rail s of run l)."""


@jit_noalias
def banded_ldl_factor(band, lower, dinv):
    """LDL^T of a banded SPD matrix (upper storage band[d, i] = A[i, i+d]) into lower, dinv."""
    n = band.shape[1]
    b = band.shape[0] - 1
    d = np.empty(n)
    for i in range(n):
        for k in range(max(0, i - b), i):
            s = band[i - k, k]
            for m in range(max(0, i - b), k):
                s -= lower[i - m, i] * d[m] * lower[k - m, k]
            lower[i - k, i] = s / d[k]
        s = band[0, i]
        for m in range(max(0, i - b), i):
            s -= lower[i - m, i] * lower[i - m, i] * d[m]
        if not s > 0.0:
            return 1
        d[i] = s
        dinv[i] = 1.0 / s
    return 0


def twisted_factor(band: np.ndarray, lower: np.ndarray, dinv: np.ndarray):
    """The twisted factor of :func:`rail_free_step_twisted` for the banded SPD matrix ``band`` (upper storage,
    half-bandwidth 3) whose top-down factor is (``lower``, ``dinv``): (split, lower_r, dinv_r, sigma_inv).

    lower_r, dinv_r factor the reversed matrix (rows n - 1 - i), whose leading rows are the bottom block's
    factor; sigma_inv [m/N] is the inverse of the middle block's Schur complement
    Sigma = A_SS - L_ST D_T L_ST^T - U_SB D_B U_SB^T. Returns None for a matrix too short to split.
    Raises ValueError if the reversed matrix is not positive definite."""
    n = band.shape[1]
    if band.shape[0] != 4 or n < 12:
        return None
    split = (n - 3) // 2
    rev = np.zeros_like(band)
    for d in range(4):
        rev[d, : n - d] = band[d, : n - d][::-1]  # A_rev[i, i + d] = A[n-1-i-d, n-1-i]
    lower_r, dinv_r = np.zeros_like(band), np.zeros(n)
    if banded_ldl_factor(rev, lower_r, dinv_r) != 0:
        raise ValueError("reversed effective rail matrix is not positive definite")
    rows = range(split, split + 3)
    sigma = np.array([[band[abs(a - b), min(a, b)] if abs(a - b) <= 3 else 0.0 for b in rows] for a in rows])
    for k in range(split - 3, split):  # top block rows coupled to S
        col = np.array([lower[s - k, s] if s - k <= 3 else 0.0 for s in rows])
        sigma -= np.outer(col, col) / dinv[k]
    for k in range(split + 3, split + 6):  # bottom block rows coupled to S
        col = np.array([lower_r[k - s, n - 1 - s] if k - s <= 3 else 0.0 for s in rows])
        sigma -= np.outer(col, col) / dinv_r[n - 1 - k]
    return TwistedFactor(split, lower_r, dinv_r, np.linalg.inv(sigma))


@jit_noalias
def newmark_coefficients(dt, gamma, beta):
    """Newmark constants (a0, a1, a2, a3, c1, c2, c3) for step ``dt`` [s] (docs/theory.md, 'Time integration').

    Predictor of the effective load: M (a0 u + a2 ud + a3 udd) + C (c1 u + c2 ud + c3 udd); update
    udd+ = a0 (u+ - u) - a2 ud - a3 udd, ud+ = ud + dt ((1 - gamma) udd + gamma udd+); a1 = gamma/(beta dt)
    is the factor of C in the effective matrix.
    """
    a0 = 1.0 / (beta * dt * dt)
    a1 = gamma / (beta * dt)
    a2 = 1.0 / (beta * dt)
    a3 = 0.5 / beta - 1.0
    c2 = gamma / beta - 1.0
    c3 = dt * (0.5 * gamma / beta - 1.0)
    return NewmarkCoefficients(a0, a1, a2, a3, a1, c2, c3)


@jit_noalias
def _mass_row(i, n, w, m_band, lane, n_lanes):
    """(M w)_i of one lane from the banded mass, guarded for the first and last rows."""
    s = m_band[0, i] * w[i * n_lanes + lane]
    for d in range(1, 4):
        if i + d < n:
            s += m_band[d, i] * w[(i + d) * n_lanes + lane]
        if i - d >= 0:
            s += m_band[d, i - d] * w[(i - d) * n_lanes + lane]
    return s


@jit_noalias
def _periodic_rhs(lanes, j, mass, w, fext, y):
    """RHS rows 2j (w) and 2j + 1 (theta) of the rail step, (M w)_i + fext_i, with the periodic mass band of
    the window interior; ``mass`` = (w row: diagonal, theta left, theta right, w neighbours, theta at +3;
    theta row: diagonal, w left, theta neighbours, w right). Row offsets are formed outside the lane loops,
    so each operand is a contiguous run of lanes."""
    n_lanes = len(lanes)
    mw0, mw_tl, mw_tr, mw_w, mw_tr3, mt0, mt_wl, mt_t, mt_wr = mass
    r = 2 * j * n_lanes
    rm2, rm1, rp1, rp2, rp3 = r - 2 * n_lanes, r - n_lanes, r + n_lanes, r + 2 * n_lanes, r + 3 * n_lanes
    for lane in range(n_lanes):
        y[_U(r + lane)] = (
            mw0 * w[_U(r + lane)]
            + mw_w * (w[_U(rm2 + lane)] + w[_U(rp2 + lane)])
            + mw_tl * w[_U(rm1 + lane)]
            + mw_tr * w[_U(rp1 + lane)]
            + mw_tr3 * w[_U(rp3 + lane)]
            + fext[_U(r + lane)]
        )
    for lane in range(n_lanes):
        y[_U(rp1 + lane)] = (
            mt0 * w[_U(rp1 + lane)]
            + mt_t * (w[_U(rm1 + lane)] + w[_U(rp3 + lane)])
            + mt_wl * w[_U(rm2 + lane)]
            + mt_wr * w[_U(rp2 + lane)]
            + mw_tr * w[_U(r + lane)]
            + fext[_U(rp1 + lane)]
        )


@jit_noalias
def _predictor_rows(lanes, first, stop, nm, rs, w):
    """Newmark predictor w = a0 u + a2 ud + a3 udd of rows ``first`` .. ``stop`` - 1, every lane."""
    n_lanes = len(lanes)
    a0, a2, a3 = nm.a0, nm.a2, nm.a3
    u, ud, udd = rs.u, rs.ud, rs.udd
    for i in range(first, stop):
        r = i * n_lanes
        for lane in range(n_lanes):
            k = _U(r + lane)
            w[k] = a0 * u[k] + a2 * ud[k] + a3 * udd[k]


@jit_noalias
def _forward_row(lanes, i, l1, l2, l3, y):
    """Forward substitution of row ``i`` >= 3 of L z = rhs on every lane, in place."""
    n_lanes = len(lanes)
    e1, e2, e3 = l1[i], l2[i], l3[i]
    r = i * n_lanes
    rm3, rm2, rm1 = r - 3 * n_lanes, r - 2 * n_lanes, r - n_lanes
    for lane in range(n_lanes):
        y[_U(r + lane)] = y[_U(r + lane)] - e3 * y[_U(rm3 + lane)] - e2 * y[_U(rm2 + lane)] - e1 * y[_U(rm1 + lane)]


@jit_noalias
def back_row(lanes, i, dinv, l1, l2, l3, y):
    """Diagonal scaling and back substitution of row ``i`` <= n - 4 of L^T x = D^-1 z on every lane, in place."""
    n_lanes = len(lanes)
    di, e1, e2, e3 = dinv[i], l1[i + 1], l2[i + 2], l3[i + 3]
    r = i * n_lanes
    rp1, rp2, rp3 = r + n_lanes, r + 2 * n_lanes, r + 3 * n_lanes
    for lane in range(n_lanes):
        y[_U(r + lane)] = (
            y[_U(r + lane)] * di - e3 * y[_U(rp3 + lane)] - e2 * y[_U(rp2 + lane)] - e1 * y[_U(rp1 + lane)]
        )


@jit_noalias
def back_last_rows(lanes, lower, dinv, y):
    """Diagonal scaling and back substitution of the last three rows (n - 1 .. n - 3) of L^T x = D^-1 z, every
    lane, in place."""
    n_lanes = len(lanes)
    n = lower.shape[1]
    for i in range(n - 1, n - 4, -1):
        for lane in range(n_lanes):
            x = y[i * n_lanes + lane] * dinv[i]
            for d in range(1, 4):
                if i + d < n:
                    x -= lower[d, i + d] * y[(i + d) * n_lanes + lane]
            y[i * n_lanes + lane] = x


@jit_noalias
def rail_free_step(lanes, factor, nm, rs, w, y, fext):
    """Displacement of one Newmark step of the banded rail without wheel loads, into ``y``
    (docs/theory.md, 'Rail and fasteners', 'Time integration').

    Solves K_eff y = f + M (a0 u + a2 ud + a3 udd) + C (c1 u + c2 ud + c3 udd) with the factor; ``fext``
    holds f + C (...) (C is the fastener dampers, sparse: :func:`settlecheck._kernels.girder.pad_loads` adds
    it), Eqs. (T1), (T2). In the window interior the mass band is periodic (w row, theta row; 5 non-zeros
    each), so its coefficients are read once. With one lane the substitutions carry the previous rows in
    registers (one multiply-add on the critical path; the kernel's single runs use the two-ended
    :func:`rail_free_step_twisted`); with several lanes the rows of all lanes are independent and run side by
    side.
    """
    n_lanes = len(lanes)
    lower, dinv, m_band = factor.lower, factor.dinv, factor.mass_band
    n = lower.shape[1]
    l1, l2, l3 = lower[1], lower[2], lower[3]
    if n_lanes == 1:
        _single_lane_rhs(m_band, _mass_band_periodic(m_band), nm, rs, w, y, fext)
        for i in range(1, 3):
            for d in range(1, i + 1):
                y[i] -= lower[d, i] * y[i - d]
        # forward substitution L z = rhs, the previous rows in registers (one multiply-add on the critical path)
        p1, p2, p3 = y[2], y[1], y[0]
        for i in range(3, n):
            cur = y[i] - l3[i] * p3 - l2[i] * p2 - l1[i] * p1
            y[i] = cur
            p3, p2, p1 = p2, p1, cur
    else:
        rail_forward_lanes(lanes, factor, nm, rs, w, y, fext)
    back_last_rows(lanes, lower, dinv, y)  # diagonal and back substitution L^T x = D^-1 z
    if n_lanes == 1:
        p1, p2, p3 = y[n - 3], y[n - 2], y[n - 1]
        for i in range(n - 4, -1, -1):
            cur = y[i] * dinv[i] - l3[i + 3] * p3 - l2[i + 2] * p2 - l1[i + 1] * p1
            y[i] = cur
            p3, p2, p1 = p2, p1, cur
    else:
        for i in range(n - 4, -1, -1):
            back_row(lanes, i, dinv, l1, l2, l3, y)


@jit_noalias
def rail_forward_lanes(lanes, factor, nm, rs, w, y, fext):
    """RHS and forward substitution L z = rhs of :func:`rail_free_step` for ``len(lanes)`` > 1 lanes, into ``y``
    (``w`` receives the predictor a0 u + a2 ud + a3 udd)."""
    n_lanes = len(lanes)
    lower, m_band = factor.lower, factor.mass_band
    n = lower.shape[1]
    mass = _mass_band_periodic(m_band)
    l1, l2, l3 = lower[1], lower[2], lower[3]
    # one streaming pass over the nodes: the predictor w of node j + 1, the RHS of node j, its forward
    # substitution. The recurrence keeps the loop vectoriser off the node loop (it would gather across
    # rows), the SLP vectoriser packs the lanes, and each row is read from memory once.
    _predictor_rows(lanes, 0, 4, nm, rs, w)
    for i in (0, 1):
        for lane in range(n_lanes):
            y[i * n_lanes + lane] = _mass_row(i, n, w, m_band, lane, n_lanes) + fext[i * n_lanes + lane]
    _predictor_rows(lanes, 4, 6, nm, rs, w)
    _periodic_rhs(lanes, 1, mass, w, fext, y)
    for i in range(1, 3):
        for d in range(1, i + 1):
            for lane in range(n_lanes):
                y[i * n_lanes + lane] -= lower[d, i] * y[(i - d) * n_lanes + lane]
    _forward_row(lanes, 3, l1, l2, l3, y)
    for j in range(2, n // 2 - 1):
        _predictor_rows(lanes, 2 * j + 2, 2 * j + 4, nm, rs, w)
        _periodic_rhs(lanes, j, mass, w, fext, y)
        _forward_row(lanes, 2 * j, l1, l2, l3, y)
        _forward_row(lanes, 2 * j + 1, l1, l2, l3, y)
    for i in (n - 2, n - 1):
        for lane in range(n_lanes):
            y[i * n_lanes + lane] = _mass_row(i, n, w, m_band, lane, n_lanes) + fext[i * n_lanes + lane]
        _forward_row(lanes, i, l1, l2, l3, y)


@jit_noalias
def _mass_band_periodic(m_band):
    """The periodic mass-band coefficients of the window interior, in the order :func:`_periodic_rhs` reads."""
    return (
        m_band[0, 2],
        m_band[1, 1],
        m_band[1, 2],
        m_band[2, 2],
        m_band[3, 2],
        m_band[0, 3],
        m_band[3, 0],
        m_band[2, 3],
        m_band[1, 3],
    )


@jit_noalias
def _single_lane_rhs(m_band, mass, nm, rs, w, y, fext):
    """RHS f + M (a0 u + a2 ud + a3 udd) of the single-lane rail step into ``y`` (``w`` receives the predictor).
    Separate passes: none has a recurrence over the rows, so LLVM's loop vectoriser packs nodes."""
    n = y.shape[0]
    a0, a2, a3 = nm.a0, nm.a2, nm.a3
    u, ud, udd = rs.u, rs.ud, rs.udd
    for i in range(n):
        w[i] = a0 * u[i] + a2 * ud[i] + a3 * udd[i]
    for i in (0, 1, n - 2, n - 1):
        y[i] = _mass_row(i, n, w, m_band, 0, 1) + fext[i]
    for j in range(1, n // 2 - 1):
        _periodic_rhs((0,), j, mass, w, fext, y)


@jit_noalias
def rail_free_step_twisted(factor, nm, rs, w, y, fext):
    """:func:`rail_free_step` for one lane with the twisted (two-ended) factor ``factor.twisted``: the
    substitutions run from both ends of the window at once and meet in a 3 x 3 block in the middle, so two
    independent chains of multiply-adds share the critical path (docs/theory.md, 'Time integration').

    ``factor.twisted`` (:class:`~settlecheck.model.kernel_records.TwistedFactor`, :func:`twisted_factor`): the
    rows are the top block T = [0, split), the middle block S = [split, split + 3) and the bottom block
    B = [split + 3, n). T and B do not touch (half-bandwidth 3), so A = (T, B, S)-ordered block LDL^T: T's
    factor is the leading rows of the top-down factor (``lower``, ``dinv``), B's the leading rows of the factor
    of the reversed matrix (``lower_r``, ``dinv_r``), and S's pivot block is the Schur complement Sigma."""
    lower, dinv, m_band = factor.lower, factor.dinv, factor.mass_band
    tw = factor.twisted
    split, lower_r, dinv_r, sigma_inv = tw.split, tw.lower_r, tw.dinv_r, tw.sigma_inv
    n = lower.shape[1]
    nb = n - split - 3
    _single_lane_rhs(m_band, _mass_band_periodic(m_band), nm, rs, w, y, fext)
    l1, l2, l3 = lower[1], lower[2], lower[3]
    r1, r2, r3 = lower_r[1], lower_r[2], lower_r[3]
    # forward: top rows downwards, bottom rows upwards (reversed index k: row n - 1 - k), first three generic
    for k in range(1, 3):
        for d in range(1, k + 1):
            y[k] -= lower[d, k] * y[k - d]
            y[n - 1 - k] -= lower_r[d, k] * y[n - 1 - k + d]
    p1, p2, p3 = y[2], y[1], y[0]
    q1, q2, q3 = y[n - 3], y[n - 2], y[n - 1]
    m = min(split, nb)
    for k in range(3, m):  # unsigned indices: no negative-index wraparound code in the hot loops
        uk = _U(k)
        cur = y[uk] - l3[uk] * p3 - l2[uk] * p2 - l1[uk] * p1
        y[uk] = cur
        p3, p2, p1 = p2, p1, cur
        i = _U(n - 1 - k)
        cur_b = y[i] - r3[uk] * q3 - r2[uk] * q2 - r1[uk] * q1
        y[i] = cur_b
        q3, q2, q1 = q2, q1, cur_b
    for k in range(m, split):
        y[k] = y[k] - l3[k] * y[k - 3] - l2[k] * y[k - 2] - l1[k] * y[k - 1]
    for k in range(m, nb):
        i = n - 1 - k
        y[i] = y[i] - r3[k] * y[i + 3] - r2[k] * y[i + 2] - r1[k] * y[i + 1]
    # middle block: z_S = b_S - L_ST z_T - U_SB z_B (L[s, k] = lower[s - k, s], U[s, k] = lower_r[k - s, n-1-s]),
    # then x_S = Sigma^-1 z_S
    s0, s1, s2 = split, split + 1, split + 2
    z0 = y[s0] - lower[1, s0] * y[s0 - 1] - lower[2, s0] * y[s0 - 2] - lower[3, s0] * y[s0 - 3]
    z0 -= lower_r[3, n - 1 - s0] * y[s0 + 3]
    z1 = y[s1] - lower[2, s1] * y[s1 - 2] - lower[3, s1] * y[s1 - 3]
    z1 -= lower_r[2, n - 1 - s1] * y[s1 + 2] + lower_r[3, n - 1 - s1] * y[s1 + 3]
    z2 = y[s2] - lower[3, s2] * y[s2 - 3]
    z2 -= lower_r[1, n - 1 - s2] * y[s2 + 1] + lower_r[2, n - 1 - s2] * y[s2 + 2] + lower_r[3, n - 1 - s2] * y[s2 + 3]
    y[s0] = sigma_inv[0, 0] * z0 + sigma_inv[0, 1] * z1 + sigma_inv[0, 2] * z2
    y[s1] = sigma_inv[1, 0] * z0 + sigma_inv[1, 1] * z1 + sigma_inv[1, 2] * z2
    y[s2] = sigma_inv[2, 0] * z0 + sigma_inv[2, 1] * z1 + sigma_inv[2, 2] * z2
    # back: top rows upwards from the middle, bottom rows downwards from it
    p1, p2, p3 = y[split], y[split + 1], y[split + 2]
    q1, q2, q3 = y[split + 2], y[split + 1], y[split]
    for k in range(split - 1, split - 1 - m, -1):
        uk = _U(k)
        cur = y[uk] * dinv[uk] - l3[_U(k + 3)] * p3 - l2[_U(k + 2)] * p2 - l1[_U(k + 1)] * p1
        y[uk] = cur
        p3, p2, p1 = p2, p1, cur
        kb = k + nb - split  # reversed index of the bottom row handled alongside
        i = _U(n - 1 - kb)
        cur_b = y[i] * dinv_r[_U(kb)] - r3[_U(kb + 3)] * q3 - r2[_U(kb + 2)] * q2 - r1[_U(kb + 1)] * q1
        y[i] = cur_b
        q3, q2, q1 = q2, q1, cur_b
    for k in range(split - 1 - m, -1, -1):
        y[k] = y[k] * dinv[k] - l3[k + 3] * y[k + 3] - l2[k + 2] * y[k + 2] - l1[k + 1] * y[k + 1]
    for kb in range(nb - 1 - m, -1, -1):
        i = n - 1 - kb
        y[i] = y[i] * dinv_r[kb] - r3[kb + 3] * y[i - 3] - r2[kb + 2] * y[i - 2] - r1[kb + 1] * y[i - 1]


@jit_noalias
def rail_free_step_2(factor, nm, rs, w, y, fext):  # noqa: C901 -- both rails' substitutions side by side in registers
    """:func:`rail_free_step` for the two rails (2 lanes), with the substitutions of both rails carried in
    registers (the one-lane scheme of that function, twice side by side); same result
    to rounding (tested)."""
    lower, dinv, m_band = factor.lower, factor.dinv, factor.mass_band
    u, ud, udd = rs.u, rs.ud, rs.udd
    n = lower.shape[1]
    a0, a2, a3 = nm.a0, nm.a2, nm.a3
    for i in range(2 * n):
        w[i] = a0 * u[i] + a2 * ud[i] + a3 * udd[i]
    for i in (0, 1, n - 2, n - 1):
        for lane in range(2):
            s = m_band[0, i] * w[2 * i + lane]
            for d in range(1, 4):
                if i + d < n:
                    s += m_band[d, i] * w[2 * (i + d) + lane]
                if i - d >= 0:
                    s += m_band[d, i - d] * w[2 * (i - d) + lane]
            y[2 * i + lane] = s + fext[2 * i + lane]
    mw0, mw_tl, mw_tr, mw_w, mw_tr3 = m_band[0, 2], m_band[1, 1], m_band[1, 2], m_band[2, 2], m_band[3, 2]
    mt0, mt_wl, mt_t, mt_wr = m_band[0, 3], m_band[3, 0], m_band[2, 3], m_band[1, 3]
    for j in range(1, n // 2 - 1):
        i = 4 * j
        for lane in range(2):
            r = i + lane
            y[r] = (
                mw0 * w[r]
                + mw_w * (w[r - 4] + w[r + 4])
                + mw_tl * w[r - 2]
                + mw_tr * w[r + 2]
                + mw_tr3 * w[r + 6]
                + fext[r]
            )
            r1 = r + 2
            y[r1] = (
                mt0 * w[r1]
                + mt_t * (w[r1 - 4] + w[r1 + 4])
                + mt_wl * w[r1 - 6]
                + mt_wr * w[r1 + 2]
                + mw_tr * w[r1 - 2]
                + fext[r1]
            )
    l1, l2, l3 = lower[1], lower[2], lower[3]
    for i in range(1, min(3, n)):
        for d in range(1, i + 1):
            for lane in range(2):
                y[2 * i + lane] -= lower[d, i] * y[2 * (i - d) + lane]
    p1, p2, p3 = y[4], y[2], y[0]
    q1, q2, q3 = y[5], y[3], y[1]
    for i in range(3, n):
        e1, e2, e3 = l1[i], l2[i], l3[i]
        cur = y[2 * i] - e3 * p3 - e2 * p2 - e1 * p1
        cuq = y[2 * i + 1] - e3 * q3 - e2 * q2 - e1 * q1
        y[2 * i] = cur
        y[2 * i + 1] = cuq
        p3, p2, p1 = p2, p1, cur
        q3, q2, q1 = q2, q1, cuq
    for i in range(n - 1, n - 4, -1):
        for lane in range(2):
            x = y[2 * i + lane] * dinv[i]
            for d in range(1, 4):
                if i + d < n:
                    x -= lower[d, i + d] * y[2 * (i + d) + lane]
            y[2 * i + lane] = x
    p1, p2, p3 = y[2 * (n - 3)], y[2 * (n - 2)], y[2 * (n - 1)]
    q1, q2, q3 = y[2 * (n - 3) + 1], y[2 * (n - 2) + 1], y[2 * (n - 1) + 1]
    for i in range(n - 4, -1, -1):
        di, e1, e2, e3 = dinv[i], l1[i + 1], l2[i + 2], l3[i + 3]
        cur = y[2 * i] * di - e3 * p3 - e2 * p2 - e1 * p1
        cuq = y[2 * i + 1] * di - e3 * q3 - e2 * q2 - e1 * q1
        y[2 * i] = cur
        y[2 * i + 1] = cuq
        p3, p2, p1 = p2, p1, cur
        q3, q2, q1 = q2, q1, cuq


@jit_noalias
def rail_update(lanes, rs, y, dt, gamma, nm):
    """Newmark state update from the new displacement ``y``, in place (flat arrays of rows of ``len(lanes)``)."""
    n_lanes = len(lanes)
    for i in range(rs.u.shape[0] // n_lanes):
        r = i * n_lanes
        for lane in range(n_lanes):
            k = _U(r + lane)
            newmark_update(y[k], k, rs, dt, gamma, nm)


@jit_noalias
def newmark_update(x, k, rs, dt, gamma, nm):
    """Newmark update of entry ``k`` to the new displacement ``x``: udd+ = a0 (x - u) - a2 ud - a3 udd,
    ud+ = ud + dt ((1 - gamma) udd + gamma udd+), u+ = x."""
    u, ud, udd = rs.u, rs.ud, rs.udd
    a_new = nm.a0 * (x - u[k]) - nm.a2 * ud[k] - nm.a3 * udd[k]
    ud[k] += dt * ((1.0 - gamma) * udd[k] + gamma * a_new)
    udd[k] = a_new
    u[k] = x


@jit_noalias
def shift_window(lanes, rs, shift_dofs):
    """Shift the rail state by ``shift_dofs`` DOFs towards the rear; the entering nodes start at rest (then
    :func:`enter_on_girders` puts them on the girders)."""
    n_lanes = len(lanes)
    u, ud, udd = rs.u, rs.ud, rs.udd
    n = u.shape[0] // n_lanes
    for i in range(n - shift_dofs):
        r = i * n_lanes
        s = (i + shift_dofs) * n_lanes
        for lane in range(n_lanes):
            u[_U(r + lane)] = u[_U(s + lane)]
            ud[_U(r + lane)] = ud[_U(s + lane)]
            udd[_U(r + lane)] = udd[_U(s + lane)]
    for i in range((n - shift_dofs) * n_lanes, n * n_lanes):
        u[i] = 0.0
        ud[i] = 0.0
        udd[i] = 0.0


@jit_noalias
def wheel_shape_functions(x_lead, x0, wheel_offset, elem_len, n_dof, resp_half, elem, shp):
    """Element and Hermite shape functions (w1, theta1, w2, theta2) under each wheel at t_{n+1}.

    Returns the first wheel whose response columns (DOFs 2e - resp_half .. 2e + 3 + resp_half of its element e)
    leave the window, or -1; ``resp_half = 0`` checks the element alone.
    """
    for w in range(wheel_offset.shape[0]):
        p = (x_lead - wheel_offset[w] - x0) / elem_len
        e = int(math.floor(p))
        if 2 * e - resp_half < 0 or 2 * e + 4 + resp_half > n_dof:
            return w
        xi = p - e
        xi2 = xi * xi
        xi3 = xi2 * xi
        shp[w, 0] = 1 - 3 * xi2 + 2 * xi3
        shp[w, 1] = elem_len * (xi - 2 * xi2 + xi3)
        shp[w, 2] = 3 * xi2 - 2 * xi3
        shp[w, 3] = elem_len * (-xi2 + xi3)
        elem[w] = e
    return -1


@jit_noalias
def rail_at(shp, w, e, u, lane, n_lanes):
    """Rail field ``u`` (flat, ``n_lanes`` lanes innermost) of lane ``lane`` interpolated under wheel ``w`` in
    element ``e`` [m, m/s, m/s^2]; the spatial kernel's rail lanes are 2 per run (left, right rail)."""
    s = 0.0
    for k in range(4):
        s += shp[w, k] * u[U((2 * e + k) * n_lanes + lane)]
    return s
