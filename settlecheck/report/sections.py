"""Report sections read from the resolved project: project and line description, model description, vehicle
parameter tables, damping assumptions and load cases.

Everything here is plain data for the templates (no HTML). The natural frequencies and the governing channels are
the study's (:mod:`settlecheck.study.modes`, :mod:`settlecheck.study.channels`); nothing here simulates or derives
an index.
"""

from __future__ import annotations

from settlecheck.model.vehicle import HALF_VEHICLE_SHARE
from settlecheck.study.modes import car_types
from settlecheck.units import to_kmh, to_kn, to_kns_per_m, to_mm, to_mn_per_m, to_ms

VEHICLE_PARAMETERS = (
    ("car_body_mass", "car-body mass M_c", "kg", float, "{:,.0f}"),
    ("car_body_pitch_inertia", "car-body pitch inertia J_c", "kg m²", float, "{:,.0f}"),
    ("bogie_mass", "bogie-frame mass M_t (one bogie)", "kg", float, "{:,.0f}"),
    ("bogie_pitch_inertia", "bogie pitch inertia J_t (one bogie)", "kg m²", float, "{:,.0f}"),
    ("wheelset_mass", "wheelset mass M_w (one wheelset)", "kg", float, "{:,.0f}"),
    ("primary_stiffness", "primary stiffness k_pz (per axle box)", "MN/m", to_mn_per_m, "{:.3g}"),
    ("primary_damping", "primary damping c_pz (per axle box)", "kN s/m", to_kns_per_m, "{:.3g}"),
    ("secondary_stiffness", "secondary stiffness k_sz (per bogie side)", "MN/m", to_mn_per_m, "{:.3g}"),
    ("secondary_damping", "secondary damping c_sz (per bogie side)", "kN s/m", to_kns_per_m, "{:.3g}"),
    ("half_bogie_spacing", "half bogie spacing l_c", "m", float, "{:.3f}"),
    ("half_wheelbase", "half wheelbase l_t", "m", float, "{:.3f}"),
    ("overhang_front", "front overhang (bogie centre to car end)", "m", float, "{:.3f}"),
    ("overhang_rear", "rear overhang (bogie centre to car end)", "m", float, "{:.3f}"),
    ("wheel_radius", "wheel rolling radius R_0", "m", float, "{:.3f}"),
)
"""(CarData attribute, label, display unit, conversion SI -> display unit (:mod:`settlecheck.units`), format) of the
vehicle tables."""


def vehicle_tables(rp) -> list[dict]:
    """Vehicle parameter tables: one per vehicle data set, one column per car type, with the source."""
    tables, seen = [], {}
    for t in rp.trains:
        v = t.vehicle
        if v.id in seen:
            seen[v.id]["trains"].append(t.spec.name)
            continue
        types = car_types(v, t.spec.cars)
        rows = []
        for attr, label, unit, convert, fmt in VEHICLE_PARAMETERS:
            rows.append(
                {"label": label, "unit": unit, "values": [fmt.format(convert(getattr(c, attr))) for _, c, _ in types]}
            )
        rows.append(
            {"label": "damper linearisation", "unit": "–", "values": [c.damping_linearisation for _, c, _ in types]}
        )
        pv = v.provenance
        table = {
            "id": v.id,
            "name": v.name,
            "trains": [t.spec.name],
            "cars": [{"id": cid, "positions": pos} for cid, _, pos in types],
            "rows": rows,
            "source": pv.source,
            "date": pv.date,
            "evidence": pv.evidence,
            "convention": v.convention_in_source,
            "proxy": pv.proxy,
            "proxy_for": pv.proxy_for,
            "proxy_reason": pv.proxy_reason,
            "static_wheel_load_kn": [to_kn(c.static_wheel_load) for _, c, _ in types],
        }
        seen[v.id] = table
        tables.append(table)
    return tables


