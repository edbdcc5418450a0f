"""Superposition of run outputs: r(t; d) = r0(t) + d g(t) (docs/theory.md, "Superposition and threshold search").

The track-bridge system is linear and the contact only weakly nonlinear, so every output channel of a
run at settlement d is, to a very good approximation, the run without settlement plus d times the
per-unit-settlement response g = (r(d_ref) - r(0)) / d_ref of the smooth track. The combination is lazy:
an index only pays for the channels it reads.
"""

from __future__ import annotations

import numpy as np

from settlecheck.analysis import indices as ix
from settlecheck.analysis.simulate import SimulationResult

CHANNELS = ("carbody_acc", "bogie_acc", "wheel_force", "girder_disp", "girder_acc", "rail_disp")
LATERAL_CHANNELS = ("wheel_lateral_force", "carbody_lat_acc", "wheelset_shift")
"""Channels of a spatial result (:class:`settlecheck.analysis.spatial_simulate.SpatialResult`), superposed alike."""


class UnitResponse(dict):
    """g(t) per channel [channel unit per m of settlement], with a cache of filtered channels and zone masks
    shared by every :class:`Combined` built on it (so filters run once per channel, not once per d)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.cache: dict = {}

    def filtered_pair(self, base: SimulationResult, channel: str, spec) -> tuple[np.ndarray, np.ndarray]:
        """(filter(r0), filter(g)) of ``channel`` under ``spec`` for the base run ``base``."""
        key = ("filter", id(base), channel, spec)
        if key not in self.cache:
            fs = ix.sample_rate(base.t)
            pair = (ix.apply_filter(getattr(base, channel), fs, spec), ix.apply_filter(self[channel], fs, spec))
            self.cache[key] = (base, pair)  # the base is kept alive, so its id stays unique
        return self.cache[key][1]

    def zone_pair(self, base: SimulationResult, channel: str, zone, spec, location: str):
        """(r0 samples, g samples, columns) of the filtered ``channel`` inside the zone (see
        :func:`settlecheck.analysis.indices.select_zone`), selected once per base run."""
        key = ("select", id(base), channel, tuple(zone), spec, location)
        if key not in self.cache:
            f0, fg = self.filtered_pair(base, channel, spec)
            a, cols = ix.select_zone(base, f0, channel, zone, location)
            b, _ = ix.select_zone(base, fg, channel, zone, location)
            self.cache[key] = (base, (a, b, cols))
        return self.cache[key][1]

    def unloading_pair(self, base: SimulationResult, zone, spec) -> tuple[np.ndarray, np.ndarray]:
        """((P0 - P_r0) / P0, -P_g / P0) of the wheel-force samples inside the zone, computed once per base run."""
        key = ("unloading", id(base), tuple(zone), spec)
        if key not in self.cache:
            a, b, wheel = self.zone_pair(base, "wheel_force", zone, spec, "bogie")
            p0 = base.static_load[wheel]
            self.cache[key] = (base, ((p0 - a) / p0, -b / p0))
        return self.cache[key][1]

    def zone_masks(self, base: SimulationResult, zone) -> tuple[np.ndarray, np.ndarray]:
        """Zone masks of the base run (they do not depend on d)."""
        key = ("zone", id(base), tuple(zone))
        if key not in self.cache:
            self.cache[key] = (base, ix.zone_masks(base, zone))
        return self.cache[key][1]


def unit_response(smooth_ref: SimulationResult, smooth_zero: SimulationResult, d_ref: float) -> UnitResponse:
    """g(t) per channel [channel unit per m of settlement]."""
    chans = CHANNELS + tuple(c for c in LATERAL_CHANNELS if hasattr(smooth_ref, c))
    return UnitResponse({c: (getattr(smooth_ref, c) - getattr(smooth_zero, c)) / d_ref for c in chans})


class _Mixed:
    """Descriptor: channel ``name`` of a :class:`Combined` as r0 + d g, computed once on first access."""

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        value = getattr(obj._base, self.name) + obj._d * obj._g[self.name]
        obj.__dict__[self.name] = value
        return value


class Combined:
    """A result-like object whose channels are r0 + d g, computed on first access.

    Offers the attributes the indices read (t, x positions, channels, static load, offsets); channel units
    as in :class:`SimulationResult`.
    """

    carbody_acc = _Mixed()
    bogie_acc = _Mixed()
    wheel_force = _Mixed()
    girder_disp = _Mixed()
    girder_acc = _Mixed()
    rail_disp = _Mixed()
    wheel_lateral_force = _Mixed()
    carbody_lat_acc = _Mixed()
    wheelset_shift = _Mixed()

    def __init__(self, base: SimulationResult, g: dict, d: float):
        self._base, self._g, self._d = base, g, d
        self.t = base.t
        self.x_lead = base.x_lead
        self.static_load = base.static_load
        self.wheel_offset = base.wheel_offset
        self.car_centre_offset = base.car_centre_offset
        self.speed = base.speed

    wheel_x = SimulationResult.wheel_x
    car_x = SimulationResult.car_x

    def filtered(self, channel: str, spec) -> np.ndarray:
        """filter(r0) + d filter(g) of ``channel`` (the filter is linear); cached filters when g is a
        :class:`UnitResponse`."""
        if isinstance(self._g, UnitResponse):
            f0, fg = self._g.filtered_pair(self._base, channel, spec)
            return f0 + self._d * fg
        return ix.apply_filter(getattr(self, channel), ix.sample_rate(self.t), spec)

    def zone_samples(self, channel: str, zone, spec, location: str) -> tuple[np.ndarray, np.ndarray]:
        """(r0 + d g, columns) of the filtered ``channel``'s samples inside the zone; the selection is made
        once per base run when g is a :class:`UnitResponse`."""
        if isinstance(self._g, UnitResponse):
            a, b, cols = self._g.zone_pair(self._base, channel, zone, spec, location)
            return a + self._d * b, cols
        return ix.select_zone(self, self.filtered(channel, spec), channel, zone, location)

    def unloading_samples(self, zone, spec) -> np.ndarray:
        """(P0 - P) / P0 of the wheel-force samples inside the zone, as r0's ratio + d g's [-]."""
        if isinstance(self._g, UnitResponse):
            ra, rb = self._g.unloading_pair(self._base, zone, spec)
            return ra + self._d * rb
        p, wheel = self.zone_samples("wheel_force", zone, spec, "bogie")
        p0 = self.static_load[wheel]
        return (p0 - p) / p0

    def zone_masks(self, zone) -> tuple[np.ndarray, np.ndarray]:
        """Wheel and car zone masks (those of the base run: positions do not depend on d)."""
        if isinstance(self._g, UnitResponse):
            return self._g.zone_masks(self._base, zone)
        return ix._zone_mask(self.wheel_x(), zone), ix._zone_mask(self.car_x(), zone)
