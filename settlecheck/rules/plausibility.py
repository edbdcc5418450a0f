"""Plausibility notes: values that are valid but look like a unit mistake.

The notes do not stop a study (the value may be meant); ``validate``, ``run``, ``report`` and ``check`` print
them on stderr before the first simulation. Three kinds:

* settlements given in metres in a key in millimetres: a design settlement (of the piers or the embankment), a
  settlement range or a settlement profile whose largest non-zero magnitude is below :data:`SMALL_SETTLEMENT_MM`
  (0.025 instead of 25 mm);
* a limit override far from the rule's own limit: a ratio outside 1 / :data:`OVERRIDE_RATIO` ..
  :data:`OVERRIDE_RATIO` (1.3 on a rule in g, meant in m/s^2, is 10 times the TB 10621 limit 0.13 g);
* a lateral displacement below :data:`SMALL_LATERAL_MM` (metres in a key in mm) or a tilt below
  :data:`SMALL_TILT_MRAD` (radians in a key in mrad).
"""

from __future__ import annotations

from settlecheck.rules.evaluate import ActiveRule
from settlecheck.units import from_mm, to_mm, to_mrad

SMALL_SETTLEMENT_MM = 0.1
"""Settlements below this [mm] are noted as possibly given in metres (pier settlement limits of the codes are
5-20 mm; 0.1 mm is below what a levelling survey resolves)."""
SMALL_LATERAL_MM = 0.01
"""Lateral displacements below this [mm] are noted as possibly given in metres (0.01 m meant as 10 mm)."""
SMALL_TILT_MRAD = 0.01
"""Tilts below this [mrad] are noted as possibly given in radians (0.002 rad meant as 2 mrad)."""
OVERRIDE_RATIO = 3.0
"""A limit override more than this factor [-] above or below the rule's limit is noted as a possible unit
mistake."""


def settlement_notes(rp) -> list[str]:
    """Notes on settlements that look like metres in a key in millimetres.

    Parameters
    ----------
    rp : ResolvedProject
        The loaded project (settlements in SI: metres).
    """
    out = []
    small = from_mm(SMALL_SETTLEMENT_MM)

    def note(key: str, value_m: float) -> None:
        out.append(
            f"{rp.file}: {key}: value {to_mm(value_m):g} mm is below {SMALL_SETTLEMENT_MM:g} mm; the key is in "
            f"millimetres (was {to_mm(value_m):g} m meant, i.e. {to_mm(to_mm(value_m)):g} mm?)"
        )

    d = rp.project.project.design_settlement
    if d is not None and 0 < d < small:
        note("project.design_settlement_mm", d)
    for i, ln in enumerate(rp.project.line):
        hi = ln.settlement_range[1]
        if 0 < hi < small:
            note(f"line[{i}].settlement_range_mm[1]", hi)
        if ln.settlement_profile is not None:
            peak = max(abs(s) for s in ln.settlement_profile)
            if 0 < peak < small:
                note(f"line[{i}].settlement_profile_mm", peak)
    emb = rp.project.track.embankment
    if emb is not None:
        if emb.settlement is not None and 0 < emb.settlement < small:
            note("track.embankment.settlement_mm", emb.settlement)
        if 0 < emb.settlement_range[1] < small:
            note("track.embankment.settlement_range_mm[1]", emb.settlement_range[1])
    return out


def deformation_notes(rp) -> list[str]:
    """Notes on a lateral displacement that looks like metres, or a tilt that looks like radians.

    Parameters
    ----------
    rp : ResolvedProject
        The loaded project (lateral displacement [m], tilt [rad]).
    """
    out = []
    for i, ln in enumerate(rp.project.line):
        lat, tilt = ln.lateral_profile, ln.tilt_profile
        peak = max((abs(v) for v in lat or ()), default=0.0)
        if 0 < to_mm(peak) < SMALL_LATERAL_MM:
            out.append(
                f"{rp.file}: line[{i}].lateral_profile_mm: value {to_mm(peak):g} mm is below {SMALL_LATERAL_MM:g} mm; "
                f"the key is in millimetres (was {to_mm(peak):g} m meant, i.e. {to_mm(to_mm(peak)):g} mm?)"
            )
        peak = max((abs(v) for v in tilt or ()), default=0.0)
        if 0 < to_mrad(peak) < SMALL_TILT_MRAD:
            out.append(
                f"{rp.file}: line[{i}].tilt_profile_mrad: value {to_mrad(peak):g} mrad is below {SMALL_TILT_MRAD:g} "
                f"mrad; the key is in milliradians (was {to_mrad(peak):g} rad meant, i.e. {to_mrad(to_mrad(peak)):g} "
                "mrad?)"
            )
    return out


def override_notes(rp, rules: list[ActiveRule]) -> list[str]:
    """Notes on limit overrides far from the rule's own limit (see :data:`OVERRIDE_RATIO`).

    Parameters
    ----------
    rp : ResolvedProject
        The loaded project.
    rules : list of ActiveRule
        The active rules with the overrides applied.
    """
    out = []
    for a in rules:
        if a.override is None or not a.rule.limit > 0:
            continue
        ratio = a.override / a.rule.limit
        if ratio > OVERRIDE_RATIO or ratio < 1 / OVERRIDE_RATIO:
            unit = "" if a.rule.unit == "1" else f" {a.rule.unit}"
            out.append(
                f"{rp.file}: rules.overrides.{a.id}: value {a.override:g}{unit} is {ratio:.3g} x the rule's limit "
                f"{a.rule.limit:g}{unit} ({a.rule.clause}); overrides are in the rule's unit ({a.rule.unit}) - "
                "check the unit"
            )
    return out
