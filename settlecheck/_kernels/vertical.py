"""The vertical train-track-bridge kernel: the time loop that sequences the stages (docs/theory.md, 'Vehicle
model', 'Rail and fasteners', 'Girders', 'Support stacks', 'Wheel–rail contact', 'Time integration').

One step from t_n to t_{n+1}:

1. the rail window moves by whole fastener bays with the train (:func:`~settlecheck._kernels.rail.shift_window`);
   the entering bay rests on the girders (:func:`~settlecheck._kernels.girder.enter_on_girders`, its support
   masses :func:`~settlecheck._kernels.girder.shift_supports`);
2. vehicles and girder modes: Zhai's explicit predictor, Eq. (T4)
   (:func:`~settlecheck._kernels.vehicle.zhai_predict`, psi = phi = 1/2, 0 on the first step);
3. element and Hermite shape functions under each wheel
   (:func:`~settlecheck._kernels.rail.wheel_shape_functions`);
4. the girder motion under the window seats (:func:`~settlecheck._kernels.girder.seat_motion`) and the rail
   load of the pads (:func:`~settlecheck._kernels.girder.pad_loads`) or, with support stacks, one Newmark step
   of the support masses (:func:`~settlecheck._kernels.girder.support_step`);
5. the rail step without wheel loads, Eqs. (T1), (T2) (:mod:`settlecheck._kernels.rail`: two-ended for one
   lane, the forward substitution only when the contact stage takes the back substitution, else by rows);
6. the wheel-rail forces, implicit in the rail, and the rail's Newmark update, Eqs. (C1)-(C5), (T3)
   (:func:`~settlecheck._kernels.contact.contact_update`; rigid contact
   :func:`~settlecheck._kernels.contact.rigid_wheel_contact`);
7. the seat forces on the girders and the modal accelerations, Eqs. (G1), (T5)
   (:func:`~settlecheck._kernels.girder.girder_accelerations`), the vehicle accelerations, Eqs. (V1), (T5);
8. block-averaged outputs (:func:`~settlecheck._kernels.record.record`).

Lanes: one call advances ``L`` runs that share the train, speed, line and numerics and differ only in their
excitation r(x) (the runs of a superposition group). Every per-run array is flat with the lane index
innermost and contiguous (``a[i * L + l]``); ``L`` is the length of the ``lanes`` tuple, a compile-time
constant, so the lane loops are unrolled and vectorised and ``L = 1`` compiles to the single-run code. Lanes
never mix: lane l of an L-lane call computes exactly what a one-lane call with lane l's excitation computes.

No aliasing: every stage is compiled with :func:`settlecheck._kernels.jit_noalias`, so no two array
arguments of one call may overlap while one of them is written; each work array is its own allocation.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from settlecheck._kernels import STATUS_NON_FINITE, STATUS_OK, STATUS_WINDOW, jit_noalias
from settlecheck._kernels.contact import ContactWork, contact_update, initial_wheel_forces, rigid_wheel_contact
from settlecheck._kernels.girder import (
    MAX_SUPPORT_MASSES,
    Seats,
    enter_on_girders,
    girder_accelerations,
    pad_loads,
    pad_seat_forces,
    seat_motion,
    shift_supports,
    stack_seat_forces,
    support_step,
)
from settlecheck._kernels.rail import (
    newmark_coefficients,
    rail_forward_lanes,
    rail_free_step,
    rail_free_step_twisted,
    rail_update,
    shift_window,
    wheel_shape_functions,
)
from settlecheck._kernels.record import VerticalChannels, record, scale_block
from settlecheck._kernels.vehicle import vehicle_accelerations, zhai_predict

__all__ = ["MAX_SUPPORT_MASSES", "VerticalWork", "simulate_kernel"]


class VerticalWork(NamedTuple):
    """Work arrays of the vertical kernel (flat, lanes innermost; each its own allocation).

    Attributes
    ----------
    acc, acc_prev, x_new, v_new : ndarray (n_cars * nd * L,)
        Vehicle accelerations at t_{n+1} and t_n [m/s^2, rad/s^2], predicted displacements and velocities.
    qdd, qdd_prev, q_new, qd_new : ndarray (n_girders * n_modes * L,)
        Modal accelerations at t_{n+1} and t_n, predicted modal coordinates and velocities.
    force, force_prev : ndarray (n_wheels * L,)
        Wheel-rail forces of the last two steps [N].
    fext, y, wbuf : ndarray (n_dof * L,)
        Rail load, rail step solution and Newmark predictor.
    elem, shp : ndarray (n_wheels,), (n_wheels, 4)
        Element and Hermite shape functions under each wheel.
    pl : ndarray (4 L,)
        Rows of the lane Newton of the contact.
    ring : ndarray (rows * L,)
        Contact corrections in flight (:func:`~settlecheck._kernels.contact.contact_update`).
    col_w : ndarray (2 half + 4,)
        Response column of one wheel [m/N].
    seats : Seats
        Girder motion and forces at the window seats.
    """

    acc: np.ndarray
    acc_prev: np.ndarray
    x_new: np.ndarray
    v_new: np.ndarray
    qdd: np.ndarray
    qdd_prev: np.ndarray
    q_new: np.ndarray
    qd_new: np.ndarray
    force: np.ndarray
    force_prev: np.ndarray
    fext: np.ndarray
    y: np.ndarray
    wbuf: np.ndarray
    elem: np.ndarray
    shp: np.ndarray
    pl: np.ndarray
    ring: np.ndarray
    col_w: np.ndarray
    seats: Seats


@jit_noalias
def vertical_work(lanes, vehicle, rail, girders, n_fast_win):
    """Allocate the work arrays (:class:`VerticalWork`); the contact warm start is the static load P0 [N]."""
    n_lanes = len(lanes)
    n = rail.factor.lower.shape[1]
    n_v = vehicle.mass.size * n_lanes
    n_q = girders.modal_mass.size * n_lanes
    n_w = vehicle.wheel_dof.shape[0]
    half = rail.factor.half
    ring_rows = 1  # rows of the contact corrections in flight (contact_update)
    while ring_rows < 2 * half + 4:
        ring_rows *= 2
    force = np.empty(n_w * n_lanes)  # warm start of the contact Newton iteration
    for w in range(n_w):
        for lane in range(n_lanes):
            force[w * n_lanes + lane] = vehicle.static_load[w]
    seats = Seats(
        np.zeros(n_fast_win * n_lanes), np.zeros(n_fast_win * n_lanes), np.zeros(n_fast_win * n_lanes), np.zeros(n_q)
    )
    return VerticalWork(
        np.zeros(n_v),
        np.zeros(n_v),
        np.zeros(n_v),
        np.zeros(n_v),
        np.zeros(n_q),
        np.zeros(n_q),
        np.zeros(n_q),
        np.zeros(n_q),
        force,
        np.zeros(n_w * n_lanes),
        np.zeros(n * n_lanes),
        np.zeros(n * n_lanes),
        np.zeros(n * n_lanes),
        np.zeros(n_w, dtype=np.int64),
        np.zeros((n_w, 4)),
        np.zeros(4 * n_lanes),
        np.zeros(ring_rows * n_lanes),
        np.zeros(2 * half + 4),
        seats,
    )


@jit_noalias
def _advance_window(lanes, rail, girders, layered, x_lead, x0, fast0, motion, state, work):
    """Shift the rail window (and the support masses) by whole bays until the leading wheel is back at its
    place in the window; returns the new rear end x0 [m] and first fastener."""
    n_fast_win = work.seats.zb.shape[0] // len(lanes)
    while x_lead - x0 > motion.lead_offset + rail.spacing:
        shift_window(lanes, state.rail, 2 * rail.elements_per_bay)
        x0 += rail.spacing
        fast0 += 1
        front = fast0 + n_fast_win - 1
        enter_on_girders(lanes, girders, rail, front, state.q, state.qd, work.qdd, state.rail)
        if layered:
            shift_supports(lanes, girders, front, state.q, state.qd, work.qdd, state.supports)
    return x0, fast0


@jit_noalias
def simulate_kernel(lanes, vehicle, rail, girders, supports, excitation, motion, state, outputs, fail):  # noqa: C901 -- the step's sequence of stages, with its branches for lanes, contact and stacks
    """Run ``motion.n_steps`` steps of ``L = len(lanes)`` coupled runs; block-averaged outputs every
    ``motion.dec`` steps.

    Units: SI throughout (m, s, kg, N). Arguments are the records of :mod:`settlecheck.model.kernel_records`:
    :class:`~settlecheck.model.kernel_records.VerticalVehicle` (wheels front to rear; hertz_g = 0 is rigid
    contact, all wheels), :class:`~settlecheck.model.kernel_records.Rail`,
    :class:`~settlecheck.model.kernel_records.Girders`, :class:`~settlecheck.model.kernel_records.Supports`
    (with no stack carrying a mass the one-layer stages run and the support state is not touched),
    :class:`~settlecheck.model.kernel_records.Excitation`, :class:`~settlecheck.model.kernel_records.Motion`,
    :class:`~settlecheck.model.kernel_records.VerticalState` (updated in place),
    :class:`~settlecheck.model.kernel_records.VerticalOutputs`. ``fail`` receives (step, wheel, lane) on
    failure. Returns a status code.
    """
    n_lanes = len(lanes)
    dt = motion.dt
    n = rail.factor.lower.shape[1]
    n_fast_win = (n - 2) // (2 * rail.elements_per_bay) + 1
    n_fast_total = girders.fast_girder.shape[0]
    nm = newmark_coefficients(dt, rail.gamma, rail.beta)
    layered = False  # a loop, not n_masses.max(): numba's array reductions would load scipy.linalg with the kernel
    for i in range(supports.n_masses.shape[0]):
        layered = layered or supports.n_masses[i] > 0
    work = vertical_work(lanes, vehicle, rail, girders, n_fast_win)
    seats, rs, factor = work.seats, state.rail, rail.factor
    # the stages called every step take only the arrays they use (views of the work arrays)
    cw = ContactWork(
        work.elem, work.shp, work.x_new, work.y, work.ring, work.col_w, work.force, work.force_prev, work.pl
    )
    channels = VerticalChannels(work.acc, work.force, state.q, work.qdd, rs.u, work.elem, work.shp)
    rigid = vehicle.wheel_dof.shape[0] > 0 and vehicle.hertz_g[0] == 0.0  # G = 0: rigid contact (every wheel)
    # initial accelerations: the wheels carry the contact force of the initial state (zero at static equilibrium)
    if not initial_wheel_forces(lanes, vehicle, rail, excitation, motion, state, work):
        fail[0] = 0
        return STATUS_WINDOW
    vehicle_accelerations(lanes, vehicle, state.x_veh, state.v_veh, work.force, work.acc)
    work.force_prev[:] = work.force  # the first warm start is the initial force
    x0, fast0 = motion.x0, motion.fast0
    out_i = 0
    blk = 0
    n_out = outputs.wheel_force.shape[0]
    inv_dec = 1.0 / motion.dec
    for step in range(motion.n_steps):
        x_lead = motion.x_lead0 + motion.speed * (step + 1) * dt
        if x_lead - x0 > motion.lead_offset + rail.spacing:
            x0, fast0 = _advance_window(lanes, rail, girders, layered, x_lead, x0, fast0, motion, state, work)
        if fast0 + n_fast_win > n_fast_total or fast0 < 0:
            fail[0] = step
            return STATUS_WINDOW
        psi = 0.5 if step > 0 else 0.0
        zhai_predict(lanes, state.x_veh, state.v_veh, work.acc, work.acc_prev, psi, dt, work.x_new, work.v_new)
        zhai_predict(lanes, state.q, state.qd, work.qdd, work.qdd_prev, psi, dt, work.q_new, work.qd_new)
        w_out = wheel_shape_functions(
            x_lead, x0, vehicle.wheel_offset, rail.element_length, n, rail.factor.half, work.elem, work.shp
        )
        if w_out >= 0:
            fail[0] = step
            fail[1] = w_out
            return STATUS_WINDOW
        seat_motion(lanes, girders, fast0, work.q_new, work.qd_new, seats)
        if layered:
            support_step(lanes, rail, supports, state.supports, fast0, nm, dt, rs, seats, work.fext)
        else:
            pad_loads(lanes, rail, nm, rs, seats, work.fext)
        if n_lanes == 1:  # one chain of multiply-adds per substitution: solve from both ends at once
            rail_free_step_twisted(factor, nm, rs, work.wbuf, work.y, work.fext)
        elif not rigid:  # the back substitution goes with the contact and the update
            rail_forward_lanes(lanes, factor, nm, rs, work.wbuf, work.y, work.fext)
        else:  # the lanes of a row are independent already
            rail_free_step(lanes, factor, nm, rs, work.wbuf, work.y, work.fext)
        if not rigid:
            status = contact_update(lanes, vehicle, excitation, rail, x_lead, cw, rs, nm, motion, fail)
        else:
            status = rigid_wheel_contact(lanes, vehicle, excitation, rail, x_lead, state, work, nm, motion, fail)
            if status == STATUS_OK:
                rail_update(lanes, rs, work.y, dt, rail.gamma, nm)
        if status != STATUS_OK:
            fail[0] = step
            return status
        work.qdd_prev[:] = work.qdd
        if layered:
            stack_seat_forces(lanes, rail, supports, state.supports, fast0, rs, seats)
        else:
            pad_seat_forces(lanes, rail, rs, seats)
        girder_accelerations(lanes, girders, fast0, seats, work.q_new, work.qd_new, work.qdd)
        state.q[:] = work.q_new
        state.qd[:] = work.qd_new
        work.acc_prev[:] = work.acc
        vehicle_accelerations(lanes, vehicle, work.x_new, work.v_new, work.force, work.acc)
        state.x_veh[:] = work.x_new
        state.v_veh[:] = work.v_new
        for lane in range(n_lanes):
            if not (
                math.isfinite(rs.u[lane])
                and math.isfinite(rs.u[(n // 2) * n_lanes + lane])
                and math.isfinite(work.acc[lane])
            ):
                fail[0] = step
                fail[2] = lane
                return STATUS_NON_FINITE
        if out_i < n_out:
            record(lanes, vehicle, girders, channels, out_i, outputs)
            blk += 1
            if blk == motion.dec:
                scale_block(outputs, out_i, inv_dec)
                blk = 0
                out_i += 1
    return STATUS_OK
