"""Recording stages of the kernels: the output channels summed per block and averaged (a boxcar anti-alias
filter before decimation; docs/theory.md, 'Indices'; docs/spatial.md, 'Outputs').

The vertical channels are :class:`settlecheck.model.kernel_records.VerticalOutputs`, the spatial ones
:class:`settlecheck.model.kernel_records.SpatialOutputs`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from settlecheck._kernels import jit_noalias
from settlecheck._kernels.rail import rail_at


class VerticalChannels(NamedTuple):
    """The arrays the vertical recorder reads (views of the kernel's state and work arrays, built once per call:
    a stage called every step takes only what it reads).

    Attributes
    ----------
    acc : ndarray (n_cars * nd * L,)
        Vehicle accelerations [m/s^2, rad/s^2].
    force : ndarray (n_wheels * L,)
        Wheel-rail forces [N].
    q, qdd : ndarray (n_girders * n_modes * L,)
        Modal coordinates [m] and accelerations [m/s^2].
    u : ndarray (n_dof * L,)
        Rail displacement [m, rad].
    elem, shp : ndarray (n_wheels,), (n_wheels, 4)
        Element and shape functions under each wheel.
    """

    acc: np.ndarray
    force: np.ndarray
    q: np.ndarray
    qdd: np.ndarray
    u: np.ndarray
    elem: np.ndarray
    shp: np.ndarray


class SpatialChannels(NamedTuple):
    """The arrays the spatial recorder reads (built once per call; flat, lanes innermost: ``L`` runs, ``2 L``
    rail lanes).

    Attributes
    ----------
    acc : ndarray (n_cars * 35 * L,)
        Car accelerations [m/s^2, rad/s^2].
    qy : ndarray (n_ws * 4 * L,)
        Q_L, Y_L, Q_R, Y_R of every wheelset [N].
    shift : ndarray (n_ws * L,)
        Wheelset lateral shifts [m].
    q, qdd : ndarray (n_girders * n_modes * 2 L,)
        Modal coordinates [m] and accelerations [m/s^2].
    uz : ndarray (n_dof * 2 L,)
        Vertical rail displacement [m, rad].
    elem, shp : ndarray (n_ws,), (n_ws, 4)
        Element and shape functions under each wheelset.
    """

    acc: np.ndarray
    qy: np.ndarray
    shift: np.ndarray
    q: np.ndarray
    qdd: np.ndarray
    uz: np.ndarray
    elem: np.ndarray
    shp: np.ndarray


@jit_noalias
def record(lanes, vehicle, girders, ch, out_i, outputs):  # noqa: C901 -- one pass over the channels of every lane
    """Add the current values of the output channels to block ``out_i`` (docs/theory.md, 'Indices').

    Car-body bounce and pitch and bogie bounce accelerations are read at the vehicle model's output DOFs
    (``vehicle.body_dofs`` (n_cars, 2) car body, ``vehicle.bogie_dofs`` (n_cars, 2) bogies; -1 = channel absent);
    ``ch`` (:class:`VerticalChannels`) holds the arrays it reads.
    """
    n_lanes = len(lanes)
    out_acc, out_bogie, out_force = outputs.carbody, outputs.bogie, outputs.wheel_force
    out_girder, out_rail = outputs.girder, outputs.rail
    body_dofs, bogie_dofs = vehicle.body_dofs, vehicle.bogie_dofs
    g_mid = girders.midspan_shape
    acc, force, q, qdd, u, elem, shp = ch.acc, ch.force, ch.q, ch.qdd, ch.u, ch.elem, ch.shp
    n_g, n_m = g_mid.shape
    for c in range(body_dofs.shape[0]):
        for k in range(2):
            db = body_dofs[c, k]
            dg = bogie_dofs[c, k]
            for lane in range(n_lanes):
                if db >= 0:
                    out_acc[out_i, c, k, lane] += acc[db * n_lanes + lane]
                if dg >= 0:
                    out_bogie[out_i, c, k, lane] += acc[dg * n_lanes + lane]
    for w in range(out_force.shape[1]):
        for lane in range(n_lanes):
            out_force[out_i, w, lane] += force[w * n_lanes + lane]
    for g in range(n_g):
        for lane in range(n_lanes):
            zm = 0.0
            am = 0.0
            for m in range(n_m):
                zm += g_mid[g, m] * q[(g * n_m + m) * n_lanes + lane]
                am += g_mid[g, m] * qdd[(g * n_m + m) * n_lanes + lane]
            out_girder[out_i, g, 0, lane] += zm
            out_girder[out_i, g, 1, lane] += am
            # modal accelerations after the two mid-span channels when the caller allocates room for them (the deck
            # acceleration along the girder is formed from them in the post-processing)
            for m in range(out_girder.shape[2] - 2):
                out_girder[out_i, g, 2 + m, lane] += qdd[(g * n_m + m) * n_lanes + lane]
    e = elem[0]
    for lane in range(n_lanes):
        zr = 0.0
        for k in range(4):
            zr += shp[0, k] * u[(2 * e + k) * n_lanes + lane]
        out_rail[out_i, lane] += zr


@jit_noalias
def scale_block(outputs, out_i, inv):
    """Divide block ``out_i`` of every output channel by its number of samples (``inv`` = 1 / count)."""
    for a in (outputs.carbody, outputs.bogie, outputs.girder):
        blk = a[out_i].ravel()
        for i in range(blk.shape[0]):
            blk[i] *= inv
    for a in (outputs.wheel_force[out_i].ravel(), outputs.rail[out_i]):
        for i in range(a.shape[0]):
            a[i] *= inv


@jit_noalias
def spatial_record(lanes, vehicle, girders, ch, out_i, outputs):
    """Add the current output values of every run lane to block ``out_i`` (docs/spatial.md, 'Outputs'); ``ch``
    (:class:`SpatialChannels`) holds the arrays it reads, ``outputs`` has the lane as last axis."""
    n_lanes = len(lanes)
    nr = 2 * n_lanes
    acc, qy, shift, q, qdd, uz, elem, shp = ch.acc, ch.qy, ch.shift, ch.q, ch.qdd, ch.uz, ch.elem, ch.shp
    out_body, out_lat, out_bogie, out_qy = outputs.carbody, outputs.carbody_lateral, outputs.bogie, outputs.wheel_forces
    out_girder, out_rail, out_shift = outputs.girder, outputs.rail, outputs.wheelset_shift
    mass = vehicle.mass
    n_cars, nd = mass.shape
    g_mid = girders.midspan_shape
    n_g, n_m = g_mid.shape
    for c in range(n_cars):
        base = c * nd
        for lane in range(n_lanes):
            out_body[out_i, c, 0, lane] += acc[(base + 1) * n_lanes + lane]
            out_body[out_i, c, 1, lane] += acc[(base + 3) * n_lanes + lane]
            out_lat[out_i, c, 0, lane] += acc[(base + 0) * n_lanes + lane]
            out_lat[out_i, c, 1, lane] += acc[(base + 2) * n_lanes + lane]
            out_lat[out_i, c, 2, lane] += acc[(base + 4) * n_lanes + lane]
            out_bogie[out_i, c, 0, lane] += acc[(base + 5 + 1) * n_lanes + lane]
            out_bogie[out_i, c, 1, lane] += acc[(base + 10 + 1) * n_lanes + lane]
    for i in range(out_qy.shape[1]):
        for lane in range(n_lanes):
            out_qy[out_i, i, lane] += qy[i * n_lanes + lane]
    for w in range(out_shift.shape[1]):
        for lane in range(n_lanes):
            out_shift[out_i, w, lane] += shift[w * n_lanes + lane]
    for g in range(n_g):
        for lane in range(n_lanes):
            zm = 0.0
            am = 0.0
            for m in range(n_m):
                zm += g_mid[g, m] * q[(g * n_m + m) * nr + 2 * lane]
                am += g_mid[g, m] * qdd[(g * n_m + m) * nr + 2 * lane]
            out_girder[out_i, g, 0, lane] += zm
            out_girder[out_i, g, 1, lane] += am
            # modal accelerations after the mid-span channels when the caller allocates room (deck along the girder)
            for m in range(out_girder.shape[2] - 2):
                out_girder[out_i, g, 2 + m, lane] += qdd[(g * n_m + m) * nr + 2 * lane]
    for lane in range(n_lanes):
        out_rail[out_i, lane] += rail_at(shp, 0, elem[0], uz, 2 * lane, nr)


@jit_noalias
def scale_spatial_block(outputs, out_i, inv):
    """Divide block ``out_i`` of every output channel by its number of samples."""
    for a in (outputs.carbody, outputs.carbody_lateral, outputs.bogie, outputs.girder):
        blk = a[out_i].ravel()
        for i in range(blk.shape[0]):
            blk[i] *= inv
    for a in (outputs.wheel_forces[out_i].ravel(), outputs.wheelset_shift[out_i].ravel(), outputs.rail[out_i]):
        for i in range(a.shape[0]):
            a[i] *= inv
