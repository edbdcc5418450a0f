"""The spatial (vertical + lateral) train-track-bridge kernel: the time loop that sequences the stages
(docs/spatial.md, section 'Coupled spatial model').

The stages are the vertical kernel's (:mod:`settlecheck._kernels.rail`, :mod:`settlecheck._kernels.girder`,
:mod:`settlecheck._kernels.vehicle`, :mod:`settlecheck._kernels.record`): the two rails are two *lanes* of
those stages, once for vertical bending (on the girders) and once for lateral bending (on laterally rigid
supports), each with its own banded Newmark factor. One step from t_n to t_{n+1}:

1. both rail windows move by whole fastener bays with the train; the vertical rails of the entering bay rest on
   the girders, the lateral ones at rest on the ground;
2. the 35-DOF cars and the girder modes (explicit, Zhai), the Maxwell (series joint) damper states by their
   exact exponential update at the mean velocity of the step;
3. element and Hermite shape functions under each wheelset (both rails);
4. girder motion under the seats of both rails and the pad loads (vertical); the lateral seats stand on rigid
   ground (laterally rigid girders, stated in docs/spatial.md);
5. vertical and lateral Newmark steps of both rails without the wheel loads
   (:func:`~settlecheck._kernels.rail.rail_free_step_2` for one run, else
   :func:`~settlecheck._kernels.rail.rail_free_step` on the rail lanes);
6. the wheel-rail forces (:func:`~settlecheck._kernels.contact_spatial.spatial_contact`), added to both rail
   steps; the Newmark updates;
7. the girder modal accelerations from the pads of both rails
   (:func:`~settlecheck._kernels.girder.two_rail_girder_accelerations`); suspension, Maxwell and contact forces
   on the cars;
8. block-averaged outputs.

Lanes: one call advances ``L = len(lanes)`` runs that share the train, speed, line and numerics and differ only
in their excitation (docs/kernels.md, 'Lanes'). Car, damper and contact arrays hold ``L`` lanes innermost; rail,
seat and girder arrays ``2 L`` rail lanes (lane 2 l + s = rail s of run l; the stages run on ``lanes + lanes``);
the excitation grid four components per run (4 l + c). Lanes never mix: lane l computes what a one-lane call
with its excitation computes (to rounding).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from settlecheck._kernels import STATUS_NON_FINITE, STATUS_OK, STATUS_WINDOW, jit_noalias
from settlecheck._kernels.contact_spatial import (
    N_EXCITATION,
    N_TABLE_COLUMNS,
    ContactKinematics,
    SpatialContactWork,
    spatial_contact,
)
from settlecheck._kernels.girder import Seats, enter_on_girders, pad_loads, seat_motion, two_rail_girder_accelerations
from settlecheck._kernels.rail import (
    newmark_coefficients,
    rail_free_step,
    rail_free_step_2,
    rail_update,
    shift_window,
    wheel_shape_functions,
)
from settlecheck._kernels.record import SpatialChannels, scale_spatial_block, spatial_record
from settlecheck._kernels.vehicle import maxwell_update, spatial_vehicle_accelerations, zhai_predict

__all__ = ["N_EXCITATION", "N_TABLE_COLUMNS", "ONE_LANE", "SpatialWork", "spatial_kernel"]

ONE_LANE = (0,)
"""Lane tuple of the elementwise stages on arrays without lanes (the cars, the girder modes)."""


class SpatialWork(NamedTuple):
    """Work arrays of the spatial kernel (flat, lanes innermost: ``L`` runs, ``2 L`` rail lanes; each its own
    allocation).

    Attributes
    ----------
    acc, acc_prev, x_new, v_new : ndarray (n_cars * 35 * L,)
        Car accelerations at t_{n+1} and t_n, predicted displacements and velocities.
    qdd, qdd_prev, q_new, qd_new : ndarray (n_girders * n_modes * 2 L,)
        Modal accelerations at t_{n+1} and t_n, predicted modal coordinates and velocities.
    fext_z, fext_y, yz, yy, wbuf : ndarray (n_dof * 2 L,)
        Rail loads, rail step solutions (vertical, lateral) and the Newmark predictor.
    seats_z, seats_y : Seats
        Girder motion and forces at the vertical and the lateral (rigid ground) seats.
    contact : SpatialContactWork
        Contact forces and work space.
    """

    acc: np.ndarray
    acc_prev: np.ndarray
    x_new: np.ndarray
    v_new: np.ndarray
    qdd: np.ndarray
    qdd_prev: np.ndarray
    q_new: np.ndarray
    qd_new: np.ndarray
    fext_z: np.ndarray
    fext_y: np.ndarray
    yz: np.ndarray
    yy: np.ndarray
    wbuf: np.ndarray
    seats_z: Seats
    seats_y: Seats
    contact: SpatialContactWork


@jit_noalias
def spatial_work(lanes, vehicle, rails, girders, n_fast_win):
    """Allocate the work arrays (:class:`SpatialWork`) of ``L = len(lanes)`` runs; the normal-force warm start is
    the static load [N]."""
    n_lanes = len(lanes)
    nr = 2 * n_lanes
    n = rails.vertical.factor.lower.shape[1]
    n_v = vehicle.mass.size * n_lanes
    n_q = girders.modal_mass.size * nr
    n_ws = vehicle.ws_dof.shape[0]
    n_s = n_fast_win * nr
    normal = np.empty(n_ws * 2 * n_lanes)
    for i in range(n_ws * 2):
        for lane in range(n_lanes):
            normal[i * n_lanes + lane] = vehicle.static_load[i]
    contact = SpatialContactWork(
        normal,
        np.zeros(n_v),
        np.zeros(n_ws * 4 * n_lanes),
        np.zeros(n_ws * n_lanes),
        np.zeros(8),
        np.zeros(2 * n_ws * n_lanes),
        np.zeros(2 * rails.vertical.factor.half + 4),
        np.zeros(2 * rails.lateral.factor.half + 4),
        np.zeros(4 * n_lanes),
        np.zeros(n_ws, dtype=np.int64),
        np.zeros((n_ws, 4)),
    )
    seats_z = Seats(np.zeros(n_s), np.zeros(n_s), np.zeros(n_s), np.zeros(n_q))
    seats_y = Seats(np.zeros(n_s), np.zeros(n_s), np.zeros(n_s), np.zeros(nr))
    return SpatialWork(
        np.zeros(n_v),
        np.zeros(n_v),
        np.zeros(n_v),
        np.zeros(n_v),
        np.zeros(n_q),
        np.zeros(n_q),
        np.zeros(n_q),
        np.zeros(n_q),
        np.zeros(n * nr),
        np.zeros(n * nr),
        np.zeros(n * nr),
        np.zeros(n * nr),
        np.zeros(n * nr),
        seats_z,
        seats_y,
        contact,
    )


@jit_noalias
def _advance_windows(rail_lanes, rails, girders, x_lead, x0, fast0, motion, state, work):
    """Shift both rail windows of every rail lane by whole bays until the leading wheelset is back at its place;
    returns the new rear end x0 [m] and first fastener."""
    rz = rails.vertical
    n_fast_win = work.seats_z.zb.shape[0] // len(rail_lanes)
    shift_dofs = 2 * rz.elements_per_bay
    while x_lead - x0 > motion.lead_offset + rz.spacing:
        shift_window(rail_lanes, state.rail_z, shift_dofs)
        shift_window(rail_lanes, state.rail_y, shift_dofs)
        x0 += rz.spacing
        fast0 += 1
        front = fast0 + n_fast_win - 1
        enter_on_girders(rail_lanes, girders, rz, front, state.q, state.qd, work.qdd, state.rail_z)
    return x0, fast0


@jit_noalias
def _free_steps(rail_lanes, rails, nm, state, work):
    """Vertical and lateral rail steps without the wheel loads of every rail lane, into ``work.yz``, ``work.yy``
    (one run: the two-rail step with both substitutions in registers)."""
    if len(rail_lanes) == 2:
        rail_free_step_2(rails.vertical.factor, nm, state.rail_z, work.wbuf, work.yz, work.fext_z)
        rail_free_step_2(rails.lateral.factor, nm, state.rail_y, work.wbuf, work.yy, work.fext_y)
    else:
        rail_free_step(rail_lanes, rails.vertical.factor, nm, state.rail_z, work.wbuf, work.yz, work.fext_z)
        rail_free_step(rail_lanes, rails.lateral.factor, nm, state.rail_y, work.wbuf, work.yy, work.fext_y)


@jit_noalias
def spatial_kernel(lanes, vehicle, contact, rails, girders, excitation, motion, state, outputs, fail):
    """Run ``motion.n_steps`` steps of ``L = len(lanes)`` spatial runs; block-averaged outputs every
    ``motion.dec`` steps.

    Units: SI throughout (m, s, kg, N, rad). Arguments are the records of :mod:`settlecheck.model.kernel_records`:
    :class:`~settlecheck.model.kernel_records.SpatialVehicle`,
    :class:`~settlecheck.model.kernel_records.SpatialContact`, :class:`~settlecheck.model.kernel_records.SpatialRails`
    (vertical and lateral bending), :class:`~settlecheck.model.kernel_records.Girders` (per rail),
    :class:`~settlecheck.model.kernel_records.Excitation` (:data:`N_EXCITATION` components per run per grid point),
    :class:`~settlecheck.model.kernel_records.Motion`, :class:`~settlecheck.model.kernel_records.SpatialState`
    (updated in place), :class:`~settlecheck.model.kernel_records.SpatialOutputs`. ``fail`` receives
    (step, wheelset, lane). Returns a status code.
    """
    rail_lanes = lanes + lanes  # rail lane 2 l + s: rail s of run l
    rz, ry = rails.vertical, rails.lateral
    dt, gamma = motion.dt, rz.gamma
    n = rz.factor.lower.shape[1]
    n_fast_win = (n - 2) // (2 * rz.elements_per_bay) + 1
    nm = newmark_coefficients(dt, gamma, rz.beta)
    half = max(rz.factor.half, ry.factor.half)
    work = spatial_work(lanes, vehicle, rails, girders, n_fast_win)
    cw = work.contact
    wheel_offset = vehicle.ws_offset
    # initial accelerations: the contact forces of the initial (static) state
    if wheel_shape_functions(motion.x_lead0, motion.x0, wheel_offset, rz.element_length, n, half, cw.elem, cw.shp) >= 0:
        fail[0] = 0
        return STATUS_WINDOW
    kin0 = ContactKinematics(state.x_veh, state.v_veh, state.rail_z.u.copy(), state.rail_y.u.copy(), state.rail_y)
    spatial_contact(lanes, vehicle, contact, excitation, rails, nm, motion.x_lead0, motion, kin0, cw, 0.0)
    spatial_vehicle_accelerations(lanes, vehicle, state.x_veh, state.v_veh, state.maxwell, cw.gen, work.acc)
    kin = ContactKinematics(work.x_new, work.v_new, work.yz, work.yy, state.rail_y)
    channels = SpatialChannels(work.acc, cw.qy, cw.shift, state.q, work.qdd, state.rail_z.u, cw.elem, cw.shp)
    x0, fast0 = motion.x0, motion.fast0
    out_i = 0
    blk = 0
    n_out = outputs.wheel_forces.shape[0]
    inv_dec = 1.0 / motion.dec
    for step in range(motion.n_steps):
        x_lead = motion.x_lead0 + motion.speed * (step + 1) * dt
        if x_lead - x0 > motion.lead_offset + rz.spacing:
            x0, fast0 = _advance_windows(rail_lanes, rails, girders, x_lead, x0, fast0, motion, state, work)
        if fast0 + n_fast_win > girders.fast_girder.shape[0] or fast0 < 0:
            fail[0] = step
            return STATUS_WINDOW
        psi = 0.5 if step > 0 else 0.0
        zhai_predict(ONE_LANE, state.x_veh, state.v_veh, work.acc, work.acc_prev, psi, dt, work.x_new, work.v_new)
        zhai_predict(ONE_LANE, state.q, state.qd, work.qdd, work.qdd_prev, psi, dt, work.q_new, work.qd_new)
        if vehicle.maxwell_b.shape[1] > 0:
            maxwell_update(lanes, vehicle, state.v_veh, work.v_new, state.maxwell, dt)
        w_out = wheel_shape_functions(x_lead, x0, wheel_offset, rz.element_length, n, half, cw.elem, cw.shp)
        if w_out >= 0:
            fail[0] = step
            fail[1] = w_out
            return STATUS_WINDOW
        seat_motion(rail_lanes, girders, fast0, work.q_new, work.qd_new, work.seats_z)
        pad_loads(rail_lanes, rz, nm, state.rail_z, work.seats_z, work.fext_z)
        pad_loads(rail_lanes, ry, nm, state.rail_y, work.seats_y, work.fext_y)  # on rigid ground: z_b = 0
        _free_steps(rail_lanes, rails, nm, state, work)
        cw.gen[:] = 0.0
        st, w_bad, lane_bad = spatial_contact(
            lanes, vehicle, contact, excitation, rails, nm, x_lead, motion, kin, cw, 1.0
        )
        if st != STATUS_OK:
            fail[0] = step
            fail[1] = w_bad
            fail[2] = lane_bad
            return st
        rail_update(rail_lanes, state.rail_z, work.yz, dt, gamma, nm)
        rail_update(rail_lanes, state.rail_y, work.yy, dt, gamma, nm)
        work.qdd_prev[:] = work.qdd
        two_rail_girder_accelerations(
            rail_lanes, girders, rz, fast0, state.rail_z, work.seats_z, work.q_new, work.qd_new, work.qdd
        )
        state.q[:] = work.q_new
        state.qd[:] = work.qd_new
        work.acc_prev[:] = work.acc
        spatial_vehicle_accelerations(lanes, vehicle, work.x_new, work.v_new, state.maxwell, cw.gen, work.acc)
        state.x_veh[:] = work.x_new
        state.v_veh[:] = work.v_new
        lane_bad = _first_non_finite(lanes, state.rail_z.u, state.rail_y.u, work.acc, vehicle.ws_dof, n)
        if lane_bad >= 0:
            fail[0] = step
            fail[2] = lane_bad
            return STATUS_NON_FINITE
        if out_i < n_out:
            spatial_record(lanes, vehicle, girders, channels, out_i, outputs)
            blk += 1
            if blk == motion.dec:
                scale_spatial_block(outputs, out_i, inv_dec)
                blk = 0
                out_i += 1
    return STATUS_OK


@jit_noalias
def _first_non_finite(lanes, uz, uy, acc, ws_dof, n):
    """The divergence probe: the first lane whose rail or car values turned non-finite, or -1."""
    n_lanes = len(lanes)
    nr = 2 * n_lanes
    for lane in range(n_lanes):
        if not (
            math.isfinite(uz[2 * lane])
            and math.isfinite(uy[(n // 2) * nr + 2 * lane])
            and math.isfinite(acc[lane])
            and math.isfinite(acc[ws_dof[0] * n_lanes + lane])
        ):
            return lane
    return -1
