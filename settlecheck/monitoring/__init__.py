"""Line-scale monitoring: measured pier settlements along a whole line.

Modules (import one way, ``lines`` -> ``surveys`` -> ``static`` / ``forecast`` -> ``screening`` -> ``dynamic`` ->
``run``):

* :mod:`~settlecheck.monitoring.lines` -- the line description (piers, chainages, span types), strict loading;
* :mod:`~settlecheck.monitoring.surveys` -- the survey table (pier, date, settlement; optionally per rail);
* :mod:`~settlecheck.monitoring.static` -- per location and survey: the settlement window around a pier, the rail
  deformation by the closed-form mapping and the static settlement checks;
* :mod:`~settlecheck.monitoring.forecast` -- settlement-time models (hyperbolic, exponential, Asaoka), fit,
  selection and the date an admissible settlement is reached;
* :mod:`~settlecheck.monitoring.screening` -- the static screening of a line, as frozen results with ``to_json``;
* :mod:`~settlecheck.monitoring.dynamic` -- the dynamic screening by superposition of per-support unit responses
  per window type, train and speed, and the full-run verification;
* :mod:`~settlecheck.monitoring.run` -- ``settlecheck monitor``: screening of every survey, verification, speed
  restrictions and the gate verdict of a survey.
"""
