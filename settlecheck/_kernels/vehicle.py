"""Vehicle stages of the kernels: Zhai's explicit predictor and the car accelerations of the vertical and the
spatial car (docs/theory.md, 'Vehicle model', 'Time integration'; docs/spatial.md, 'Vehicle').

References
----------
Zhai, W. M. (1996). Two simple fast integration methods for large-scale dynamic problems in engineering.
*Int. J. Numer. Methods Eng.* 39(24), 4199-4214.
DOI 10.1002/(SICI)1097-0207(19961230)39:24<4199::AID-NME39>3.0.CO;2-Y.
"""

from __future__ import annotations

import math

from settlecheck._kernels import jit_noalias
from settlecheck._kernels.rail import U


@jit_noalias
def zhai_predict(lanes, x, v, a, a_prev, psi, dt, x_new, v_new):
    """Zhai's explicit predictor Eq. (T4) (docs/theory.md, 'Time integration'), elementwise on flat arrays of rows of
    ``len(lanes)``: X+ = X + V dt + (1/2 + psi) A dt^2 - psi A- dt^2, V+ = V + (1 + psi) A dt - psi A- dt."""
    n_lanes = len(lanes)
    for i in range(x.shape[0] // n_lanes):
        r = i * n_lanes
        for lane in range(n_lanes):
            k = U(r + lane)
            x_new[k] = x[k] + v[k] * dt + ((0.5 + psi) * a[k] - psi * a_prev[k]) * dt * dt
            v_new[k] = v[k] + ((1.0 + psi) * a[k] - psi * a_prev[k]) * dt


@jit_noalias
def vehicle_accelerations(lanes, vehicle, x_new, v_new, force, acc):
    """Vehicle accelerations M^-1 (F_g - K X - C V - P) at t_{n+1} [m/s^2, rad/s^2], Eq. (V1) (docs/theory.md,
    'Vehicle model'), over the non-zero pattern (nz_row, nz_col) of the suspension matrices."""
    n_lanes = len(lanes)
    v_mass, v_k, v_c, v_grav = vehicle.mass, vehicle.stiffness, vehicle.damping, vehicle.gravity
    nz_row, nz_col, wheel_dof = vehicle.nz_row, vehicle.nz_col, vehicle.wheel_dof
    n_cars, nd = v_mass.shape
    for c in range(n_cars):
        base = c * nd
        for i in range(nd):
            for lane in range(n_lanes):
                acc[(base + i) * n_lanes + lane] = v_grav[c, i]
        for z in range(nz_row.shape[0]):
            i = nz_row[z]
            j = nz_col[z]
            kij, cij = v_k[c, i, j], v_c[c, i, j]
            ri = (base + i) * n_lanes
            rj = (base + j) * n_lanes
            for lane in range(n_lanes):
                acc[U(ri + lane)] -= kij * x_new[U(rj + lane)] + cij * v_new[U(rj + lane)]
    for w in range(wheel_dof.shape[0]):
        for lane in range(n_lanes):
            acc[wheel_dof[w] * n_lanes + lane] -= force[w * n_lanes + lane]
    for c in range(n_cars):
        for i in range(nd):
            inv = 1.0 / v_mass[c, i]
            for lane in range(n_lanes):
                acc[(c * nd + i) * n_lanes + lane] *= inv


@jit_noalias
def maxwell_update(lanes, vehicle, v, v_new, smx, dt):
    """Exact update of the series-joint damper states s' = b . q' - (k_j / c) s over one step with the mean
    velocity of the step [m] (docs/spatial.md, 'Vehicle'); b over its non-zero entries ``vehicle.maxwell_index``.
    Flat arrays of rows of ``len(lanes)`` (lanes innermost: ``v[(c * 35 + i) * L + l]``, ``smx[(c * n_mx + m) * L
    + l]``)."""
    n_lanes = len(lanes)
    mass, mx_b, mx_rate, mx_idx = vehicle.mass, vehicle.maxwell_b, vehicle.maxwell_rate, vehicle.maxwell_index
    n_cars, nd = mass.shape
    n_mx = mx_b.shape[1]
    for c in range(n_cars):
        for m in range(n_mx):
            rate = mx_rate[c, m]
            decay = math.exp(-rate * dt)
            row = (c * n_mx + m) * n_lanes
            for lane in range(n_lanes):
                bv = 0.0
                for q in range(mx_idx.shape[2]):
                    i = mx_idx[c, m, q]
                    if i < 0:
                        break
                    r = U((c * nd + i) * n_lanes + lane)
                    bv += mx_b[c, m, i] * 0.5 * (v[r] + v_new[r])
                smx[U(row + lane)] = smx[U(row + lane)] * decay + bv * (1.0 - decay) / rate


@jit_noalias
def spatial_vehicle_accelerations(lanes, vehicle, x, v, smx, gen, acc):
    """Car accelerations M^-1 (F_g - K q - C q' - sum k_j s b + Q_contact) [m/s^2, rad/s^2] (docs/spatial.md);
    flat arrays of rows of ``len(lanes)`` (lanes innermost, as :func:`maxwell_update`)."""
    n_lanes = len(lanes)
    mass, k, c, grav = vehicle.mass, vehicle.stiffness, vehicle.damping, vehicle.gravity
    nz_row, nz_col, mx_b = vehicle.nz_row, vehicle.nz_col, vehicle.maxwell_b
    mx_k, mx_idx = vehicle.maxwell_joint, vehicle.maxwell_index
    n_cars, nd = mass.shape
    n_mx = mx_b.shape[1]
    for car in range(n_cars):
        base = car * nd
        for i in range(nd):
            r = (base + i) * n_lanes
            for lane in range(n_lanes):
                acc[U(r + lane)] = grav[car, i] + gen[U(r + lane)]
        for z in range(nz_row.shape[0]):
            i = nz_row[z]
            j = nz_col[z]
            kij, cij = k[car, i, j], c[car, i, j]
            ri = (base + i) * n_lanes
            rj = (base + j) * n_lanes
            for lane in range(n_lanes):
                acc[U(ri + lane)] -= kij * x[U(rj + lane)] + cij * v[U(rj + lane)]
        for m in range(n_mx):
            km = mx_k[car, m]
            rm = (car * n_mx + m) * n_lanes
            for q in range(mx_idx.shape[2]):
                i = mx_idx[car, m, q]
                if i < 0:
                    break
                b = mx_b[car, m, i]
                ri = (base + i) * n_lanes
                for lane in range(n_lanes):
                    acc[U(ri + lane)] -= (km * smx[U(rm + lane)]) * b
        for i in range(nd):
            mi = mass[car, i]
            r = (base + i) * n_lanes
            for lane in range(n_lanes):
                acc[U(r + lane)] /= mi