def _support_row(rp) -> dict:
    """The rail-support row of the model table: the fastener, or the support stacks of the track sections."""
    f = rp.fastener
    if not rp.project.track.sections:
        return {
            "component": "fastener",
            "model": "discrete linear spring-dashpot per rail seat between rail and girder (or ground)",
            "data": f"{f.id}: k_p = {to_mn_per_m(f.stiffness):.4g} MN/m, c_p = {to_kns_per_m(f.damping):.4g} kN s/m, "
            f"spacing {f.spacing:g} m",
        }
    parts = []
    for sec, st in zip(rp.project.track.sections, rp.stacks):
        where = (
            sec.region
            or f"{sec.from_x if sec.from_x is not None else '-inf'} to {sec.to_x if sec.to_x is not None else 'inf'} m"
        )
        parts.append(f"{where}: {st.id} ({stack_layers_text(st)}; series {to_mn_per_m(st.series_stiffness):.4g} MN/m)")
    return {
        "component": "rail supports",
        "model": "support stack per rail seat: up to three spring-dashpot layers with lumped masses between them, "
        "the lowest on the girder (or ground); the masses of each stack are integrated implicitly (Newmark) and "
        f"coupled to the rail by the pad; the stacks replace the spring of the fastener {f.id}",
        "data": "; ".join(parts) + f"; spacing {f.spacing:g} m",
    }


def stack_layers_text(st) -> str:
    """The layers of a support stack from the rail down, with stiffness [MN/m], damping [kN s/m] and the
    masses between them [kg]: "rail pad 65 MN/m, 75 kN s/m – 125.5 kg half sleeper – ..."."""
    return " – ".join(
        f"{la.name} {to_mn_per_m(la.stiffness):.4g} MN/m, {to_kns_per_m(la.damping):.4g} kN s/m"
        + (f" – {la.mass_below:g} kg {la.mass_below_name}".rstrip() if la.mass_below is not None else "")
        for la in st.layers
    )


def model_description(rp) -> list[dict]:
    """The model's components with their data (rows: component, model, data)."""
    a = rp.project.analysis
    r = rp.rail
    n_modes = sorted({g.modes for ln in rp.lines for g in ln.girders})
    share = HALF_VEHICLE_SHARE
    return [
        {
            "component": "vehicle",
            "model": "10 DOF per car in the vertical plane: car-body bounce and pitch, two bogies bounce and pitch, "
            f"four wheelsets bounce; linear primary and secondary suspension; cars not coupled vertically; "
            f"one rail carries {share:g} of each car (half vehicle)",
            "data": ", ".join(dict.fromkeys(t.vehicle.id for t in rp.trains)),
        },
        {
            "component": "rail",
            "model": f"Euler-Bernoulli beam (Hermite elements, {a.elements_per_bay} per fastener bay) on a moving "
            f"window {a.window_margin:g} m beyond the first and last wheel",
            "data": f"{r.id}: EI = {to_mn_per_m(r.bending_stiffness):.3f} MN m², m = {r.mass_per_length:.2f} kg/m",
        },
        _support_row(rp),
        {
            "component": "girder",
            "model": "simply supported Euler-Bernoulli beams by modal superposition, "
            f"{' / '.join(str(n) for n in n_modes)} vertical mode(s) per girder, modal damping; overhangs follow the "
            "end rotation; one rail loads half the girder (EI/2, m/2)",
            "data": ", ".join(dict.fromkeys(g.id for ln in rp.lines for g in ln.girders)),
        },
        {
            "component": "wheel-rail contact",
            "model": "rigid: the wheel follows rail + profile while the force is compressive (wheelsets implicit "
            "with the rail), loss of contact allowed"
            if a.contact == "rigid"
            else "nonlinear Hertz spring P = (δ/G)^(3/2) for compression δ > 0, P = 0 otherwise "
            "(loss of contact allowed)",
            "data": "no contact compliance"
            if a.contact == "rigid"
            else f"G from the {rp.project.track.wheel_profile} tread formula",
        },
        {
            "component": "excitation",
            "model": "static rail deformation from the pier settlement (closed form) + random vertical "
            "irregularity + deterministic defects, as one profile under the wheels",
            "data": rp.spectrum.id if rp.spectrum is not None else "no random irregularity",
        },
        {
            "component": "time integration",
            "model": f"rail: Newmark (γ = {a.rail_newmark_gamma:g}, β = {a.rail_newmark_beta:.6g}"
            + ("; trapezoidal rule" if a.rail_newmark_gamma == 0.5 else "; slightly dissipative")
            + "); vehicles and girders: Zhai's explicit two-step method (ψ = φ = 1/2)",
            "data": f"Δt = {to_ms(a.dt):g} ms; output {a.output_rate:g} Hz (block averages)",
        },
    ]


