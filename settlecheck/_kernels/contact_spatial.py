"""Wheel-rail contact stage of the spatial kernel (docs/spatial.md, 'Contact'): rigid contact geometry from the
tables against the lateral shift, Hertz normal force implicit in the vertical rail, Kalker creep with
Shen-Hedrick-Elkins saturation implicit in the lateral rail velocity. The rail coupling (columns,
compliances, load adds, status) is :mod:`settlecheck._kernels.contact`'s.

Axes as :mod:`settlecheck.model.spatial_vehicle`: x forward, y to the left, z downwards; roll positive
left side up, yaw positive nose left. Rail displacements: vertical positive down, lateral positive left.

References
----------
Kalker, J. J. (1990). *Three-Dimensional Elastic Bodies in Rolling Contact*. Kluwer, Dordrecht.
Shen, Z. Y., Hedrick, J. K., Elkins, J. A. (1983). A comparison of alternative creep force models for rail
vehicle dynamic analysis. Proc. 8th IAVSD Symposium, MIT, Swets & Zeitlinger, Lisse.
Zhai, W. (2020). *Vehicle-Track Coupled Dynamics: Theory and Applications*. Springer.
DOI 10.1007/978-981-32-9283-3.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from settlecheck._kernels import STATUS_OK, jit_noalias
from settlecheck._kernels.contact import (
    add_column_load,
    excitation_at,
    force_status,
    hertz_newton,
    load_column,
    rail_compliance,
)
from settlecheck._kernels.rail import rail_at

SIDE_COLUMNS = 6
"""Contact table columns per side: rolling radius [m], cos and sin of the contact angle [-], Hertz constant G
[m/N^(2/3)], f11 / N^(2/3) and f22 / N^(2/3) [N^(1/3)] (Kalker coefficients at the unit-load patch)."""
N_TABLE_COLUMNS = 2 + 2 * SIDE_COLUMNS
"""Contact table columns: rigid wheelset centre drop [m, down], rigid roll [rad], then :data:`SIDE_COLUMNS` for
the left and for the right wheel."""
CREEP_TOLERANCE = 1e-7
"""The lateral creep force is converged when its Newton update is below this fraction of P0 [-]."""
N_EXCITATION = 4
"""Excitation components per grid point: vertical left, vertical right (positive down), lateral left,
lateral right (positive left) [m]."""


class ContactKinematics(NamedTuple):
    """The car and rail motion a spatial contact solve sees (flat, lanes innermost: ``L`` runs, ``2 L`` rail
    lanes, lane 2 l + s = rail s of run l).

    Attributes
    ----------
    x, v : ndarray (n_cars * 35 * L,)
        Car displacements [m, rad] and velocities at t_{n+1}.
    yz, yy : ndarray (n_dof * 2 L,)
        Free vertical and lateral rail steps [m, rad]; the wheel loads are added to them.
    rail_y : RailState
        Lateral rail state at t_n (its Newmark velocity update).
    """

    x: np.ndarray
    v: np.ndarray
    yz: np.ndarray
    yy: np.ndarray
    rail_y: object


class SpatialContactWork(NamedTuple):
    """Outputs and work arrays of the spatial contact stage (flat, the run lane innermost).

    Attributes
    ----------
    normal : ndarray (n_ws * 2 * L,)
        Normal forces of wheel (wheelset w, side s) at ``(2 w + s) L + l``, the Newton warm start [N].
    gen : ndarray (n_cars * 35 * L,)
        Generalised contact forces on the car DOFs [N, N m].
    qy : ndarray (n_ws * 4 * L,)
        Q_L, Y_L, Q_R, Y_R of every wheelset in track axes [N] (``(4 w + c) L + l``).
    shift : ndarray (n_ws * L,)
        Lateral shift of every wheelset relative to the track centre line [m].
    scratch : ndarray (8,)
        Per-wheelset rail position, velocity, lateral irregularity and its rate, both rails (one run at a time).
    creep_prev : ndarray (n_ws * 2 * L,)
        Lateral creep force of every wheel (Newton warm start) [N].
    col_z, col_y : ndarray
        Response columns of the vertical and lateral rail under the wheelset [m/N] (the same for every lane).
    loads : ndarray (4 L,)
        Vertical (first 2 L) and lateral (last 2 L) rail loads of every rail lane of one column add [N].
    elem, shp : ndarray (n_ws,), (n_ws, 4)
        Element and Hermite shape functions under each wheelset.
    """

    normal: np.ndarray
    gen: np.ndarray
    qy: np.ndarray
    shift: np.ndarray
    scratch: np.ndarray
    creep_prev: np.ndarray
    col_z: np.ndarray
    col_y: np.ndarray
    loads: np.ndarray
    elem: np.ndarray
    shp: np.ndarray


@jit_noalias
def _row(tab, y0, dy, y):
    """(index, fraction) of the linear interpolation of a uniform table at ``y`` [m], clamped at its ends."""
    n = tab.shape[0]
    p = (y - y0) / dy
    j = int(math.floor(p))
    if j < 0:
        return 0, 0.0
    if j >= n - 1:
        return n - 2, 1.0
    return j, p - j


@jit_noalias
def _col(tab, j, f, c):
    """Column ``c`` of a table at (index, fraction) from :func:`_row`."""
    return tab[j, c] + f * (tab[j + 1, c] - tab[j, c])


@jit_noalias
def _she(fx, fy, limit):
    """Shen-Hedrick-Elkins saturation of the linear creep forces (fx, fy) [N] with the friction limit mu N [N];
    returns the saturated forces, d(F')/d(F0) [-], eps = F'/F0 [-] and F0 = |(fx, fy)| [N] (docs/spatial.md,
    'Contact')."""
    f0 = math.hypot(fx, fy)
    if f0 == 0.0 or limit <= 0.0:
        one = 1.0 if limit > 0.0 else 0.0
        return 0.0, 0.0, one, one, f0
    b = f0 / limit
    if b <= 3.0:
        fs = limit * (b - b * b / 3.0 + b * b * b / 27.0)
        slope = 1.0 - 2.0 * b / 3.0 + b * b / 9.0
    else:
        fs = limit
        slope = 0.0
    eps = fs / f0
    return fx * eps, fy * eps, slope, eps, f0


@jit_noalias
def _interp_slope(excitation, x, comp, n_comp):
    """Value [m] and slope [-] of component ``comp`` of the excitation grid (n_x, n_comp) at ``x``, linear,
    clamped."""
    grid, x0, dx = excitation.grid, excitation.x0, excitation.dx
    n = grid.shape[0] // n_comp
    p = (x - x0) / dx
    j = int(math.floor(p))
    if j < 0:
        return grid[comp], 0.0
    if j >= n - 1:
        return grid[(n - 1) * n_comp + comp], 0.0
    g0 = grid[j * n_comp + comp]
    d = grid[(j + 1) * n_comp + comp] - g0
    return g0 + (p - j) * d, d / dx


@jit_noalias
def spatial_contact(lanes, vehicle, contact, excitation, rails, nm, x_lead, motion, kin, work, implicit):
    """Wheel-rail forces of every wheel of ``L = len(lanes)`` runs at t_{n+1} (docs/spatial.md, 'Contact'); adds
    the rail loads to the free rail steps ``kin.yz``, ``kin.yy``. Returns (status, wheelset, lane) with status
    STATUS_OK on success.

    The excitation grid holds :data:`N_EXCITATION` components per run (component c of run l at 4 l + c). The
    wheelsets are met front to rear; for each, the shape functions, compliances and response columns are
    shared by the lanes, each lane solves its own contact, and one pass over the columns adds the loads of
    every rail lane. ``implicit`` = 1.0 for the rail-implicit contact, 0.0 leaves the rail compliance out (the
    initial state); ``work`` (:class:`SpatialContactWork`) receives the forces, the warm starts persist in it
    between steps.
    """
    n_lanes = len(lanes)
    ws_dof = vehicle.ws_dof
    rz, ry = rails.vertical, rails.lateral
    cols_z, half_z, epb = rz.factor.columns, rz.factor.half, rz.elements_per_bay
    cols_y, half_y = ry.factor.columns, ry.factor.half
    col_z, col_y, loads, elem, shp = work.col_z, work.col_y, work.loads, work.elem, work.shp
    rail_lanes = lanes + lanes
    for w in range(ws_dof.shape[0]):
        e_el = elem[w]
        t_el = e_el % epb
        gcz = implicit * rail_compliance(shp, w, cols_z, t_el, half_z)
        gcy = implicit * rail_compliance(shp, w, cols_y, t_el, half_y)
        for lane in range(n_lanes):
            status = _wheelset_contact(
                vehicle, contact, excitation, rails, nm, x_lead, motion, kin, work, (w, lane, n_lanes, gcz, gcy)
            )
            if status != STATUS_OK:
                return status, w, lane
        # the rails of every run are independent lanes: all wheels' loads in one pass over the response columns
        load_column(shp, w, cols_z, t_el, col_z)
        load_column(shp, w, cols_y, t_el, col_y)
        add_column_load(rail_lanes, kin.yz, col_z, 2 * e_el - half_z, loads, 0)
        add_column_load(rail_lanes, kin.yy, col_y, 2 * e_el - half_y, loads, 2 * n_lanes)
    return STATUS_OK, -1, -1


@jit_noalias
def _wheelset_contact(vehicle, contact, excitation, rails, nm, x_lead, motion, kin, work, at):  # noqa: C901 -- both wheels, their Hertz and creep Newton
    """Contact forces of both wheels of one wheelset of one run (``at`` = (wheelset w, run lane l, lane count L,
    vertical and lateral rail compliance under the wheelset [m/N])) into ``work``; their rail loads into
    ``work.loads`` (rail lane 2 l + s). Returns the status."""
    w, lane, n_lanes, gcz, gcy = at
    nr = 2 * n_lanes  # rail lanes
    n_comp = N_EXCITATION * n_lanes
    p_static = vehicle.static_load
    tab, t_y0, t_dy, r0, b0, friction = contact.table, contact.y0, contact.dy, contact.r0, contact.b0, contact.friction
    x_new, v_new, yz, yy = kin.x, kin.v, kin.yz, kin.yy
    uy, udy, uddy = kin.rail_y.u, kin.rail_y.ud, kin.rail_y.udd
    dt, v, diverge = motion.dt, motion.speed, motion.divergence_factor
    normal, gen, out_qy, work_s, creep_prev = work.normal, work.gen, work.qy, work.scratch, work.creep_prev
    loads, shp = work.loads, work.shp
    gamma = rails.lateral.gamma
    a1, a2, a3 = nm.a1, nm.a2, nm.a3
    e_el = work.elem[w]
    iw = vehicle.ws_dof[w]
    xw = x_lead - vehicle.ws_offset[w]
    yw, zw, phw = x_new[(iw + 0) * n_lanes + lane], x_new[(iw + 1) * n_lanes + lane], x_new[(iw + 2) * n_lanes + lane]
    vy, vph = v_new[(iw + 0) * n_lanes + lane], v_new[(iw + 2) * n_lanes + lane]
    vbe, vps = v_new[(iw + 3) * n_lanes + lane], v_new[(iw + 4) * n_lanes + lane]
    psw = x_new[(iw + 4) * n_lanes + lane]
    # lateral rail position and velocity under the wheelset (free step), lateral irregularity, both rails:
    # work_s[s] rail position, work_s[2 + s] rail velocity, work_s[4 + s] irregularity, work_s[6 + s] its rate
    for s in range(2):
        rl = 2 * lane + s
        ut = rail_at(shp, w, e_el, uy, rl, nr)
        udt = rail_at(shp, w, e_el, udy, rl, nr)
        uddt = rail_at(shp, w, e_el, uddy, rl, nr)
        work_s[s] = rail_at(shp, w, e_el, yy, rl, nr)
        work_s[2 + s] = udt + dt * (1.0 - gamma) * uddt + a1 * (work_s[s] - ut) - dt * gamma * (a2 * udt + a3 * uddt)
        value, slope = _interp_slope(excitation, xw, N_EXCITATION * lane + 2 + s, n_comp)
        work_s[4 + s] = value
        work_s[6 + s] = v * slope  # the wheelset runs over a fixed profile: d/dt r(x_w(t)) = V dr/dx
    y_c = yw - 0.5 * (work_s[0] + work_s[4] + work_s[1] + work_s[5])
    work.shift[w * n_lanes + lane] = y_c
    j, f = _row(tab, t_y0, t_dy, y_c)
    zrig = _col(tab, j, f, 0)
    phrig = _col(tab, j, f, 1)
    for s in range(2):
        sg = 1.0 - 2.0 * s
        e = sg * b0
        js, fs_ = _row(tab, t_y0, t_dy, yw - (work_s[s] + work_s[4 + s]))
        c0 = 2 + SIDE_COLUMNS * s
        r = _col(tab, js, fs_, c0)
        cd = _col(tab, js, fs_, c0 + 1)
        sd = _col(tab, js, fs_, c0 + 2)
        gh = _col(tab, js, fs_, c0 + 3)
        f11u = _col(tab, js, fs_, c0 + 4)
        f22u = _col(tab, js, fs_, c0 + 5)
        zr = rail_at(shp, w, e_el, yz, 2 * lane + s, nr)
        zi = excitation_at(excitation, xw, N_EXCITATION * lane + s, n_comp)
        d0 = (zw - zrig) - e * (phw - phrig) - zr - zi
        k = w * 2 + s
        kl = k * n_lanes + lane
        n_f = hertz_newton(d0 * cd, gcz * cd * cd, gh, normal[kl], p_static[k])
        status = force_status(n_f * cd, diverge * p_static[k])
        if status != STATUS_OK:
            return status
        normal[kl] = n_f
        fx = 0.0
        fc = 0.0
        if n_f > 0.0:
            n23 = max(cd * (d0 - gcz * cd * n_f), 0.0) / gh  # N^(2/3) = delta_n / G of the solved contact
            f11 = f11u * n23
            f22 = f22u * n23
            limit = friction * n_f
            xi_x = (r0 - r) / r0 - e * vps / v - r * vbe / v
            kap = a1 * gcy / v  # d(rail lateral velocity) / d(lateral rail load), divided by V
            xi_y0 = (vy + r * vph - work_s[2 + s] - work_s[6 + s]) / v - psw - kap * sg * n_f * sd
            fc = creep_prev[kl]
            for _it in range(8):  # h(F) = F - F_y(xi_y(F)) is increasing: Newton on the lateral creep force
                fyl = -f22 * (xi_y0 + kap * cd * fc)
                fx, fy, slope, eps, f0 = _she(-f11 * xi_x, fyl, limit)
                # dF_y/dF_y,lin = eps + (F_y,lin / F0)^2 (F'_slope - eps): SHE scales both forces by eps
                dfy = eps + (fyl / f0) ** 2 * (slope - eps) if f0 > 0.0 else slope
                step = (fc - fy) / (1.0 + kap * cd * f22 * dfy)
                fc -= step
                if abs(step) <= CREEP_TOLERANCE * p_static[k]:
                    break
        creep_prev[kl] = fc
        fy_t = fc * cd - sg * n_f * sd  # on the wheel, track axes, positive left
        fz_d = -n_f * cd - sg * fc * sd  # on the wheel, positive down
        gen[(iw + 0) * n_lanes + lane] += fy_t
        gen[(iw + 1) * n_lanes + lane] += fz_d
        gen[(iw + 2) * n_lanes + lane] += r * fy_t - e * fz_d
        gen[(iw + 3) * n_lanes + lane] += -r * fx
        gen[(iw + 4) * n_lanes + lane] += -e * fx
        out_qy[(4 * w + 2 * s) * n_lanes + lane] = -fz_d
        out_qy[(4 * w + 2 * s + 1) * n_lanes + lane] = -fy_t
        loads[2 * lane + s] = -fz_d
        loads[2 * n_lanes + 2 * lane + s] = -fy_t
    return STATUS_OK
