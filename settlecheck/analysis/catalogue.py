"""The index catalogue: one frozen record per index a rule file may name (docs/architecture.md, "Index catalogue").

Everything the rule registry, the criteria, the rule evaluation, the study's results, the report and the
monitoring screening need to know about an index is a field of its :class:`IndexEntry`: the function that computes
it, its SI unit, how it is evaluated (on a time history, on the settlement vector, ...), whether it needs the spatial
model, whether it depends on the car-body measuring point, the time-history channel of its figure, its vectorised
screening form and which rule parameters its function takes. A new index is added here (with its function in
:mod:`settlecheck.analysis.indices` and its entry in a rule file) and nowhere else.

The catalogue is an immutable value (:class:`Catalogue`); :data:`CATALOGUE` is the shipped one. Who needs another
(a test, a plugin host) builds a copy with :meth:`Catalogue.with_entry` and passes it on
(:meth:`settlecheck.rules.registry.RuleRegistry.discover`); there is no global registry to mutate.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from types import MappingProxyType

from settlecheck.analysis import indices as ix

RECORD = "record"
"""Evaluation on the time history of a run (a dynamic index)."""
SETTLEMENT = "settlement"
"""A static check on the support settlement vector [m]."""
BEAM_END = "beam-end"
"""A static beam-end rotation check under the settlement and the code's live load."""
LINE_SURVEY = "line-survey"
"""A static check on the surveyed settlements of a line (``settlecheck monitor`` only; a study does not evaluate
it)."""
EMBANKMENT = "embankment"
"""A static check of the embankment-abutment transition on the settled track bed next to the abutments
(:mod:`settlecheck.rules.transition`; its own critical embankment settlement, outside the pier's)."""
NO_MODEL = "none"
"""No model of this project evaluates the index (it needs a degree of freedom neither model has)."""
TWIST = "twist"
"""A static check on the cross level of the deformed track over the rule's base length
(:mod:`settlecheck.analysis.twist`)."""
EVALUATIONS = (RECORD, SETTLEMENT, BEAM_END, LINE_SURVEY, EMBANKMENT, NO_MODEL, TWIST)

RULE_ARGUMENTS = ("location", "filter", "practice", "segments", "axle_load_limit", "deck")
"""The rule parameters an index function may take (:attr:`IndexEntry.arguments`); the rules layer binds each to
keyword arguments (:class:`settlecheck.rules.registry.CatalogueIndex`): ``location`` -> ``location``
(car-body measuring point), ``filter`` -> ``filt`` (:class:`~settlecheck.analysis.indices.FilterSpec`),
``practice`` -> ``practice`` (:class:`~settlecheck.analysis.statistics.Practice`), ``segments`` ->
``segment_s``, ``overlap``, ``window`` (Sperling segments), ``axle_load_limit`` -> ``constant`` [N], ``factor``
[-] (a limit constant + factor x P0), ``deck`` -> ``filt`` at mid-span or ``along`` (deck points and mode
selection) along the deck."""

ANY_SAMPLING = ("time", "distance", "sliding-mean", "window-peaks")
"""The samplings of the general statistics (docs/evaluation.md)."""

SIGNALS = ("car body", "wheel", "wheelset", "girder", "")
"""Where an index's signal is taken ("" for the static checks)."""

FIGURES = ("carbody", "wheel_unloading", "derailment", "wheelset_force", "wheelset_ratio", "girder", "")
"""The time-history figure the report draws for an index ("": the car-body figure, the report's default)."""