def damping_assumptions(rp) -> list[dict]:
    """Where the model's damping comes from and what it is (rows: part, assumption)."""
    rows = []
    for g in dict((g.id, g) for ln in rp.lines for g in ln.girders).values():  # girder types in order of first use
        rows.append(
            {
                "part": f"girder {g.id}",
                "assumption": (
                    f"Rayleigh damping C = αM + βK, α = {g.rayleigh_alpha:.4g} 1/s, β = {g.rayleigh_beta:.4g} s "
                    "(ζ_n = α/(2ω_n) + βω_n/2)"
                    if g.rayleigh
                    else f"modal damping ratio ζ = {g.damping_ratio:.3g} in every mode (stiffness-"
                    "independent, as in the girder data)"
                ),
            }
        )
    for t in vehicle_tables(rp):
        lin = sorted({r for r in t["rows"][-1]["values"]})
        rows.append(
            {
                "part": f"vehicle {t['id']}",
                "assumption": "viscous primary and secondary dampers (values per car type in the vehicle table); "
                f"linearisation: {'; '.join(lin)}",
            }
        )
    f = rp.fastener
    if not rp.project.track.sections:
        rows.append(
            {
                "part": f"fastener {f.id}",
                "assumption": f"viscous c_p = {to_kns_per_m(f.damping):.4g} kN s/m per rail seat ({f.context})",
            }
        )
    for st in dict((st.id, st) for st in rp.stacks).values():
        rows.append(
            {
                "part": f"support stack {st.id}",
                "assumption": "viscous dashpot in every layer, per rail seat: "
                + "; ".join(f"{la.name} c = {to_kns_per_m(la.damping):.4g} kN s/m" for la in st.layers)
                + f" ({st.context}); replaces the fastener {f.id}",
            }
        )
    rows.append({"part": f"rail {rp.rail.id}", "assumption": "no material damping of the rail itself"})
    rows.append({"part": "wheel-rail contact", "assumption": "undamped Hertz contact"})
    return rows


def load_cases(rp, n_realizations: int) -> dict:
    """The load-case matrix: trains x speeds x girder lines x settlement range x realizations."""
    a = rp.project.analysis
    trains = [
        {
            "train": t.spec.name,
            "cars": t.spec.cars,
            "speeds_kmh": [round(float(to_kmh(v)), 6) for v in t.spec.speed_list],
        }
        for t in rp.trains
    ]
    lines = [
        {
            "line": ln.spec.name,
            "girders": len(ln.girders),
            "settled": "profile (d = its largest |settlement|)"
            if ln.spec.settled_pier is None
            else f"support {ln.spec.settled_pier}",
            "range_mm": [to_mm(x) for x in ln.spec.settlement_range],
        }
        for ln in rp.lines
    ]
    n_speed_cases = sum(len(t["speeds_kmh"]) for t in trains)
    return {
        "trains": trains,
        "lines": lines,
        "realizations": n_realizations,
        "groups": n_speed_cases * len(lines),
        "grid_step_mm": to_mm(a.grid_step),
        "method": a.method,
    }


def project_description(rp) -> dict:
    """Project, track and lines in words and numbers."""
    p = rp.project
    lines = []
    for ln in rp.lines:
        g = ln.girders
        lengths = sum(x.length for x in g) + ln.spec.gap * (len(g) - 1)
        lines.append(
            {
                "name": ln.spec.name,
                "girders": len(g),
                "types": ", ".join(dict.fromkeys(x.name for x in g)),
                "spans_m": ", ".join(dict.fromkeys(f"{x.span:g}" for x in g)),
                "length_m": lengths,
                "gap_m": ln.spec.gap,
                "settled": "settlement profile (d = its largest |settlement|)"
                if ln.spec.settled_pier is None
                else f"support {ln.spec.settled_pier}",
            }
        )
    return {
        "name": p.project.name,
        "description": p.project.description,
        "design_settlement_mm": None if p.project.design_settlement is None else to_mm(p.project.design_settlement),
        "target_threshold_mm": None if p.project.target_threshold is None else to_mm(p.project.target_threshold),
        "track_type": p.track.track_type,
        "rail": rp.rail.name,
        "fastener": rp.fastener.name
        if not p.track.sections
        else f"{rp.fastener.id} for the rail-seat spacing {rp.fastener.spacing:g} m only; its spring and dashpot are "
        f"replaced by the support stacks {', '.join(dict.fromkeys(st.id for st in rp.stacks))} of the track sections",
        "lines": lines,
    }


