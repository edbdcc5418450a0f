"""Limits the code writes as constant + factor x P0 (GB/T 5599 wheelset lateral force H): the index is H over each
wheelset's own limit, so the report prints H and the limit in kN, per train, beside the ratio. The axle loads and
limits are the study's (:mod:`settlecheck.study.axle_load`); here they only become display values."""

from __future__ import annotations

from settlecheck.units import to_kn


def axle_limit_rows(limits) -> dict[str, list[dict]]:
    """Rule id -> per train ``train``, ``p0_kN`` and ``limit_kN`` as (min, max) [kN] and ``uniform``, from the
    study's :class:`~settlecheck.study.axle_load.AxleLoadLimit` rows."""
    out: dict[str, list[dict]] = {}
    for a in limits:
        out.setdefault(a.rule_id, []).append(
            {
                "train": a.train,
                "p0_kN": (to_kn(a.axle_load[0]), to_kn(a.axle_load[1])),
                "limit_kN": (to_kn(a.limit[0]), to_kn(a.limit[1])),
                "uniform": a.uniform,
            }
        )
    return out


def add_forces(res: dict, limits) -> None:
    """Add, in place, to the display copy of results.json: ``axle_limits`` to every rule with an axle-load limit and
    ``force_kN``, ``force_limit_kN`` (H and its limit [kN]: the ratio and its limit 1 times the train's force limit)
    to its design outcomes of a train whose wheelsets share one limit (``force_note`` when they do not).

    Parameters
    ----------
    res : dict
        The display copy of results.json.
    limits : tuple of AxleLoadLimit
        :attr:`settlecheck.study.report_data.ReportData.axle_limits`.
    """
    rows = axle_limit_rows(limits)
    rules = {r["rule_id"]: r for r in res["rules"] if r["rule_id"] in rows}
    for rid, r in rules.items():
        r["axle_limits"] = rows[rid]
    for o in res["design_check"]["outcomes"]:
        r = rules.get(o["rule_id"])
        if r is None or o["value"] is None:
            continue
        row = next(a for a in r["axle_limits"] if a["train"] == o["train"])
        lo, hi = row["limit_kN"]
        if row["uniform"]:
            o["force_kN"], o["force_limit_kN"] = o["value"] * hi, o["limit"] * hi
        else:
            o["force_note"] = f"H over each wheelset's own limit, {lo:.1f}-{hi:.1f} kN"
