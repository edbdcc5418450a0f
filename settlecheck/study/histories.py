"""Full runs of the governing cases (the time histories written beside results.json and shown in the report)."""

from __future__ import annotations

from settlecheck.analysis.cases import Case, run_case
from settlecheck.analysis.simulate import SimulationResult
from settlecheck.results import (
    StudyResult,
)


def governing_time_history(study: StudyResult, train: str) -> tuple[Case | None, SimulationResult | None]:
    """Full run of the governing case of ``train`` at its critical settlement ((None, None) if not reached).

    The case is the critical row's own description (speed [m/s], d* [m], realization), not a value rebuilt
    from the display units.
    """
    row = study.governing_of(train)
    if row is None:
        return None, None
    return row.case, run_case(study.context, row.case)
