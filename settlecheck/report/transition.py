"""The report's transition part: the study's runs across the track-section boundaries, the boundary table against
the baseline without the step, the static transition rules and the critical embankment settlement
(docs/embankment.md). Formats :class:`settlecheck.rules.transition.TransitionResult`; computes nothing."""

from __future__ import annotations

from settlecheck.analysis.transition import LEVELS, WINDOW
from settlecheck.report import figures
from settlecheck.results import failure_text
from settlecheck.units import to_g, to_kmh, to_kn, to_mm, to_mn_per_m


def trace_figure_data(lt) -> dict:
    """The input of :func:`settlecheck.report.figures.transition_wheel_forces` from a
    :class:`settlecheck.analysis.transition.LineTransition` ([m], [kN])."""
    tr = lt.trace
    bounds = list(dict.fromkeys((r.boundary.x, r.boundary.from_stack, r.boundary.to_stack) for r in lt.rows))
    return {
        "x_wheel": {f"wheel {w + 1}": x for w, x in enumerate(tr.x)},
        "wheel_kN": {f"wheel {w + 1}": to_kn(f) for w, f in enumerate(tr.force)},
        "p0_kN": to_kn(tr.p0),
        "zone": lt.zone,
        "boundaries": bounds,
        "supports_x": list(lt.supports_x),
    }


def table_limits(tr, speed: float, track_type: str) -> dict:
    """The dynamic rules the boundary table's car-body and unloading columns are compared with (by their
    catalogue entry: the vertical car-body acceleration and the wheel unloading rate), applying at ``speed``
    [m/s] on ``track_type``: ``{"carbody": ActiveRule, "unloading": ActiveRule}`` (a key absent without one)."""
    out = {}
    for a in tr.rules.values():
        e = getattr(a, "index_entry", None)
        if a.kind != "dynamic" or e is None or not a.rule.applies_to(speed, track_type):
            continue
        if e.screening == "carbody" and e.channel == "carbody_acc":
            out.setdefault("carbody", a)
        elif e.screening == "unloading":
            out.setdefault("unloading", a)
    return out


def _row(r, limits: dict) -> dict:
    """One row of the boundary table (display units), the car body also in g, each against its rule's limit."""
    b = r.boundary
    out = {
        "x_m": b.x,
        "from_stack": b.from_stack,
        "to_stack": b.to_stack,
        "k_from": to_mn_per_m(b.from_stiffness),
        "k_to": to_mn_per_m(b.to_stiffness),
        "pier_mm": to_mm(r.pier),
        "embankment_mm": to_mm(r.embankment),
    }
    cb, un = limits.get("carbody"), limits.get("unloading")
    for key, ex in r.extremes().items():
        out[key] = None if ex is None else ex.to_json()
        if ex is None:
            continue
        over = []
        out[key]["carbody_g"] = to_g(ex.carbody_acc)
        if cb is not None:
            out[key]["carbody_utilisation"] = ex.carbody_acc / cb.limit_si
            over += [cb.id] if ex.carbody_acc > cb.limit_si else []
        if un is not None:
            out[key]["unloading_utilisation"] = ex.unloading / un.limit_si
            over += [un.id] if ex.unloading > un.limit_si else []
        out[key]["over"] = over
    return out


def track_type_note(rp) -> str | None:
    """Which track type governs the rules when a section's stack is ballasted under a ballastless track type (None
    otherwise): the project's ``[track] track_type`` selects every rule, the transition rules included."""
    track = rp.project.track
    if track.track_type != "ballastless" or not track.sections:
        return None
    ballasted = [
        (sec, st)
        for sec, st in zip(track.sections, rp.stacks, strict=False)
        if any(layer.name.lower() == "ballast" for layer in st.layers)
    ]
    if not ballasted:
        return None
    where = " and ".join(dict.fromkeys(sec.region or "a chainage" for sec, _ in ballasted))
    stacks = ", ".join(dict.fromkeys(st.id for _, st in ballasted))
    return (
        f"Track type: the project's track type, ballastless, selects every rule of this study, the pier rules and "
        f"the transition rules alike (the rules for ballastless track). The {where} section(s) carry a ballasted "
        f"support stack ({stacks}): its layers give the support stiffness and damping of the track on the "
        "embankment, while the limits applied there are those for ballastless track (the stricter ones), not those "
        "for a ballasted approach."
    )


