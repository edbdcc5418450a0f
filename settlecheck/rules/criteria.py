"""Dynamic rules as criteria for the sweep: picklable objects with ``value(result, zone)`` [SI].

The analysis layer only sees this small interface (id, limit, applicability, value), so it does not
depend on how rules are stored or which plugin supplies an index.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from settlecheck.analysis.context import extended_zone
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
    companion_of : str or None
        For a companion criterion, the id of the rule it accompanies: the same rule evaluated at another
        car-body measuring point, reported beside it but never part of the verdict.
    """

    active: ActiveRule
    index_fn: object
    girder_frequencies: np.ndarray
    companion_of: str | None = None
    deck_points: object = None
    """:class:`settlecheck.analysis.deck.DeckPoints` of the line, for the deck acceleration along the deck."""

    @property
    def id(self) -> str:
        """Rule id."""
        return self.active.id

    @property
    def limit_si(self) -> float:
        """Limit [SI] after overrides."""
        return self.active.limit_si

    def applies(self, speed: float, track_type: str) -> bool:
        """Whether the criterion is evaluated at speed [m/s] on a track type: the rule applies and its limit is known
        there (a rule whose limit is unknown at the speed is not evaluated, see
        :meth:`settlecheck.rules.model.Rule.limit_known_at`)."""
        r = self.active.rule
        return r.applies_to(speed, track_type) and r.limit_known_at(speed)

    def record_zone(self, zone: tuple[float, float], speed: float) -> tuple[float, float]:
        """The zone [m] the rule is evaluated on at ``speed`` [m/s]: ``zone`` extended about its centre to the
        rule's minimum record (:meth:`settlecheck.rules.model.Rule.min_record`); ``zone`` for a rule without one."""
        return extended_zone(zone, self.active.rule.min_record(speed))

    def value(self, res, zone) -> float:
        """Index value [SI] over ``zone`` [m], extended to the rule's minimum record (:meth:`record_zone`)."""
        speed = getattr(res, "speed", None)
        if speed is not None:
            zone = self.record_zone(zone, speed)
        ctx = {"girder_frequencies": self.girder_frequencies, "deck_points": self.deck_points}
        return float(self.index_fn(res, zone, self.active.rule, ctx))

    def passes(self, value_si: float) -> bool:
        """Limit check."""
        return self.active.rule.passes(value_si, self.active.limit_si)


MEASURING_POINTS = ("bogie", "centre")
"""Car-body measuring points reported side by side: over the bogie centres and at the car-body centre."""


def companion_id(rule_id: str, location: str) -> str:
    """Id of the companion of ``rule_id`` at ``location`` (e.g. ``CN.TB10621.CB_AZ@centre``)."""
    return f"{rule_id}@{location}"


def _companions(a: ActiveRule) -> list[ActiveRule]:
    """The rule at the measuring points it does not use (both for a rule on the worst of them), for an index whose
    value depends on the measuring point (:attr:`settlecheck.analysis.catalogue.IndexEntry.location_dependent`)."""
    entry = a.index_entry
    if entry is None or not entry.location_dependent:
        return []
    return [
        dataclasses.replace(a, rule=dataclasses.replace(a.rule, id=companion_id(a.id, loc), location=loc))
        for loc in MEASURING_POINTS
        if loc != a.rule.location
    ]


def criteria_for_line(
    registry, active: list[ActiveRule], girder_frequencies: np.ndarray, companions: bool = True, deck_points=None
) -> list[Criterion]:
    """Criteria of every dynamic rule (static and not-evaluated rules are handled separately).

    With ``companions``, every car-body floor rule is followed by its companions at the other measuring
    points (:data:`MEASURING_POINTS`), so that the threshold is known at both; the verdict uses only the
    rule's own location.
    """
    out = []
    for a in active:
        if a.kind != "dynamic":
            continue
        fn = registry.indices[a.rule.index]
        out.append(Criterion(a, fn, girder_frequencies, deck_points=deck_points))
        if companions:
            out.extend(
                Criterion(c, fn, girder_frequencies, companion_of=a.id, deck_points=deck_points) for c in _companions(a)
            )
    return out
