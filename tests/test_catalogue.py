"""The index catalogue (settlecheck.analysis.catalogue; docs/architecture.md): every index of the shipped rule files
is in it with what the layers above need, and an index added to a copy of it is picked up by the registry, the
rule kinds, the criteria (measuring-point companions, minimum record) and the monitoring screening without any
other edit."""

from __future__ import annotations

import dataclasses
import inspect
import textwrap
import tomllib

import numpy as np
import pytest

from settlecheck.analysis import indices as ix
from settlecheck.analysis.catalogue import CATALOGUE, RECORD, RULE_ARGUMENTS, IndexEntry
from settlecheck.analysis.simulate import SimulationResult
from settlecheck.analysis.spatial_simulate import SpatialResult
from settlecheck.errors import InputError
from settlecheck.monitoring import dynamic as monitoring_dynamic
from settlecheck.rules.criteria import criteria_for_line
from settlecheck.rules.evaluate import ActiveRule, record_need
from settlecheck.rules.model import UNIT_TO_SI, shipped_ruleset_paths
from settlecheck.rules.registry import RULE_ARGUMENT_VALUES, CatalogueIndex, RuleRegistry, practice, rule_filter
from tests.test_rules import CTX, ZONE, synthetic

RULE_FILE_INDICES = {
    r["index"] for p in shipped_ruleset_paths().values() for r in tomllib.loads(p.read_text(encoding="utf-8"))["rule"]
}

SI_OF_RULE_UNIT = {"g": "m/s2", "m/s2": "m/s2", "kN": "N", "mm": "m", "permille": ("rad", "1"), "1": "1"}
"""The SI unit each rule-file unit converts to (UNIT_TO_SI gives the factor)."""

KWARGS_OF_ARGUMENT = {
    "location": {"location"},
    "filter": {"filt"},
    "practice": {"practice"},
    "segments": {"segment_s", "overlap", "window"},
    "axle_load_limit": {"constant", "factor"},
    "deck": {"filt", "along"},
}


def test_every_index_of_the_rule_files_is_catalogued():
    assert RULE_FILE_INDICES, "no shipped rule file read"
    assert RULE_FILE_INDICES <= CATALOGUE.keys(), RULE_FILE_INDICES - CATALOGUE.keys()


def test_rule_units_convert_to_the_catalogue_unit():
    for p in shipped_ruleset_paths().values():
        for r in tomllib.loads(p.read_text(encoding="utf-8"))["rule"]:
            si = SI_OF_RULE_UNIT[r["unit"]]
            assert CATALOGUE[r["index"]].unit in ((si,) if isinstance(si, str) else si), (p.name, r["id"])
            assert r["unit"] in UNIT_TO_SI


def test_dynamic_entries_have_function_channel_and_matching_signature():
    fields = {f.name for f in dataclasses.fields(SimulationResult)} | {
        f.name for f in dataclasses.fields(SpatialResult)
    }
    for e in CATALOGUE:
        if e.evaluation != RECORD:
            assert not e.channel and not e.screening, e.key
            continue
        assert callable(e.function) and e.unit and e.signal_at, e.key
        assert e.channel in fields, (e.key, e.channel)
        # the keyword arguments the rule arguments bind to are parameters of the function
        params = set(inspect.signature(e.function).parameters)
        kwargs = set().union(*(KWARGS_OF_ARGUMENT[a] for a in e.arguments)) | {k for k, _ in e.fixed}
        assert kwargs <= params, (e.key, kwargs - params)
        assert not e.location_dependent or "location" in e.arguments, e.key
    assert set(RULE_ARGUMENT_VALUES) == set(RULE_ARGUMENTS) == set(KWARGS_OF_ARGUMENT)


def test_catalogue_refuses_a_duplicate_key_and_an_unknown_argument():
    with pytest.raises(ValueError, match="twice"):
        type(CATALOGUE)(CATALOGUE.entries + CATALOGUE.entries[:1])
    with pytest.raises(ValueError, match="unknown rule arguments"):
        IndexEntry("x", "x", "1", RECORD, ix.wheel_rail_force, ("speed",))
    with pytest.raises(ValueError, match="needs its function"):
        IndexEntry("x", "x", "1", RECORD)


def _peak_front_bogie_acceleration(res, zone, location="bogie", segment_s=5.0, overlap=0.5, window="hann"):
    """Throw-away index [m/s^2]: the largest |a| of the car-body channels at ``location`` (no zone cut)."""
    return float(np.max(np.abs(ix.carbody_signals(res, location))))


THROWAWAY = IndexEntry(
    "throwaway_carbody_peak",
    "throw-away car-body peak",
    "m/s2",
    RECORD,
    _peak_front_bogie_acceleration,
    ("location", "segments"),
    location_dependent=True,
    channel="carbody_acc",
    signal_at="car body",
    samplings=("segments",),
    segments=True,
    figure="carbody",
)