SPATIAL_PARAMETERS = (
    ("car_body_roll_inertia", "car-body roll inertia J_cx", "kg m²", float, "{:,.0f}"),
    ("car_body_yaw_inertia", "car-body yaw inertia J_cz", "kg m²", float, "{:,.0f}"),
    ("bogie_roll_inertia", "bogie roll inertia J_tx (one bogie)", "kg m²", float, "{:,.0f}"),
    ("bogie_yaw_inertia", "bogie yaw inertia J_tz (one bogie)", "kg m²", float, "{:,.0f}"),
    ("wheelset_roll_inertia", "wheelset roll inertia J_wx", "kg m²", float, "{:,.0f}"),
    ("wheelset_yaw_inertia", "wheelset yaw inertia J_wz", "kg m²", float, "{:,.0f}"),
    ("height_car_body", "car-body CG above rail top", "m", float, "{:.3f}"),
    ("height_bogie", "bogie-frame CG above rail top", "m", float, "{:.3f}"),
    ("primary_half_span", "lateral half span of the primary springs", "m", float, "{:.3f}"),
    ("primary_stiffness_x", "primary stiffness k_px (per axle box)", "MN/m", to_mn_per_m, "{:.3g}"),
    ("primary_stiffness_y", "primary stiffness k_py (per axle box)", "MN/m", to_mn_per_m, "{:.3g}"),
    ("arm_stiffness_x", "axle-box arm node, longitudinal", "MN/m", to_mn_per_m, "{:.4g}"),
    ("arm_stiffness_y", "axle-box arm node, lateral", "MN/m", to_mn_per_m, "{:.4g}"),
    ("primary_damper", "primary vertical damper, first slope (per box)", "kN s/m", to_kns_per_m, "{:.4g}"),
    ("secondary_half_span", "lateral half span of the air springs", "m", float, "{:.3f}"),
    ("secondary_stiffness_x", "secondary stiffness k_sx (per air spring)", "MN/m", to_mn_per_m, "{:.3g}"),
    ("secondary_stiffness_y", "secondary stiffness k_sy (per air spring)", "MN/m", to_mn_per_m, "{:.3g}"),
    ("lateral_damper", "secondary lateral damper, first slope", "kN s/m", to_kns_per_m, "{:.4g}"),
    ("lateral_damper_joint", "lateral damper series joint (0 = none)", "MN/m", to_mn_per_m, "{:.4g}"),
    ("yaw_damper", "anti-yaw damper, first slope (per bogie side)", "kN s/m", to_kns_per_m, "{:.5g}"),
    ("yaw_damper_joint", "anti-yaw damper series joint (0 = none)", "MN/m", to_mn_per_m, "{:.4g}"),
    ("anti_roll_stiffness", "anti-roll bar (per bogie)", "MN m/rad", to_mn_per_m, "{:.4g}"),
    ("traction_rod_stiffness", "traction rod (per bogie)", "MN/m", to_mn_per_m, "{:.4g}"),
)
"""(SpatialCarData attribute, label, display unit, conversion SI -> display unit, format) of the spatial tables."""


def _spatial_sets(rp) -> list:
    """The spatial data sets of the fleet, one per data set id, in fleet order."""
    from settlecheck.analysis.context import spatial_vehicle_of

    out: dict = {}
    for i in range(len(rp.trains)):
        sp = spatial_vehicle_of(rp, i)
        out.setdefault(sp.id, sp)
    return list(out.values())