@dataclass(frozen=True)
class IndexEntry:
    """What the code knows about one index.

    Attributes
    ----------
    key : str
        The name a rule file gives in ``index``.
    name : str
        Display name (lower case, for tables and messages).
    unit : str
        SI unit of the value the function returns: ``"m/s2"``, ``"N"``, ``"m"``, ``"rad"`` or ``"1"``
        (dimensionless); a rule's ``unit`` converts to it (:data:`settlecheck.rules.model.UNIT_TO_SI`).
    evaluation : str
        One of :data:`EVALUATIONS`.
    function : callable or None
        ``record``: ``function(result, zone, **arguments)`` -> value [unit]; ``settlement``:
        ``function(settlements [m])`` -> value [m]; None for the others.
    arguments : tuple of str
        The rule parameters the function takes (:data:`RULE_ARGUMENTS`).
    fixed : tuple of (str, object)
        Keyword arguments the function always takes with these values.
    needs_spatial : bool
        Needs the spatial (lateral) model or both rails: the vertical model reports it as not evaluated.
    location_dependent : bool
        Measured on the car body: its value depends on the measuring point (over the bogies or at the centre), and
        the study reports its companion at the other point.
    channel : str
        The time-history channel of its signal (a result attribute, e.g. ``"carbody_acc"``); "" for static checks.
    signal_at : str
        One of :data:`SIGNALS`.
    samplings : tuple of str
        The ``evaluation.sampling`` values its function implements with any statistic; empty: only the peak of
        every output sample (sampling ``time``, statistic ``peak``).
    segments : bool
        Evaluated on time segments (the Sperling index: statistic ``sperling``; a record holds one whole segment).
    wheel_forces : bool
        Computed from the vertical wheel–rail forces (refused with the rigid contact).
    screening : str
        Its vectorised form in the monitoring screening (``"carbody"``, ``"unloading"``, ``"force"``, ``"deck"``;
        :mod:`settlecheck.monitoring.dynamic`); "" for none (evaluated per location on a superposed result).
    figure : str
        One of :data:`FIGURES`.
    beam_end : str
        For a ``beam-end`` check: ``"abutment"`` (the kink at an abutment) or ``"joint"`` (the sum at a joint).
    transition : str
        For an ``embankment`` check: ``"settlement"`` (the bed's settlement relative to the abutment) or
        ``"angle"`` (the angle between the settled bed and the deck).
    unmodelled : str
        For ``evaluation = "none"``: what the index needs that neither model has.
    """

    key: str
    name: str
    unit: str
    evaluation: str
    function: Callable | None = None
    arguments: tuple[str, ...] = ()
    fixed: tuple[tuple[str, object], ...] = ()
    needs_spatial: bool = False
    location_dependent: bool = False
    channel: str = ""
    signal_at: str = ""
    samplings: tuple[str, ...] = ()
    segments: bool = False
    wheel_forces: bool = False
    screening: str = ""
    figure: str = ""
    beam_end: str = ""
    transition: str = ""
    unmodelled: str = ""

    def __post_init__(self):
        if self.evaluation not in EVALUATIONS:
            raise ValueError(f"index {self.key!r}: evaluation {self.evaluation!r} not one of {EVALUATIONS}")
        unknown = set(self.arguments) - set(RULE_ARGUMENTS)
        if unknown:
            raise ValueError(f"index {self.key!r}: unknown rule arguments {sorted(unknown)}; allowed {RULE_ARGUMENTS}")
        if self.evaluation in (RECORD, SETTLEMENT) and self.function is None:
            raise ValueError(f"index {self.key!r}: a {self.evaluation!r} index needs its function")
        if self.signal_at not in SIGNALS or self.figure not in FIGURES:
            raise ValueError(f"index {self.key!r}: signal_at {self.signal_at!r} / figure {self.figure!r} not known")

    @property
    def dynamic(self) -> bool:
        """Evaluated on the time history of a run."""
        return self.evaluation == RECORD

    @property
    def static(self) -> bool:
        """A static check a study evaluates (settlement vector, beam-end rotation or track twist)."""
        return self.evaluation in (SETTLEMENT, BEAM_END, TWIST)

    @property
    def lateral(self) -> bool:
        """A dynamic index of the spatial model (evaluated by it only)."""
        return self.dynamic and self.needs_spatial


@dataclass(frozen=True)
class Catalogue:
    """An immutable set of :class:`IndexEntry` by key."""

    entries: tuple[IndexEntry, ...]
    _by_key: MappingProxyType = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        by_key = {e.key: e for e in self.entries}
        if len(by_key) != len(self.entries):
            raise ValueError("index catalogue: a key is listed twice")
        object.__setattr__(self, "_by_key", MappingProxyType(by_key))

    def get(self, key: str) -> IndexEntry | None:
        """The entry of ``key``, None for an index the catalogue does not know (a plugin's own)."""
        return self._by_key.get(key)

    def __getitem__(self, key: str) -> IndexEntry:
        return self._by_key[key]

    def __contains__(self, key: object) -> bool:
        return key in self._by_key

    def __iter__(self) -> Iterator[IndexEntry]:
        return iter(self.entries)

    def keys(self, where: Callable[[IndexEntry], bool] = lambda e: True) -> frozenset[str]:
        """The keys of the entries for which ``where(entry)`` holds."""
        return frozenset(e.key for e in self.entries if where(e))

    def with_entry(self, entry: IndexEntry) -> Catalogue:
        """A copy with ``entry`` added (or replacing the entry of its key)."""
        return Catalogue(tuple(e for e in self.entries if e.key != entry.key) + (entry,))


_CARBODY = dict(location_dependent=True, signal_at="car body", figure="carbody")
_LATERAL_CARBODY = dict(_CARBODY, needs_spatial=True, channel="carbody_lat_acc")

