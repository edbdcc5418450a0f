"""Girder stages of the kernels: the girder motion under the rail seats, the rail-pad loads, the lumped support
masses of the support stacks, and the modal accelerations from the seat forces (docs/theory.md, 'Girders',
'Support stacks').

The girders are modal superpositions, Eq. (G1) of docs/theory.md: z_b(x, t) = sum_m phi_m(x) q_m(t), with
m_m qdd_m + c_m qd_m + k_m q_m = sum_j phi_m(x_j) F_j, F_j the force of rail seat j on the girder.
**One coupling path**: every model computes the girder motion under the window's seats
(:func:`seat_motion`), its seat forces (the rail pad, :func:`pad_seat_forces`, or the lowest layer of a support
stack, :func:`stack_seat_forces`) and then :func:`girder_accelerations`, the modal projection and the modal equations.
The spatial model carries the two rails of each run as two lanes and lets one girder carry both
(:func:`two_rail_girder_accelerations`); a girder degree of freedom that distinguishes the rails (torsion,
lateral bending) changes that function, :class:`settlecheck.model.kernel_records.Girders` and the modal data
only.

Flat per-run arrays hold the lane index innermost (``a[i * L + l]``); ``seats`` is a :class:`Seats` work record.

References
----------
Zhai, W. (2020). *Vehicle-Track Coupled Dynamics: Theory and Applications*. Springer.
DOI 10.1007/978-981-32-9283-3.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from settlecheck._kernels import jit_noalias
from settlecheck._kernels.rail import U

MAX_SUPPORT_MASSES = 2
"""Lumped masses per support stack (three layers) [-]; the support state holds this many per window fastener."""


class Seats(NamedTuple):
    """Work arrays of the rail seats of the window (flat, lanes innermost).

    Attributes
    ----------
    zb, zbd : ndarray (n_fast_window * L,)
        Girder displacement [m] and velocity [m/s] under each seat (0 on the ground).
    force : ndarray (n_fast_window * L,)
        Force of each seat on the girder, positive down [N].
    modal_f : ndarray (n_girders * n_modes * L,)
        Modal forces [N].
    """

    zb: np.ndarray
    zbd: np.ndarray
    force: np.ndarray
    modal_f: np.ndarray


@jit_noalias
def girder_motion(girders, j, q, qd, qdd, lane, n_lanes):
    """Girder displacement [m], velocity [m/s] and acceleration [m/s^2] under global fastener ``j`` in one lane,
    sum_m phi_m(x_j) (q_m, qd_m, qdd_m), Eq. (G1); zero on the ground (girder -1)."""
    g = girders.fast_girder[j]
    fast_phi = girders.fast_phi
    z = zd = zdd = 0.0
    if g >= 0:
        n_m = fast_phi.shape[1]
        for m in range(n_m):
            r = (g * n_m + m) * n_lanes + lane
            ph = fast_phi[j, m]
            z += ph * q[r]
            zd += ph * qd[r]
            zdd += ph * qdd[r]
    return z, zd, zdd


@jit_noalias
def enter_on_girders(lanes, girders, rail, front, q, qd, qdd, rs):
    """The bay that has just entered the front of the rail window (:func:`settlecheck._kernels.rail.shift_window`)
    rests on the girders: its nodes take the girder motion (displacement [m], velocity [m/s], acceleration
    [m/s^2]) linear between the bay's two fasteners ``front - 1`` and ``front`` (global indices), the rotations
    their slope [rad].

    The rail ahead of the train follows the girders (the pad carries no load there); a bay entering at rest on a
    deflected girder would load it with k_p z_b at once, a numerical kick of the girder's highest modes
    (docs/theory.md, 'Moving window'). On the ground (girder -1) the entering bay is at rest.
    """
    n_lanes = len(lanes)
    elems_per_bay, spacing = rail.elements_per_bay, rail.spacing
    u, ud, udd = rs.u, rs.ud, rs.udd
    if front >= girders.fast_girder.shape[0] or front < 1:
        return  # the window has left the fastener grid: the driver stops with STATUS_WINDOW
    last = u.shape[0] // n_lanes // 2 - 1  # the front node (on fastener ``front``)
    for lane in range(n_lanes):
        z0, zd0, zdd0 = girder_motion(girders, front - 1, q, qd, qdd, lane, n_lanes)
        z1, zd1, zdd1 = girder_motion(girders, front, q, qd, qdd, lane, n_lanes)
        for s in range(1, elems_per_bay + 1):
            f = s / elems_per_bay
            w = 2 * (last - elems_per_bay + s) * n_lanes + lane
            t = w + n_lanes
            u[w] = z0 + f * (z1 - z0)
            ud[w] = zd0 + f * (zd1 - zd0)
            udd[w] = zdd0 + f * (zdd1 - zdd0)
            u[t] = (z1 - z0) / spacing
            ud[t] = (zd1 - zd0) / spacing
            udd[t] = (zdd1 - zdd0) / spacing


@jit_noalias
def seat_motion(lanes, girders, fast0, q_new, qd_new, seats):
    """Girder displacement z_b [m] and velocity zd_b [m/s] under each window seat at the predicted modal state,
    Eq. (G1), into ``seats.zb``, ``seats.zbd`` (zero on the ground)."""
    n_lanes = len(lanes)
    fast_girder, fast_phi = girders.fast_girder, girders.fast_phi
    zb, zbd = seats.zb, seats.zbd
    n_m = fast_phi.shape[1]
    for k in range(zb.shape[0] // n_lanes):
        jg = fast0 + k
        g = fast_girder[jg]
        kl = k * n_lanes
        for lane in range(n_lanes):
            zb[U(kl + lane)] = 0.0
            zbd[U(kl + lane)] = 0.0
        if g >= 0:
            for m in range(n_m):
                ph = fast_phi[jg, m]
                row = (g * n_m + m) * n_lanes
                for lane in range(n_lanes):
                    zb[U(kl + lane)] += ph * q_new[U(row + lane)]
                    zbd[U(kl + lane)] += ph * qd_new[U(row + lane)]


@jit_noalias
def pad_loads(lanes, rail, nm, rs, seats, fext):
    """Rail load of the one-layer seats with the fastener part of the Newmark damping predictor,
    fext = k_p z_b + c_p (zd_b + c1 u + c2 ud + c3 udd) on the fastener w DOFs, Eqs. (R1), (T2) (the only
    non-zero entries of fext) [N]."""
    n_lanes = len(lanes)
    k_p, c_p = rail.k_p, rail.c_p
    shift_dofs = 2 * rail.elements_per_bay
    c1, c2, c3 = nm.c1, nm.c2, nm.c3
    u, ud, udd = rs.u, rs.ud, rs.udd
    zb, zbd = seats.zb, seats.zbd
    for k in range(zb.shape[0] // n_lanes):
        kl = k * n_lanes
        dof = k * shift_dofs * n_lanes
        for lane in range(n_lanes):
            r = U(dof + lane)
            s = U(kl + lane)
            fext[r] = k_p * zb[s] + c_p * (zbd[s] + c1 * u[r] + c2 * ud[r] + c3 * udd[r])


@jit_noalias
def pad_seat_forces(lanes, rail, rs, seats):
    """Force of each one-layer seat on its girder, F = k_p (u - z_b) + c_p (ud - zd_b), Eq. (G1) [N], into
    ``seats.force``."""
    n_lanes = len(lanes)
    k_p, c_p = rail.k_p, rail.c_p
    shift_dofs = 2 * rail.elements_per_bay
    u, ud = rs.u, rs.ud
    zb, zbd, force = seats.zb, seats.zbd, seats.force
    for k in range(zb.shape[0] // n_lanes):
        dof = k * shift_dofs
        for lane in range(n_lanes):
            r = U(dof * n_lanes + lane)
            s = U(k * n_lanes + lane)
            force[s] = k_p * (u[r] - zb[s]) + c_p * (ud[r] - zbd[s])


@jit_noalias
def girder_accelerations(lanes, girders, fast0, seats, q_new, qd_new, qdd):
    """Modal accelerations at t_{n+1} from the seat forces ``seats.force`` on the girders, Eq. (G1):
    qdd_m = (sum_j phi_m(x_j) F_j - c_m qd_m - k_m q_m) / m_m [m/s^2]; ``seats.modal_f`` is work space."""
    n_lanes = len(lanes)
    fast_girder, fast_phi = girders.fast_girder, girders.fast_phi
    g_mass, g_k, g_c = girders.modal_mass, girders.modal_stiffness, girders.modal_damping
    force, modal_f = seats.force, seats.modal_f
    n_m = fast_phi.shape[1]
    modal_f[:] = 0.0
    for k in range(force.shape[0] // n_lanes):
        jg = fast0 + k
        g = fast_girder[jg]
        if g >= 0:
            for m in range(n_m):
                ph = fast_phi[jg, m]
                row = (g * n_m + m) * n_lanes
                for lane in range(n_lanes):
                    modal_f[U(row + lane)] += ph * force[U(k * n_lanes + lane)]
    n_g = g_mass.shape[0]
    for g in range(n_g):
        for m in range(n_m):
            row = (g * n_m + m) * n_lanes
            for lane in range(n_lanes):
                r = U(row + lane)
                qdd[r] = (modal_f[r] - g_c[g, m] * qd_new[r] - g_k[g, m] * q_new[r]) / g_mass[g, m]


@jit_noalias
def _average_lanes(a):
    """Make both rail lanes (2 l, 2 l + 1) of every run l of a girder array their mean (one girder carries both
    rails)."""
    for i in range(a.shape[0] // 2):
        m = 0.5 * (a[2 * i] + a[2 * i + 1])
        a[2 * i] = m
        a[2 * i + 1] = m


@jit_noalias
def two_rail_girder_accelerations(lanes, girders, rail, fast0, rs, seats, q_new, qd_new, qdd):
    """Modal accelerations of girders that carry both rails (the rail lanes of the spatial kernel: ``lanes`` has
    two per run, lane 2 l + s = rail s of run l), from the pad forces of both rails, Eq. (G1) [m/s^2].

    The girder modes are vertical bending only: each rail's seats drive a lane of its own and the two lanes of
    a run are averaged (one girder, both rails on it, each rail carrying its share of the modal mass). A torsion
    or lateral-bending mode would instead project the left and right seat forces with their lever arms onto the
    modes here."""
    pad_seat_forces(lanes, rail, rs, seats)
    girder_accelerations(lanes, girders, fast0, seats, q_new, qd_new, qdd)
    _average_lanes(qdd)


@jit_noalias
def shift_supports(lanes, girders, front, q, qd, qdd, sup):
    """Shift the support-mass state ``sup`` by one fastener towards the rear, with the rail window; the masses of
    the entering seat (on global fastener ``front``) start unloaded on the girder, moving with it (z [m], zd
    [m/s], zdd [m/s^2] of the girder there; at rest on the ground), like the entering rail nodes
    (:func:`enter_on_girders`)."""
    n_lanes = len(lanes)
    zs, zsd, zsdd = sup.z, sup.zd, sup.zdd
    ns = MAX_SUPPORT_MASSES * n_lanes
    n = zs.shape[0]
    for i in range(n - ns):
        zs[i] = zs[i + ns]
        zsd[i] = zsd[i + ns]
        zsdd[i] = zsdd[i + ns]
    for lane in range(n_lanes):
        z = zd = zdd = 0.0
        if front < girders.fast_girder.shape[0]:
            z, zd, zdd = girder_motion(girders, front, q, qd, qdd, lane, n_lanes)
        for i in range(n - ns + lane, n, n_lanes):
            zs[i] = z
            zsd[i] = zd
            zsdd[i] = zdd


@jit_noalias
def support_step(lanes, rail, supports, sup, fast0, nm, dt, rs, seats, fext):
    """One Newmark step of the lumped support masses under the window seats and the rail load of the pad,
    Eqs. (S1), (S2), (T2), (T3) (docs/theory.md, 'Support stacks'); the girder motion under the seats is
    :func:`seat_motion`'s.

    The masses of one stack form a chain (pad, mass 0, layer 1, mass 1, layer 2) on the girder or the ground;
    each step solves their Newmark equations implicitly with the precomputed inverse of the effective matrix
    of the stack (``supports.newmark_inverse``), the girder under the stack at its predicted state, and the rail
    at the fastener at the first-order predictor u + dt ud, ud + dt udd (a partitioned step: the rail then sees
    the top mass as it sees the girder on a one-layer support). A stack without masses is the one-layer path:
    the pad rests on the girder. fext = k_p z_top + c_p (zd_top + c1 u + c2 ud + c3 udd) on the fastener w DOFs
    [N] (k_p, c_p: the pad of every stack; ``rail``'s).
    """
    n_lanes = len(lanes)
    k_p, c_p = rail.k_p, rail.c_p
    shift_dofs = 2 * rail.elements_per_bay
    fast_stack, st_nm, st_mass, st_k, st_c = (
        supports.fast_stack,
        supports.n_masses,
        supports.mass,
        supports.k,
        supports.c,
    )
    st_dinv = supports.newmark_inverse
    zs, zsd, zsdd = sup.z, sup.zd, sup.zdd
    u, ud, udd = rs.u, rs.ud, rs.udd
    zb, zbd = seats.zb, seats.zbd
    a0, a2, a3, c1, c2, c3 = nm.a0, nm.a2, nm.a3, nm.c1, nm.c2, nm.c3
    gamma_dt = nm.a1 * (1.0 / nm.a2) * dt  # gamma dt (a1 / a2 = gamma)
    for k in range(zb.shape[0] // n_lanes):
        jg = fast0 + k
        s = fast_stack[jg]
        nms = st_nm[s]
        kl = k * n_lanes
        dof = k * shift_dofs * n_lanes
        sb = k * MAX_SUPPORT_MASSES * n_lanes
        if nms == 0:
            for lane in range(n_lanes):
                r = U(dof + lane)
                b = U(kl + lane)
                fext[r] = k_p * zb[b] + c_p * (zbd[b] + c1 * u[r] + c2 * ud[r] + c3 * udd[r])
            continue
        # chain constants of this stack: C_s = [[c0 + c1, -c1], [-c1, c1 + c2]] (one mass: [[c0 + c1]])
        m0, m1 = st_mass[s, 0], st_mass[s, 1]
        k0, k1, k2 = st_k[s, 0], st_k[s, 1], st_k[s, 2]
        e0, e1, e2 = st_c[s, 0], st_c[s, 1], st_c[s, 2]
        d00, d01, d10, d11 = st_dinv[s, 0, 0], st_dinv[s, 0, 1], st_dinv[s, 1, 0], st_dinv[s, 1, 1]
        for lane in range(n_lanes):
            r = U(dof + lane)
            b = U(kl + lane)
            j0 = U(sb + lane)
            j1 = U(sb + n_lanes + lane)
            h0 = c1 * zs[j0] + c2 * zsd[j0] + c3 * zsdd[j0]
            rhs0 = m0 * (a0 * zs[j0] + a2 * zsd[j0] + a3 * zsdd[j0]) + (e0 + e1) * h0
            rhs0 += k0 * (u[r] + dt * ud[r]) + e0 * (ud[r] + dt * udd[r])
            if nms == 1:
                rhs0 += k1 * zb[b] + e1 * zbd[b]
                x0 = d00 * rhs0
            else:
                h1 = c1 * zs[j1] + c2 * zsd[j1] + c3 * zsdd[j1]
                rhs0 -= e1 * h1
                rhs1 = m1 * (a0 * zs[j1] + a2 * zsd[j1] + a3 * zsdd[j1]) + (e1 + e2) * h1 - e1 * h0
                rhs1 += k2 * zb[b] + e2 * zbd[b]
                x0 = d00 * rhs0 + d01 * rhs1
                x1 = d10 * rhs0 + d11 * rhs1
                a_new = a0 * (x1 - zs[j1]) - a2 * zsd[j1] - a3 * zsdd[j1]
                zsd[j1] += (dt - gamma_dt) * zsdd[j1] + gamma_dt * a_new
                zsdd[j1] = a_new
                zs[j1] = x1
            a_new = a0 * (x0 - zs[j0]) - a2 * zsd[j0] - a3 * zsdd[j0]
            zsd[j0] += (dt - gamma_dt) * zsdd[j0] + gamma_dt * a_new
            zsdd[j0] = a_new
            zs[j0] = x0
            fext[r] = k_p * x0 + c_p * (zsd[j0] + c1 * u[r] + c2 * ud[r] + c3 * udd[r])


@jit_noalias
def stack_seat_forces(lanes, rail, supports, sup, fast0, rs, seats):
    """Force of each seat's lowest stack layer on its girder, F = k_L (z_low - z_b) + c_L (zd_low - zd_b), z_low
    the lowest support mass (the rail on a one-layer seat), Eq. (S2) [N], into ``seats.force``."""
    n_lanes = len(lanes)
    shift_dofs = 2 * rail.elements_per_bay
    fast_stack, st_nm, st_k, st_c = supports.fast_stack, supports.n_masses, supports.k, supports.c
    zs, zsd = sup.z, sup.zd
    u, ud = rs.u, rs.ud
    zb, zbd, force = seats.zb, seats.zbd, seats.force
    for k in range(zb.shape[0] // n_lanes):
        s = fast_stack[fast0 + k]
        nms = st_nm[s]
        k_l, c_l = st_k[s, nms], st_c[s, nms]
        dof = k * shift_dofs * n_lanes
        sb = (k * MAX_SUPPORT_MASSES + nms - 1) * n_lanes
        for lane in range(n_lanes):
            s_b = U(k * n_lanes + lane)
            if nms == 0:
                force[s_b] = k_l * (u[U(dof + lane)] - zb[s_b]) + c_l * (ud[U(dof + lane)] - zbd[s_b])
            else:
                force[s_b] = k_l * (zs[U(sb + lane)] - zb[s_b]) + c_l * (zsd[U(sb + lane)] - zbd[s_b])