def _profile_label(pid: str) -> str:
    """A profile id with its status: 'lma_proxy (PROXY for ..., geometry of s1002; definition not verified)'."""
    from settlecheck.config import library

    d = library.load("profiles", pid)
    tags = []
    if d.provenance.proxy:
        tags.append(f"PROXY for {d.provenance.proxy_for}" + (f", geometry of {d.same_as}" if d.same_as else ""))
    if not d.verified:
        tags.append("definition not verified")
    return pid + (f" ({'; '.join(tags)})" if tags else "")


def spatial_vehicle_tables(rp) -> list[dict]:
    """Lateral, roll and yaw parameters of the 35-DOF car: one table per spatial data set (the values apply to
    every car of the vertical vehicle it extends), with the source and the linearisation of the dampers."""
    tables = []
    for sp in _spatial_sets(rp):
        rows = [
            {"label": label, "unit": unit, "value": fmt.format(convert(getattr(sp.car, attr)))}
            for attr, label, unit, convert, fmt in SPATIAL_PARAMETERS
        ]
        rows.append({"label": "rolling-circle spacing 2 b₀", "unit": "m", "value": f"{sp.rolling_circle_spacing:.3f}"})
        pv = sp.provenance
        tables.append(
            {
                "id": sp.id,
                "name": sp.name,
                "vertical_vehicle": sp.vertical_vehicle,
                "trains": [t.spec.name for t in rp.trains if t.vehicle.id == sp.vertical_vehicle],
                "rows": rows,
                "wheel_profile": _profile_label(sp.wheel_profile),
                "rail_profile": _profile_label(sp.rail_profile),
                "damping_linearisation": sp.damping_linearisation,
                "estimated": list(sp.estimated),
                "source": pv.source,
                "date": pv.date,
                "evidence": pv.evidence,
            }
        )
    return tables


def spatial_data_sets(rp) -> list[dict]:
    """Provenance records (as the report's data-set table) of the spatial data sets and their wheel and rail
    profiles; a profile whose definition is not verified says so in its name."""
    from settlecheck.config import library

    out, seen = [], set()
    for sp in _spatial_sets(rp):
        for kind, d in [("spatial vehicle", sp)] + [
            ("profile", library.load("profiles", pid)) for pid in (sp.wheel_profile, sp.rail_profile)
        ]:
            if d.id in seen:
                continue
            seen.add(d.id)
            pv = d.provenance
            name = d.name + ("" if getattr(d, "verified", True) else " — definition NOT VERIFIED")
            out.append(
                {
                    "kind": kind,
                    "id": d.id,
                    "name": name,
                    "source": pv.source,
                    "date": pv.date,
                    "evidence": pv.evidence,
                    "notes": pv.notes,
                    "proxy": pv.proxy,
                    "proxy_for": pv.proxy_for,
                    "proxy_reason": pv.proxy_reason,
                    "estimated": bool(getattr(d, "estimated", ())),
                }
            )
    return out