CATALOGUE = Catalogue(
    (
        IndexEntry(
            "carbody_vertical_acceleration",
            "car-body vertical acceleration",
            "m/s2",
            RECORD,
            ix.carbody_acceleration,
            ("location", "filter", "practice"),
            channel="carbody_acc",
            samplings=ANY_SAMPLING,
            screening="carbody",
            **_CARBODY,
        ),
        IndexEntry(
            "wheel_unloading_rate",
            "wheel unloading rate",
            "1",
            RECORD,
            ix.wheel_unloading_rate,
            ("filter", "practice"),
            channel="wheel_force",
            signal_at="wheel",
            samplings=ANY_SAMPLING,
            wheel_forces=True,
            screening="unloading",
            figure="wheel_unloading",
        ),
        IndexEntry(
            "wheel_rail_force",
            "wheel–rail vertical force",
            "N",
            RECORD,
            ix.wheel_rail_force,
            ("filter", "practice"),
            channel="wheel_force",
            signal_at="wheel",
            samplings=ANY_SAMPLING,
            wheel_forces=True,
            screening="force",
        ),
        IndexEntry(
            "sperling_vertical",
            "Sperling index, vertical",
            "1",
            RECORD,
            ix.sperling_index,
            ("location", "segments"),
            channel="carbody_acc",
            samplings=("segments",),
            segments=True,
            **_CARBODY,
        ),
        IndexEntry(
            "deck_vertical_acceleration",
            "deck vertical acceleration",
            "m/s2",
            RECORD,
            ix.deck_index,
            ("deck",),
            channel="girder_acc",
            signal_at="girder",
            screening="deck",
            figure="girder",
        ),
        IndexEntry(
            "carbody_lateral_acceleration",
            "car-body lateral acceleration",
            "m/s2",
            RECORD,
            ix.carbody_lateral_acceleration,
            ("location", "filter", "practice"),
            samplings=ANY_SAMPLING,
            **_LATERAL_CARBODY,
        ),
        IndexEntry(
            "derailment_coefficient",
            "derailment coefficient Y/Q",
            "1",
            RECORD,
            ix.derailment_coefficient,
            ("filter", "practice"),
            needs_spatial=True,
            channel="wheel_lateral_force",
            signal_at="wheel",
            samplings=ANY_SAMPLING,
            figure="derailment",
        ),
        IndexEntry(
            "wheelset_lateral_force",
            "wheelset lateral force",
            "N",
            RECORD,
            ix.wheelset_lateral_force,
            ("filter",),
            needs_spatial=True,
            channel="wheel_lateral_force",
            signal_at="wheelset",
            figure="wheelset_force",
        ),
        IndexEntry(
            "wheelset_lateral_force_ratio",
            "wheelset lateral force over its axle-load limit",
            "1",
            RECORD,
            ix.wheelset_lateral_force_ratio,
            ("filter", "practice", "axle_load_limit"),
            needs_spatial=True,
            channel="wheel_lateral_force",
            signal_at="wheelset",
            samplings=ANY_SAMPLING,
            figure="wheelset_ratio",
        ),
        IndexEntry(
            "sperling_lateral",
            "Sperling index, lateral",
            "1",
            RECORD,
            ix.sperling_index,
            ("location", "segments"),
            fixed=(("direction", "lateral"),),
            samplings=("segments",),
            segments=True,
            **_LATERAL_CARBODY,
        ),
        IndexEntry("track_twist", "track twist of the support deformation", "m", TWIST),
        IndexEntry(
            "track_twist_total",
            "total track twist (deformation and irregularity)",
            "m",
            TWIST,
            needs_spatial=True,
            unmodelled="the cross-level irregularity of the two rails (the spatial model)",
        ),
        IndexEntry(
            "pier_differential_settlement",
            "differential settlement of adjacent piers",
            "m",
            SETTLEMENT,
            ix.differential_settlement,
        ),
        IndexEntry("pier_uniform_settlement", "uniform pier settlement", "m", SETTLEMENT, ix.uniform_settlement),
        IndexEntry("joint_angular_change", "angular change at a girder joint", "rad", LINE_SURVEY),
        IndexEntry("beam_end_rotation", "beam-end rotation at an abutment", "rad", BEAM_END, beam_end="abutment"),
        IndexEntry("beam_end_rotation_sum", "beam-end rotations summed at a joint", "rad", BEAM_END, beam_end="joint"),
        IndexEntry(
            "embankment_differential_settlement",
            "differential settlement between embankment and abutment",
            "m",
            EMBANKMENT,
            transition="settlement",
        ),
        IndexEntry(
            "embankment_angular_change",
            "largest slope change between the deck and the settled embankment (envelope)",
            "rad",
            EMBANKMENT,
            transition="angle",
        ),
    )
)
"""The shipped index catalogue."""
