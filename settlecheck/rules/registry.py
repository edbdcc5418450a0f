"""Rule registry: shipped rule sets, installed plugins, and the index implementations.

Plugins register under the entry-point group ``settlecheck.rules``. The entry point loads an object
(module or class) with optional attributes ``INDICES`` (index name -> function(result, zone, rule,
context) -> value in SI) and ``RULESET_PATHS`` (paths of rule-set TOML files). The registry is a plain
object built on request; there is no global state, and nothing from a project or rule TOML is executed.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np

from settlecheck.analysis import indices as ix
from settlecheck.analysis.catalogue import (
    BEAM_END,
    CATALOGUE,
    EMBANKMENT,
    LINE_SURVEY,
    SETTLEMENT,
    TWIST,
    Catalogue,
    IndexEntry,
)
from settlecheck.analysis.deck import en1990_max_frequency
from settlecheck.analysis.statistics import Practice
from settlecheck.errors import InputError
from settlecheck.rules.model import Rule, RuleSet, load_ruleset_file, shipped_ruleset_paths

ENTRY_POINT_GROUP = "settlecheck.rules"

NEEDS_SPATIAL = CATALOGUE.keys(lambda e: e.needs_spatial)
"""Indices of the shipped catalogue that need the spatial (lateral) model or both rails."""
STATIC_SETTLEMENT = CATALOGUE.keys(lambda e: e.evaluation == SETTLEMENT)
"""Static settlement checks of the shipped catalogue, evaluated on the settlement vector."""
LINE_STATIC = CATALOGUE.keys(lambda e: e.evaluation == LINE_SURVEY)
"""Static checks on the surveyed settlements of a line (``settlecheck monitor``); a study reports them as not
evaluated."""
STATIC_ROTATION = CATALOGUE.keys(lambda e: e.evaluation == BEAM_END)
STATIC_TWIST = CATALOGUE.keys(lambda e: e.evaluation == TWIST)
"""Static twist checks over the rule's base length (:mod:`settlecheck.analysis.twist`): ``track_twist`` from the
cross level of the support deformation (both models), ``track_twist_total`` from the deformed and irregular track the
spatial model's wheels run on."""
"""Static beam-end rotation checks of the shipped catalogue (:mod:`settlecheck.analysis.beam_end`)."""
SPATIAL_INDICES = CATALOGUE.keys(lambda e: e.lateral)
"""Indices of :data:`NEEDS_SPATIAL` that the spatial model (``[analysis] model = "spatial"``) evaluates."""
TRANSITION_STATIC = CATALOGUE.keys(lambda e: e.evaluation == EMBANKMENT)
"""Static checks of the embankment-abutment transition of the shipped catalogue, evaluated on the settled track bed
next to the abutments (:mod:`settlecheck.rules.transition`)."""


def rule_filter(rule: Rule, ctx) -> ix.FilterSpec:
    """Filter of a rule; ``corner_rule = "en1990"``: low-pass corner max(30 Hz, 1.5 n0, n3) over the line's girders
    (EN 1990:2002/A1:2005 Annex A2; docs/theory.md, "Indices")."""
    f = rule.filter
    if f.kind == "modal":  # a selection of girder modes (analysis/deck.py), not a frequency filter of the signal
        return ix.FilterSpec()
    high = f.high_hz
    if f.corner_rule == "en1990":
        fr = ctx["girder_frequencies"]  # (n_girders, n_modes) [Hz]
        n3 = fr[:, 2] if fr.shape[1] >= 3 else fr[:, -1]
        high = float(max(30.0, (1.5 * fr[:, 0]).max(), n3.max()))
    return ix.FilterSpec(f.kind, f.order, f.low_hz, high)


def practice(rule: Rule) -> Practice:
    """The analysis form of a rule's evaluation practice (``evaluation`` of the rule file)."""
    e = rule.evaluation
    return Practice(e.statistic, e.sampling, e.spacing_m, e.window_m, e.step_m, e.percentile, e.k_sigma)


def _deck_arguments(rule: Rule, ctx) -> dict:
    """The deck acceleration's arguments: the filter at mid-span, or along the deck its points and the highest mode
    frequency per girder [Hz] (``filter.kind = "modal"``; None: every modelled mode)."""
    if rule.location != "deck":
        return {"filt": rule_filter(rule, ctx)}
    points = ctx.get("deck_points")
    if points is None:
        raise ValueError(f"{rule.id}: the deck acceleration along the deck needs the deck points of the line")
    f = rule.filter
    fmax = None
    if f.kind == "modal":
        fmax = (
            en1990_max_frequency(points.frequencies)
            if f.corner_rule == "en1990"
            else np.full(len(points.shapes), f.high_hz)
        )
    return {"along": (points, fmax)}


