"""Outputs of ``settlecheck monitor``: the line report (HTML/PDF), results.json and JUnit XML (one test case per
location of the gate survey).

The report is one jinja2 render of ``templates/monitor.html`` (it extends ``base.html``, so it shares the print
CSS of the study report) and WeasyPrint for the PDF (:func:`settlecheck.report.render.write_pdf`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from settlecheck import __version__
from settlecheck.monitoring.lines import k_chainage
from settlecheck.monitoring.modes import SECONDS_PER_YEAR
from settlecheck.monitoring.run import MonitoringResult
from settlecheck.monitoring.surveys import SECONDS_PER_DAY
from settlecheck.monitoring.urgency import CLASSES, state_order
from settlecheck.report import figures
from settlecheck.report.files import write_json
from settlecheck.report.outputs import write_text_atomic
from settlecheck.report.render import environment, write_pdf
from settlecheck.study import timestamp
from settlecheck.units import to_km, to_kmh

MM = 1e-3
WORST_ROWS = 20
"""Rows of the worst-locations table beyond the failing ones [-]."""


@figures.styled
def utilisation_figure(result: MonitoringResult) -> str:
    """Utilisation along the chainage per survey: static (top) and dynamic (bottom) panels, SVG text."""
    dyn = result.dynamic_utilisation
    nrows = 1 if dyn is None else 2
    fig, axes = figures.panel_grid(nrows, 1, 1.7, legend="right")
    ch_km = to_km(result.line.chainages)
    names = result.surveys.surveys
    panels = [("static", np.stack([s.max_utilisation for s in result.static.surveys]))]
    if dyn is not None:
        panels.append(("dynamic", dyn))
    n = len(names)
    for ax, (what, u) in zip(axes[:, 0], panels):
        for j in range(n):
            gate = j == result.gate_survey
            shade = 0.8 - 0.6 * j / max(n - 1, 1)
            ax.plot(
                ch_km,
                u[j],
                color="#b8322a" if gate else str(shade),
                lw=1.2 if gate else 0.6,
                zorder=3 if gate else 2,
                label=f"{names[j]}{' (gate)' if gate else ''}",
            )
        if what == "dynamic":
            base = [np.stack(list(d.baseline.values())) for d in result.dynamic if d.baseline]
            if base:
                b = np.nanmax(np.concatenate(base), axis=0)
                ax.plot(ch_km, b, color="#1f5fa8", lw=0.7, ls="-.", zorder=4, label="irregularity alone")
        ax.axhline(1.0, color="k", lw=0.8, ls="--", label="limit")
        ax.axhline(result.static.margin, color="k", lw=0.6, ls=":", label=f"verify margin {result.static.margin:g}")
        ax.set_ylabel(f"{what} utilisation [-]")
        ax.set_xlim(ch_km[0], ch_km[-1])
        ax.set_ylim(bottom=0)
    axes[-1, 0].set_xlabel("chainage [km]")
    _legend_small(fig, axes[0, 0], n)
    return figures.svg_text(fig)


def _legend_small(fig: Figure, ax, n: int) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if n > 8:  # first, gate, last and the reference lines
        keep = [i for i, lab in enumerate(labels) if i in (0, n - 1) or "(gate)" in lab or i >= n]
        handles, labels = [handles[i] for i in keep], [labels[i] for i in keep]
    fig.legend(
        handles, labels, loc="upper left", bbox_to_anchor=(1 - figures.LEGEND_IN / figures.WIDTH_IN + 0.01, 0.98)
    )


def hot_spot_figure(result: MonitoringResult, spot) -> str:
    """Time-settlement plot of a hot spot, SVG text: readings, fitted curve and its 95 % prediction band of every
    support (left), and the governing differential or angular mode with its forecast band (right, if any)."""
    a = result.assessment
    surveys = result.surveys
    j = result.gate_survey
    gate_date = surveys.dates[j].max()
    months = max(24.0, result.monitor.plan_horizon_months)
    end = gate_date + np.timedelta64(int(months * 30.44), "D")
    other = [s for s in spot.states if s.mode.kind != "uniform"]
    ncols = 2 if other else 1
    fig, axes = figures.panel_grid(1, ncols, 1.9, legend="bottom")
    ax = axes[0, 0]
    uni = next((r for r in result.static.rules if r.index == "pier_uniform_settlement"), None)
    colors = ["#1f5fa8", "#b8322a", "#2a8a3e", "#8a5a2a", "#6a3d9a", "#444444", "#c06000", "#008080"]
    for i, k in enumerate(spot.supports[:8]):
        rail = "left" if surveys.left[j, k] >= surveys.right[j, k] else "right"
        table = surveys.left if rail == "left" else surveys.right
        col = colors[i % len(colors)]
        ax.plot(surveys.dates[:, k], table[:, k] / MM, "o", ms=2.5, color=col, label=f"{result.line.ids[k]} {rail}")
        f = a.forecasts[rail][k]
        if f.selected is not None:
            grid = np.arange(f.origin, end, np.timedelta64(15, "D"))
            mean, lo, hi = f.settlement_at(grid)
            ax.plot(grid, mean / MM, "-", lw=0.9, color=col)
            ax.fill_between(grid, lo / MM, hi / MM, color=col, alpha=0.15, lw=0)
    if uni is not None:
        ax.axhline(uni.limit, color="k", ls="--", lw=0.8, label=f"uniform limit {uni.limit:g} mm")
    ax.axvline(gate_date, color="0.5", lw=0.6, ls=":")
    ax.set_ylabel("settlement [mm]")
    ax.set_title("settlement, fit and 95 % band")
    if other:
        s = other[0]
        axr = axes[0, 1]
        rule = s.mode.rule
        unit = rule.rule.unit
        read = surveys.dates[:, list(s.mode.supports)].max(axis=1)
        axr.plot(read, rule.to_unit(s.values), "o", ms=2.5, color="#b8322a", label=f"{s.mode.kind} {s.mode.label}")
        fc = [a.forecasts[s.rail][k] for k in s.mode.supports]
        if all(f.selected is not None for f in fc):
            grid = np.arange(max(f.origin for f in fc), end, np.timedelta64(15, "D"))
            mean, se = _combination(fc, s.mode.coeffs, grid)
            q = 1.96
            axr.plot(grid, rule.to_unit(np.abs(mean)), "-", lw=0.9, color="#b8322a", label=f"fit ({s.rail} rail)")
            axr.fill_between(
                grid, rule.to_unit(np.abs(mean) - q * se), rule.to_unit(np.abs(mean) + q * se), color="#b8322a",
                alpha=0.15, lw=0, label="95 % band",
            )  # fmt: skip
        axr.axhline(
            rule.to_unit(s.mode.limit), color="k", ls="--", lw=0.8, label=f"limit {rule.to_unit(s.mode.limit):g}"
        )
        axr.axvline(gate_date, color="0.5", lw=0.6, ls=":")
        axr.set_ylabel(f"{s.mode.kind} [{unit}]")
        axr.set_title(f"{s.mode.kind} {s.mode.label}")
        axr.legend(loc="upper left", fontsize=6)
    for axx in axes[0]:
        axx.tick_params(axis="x", labelrotation=30)
    ax.legend(loc="upper left", fontsize=6, ncol=2)
    return figures.svg_text(fig)


def _combination(forecasts, coeffs, dates) -> tuple[np.ndarray, np.ndarray]:
    """Mean [m or rad] and standard error of the mean of sum_i c_i s_i(t) at ``dates`` (independent fits)."""
    mean = np.zeros(len(dates))
    var = np.zeros(len(dates))
    for f, c in zip(forecasts, coeffs):
        t = (np.asarray(dates, dtype="datetime64[D]") - f.origin).astype(float) * SECONDS_PER_DAY
        m, se, _pred = f.selected.bands(t)
        mean += c * m
        var += (c * se) ** 2
    return mean, np.sqrt(var)


def _spot_rows(result: MonitoringResult, js: dict) -> list[dict]:
    """Per hot spot the facts of its table row and its detail (supports, modes, actions, figure)."""
    a = result.assessment
    j = result.gate_survey
    dparts = {d["pier"]: d for d in js.get("dynamic_parts", [])}
    h = result.monitor.forecast_horizon_years
    out = []
    for spot in a.spots:
        gov = spot.states[0] if spot.states else None
        ids = [result.line.ids[k] for k in spot.supports]
        dyn_rows = [dparts[p] for p in ids if p in dparts]
        dyn = max(dyn_rows, key=lambda d: d["utilisation"]) if dyn_rows else None
        supports = []
        for k in spot.supports:
            pid = result.line.ids[k]
            uni = next((s for s in a.states if s.mode.kind == "uniform" and s.mode.supports == (k,)), None)
            cls = a.classes[k]
            supports.append(
                {
                    "pier": pid,
                    "chainage": k_chainage(result.line.chainages[k]),
                    "left_mm": result.surveys.left[j, k] / MM,
                    "right_mm": result.surveys.right[j, k] / MM,
                    "rate_mm_per_year": None if uni is None else uni.rate * SECONDS_PER_YEAR / MM,
                    "class": cls.cls,
                    "reasons": cls.reasons,
                    "dynamic": dparts.get(pid),
                }
            )
        out.append(
            {
                "label": spot.label,
                "chainage": f"{k_chainage(result.line.chainages[spot.supports[0]])}"
                + (f" - {k_chainage(result.line.chainages[spot.supports[-1]])}" if len(spot.supports) > 1 else ""),
                "cls": spot.cls,
                "utilisation": spot.utilisation,
                "governing": None if gov is None else _mode_row(gov, h),
                "modes": [_mode_row(s, h) for s in spot.states],
                "dynamic": dyn,
                "supports": supports,
                "actions": a.actions[spot.label],
                "window": _spot_window_text(result, spot),
                "figure": hot_spot_figure(result, spot) if spot.cls != "normal" else "",
            }
        )
    return out


def _spot_window_text(result: MonitoringResult, spot) -> str:
    """The window of a hot spot's dynamic values and the convergence check behind it (one sentence)."""
    if result.window_spans is None:
        return ""
    n = int(max(result.window_spans[k] for k in spot.supports))
    c = result.window_choice_of(spot.supports)
    if c is None:
        return f"{n} spans each side (no window check: no dynamic rule applies)."
    return f"{n} spans each side. {c.text()}"


