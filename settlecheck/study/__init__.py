"""The study: from a resolved project to every critical settlement, the governing threshold, the check at
the design settlement and the static settlement checks, as a typed :class:`~settlecheck.results.StudyResult`.

Sits between the rules layer (it builds the criteria) and the report layer (which only reads its output). The
package re-exports the names the command line, the API, the monitoring, the tests and the benchmarks use.
"""

from settlecheck.study.assemble import (
    assemble,
    characteristic_rows,
    envelope_group,
    governing_case,
    irregularity_checks,
    measuring_point_rows,
    not_evaluable_flags,
    record_rows,
    timestamp,
    validity_flags,
    without_not_evaluable,
)
from settlecheck.study.channels import GoverningChannel, governing_channel, worst_lateral_channel
from settlecheck.study.histories import GoverningRun, governing_runs, governing_time_history
from settlecheck.study.load_cases import load_case_notes, train_load_cases
from settlecheck.study.modes import (
    CarBodyFrequencies,
    GirderFrequencies,
    Mode,
    car_body_modes,
    damped_modes,
    girder_frequency_rows,
    vehicle_frequency_rows,
)
from settlecheck.study.refinement import refinement_checks
from settlecheck.study.report_data import ReportData, report_data, with_governing_runs, with_report_data
from settlecheck.study.run import cache_dir_of, identical_inputs, limit_verification_summary, run_study, speed_check
from settlecheck.study.verdict import (
    BLOCKING_VALIDITY,
    classification_rows,
    design_check,
    settlement_measure,
    static_checks,
    verdict,
    verdict_notes,
)
from settlecheck.study.verification import companion_ids, critical_rows

__all__ = [
    "GoverningRun",
    "governing_runs",
    "ReportData",
    "report_data",
    "with_governing_runs",
    "with_report_data",
    "GoverningChannel",
    "governing_channel",
    "worst_lateral_channel",
    "CarBodyFrequencies",
    "GirderFrequencies",
    "Mode",
    "car_body_modes",
    "damped_modes",
    "girder_frequency_rows",
    "vehicle_frequency_rows",
    "BLOCKING_VALIDITY",
    "assemble",
    "cache_dir_of",
    "characteristic_rows",
    "classification_rows",
    "companion_ids",
    "critical_rows",
    "design_check",
    "envelope_group",
    "governing_case",
    "governing_time_history",
    "identical_inputs",
    "irregularity_checks",
    "limit_verification_summary",
    "load_case_notes",
    "measuring_point_rows",
    "not_evaluable_flags",
    "record_rows",
    "refinement_checks",
    "run_study",
    "settlement_measure",
    "speed_check",
    "static_checks",
    "timestamp",
    "train_load_cases",
    "validity_flags",
    "verdict",
    "verdict_notes",
    "without_not_evaluable",
]