def spatial_model_description(rp) -> list[dict]:
    """The spatial model's components with their data (rows: component, model, data); docs/spatial.md,
    'Coupled spatial model'."""
    a = rp.project.analysis
    r = rp.rail
    f = rp.fastener
    n_modes = sorted({g.modes for ln in rp.lines for g in ln.girders})
    sets = _spatial_sets(rp)
    profiles = sorted({(sp.wheel_profile, sp.rail_profile) for sp in sets})
    hertz = (
        "Hertz constant G from the profile curvatures at the contact point"
        if a.spatial_hertz == "profiles"
        else f"Hertz constant G from the {rp.project.track.wheel_profile} tread formula of the vertical model"
    )
    comps = [a.lateral_excitation and "vertical profile, alignment, cross level and gauge" or "vertical profile only"]
    return [
        {
            "component": "vehicle",
            "model": "35 DOF per car: car body, two bogie frames and four wheelsets, each lateral, vertical, roll, "
            "pitch and yaw; primary springs with axle-box arm nodes, air springs, secondary lateral dampers, "
            "anti-yaw dampers (Maxwell elements with their series joints), anti-roll bars, traction rods; cars "
            "not coupled; lateral bump stops not modelled",
            "data": ", ".join(f"{sp.id} (+ {sp.vertical_vehicle})" for sp in sets),
        },
        {
            "component": "rails",
            "model": "two rails, each an Euler-Bernoulli beam in vertical and lateral bending (Hermite elements, "
            f"{a.elements_per_bay} per fastener bay) on a moving window {a.window_margin:g} m beyond the first "
            "and last wheel; rail torsion not modelled",
            "data": f"{r.id}: EI_y = {to_mn_per_m(r.bending_stiffness):.3f} MN m², EI_z = "
            f"{to_mn_per_m(a.rail_lateral_bending_stiffness):.3f} MN m², m = {r.mass_per_length:.2f} kg/m",
        },
        {
            "component": "fastener",
            "model": "discrete linear spring-dashpots per rail seat, vertical (rail to girder or ground) and "
            "lateral (rail to rigid support)",
            "data": f"{f.id}: vertical k = {to_mn_per_m(f.stiffness):.4g} MN/m, c = {to_kns_per_m(f.damping):.4g} "
            f"kN s/m; lateral k = {to_mn_per_m(a.fastener_lateral_stiffness):.4g} MN/m, c = "
            f"{to_kns_per_m(a.fastener_lateral_damping):.4g} kN s/m "
            "(standard-track values of Zhai 2020, not verified for this fastener); spacing "
            f"{f.spacing:g} m",
        },
        {
            "component": "girder",
            "model": "simply supported Euler-Bernoulli beams by modal superposition, "
            f"{' / '.join(str(n) for n in n_modes)} vertical mode(s) per girder, modal damping, loaded by the "
            "fasteners of both rails; laterally rigid and without torsion",
            "data": ", ".join(dict.fromkeys(g.id for ln in rp.lines for g in ln.girders)),
        },
        {
            "component": "wheel-rail contact",
            "model": "single point per wheel from a rigid contact table of the wheel and rail profiles against the "
            "wheelset lateral shift (rolling radius, contact angle, curvatures); nonlinear Hertz normal force "
            f"N = (δ/G)^(3/2), loss of contact allowed; {hertz}; Kalker linear creep forces (f11, f22; spin "
            "creepage and f23 neglected) saturated by Shen-Hedrick-Elkins with μ N",
            "data": "; ".join(
                f"wheel {w} on rail {rl}" for w, rl in ((_profile_label(w), _profile_label(rl)) for w, rl in profiles)
            )
            + f"; μ = {a.friction:g}",
        },
        {
            "component": "excitation",
            "model": "static rail deformation from the pier settlement (closed form, the same on both rails) + four "
            "random irregularity components, each its own sample and seed + deterministic defects",
            "data": (rp.spectrum.id + " family: " + comps[0]) if rp.spectrum is not None else "no random irregularity",
        },
        {
            "component": "time integration",
            "model": f"rails: Newmark (γ = {a.rail_newmark_gamma:g}, β = {a.rail_newmark_beta:.6g}), normal force "
            "implicit in the vertical rail, lateral creep force implicit in the lateral rail velocity; vehicles and "
            "girders: Zhai's explicit two-step method (ψ = φ = 1/2)",
            "data": f"Δt = {to_ms(a.dt):g} ms; output {a.output_rate:g} Hz (block averages)",
        },
    ]


def spatial_damping_assumptions(rp) -> list[dict]:
    """Damping of the spatial model: girders as the vertical model, the dampers of the 35-DOF car, both fastener
    directions, the contact (rows: part, assumption)."""
    rows = [r for r in damping_assumptions(rp) if r["part"].startswith("girder")]
    for sp in _spatial_sets(rp):
        rows.append({"part": f"vehicle {sp.id}", "assumption": sp.damping_linearisation})
    a = rp.project.analysis
    f = rp.fastener
    rows.append(
        {
            "part": f"fastener {f.id}",
            "assumption": f"viscous, vertical c = {to_kns_per_m(f.damping):.4g} kN s/m, lateral c = "
            f"{to_kns_per_m(a.fastener_lateral_damping):.4g} kN s/m per rail seat",
        }
    )
    rows.append({"part": f"rail {rp.rail.id}", "assumption": "no material damping of the rails themselves"})
    rows.append(
        {
            "part": "wheel-rail contact",
            "assumption": "no normal damping (Hertz spring); the creep forces dissipate energy (Kalker / "
            "Shen-Hedrick-Elkins)",
        }
    )
    return rows