def _mode_row(s, horizon: float) -> dict:
    rule = s.mode.rule
    to = rule.to_unit
    return {
        "kind": s.mode.kind,
        "label": s.mode.label,
        "rule_id": rule.id,
        "unit": rule.rule.unit,
        "value": to(s.value),
        "limit": to(s.mode.limit),
        "utilisation": s.utilisation,
        "rail": s.rail,
        "rate": to(s.rate * SECONDS_PER_YEAR),
        "rate_fitted": None if s.rate_fitted is None else to(s.rate_fitted * SECONDS_PER_YEAR),
        "state": s.state,
        "text": s.text(horizon),
        "first_exceeded": None if s.first_exceeded is None else str(s.first_exceeded),
    }


def context(result: MonitoringResult) -> dict:
    """Template context of the line report."""
    js = result.to_json()
    st = js["static"]
    j = result.gate_survey
    gate_label = result.surveys.surveys[j]
    worst = sorted(js["locations"], key=lambda v: -max(v["static_utilisation"], v["dynamic_utilisation"] or 0.0))
    failing = [v for v in worst if v["status"] == "fail"]
    n_fail = len(failing)
    worst = worst[: max(WORST_ROWS, n_fail)]
    for v in worst:
        v["chainage"] = k_chainage(v["chainage_m"])
    a = result.assessment
    spots = _spot_rows(result, js) if a is not None else []
    by_class = {c: [s["label"] for s in spots if s["cls"] == c] for c in CLASSES}
    h = result.monitor.forecast_horizon_years
    modes = []
    if a is not None:
        wu = result.monitor.watch_utilisation
        shown = [s for s in a.states if s.state in ("over", "expected") or s.utilisation >= wu]
        modes = [_mode_row(s, h) for s in sorted(shown, key=state_order)]
    restrictions = js["speed_restrictions"]
    for r in restrictions:
        r["chainage"] = k_chainage(r["chainage_m"])
    dyn_rules = js["dynamic"]["rules"]
    adjust = js.get("fastener_adjustment", {"assessed": False, "range": None, "hot_spots": []})
    return {
        "version": __version__,
        "model_version": js["model_version"],
        "generated": timestamp(),
        "line": result.line.info.name,
        "description": result.line.info.description,
        "synthetic": result.line.info.synthetic,
        "signoff": js["sign_off"],
        "n_supports": result.line.n_supports,
        "surveys": list(result.surveys.surveys),
        "gate": gate_label,
        "gate_date": str(result.surveys.dates[j].max()),
        "passed": result.passed,
        "n_fail": n_fail,
        "failing": [
            {"pier": v["pier"], "chainage": k_chainage(v["chainage_m"]), "failures": v["failures"]} for v in failing
        ],
        "by_class": by_class,
        "n_normal": sum(1 for c in (a.classes if a else ()) if c.cls == "normal"),
        "static_rules": st["rules"],
        "dynamic_rules": dyn_rules,
        "trains": [
            {"train": d.train, "speed_kmh": to_kmh(d.speed), "rules": sorted(d.utilisation)} for d in result.dynamic
        ],
        "figure": utilisation_figure(result),
        "spots": spots,
        "modes": modes,
        "settings": js.get("monitor_settings", {}),
        "survey_interval": js.get("survey_interval_months"),
        "worst": worst,
        "adjust": adjust,
        "restrictions": restrictions,
        "verification": js["verification"],
        "screening_error": js["screening_error"],
        "margin": result.static.margin,
        "inputs": js["input_sha256"],
        "ruleset_sha256": js["ruleset_sha256"],
        "rules": js["rules"],
        "caveats": js["caveats"],
        "seeds": js["seeds"],
        "execution": js["execution"],
        "window_spans": result.static.window_spans,
        "window_checks": [c.text() for c in result.window_choices],
        "refused": sum(1 for f in st["forecasts"] if f["selected"] is None),
    }


