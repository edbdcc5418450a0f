"""Load cases per train (check speed, resonance speeds) and the page-1 note of load cases that are a
demonstration.
"""

from __future__ import annotations

from settlecheck.config.load_cases import demonstration_reasons
from settlecheck.results import (
    TrainLoadCases,
    VerdictNote,
)


def load_case_notes(load_cases: list[TrainLoadCases]) -> list[VerdictNote]:
    """A page-1 note per train whose load cases are a demonstration: no compliance verdict rests on them."""
    return [
        VerdictNote("load-cases", f"{t.train}: load cases not for acceptance (demonstration) - {'; '.join(t.reasons)}")
        for t in load_cases
        if t.reasons
    ]


def train_load_cases(rp) -> list[TrainLoadCases]:
    """Per train: its load cases and why they are a demonstration (:mod:`settlecheck.config.load_cases`); a smooth
    track (no irregularity) is a demonstration too."""
    smooth = rp.spectrum is None and rp.project.track.irregularity.profile_csv is None
    out = []
    for t in rp.trains:
        speeds = t.spec.speed_list
        why = demonstration_reasons(t.spec.cars, speeds, t.operating or speeds, t.check_speed, t.resonances)
        if smooth:
            why.append("smooth track (no track irregularity)")
        out.append(
            TrainLoadCases(
                t.spec.name, t.spec.cars, t.operating or speeds, speeds, t.check_speed, t.resonances, tuple(why)
            )
        )
    return out
