"""Limits the code writes as constant + factor x P0 (GB/T 5599 wheelset lateral force H): the index is H over each
wheelset's own limit; per train the static axle loads P0 and the force limits they give, for the report to print H
and its limit in kN beside the ratio."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

UNIFORM_RTOL = 1e-9
"""Relative spread below which the wheelsets of a train share one limit [-]."""


@dataclass(frozen=True)
class AxleLoadLimit:
    """The force limit constant + factor x P0 of the wheelsets of one train under one rule.

    Attributes
    ----------
    rule_id, train : str
        The rule and the train.
    axle_load : tuple of float
        (lowest, highest) static axle load P0 of its wheelsets [N].
    limit : tuple of float
        (lowest, highest) force limit [N].
    uniform : bool
        Whether all its wheelsets share one limit (spread below :data:`UNIFORM_RTOL`).
    """

    rule_id: str
    train: str
    axle_load: tuple[float, float]
    limit: tuple[float, float]
    uniform: bool


def wheelset_axle_loads(study) -> dict[str, np.ndarray]:
    """Static axle load P0 of every wheelset of every train {label: (n_wheelsets,)} [N]: the spatial train's
    wheel loads (the runs' own), or for the vertical model twice the static wheel load of each car."""
    ctx = study.context
    out = {}
    for t in ctx.rp.trains:
        label = t.spec.name
        if label in (ctx.spatial or {}):
            out[label] = np.asarray(ctx.spatial[label][0].static_load).reshape(-1, 2).sum(axis=1)
        else:
            cars = t.vehicle.car_sequence(t.spec.cars)
            out[label] = np.array([2.0 * c.static_wheel_load for c in cars for _ in range(4)])
    return out


def axle_load_limits(study) -> tuple[AxleLoadLimit, ...]:
    """Per rule with a limit constant + factor x P0 and per train: the range of P0 and of the force limit [N]."""
    rules = [a for a in study.rules if a.rule.limit_constant is not None]
    if not rules:
        return ()
    loads = wheelset_axle_loads(study)
    out = []
    for a in rules:
        for train, p0 in loads.items():
            lim = a.rule.limit_constant + a.rule.limit_axle_load_factor * p0
            out.append(
                AxleLoadLimit(
                    a.id,
                    train,
                    (float(p0.min()), float(p0.max())),
                    (float(lim.min()), float(lim.max())),
                    bool(np.ptp(lim) <= UNIFORM_RTOL * lim.max()),
                )
            )
    return tuple(out)
