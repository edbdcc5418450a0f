"""Dynamic rules as criteria for the sweep: picklable objects with ``value(result, zone)`` [SI].

The analysis layer only sees this small interface (id, limit, applicability, value), so it does not
depend on how rules are stored or which plugin supplies an index.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from settlecheck.rules.evaluate import ActiveRule


@dataclass(frozen=True)
class Criterion:
    """One dynamic rule ready for evaluation.

    Attributes
    ----------
    active : ActiveRule
    index_fn : callable
        (result, zone, rule, ctx) -> value [SI].
    girder_frequencies : ndarray
        (n_girders, n_modes) [Hz] of the line, for frequency-dependent filters.
    """

    active: ActiveRule
    index_fn: object
    girder_frequencies: np.ndarray

    @property
    def id(self) -> str:
        """Rule id."""
        return self.active.id

    @property
    def limit_si(self) -> float:
        """Limit [SI] after overrides."""
        return self.active.limit_si

    def applies(self, speed: float, track_type: str) -> bool:
        """Applicability at speed [m/s] on a track type."""
        return self.active.rule.applies_to(speed, track_type)

    def value(self, res, zone) -> float:
        """Index value [SI]."""
        return float(self.index_fn(res, zone, self.active.rule, {"girder_frequencies": self.girder_frequencies}))

    def passes(self, value_si: float) -> bool:
        """Limit check."""
        return self.active.rule.passes(value_si, self.active.limit_si)


def criteria_for_line(registry, active: list[ActiveRule], girder_frequencies: np.ndarray) -> list[Criterion]:
    """Criteria of every dynamic rule (static and not-evaluated rules are handled separately)."""
    return [Criterion(a, registry.indices[a.rule.index], girder_frequencies) for a in active if a.kind == "dynamic"]
