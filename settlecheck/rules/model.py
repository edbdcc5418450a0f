"""Rule-set files: schema and loading (strict, nothing executed).

A rule set is a TOML file with a ``[ruleset]`` table and ``[[rule]]`` entries, each holding the
quantity definition, filter, statistic, limit with unit, applicability, clause and evidence level as
separate fields, so that every value carries its source (docs/theory.md, "Indices").
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from settlecheck._resources import data_dir
from settlecheck.analysis.catalogue import CATALOGUE
from settlecheck.config._schema import from_dict, spec
from settlecheck.config.textfile import read_user_toml
from settlecheck.errors import InputError
from settlecheck.units import G_ACCEL, KN, MM, to_kmh

UNIT_TO_SI = {"g": G_ACCEL, "m/s2": 1.0, "1": 1.0, "kN": KN, "mm": MM, "permille": 1e-3}
"""Factor from a rule's limit unit to SI (g = :data:`settlecheck.units.G_ACCEL`, the value the basis study's 0.13 g
assumes)."""


AXLE_LOAD_INDICES = tuple(e.key for e in CATALOGUE if "axle_load_limit" in e.arguments)
"""Indices that are a force over a limit constant + factor x P0 of each wheelset (the rule's limit is the ratio)."""


@dataclass(frozen=True, kw_only=True)
class RuleFilter:
    """Filter applied before the statistic."""

    kind: str = spec(
        "kind",
        default="none",
        choices=("none", "lowpass", "highpass", "bandpass", "modal"),
        doc="modal: the girder modes up to the corner (deck acceleration along the deck), no frequency filter",
    )
    order: int = spec("order", default=4, ge=1, le=10)
    low_hz: float = spec("low_hz", default=0.0, ge=0)
    high_hz: float = spec("high_hz", default=0.0, ge=0)
    corner_rule: str = spec(
        "corner_rule",
        default="",
        choices=("", "en1990"),
        doc="en1990: low-pass at max(30 Hz, 1.5 n0, n3) of the girder",
    )


SPERLING_INDICES = tuple(e.key for e in CATALOGUE if e.segments)
"""Indices evaluated on time segments (statistic ``sperling``)."""

STATISTICS = ("peak", "percentile", "mean-k-sigma", "rms", "sperling")
"""Statistics a rule may prescribe (docs/evaluation.md): the peak of the samples, a percentile of them, the mean
plus k standard deviations of window peaks, the root mean square, and the Sperling index of time segments."""

SAMPLINGS = ("time", "distance", "sliding-mean", "window-peaks", "segments")
"""How the statistic's samples are taken from the (filtered) signal: every output sample (``time``), point
samples every ``spacing_m`` along the track (``distance``), the mean over ``window_m`` moved by ``step_m``
(``sliding-mean``), the peak magnitude of consecutive ``window_m`` windows (``window-peaks``), or time segments of
``segment_s`` seconds (``segments``, the Sperling index)."""


@dataclass(frozen=True, kw_only=True)
class RuleEvaluation:
    """The evaluation practice of a rule: how samples are taken from the signal and reduced to one value.

    Per channel (wheel, wheelset or car-body measuring point) the samples are reduced by ``statistic``; the rule's
    value is the maximum over channels (and, for Sperling, over segments).
    """

    statistic: str = spec("statistic", default="peak", choices=STATISTICS)
    sampling: str = spec("sampling", default="time", choices=SAMPLINGS)
    spacing_m: float = spec("spacing_m", default=2.0, gt=0, le=100, doc="point-sample spacing along the track")
    window_m: float = spec("window_m", default=2.0, gt=0, le=100, doc="sliding-mean or peak window length")
    step_m: float = spec("step_m", default=0.5, gt=0, le=100, doc="sliding-mean step")
    percentile: float = spec("percentile", default=99.85, gt=0, le=100, doc="percentile [%] of the samples")
    k_sigma: float = spec("k_sigma", default=2.2, ge=0, le=10, doc="k of mean + k sigma of the window peaks")
    evidence: str = spec(
        "evidence", default="", choices=("", "V", "S", "R", "?"), doc="evidence level of the processing itself"
    )
    source: str = spec("source", default="", doc="where the processing comes from")

    def _check(self, file, path):
        if self.statistic == "sperling" and self.sampling != "segments":
            raise InputError(
                file, f"{path}.sampling", f"value {self.sampling!r}: statistic 'sperling' needs 'segments'"
            )
        if self.sampling == "segments" and self.statistic != "sperling":
            raise InputError(
                file, f"{path}.statistic", f"value {self.statistic!r}: sampling 'segments' is for 'sperling' only"
            )
        if self.statistic == "mean-k-sigma" and self.sampling != "window-peaks":
            raise InputError(
                file, f"{path}.sampling", f"value {self.sampling!r}: statistic 'mean-k-sigma' needs 'window-peaks'"
            )


@dataclass(frozen=True, kw_only=True)
class Rule:
    """One code-limit rule."""

    id: str = spec("id")
    title: str = spec("title")
    clause: str = spec("clause")
    index: str = spec("index")
    definition: str = spec("definition")
    location: str = spec(
        "location",
        default="bogie",
        choices=("bogie", "centre", "worst", "midspan", "deck"),
        doc="car body: bogie, centre, worst; deck acceleration: midspan (default) or deck (along the track over "
        "every girder)",
    )
    filter: RuleFilter = spec("filter", default=RuleFilter())
    statistic: str = spec("statistic", default="", doc="free-text remark on the statistic (the practice: evaluation)")
    evaluation: RuleEvaluation = spec("evaluation", default=RuleEvaluation())
    segment_s: float = spec("segment_s", default=5.0, gt=0)
    overlap: float = spec("overlap", default=0.5, ge=0, lt=1)
    window: str = spec("window", default="hann", choices=("hann", "rectangular"))
    limit: float = spec("limit", gt=0)
    unit: str = spec("unit", choices=tuple(UNIT_TO_SI))
    comparison: str = spec("comparison", default="<=", choices=("<=", "<"))
    speed_range_kmh: tuple[float, ...] | None = spec("speed_range_kmh", default=None)
    track_type: str = spec("track_type", default="any", choices=("any", "ballastless", "ballasted"))
    limit_known_kmh: tuple[float, ...] | None = spec(
        "limit_known_kmh",
        default=None,
        doc="[min, max] speeds [km/h] for which the limit is known; outside, the rule applies but is not evaluated",
    )
    min_record_s: float = spec(
        "min_record_s", default=0.0, ge=0, doc="minimum duration of a channel's evaluated record [s]"
    )
    min_record_m: float = spec(
        "min_record_m", default=0.0, ge=0, doc="minimum length of a channel's evaluated record along the track [m]"
    )
    classification: str = spec(
        "classification", default="", doc="id of the grade scale this rule is one grade of (e.g. a ride index)"
    )
    grade: str = spec("grade", default="", doc="the grade of the classification this rule's limit bounds")
    acceptance_grade: bool = spec(
        "acceptance_grade", default=False, doc="this grade is the code's acceptance level (the default requirement)"
    )
    limit_constant: float | None = spec(
        "limit_constant_kN",
        unit=KN,
        ge=0,
        default=None,
        doc="a limit written as constant + factor x P0 (wheelset lateral force): the constant",
    )
    limit_axle_load_factor: float | None = spec(
        "limit_axle_load_factor",
        gt=0,
        default=None,
        doc="a limit written as constant + factor x P0: the factor on the static axle load P0 of the wheelset [-]",
    )
    limit_form: str = spec("limit_form", default="", doc="the limit as the code writes it, e.g. '15 + P0/3 kN'")
    live_load_tracks: int = spec(
        "live_load_tracks",
        default=1,
        ge=1,
        le=4,
        doc="static beam-end rotation rules: tracks of the girder loaded with the code's live load",
    )
    base_length_m: float = spec(
        "base_length_m", default=3.0, gt=0, le=100, doc="track twist rules: the base length of the twist"
    )
    evidence: str = spec("evidence", choices=("V", "S", "R", "?"))
    normative: bool = spec("normative")
    source: str = spec("source")
    notes: str = spec("notes", default="")
    disputed: str = spec(
        "disputed",
        default="",
        doc="another value that public sources give for this limit, with its source (shown beside the limit)",
    )

    def _check(self, file, path):
        r = self.speed_range_kmh
        if r is not None and (len(r) != 2 or not r[1] > r[0]):
            raise InputError(file, f"{path}.speed_range_kmh", f"value {list(r)} must be [min, max] with max > min")
        k = self.limit_known_kmh
        if k is not None and (len(k) != 2 or not k[1] > k[0]):
            raise InputError(file, f"{path}.limit_known_kmh", f"value {list(k)} must be [min, max] with max > min")
        if bool(self.classification) != bool(self.grade):
            raise InputError(
                file, f"{path}.grade", f"value {self.grade!r}: 'classification' and 'grade' are given together or not"
            )
        if self.acceptance_grade and not self.grade:
            raise InputError(file, f"{path}.acceptance_grade", "value true needs 'classification' and 'grade'")
        entry = CATALOGUE.get(self.index)
        deck = entry is not None and entry.signal_at == "girder"
        if deck and self.location in ("bogie", "centre", "worst"):
            # the car-body default means nothing for the deck: its default is the mid-span
            object.__setattr__(self, "location", "midspan")
        if not deck and self.location in ("midspan", "deck"):
            raise InputError(file, f"{path}.location", f"value {self.location!r} is for the deck acceleration only")
        if self.filter.kind == "modal" and not (deck and self.location == "deck"):
            raise InputError(
                file, f"{path}.filter.kind", "value 'modal' needs the deck acceleration at location 'deck'"
            )
        if deck and self.location == "deck" and self.filter.kind not in ("none", "modal"):
            raise InputError(
                file,
                f"{path}.filter.kind",
                f"value {self.filter.kind!r}: along the deck the modes are selected ('modal') or all kept ('none')",
            )
        if self.index in SPERLING_INDICES and self.evaluation.statistic != "sperling":
            if self.evaluation != RuleEvaluation():
                raise InputError(
                    file,
                    f"{path}.evaluation.statistic",
                    f"value {self.evaluation.statistic!r}: the index "
                    f"{self.index!r} is evaluated by statistic 'sperling' on segments",
                )
            # the Sperling index is defined on its segments: that is its practice when the file states none
            object.__setattr__(self, "evaluation", RuleEvaluation(statistic="sperling", sampling="segments"))
        self._check_axle_load(file, path)

    def _check_axle_load(self, file, path):
        """A limit written as constant + factor x P0: both keys for its indices, neither for the others."""
        axle = (self.limit_constant, self.limit_axle_load_factor)
        if self.index in AXLE_LOAD_INDICES and None in axle:
            missing = "limit_constant_kN" if axle[0] is None else "limit_axle_load_factor"
            raise InputError(
                file,
                f"{path}.{missing}",
                f"missing: index {self.index!r} is the force over its axle-load limit constant + factor x P0; "
                "allowed: limit_constant_kN >= 0 and limit_axle_load_factor > 0 (e.g. 15 and 0.3333 for 15 + P0/3 kN)",
            )
        if self.index not in AXLE_LOAD_INDICES and axle != (None, None):
            raise InputError(file, f"{path}.limit_constant_kN", f"only for the indices {', '.join(AXLE_LOAD_INDICES)}")

    def axle_load_limit(self, axle_load: float) -> float:
        """The force limit constant + factor x P0 of a wheelset of static axle load ``axle_load`` [N] -> [N]."""
        return self.limit_constant + self.limit_axle_load_factor * axle_load

    @property
    def limit_si(self) -> float:
        """Limit in SI units."""
        return self.limit * UNIT_TO_SI[self.unit]

    def passes(self, value_si: float, limit_si: float | None = None) -> bool:
        """Whether ``value_si`` satisfies the limit (``limit_si`` overrides)."""
        lim = self.limit_si if limit_si is None else limit_si
        return value_si <= lim if self.comparison == "<=" else value_si < lim

    def limit_known_at(self, speed: float) -> bool:
        """Whether the rule's limit is known at ``speed`` [m/s] (:attr:`limit_known_kmh`)."""
        k = self.limit_known_kmh
        return k is None or k[0] <= to_kmh(speed) <= k[1]

    def min_record(self, speed: float) -> float:
        """Minimum length [m] of a channel's evaluated record at ``speed`` [m/s]: the larger of
        :attr:`min_record_m`, :attr:`min_record_s` times the speed, and one window of a windowed statistic."""
        e = self.evaluation
        window = {"distance": e.spacing_m, "sliding-mean": e.window_m, "window-peaks": e.window_m}.get(e.sampling, 0.0)
        if e.sampling == "segments":
            window = self.segment_s * speed
        return max(self.min_record_m, self.min_record_s * speed, window)

    def applies_to(self, speed: float, track_type: str) -> bool:
        """Applicability to a speed [m/s] and a track type."""
        if self.track_type not in ("any", track_type):
            return False
        r = self.speed_range_kmh
        return r is None or r[0] <= to_kmh(speed) <= r[1]


@dataclass(frozen=True, kw_only=True)
class RuleSetInfo:
    """Identification of a rule set."""

    id: str = spec("id")
    name: str = spec("name")
    code: str = spec("code")
    edition: str = spec("edition")
    source: str = spec("source")
    notes: str = spec("notes", default="")


@dataclass(frozen=True, kw_only=True)
class RuleSet:
    """A rule-set file."""

    ruleset: RuleSetInfo = spec("ruleset")
    rule: tuple[Rule, ...] = spec("rule", min_items=1)

    def _check(self, file, path):
        ids = [r.id for r in self.rule]
        dup = {i for i in ids if ids.count(i) > 1}
        if dup:
            raise InputError(file, "rule", f"duplicate rule id(s): {', '.join(sorted(dup))}")


def load_ruleset_file(path: str | Path) -> RuleSet:
    """Load and validate a rule-set file; errors name the file and the key."""
    path = Path(path)
    data = read_user_toml(path, "rule-set file")
    return from_dict(RuleSet, data, str(path))


def shipped_ruleset_paths() -> dict[str, Path]:
    """Rule sets shipped with settlecheck (package data from the top-level ``rules/``)."""
    root = data_dir("rulesets")
    return {p.stem: p for p in sorted(root.glob("*.toml"))}