def _throwaway_ruleset(tmp_path, index: str):
    f = tmp_path / "throwaway.toml"
    f.write_text(
        textwrap.dedent(f"""
        [ruleset]
        id = "throwaway"
        name = "Throw-away"
        code = "TEST"
        edition = "1"
        source = "test"
        [[rule]]
        id = "TEST.PEAK"
        title = "Throw-away peak"
        clause = "-"
        index = "{index}"
        definition = "largest |a| of the car body"
        limit = 1.0
        unit = "m/s2"
        location = "bogie"
        segment_s = 2.0
        evaluation = {{ statistic = "sperling", sampling = "segments" }}
        evidence = "?"
        normative = false
        source = "test"
    """)
    )
    return f


def test_an_index_added_to_a_copy_of_the_catalogue_is_picked_up(tmp_path):
    catalogue = CATALOGUE.with_entry(THROWAWAY)
    assert THROWAWAY.key not in CATALOGUE  # the shipped catalogue is untouched
    f = _throwaway_ruleset(tmp_path, THROWAWAY.key)
    with pytest.raises(InputError, match="unknown index 'throwaway_carbody_peak'"):
        RuleRegistry.discover().load(str(f))
    reg = RuleRegistry.discover(catalogue)
    assert reg.indices[THROWAWAY.key] == CatalogueIndex(THROWAWAY) and reg.is_builtin(THROWAWAY.key)
    rule = reg.load(str(f)).rule[0]
    active = ActiveRule(rule, "throwaway", rule.limit_si, None, entry=catalogue[THROWAWAY.key])
    assert active.kind == "dynamic"
    assert record_need(rule, active.index_entry) == (2.0, 0.0)  # a segment index needs one whole segment
    crit = criteria_for_line(reg, [active], CTX["girder_frequencies"])
    assert [c.id for c in crit] == ["TEST.PEAK", "TEST.PEAK@centre"]  # its companion at the car-body centre
    res = synthetic(acc_front=lambda t: 0.3 * np.sin(2 * np.pi * t), acc_centre=lambda t: 0.1 * np.sin(t))
    assert crit[0].value(res, ZONE) == pytest.approx(0.3, rel=1e-6)
    assert crit[1].value(res, ZONE) == pytest.approx(0.1, rel=1e-3)
    # the monitoring screening vectorises it as soon as its entry names a screening form
    assert not monitoring_dynamic.vectorised(crit[0])
    screened = dataclasses.replace(THROWAWAY, screening="carbody")
    reg2 = RuleRegistry.discover(catalogue.with_entry(screened))
    c2 = criteria_for_line(reg2, [dataclasses.replace(active, entry=screened)], CTX["girder_frequencies"])[0]
    assert monitoring_dynamic.vectorised(c2)


def test_the_shipped_indices_evaluate_through_the_catalogue():
    """The catalogue binding gives the values of the analysis functions called with the rule's parameters."""
    reg = RuleRegistry.discover()
    res = synthetic(acc_front=lambda t: 0.4 * np.sin(6 * t), force=lambda t: 65e3 * (1 - 0.2 * np.sin(7 * t)))
    direct = {
        "carbody_vertical_acceleration": lambda r: ix.carbody_acceleration(
            res, ZONE, r.location, rule_filter(r, CTX), practice(r)
        ),
        "wheel_unloading_rate": lambda r: ix.wheel_unloading_rate(res, ZONE, rule_filter(r, CTX), practice(r)),
        "wheel_rail_force": lambda r: ix.wheel_rail_force(res, ZONE, rule_filter(r, CTX), practice(r)),
        "sperling_vertical": lambda r: ix.sperling_index(res, ZONE, r.location, r.segment_s, r.overlap, r.window),
        "deck_vertical_acceleration": lambda r: ix.deck_acceleration(res, rule_filter(r, CTX)),
    }
    seen = set()
    for name in ("tb10621-2014", "gbt5599-2019", "en14363-2016"):
        for r in reg.load(name).rule:
            if r.index in direct and r.location != "deck":
                got = reg.indices[r.index](res, ZONE, r, CTX)
                assert got == direct[r.index](r), r.id
                seen.add(r.index)
    assert seen == set(direct)


KEY_PLACES_LEFT = {
    "settlecheck/analysis/catalogue.py",  # the catalogue itself
    "settlecheck/analysis/indices.py",  # summary(): output names of the simulate command, two equal index keys
    "settlecheck/cli.py",  # prints summary()
    "settlecheck/monitoring/modes.py",  # the static line checks: one failure mode per index
    "settlecheck/monitoring/screening.py",
    "settlecheck/monitoring/static.py",
    "settlecheck/report/monitor.py",
}
"""Modules that may still write an index key as a string constant (docs/architecture.md, "Design decisions")."""


def test_index_keys_are_written_only_in_the_catalogue_and_the_known_places():
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("architecture_counts", root / "scripts" / "architecture_counts.py")
    counts = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(counts)
    places = set(counts.counts(root)["index_key_places"])
    assert "settlecheck/analysis/catalogue.py" in places  # the count sees the keys at all
    assert places <= KEY_PLACES_LEFT, sorted(places - KEY_PLACES_LEFT)