def render_monitor_html(result: MonitoringResult) -> str:
    """The self-contained HTML line report."""
    return environment().get_template("monitor.html").render(**context(result))


def monitor_junit(result: MonitoringResult) -> str:
    """JUnit XML: one test case per location of the gate survey; a failing location lists its failing rules."""
    suite = ET.Element("testsuite", name=f"settlecheck monitor: {result.line.info.name}")
    gate = result.surveys.surveys[result.gate_survey]
    fail = 0
    for v in result.verdicts:
        case = ET.SubElement(suite, "testcase", classname=f"monitor.{gate}", name=f"{v.pier} @ {v.chainage:.3f} m")
        if v.failures:
            fail += 1
            ET.SubElement(case, "failure", message=f"{v.pier}: " + "; ".join(v.failures))
    suite.set("tests", str(len(result.verdicts)))
    suite.set("failures", str(fail))
    suite.set("errors", "0")
    suite.set("skipped", "0")
    ET.indent(suite)
    return ET.tostring(suite, encoding="unicode", xml_declaration=True)


@dataclass(frozen=True)
class MonitorFiles:
    """Files written by :func:`write_monitor_outputs` (None: not written)."""

    results: Path
    html: Path | None
    pdf: Path | None
    pdf_note: str | None
    junit: Path | None


def write_monitor_outputs(
    result: MonitoringResult,
    outdir: str | Path,
    *,
    report: bool = True,
    pdf: bool = True,
    junit: str | Path | None = None,
) -> MonitorFiles:
    """Write results.json (always), monitor.html and monitor.pdf (``report``, ``pdf``) and the JUnit XML."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    results = write_json(result.to_json(), out / "results.json")
    html = pdf_path = note = None
    if report:
        text = render_monitor_html(result)
        html = out / "monitor.html"
        write_text_atomic(html, text)
        if pdf:
            pdf_path = out / "monitor.pdf"
            note = write_pdf(text, pdf_path)
            if note is not None:
                pdf_path = None
    jpath = None
    if junit is not None:
        jpath = Path(junit)
        write_text_atomic(jpath, monitor_junit(result))
    return MonitorFiles(results, html, pdf_path, note, jpath)