def transition_section(num, study) -> dict | None:
    """Figures, tables and text data of the transition part of the history section (None without sections)."""
    tr = getattr(study, "transition", None)
    if tr is None or not tr.lines:
        return None
    lt = tr.lines[0]
    h = trace_figure_data(lt)
    limits = table_limits(tr, lt.speed, study.context.rp.project.track.track_type)
    emb = tr.embankment
    design = study.design_check.design_settlement or 0.0
    state = f"pier settlement {to_mm(design):.4g} mm" + (
        f", embankment {emb['design_settlement_mm']:.3g} mm ({emb['shape']})" if emb else ""
    )
    where = ", ".join(f"{x:.1f} m ({b} to {a})" for x, b, a in h["boundaries"])
    caption = (
        f"Wheel-rail forces of the first car across the track-section boundaries ({where}): {lt.train}, "
        f"{to_kmh(lt.speed):g} km/h, line {lt.line}, design state ({state}), {lt.trace.label.split(', ')[-1]}. "
        "Shaded: evaluation zone; red dashed: section boundary (stiffness step); thin verticals: supports."
    )
    figure = None  # no stiffness step (one stack along a line with a settled embankment): no boundary to plot
    if h["boundaries"]:
        figure = num.figure("transition", caption, figures.transition_wheel_forces(h), "history")
    table = num.table(
        "transition_extremes",
        f"Extremes of the first car at each track-section boundary (within ±{WINDOW:g} m) at {LEVELS} or more "
        "settlement levels: with the stiffness step, over the plain stretch "
        f"{WINDOW:g}–{2 * WINDOW:g} m before it, and on the baseline without the step (the stack the train comes "
        "from at every rail seat, the same excitation); worst over the study's realizations.",
        "history",
    )
    static = None
    if tr.static:
        static = num.table(
            "transition_static",
            "Static transition rules at the design state and the critical embankment settlement of each "
            "(the pier pattern at its design settlement).",
            "history",
        )
    return {
        "figure": figure,
        "table": table,
        "static_table": static,
        "rows": [_row(r, limits) for t in tr.lines for r in t.rows],
        "limits": {
            k: {"rule_id": a.id, "limit": a.to_unit(a.limit_si), "unit": a.rule.unit} for k, a in limits.items()
        },
        "lines": [t.to_json(with_trace=False) for t in tr.lines],
        "boundaries": h["boundaries"],
        "zone": lt.zone,
        "p0_kN": h["p0_kN"],
        "result": tr.to_json(),
        "track_type_note": track_type_note(study.context.rp),
        "window_m": WINDOW,
    }


def transition_conclusions(res: dict) -> list[str]:
    """The conclusion sentence of the embankment at the abutments (none without one), from results.json."""
    tr = res.get("transition") or {}
    c, emb = tr.get("critical_embankment"), tr.get("embankment")
    if not emb or c is None:
        return []
    if c["settlement_mm"] is None:
        head = f"no rule reaches its limit up to {emb['settlement_range_mm'][1]:.2f} mm"
    else:
        head = f"{c['settlement_mm']:.2f} mm, governed by the {c['kind']} rule {c['rule_id']} (line {c['girder']})"
    fails = tr.get("design_failures") or []
    if fails:
        state = "it fails: " + "; ".join(failure_text(f) for f in fails)
    else:
        mu = tr.get("max_utilisation")
        util = "" if mu is None else f" (highest utilisation {mu['utilisation']:.2f}, {mu['rule_id']})"
        state = f"every transition rule passes{util}"
    return [
        f"The critical embankment settlement (the largest amplitude of the {emb['shape']} bed settlement next to "
        f"the abutments at which every rule passes, the piers at their design settlement) is {head}; at the "
        f"design embankment settlement {emb['design_settlement_mm']:.2f} mm {state}. This is the embankment's "
        "result: the pier verdict is computed without the embankment settlement."
    ]