RULE_ARGUMENT_VALUES = {
    "location": lambda rule, ctx: {"location": rule.location},
    "filter": lambda rule, ctx: {"filt": rule_filter(rule, ctx)},
    "practice": lambda rule, ctx: {"practice": practice(rule)},
    "segments": lambda rule, ctx: {"segment_s": rule.segment_s, "overlap": rule.overlap, "window": rule.window},
    "axle_load_limit": lambda rule, ctx: {"constant": rule.limit_constant, "factor": rule.limit_axle_load_factor},
    "deck": _deck_arguments,
}
"""How each rule argument of the catalogue (:data:`settlecheck.analysis.catalogue.RULE_ARGUMENTS`) is read from a
rule and the line context: (rule, ctx) -> keyword arguments of the index function."""


@dataclass(frozen=True)
class CatalogueIndex:
    """A catalogue index as a rule evaluates it: ``(result, zone, rule, ctx)`` -> value [SI] (picklable: the
    entry holds module-level functions).

    Attributes
    ----------
    entry : IndexEntry
    """

    entry: IndexEntry

    def __call__(self, res, zone, rule: Rule, ctx) -> float:
        kwargs = dict(self.entry.fixed)
        for name in self.entry.arguments:
            kwargs.update(RULE_ARGUMENT_VALUES[name](rule, ctx))
        return self.entry.function(res, zone, **kwargs)


def builtin_indices(catalogue: Catalogue = CATALOGUE) -> dict[str, CatalogueIndex]:
    """The index implementations of every dynamic index of ``catalogue``, by key."""
    return {e.key: CatalogueIndex(e) for e in catalogue if e.dynamic}


BUILTIN_INDICES = builtin_indices()
"""The implementations of the shipped catalogue's dynamic indices."""


@dataclass
class RuleRegistry:
    """Available rule sets (by id) and index implementations (by name)."""

    rulesets: dict[str, Path] = field(default_factory=dict)
    indices: dict[str, object] = field(default_factory=dict)
    plugins: list[str] = field(default_factory=list)
    catalogue: Catalogue = CATALOGUE
    """The index catalogue the built-in indices and the kinds of the rules come from."""

    @classmethod
    def discover(cls, catalogue: Catalogue = CATALOGUE) -> RuleRegistry:
        """Shipped rule sets and the built-in indices of ``catalogue``, plus every installed ``settlecheck.rules``
        plugin (a plugin's ``INDICES`` replace a built-in index of the same name)."""
        reg = cls(dict(shipped_ruleset_paths()), builtin_indices(catalogue), catalogue=catalogue)
        for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
            obj = ep.load()
            reg.indices.update(getattr(obj, "INDICES", {}))
            for p in getattr(obj, "RULESET_PATHS", []):
                p = Path(p)
                reg.rulesets[p.stem] = p
            reg.plugins.append(f"{ep.name} ({ep.value})")
        return reg

    def path_of(self, name: str, base_dir: Path | None = None, file: str = "<inline>", key: str = "") -> Path:
        """The file of a rule set given by id or path (a name ending in ``.toml``, relative to ``base_dir``)."""
        if name.endswith(".toml"):
            p = Path(name)
            if base_dir is not None and not p.is_absolute():
                p = base_dir / p
            if not p.exists():
                raise InputError(file, key, f"rule-set file {str(p)!r} not found")
            return p
        if name in self.rulesets:
            return self.rulesets[name]
        close = difflib.get_close_matches(name, list(self.rulesets), n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise InputError(file, key, f"unknown rule set {name!r}; {hint}available: {', '.join(sorted(self.rulesets))}")

    def load(self, name: str, base_dir: Path | None = None, file: str = "<inline>", key: str = "") -> RuleSet:
        """Load a rule set by id or path (a name ending in ``.toml``), and check its indices are known."""
        p = self.path_of(name, base_dir, file, key)
        rs = load_ruleset_file(p)
        known = set(self.indices) | self.catalogue.keys()
        for i, r in enumerate(rs.rule):
            if r.index not in known:
                raise InputError(
                    str(p), f"rule[{i}].index", f"unknown index {r.index!r}; known: {', '.join(sorted(known))}"
                )
            _check_practice(r, self.catalogue.get(r.index), str(p), f"rule[{i}].evaluation", self.is_builtin(r.index))
        return rs

    def is_builtin(self, index: str) -> bool:
        """Whether ``index`` is evaluated by the catalogue's own implementation (not replaced by a plugin's)."""
        entry = self.catalogue.get(index)
        own = CatalogueIndex(entry) if entry is not None and entry.dynamic else None
        return self.indices.get(index) == own


def _check_practice(rule: Rule, entry: IndexEntry | None, file: str, key: str, builtin: bool) -> None:
    """Refuse a practice the built-in index does not implement (a plugin's own index receives the rule)."""
    if not builtin or (entry is not None and entry.evaluation in (SETTLEMENT, EMBANKMENT)):
        return
    e = rule.evaluation
    samplings = entry.samplings if entry is not None else ()
    allowed = samplings or ("time",)
    if e.sampling not in allowed or (not samplings and e.statistic != "peak"):
        what = ", ".join(allowed) if samplings else "the peak of every output sample (sampling 'time')"
        raise InputError(
            file,
            key,
            f"value {{statistic = {e.statistic!r}, sampling = {e.sampling!r}}} is not implemented for the index "
            f"{rule.index!r}; allowed samplings: {what}",
        )
