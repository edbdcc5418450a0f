"""Component library: cited vehicle, rail, fastener, support-stack, girder and spectrum data shipped as package data.

Every data set is a TOML file under ``settlecheck/data/<kind>/`` with its provenance (source, date,
evidence, notes) and, for a data set standing in for another train, ``proxy = true`` with the reason.
Data files hold the **full physical** vehicle and structure; any per-rail reduction is done in
:mod:`settlecheck.model`, never here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from settlecheck.config._schema import from_dict, spec
from settlecheck.config.provenance import Provenance
from settlecheck.config.textfile import read_user_toml
from settlecheck.errors import InputError
from settlecheck.units import G_ACCEL, to_kn  # G_ACCEL also imported from here by the vehicle model

DATA_CHECK_TOLERANCE = 0.02
"""Largest accepted relative difference [-] between a stored check value (a girder's ``first_frequency_hz``, a
vehicle's ``reference_static_wheel_load_kN``) and the value computed from the data (2 %: the shipped data
agree within 1e-4; a data sheet's rounding stays well inside, a stale or mistyped value does not)."""

KINDS = ("vehicles", "rails", "fasteners", "girders", "spectra", "stacks", "profiles", "spatial_vehicles")


@dataclass(frozen=True, kw_only=True)
class CarData:
    """One car of the full physical vehicle (both sides), vertical-plane data."""

    car_body_mass: float = spec("car_body_mass_kg", gt=0, doc="whole car body mass Mc")
    car_body_pitch_inertia: float = spec("car_body_pitch_inertia_kgm2", gt=0, doc="whole car body Jc")
    bogie_mass: float = spec("bogie_mass_kg", gt=0, doc="one bogie frame Mt")
    bogie_pitch_inertia: float = spec("bogie_pitch_inertia_kgm2", gt=0, doc="one bogie frame Jt")
    wheelset_mass: float = spec("wheelset_mass_kg", gt=0, doc="one wheelset Mw")
    primary_stiffness: float = spec("primary_stiffness_N_per_m", gt=0, doc="k_pz per axle box")
    primary_damping: float = spec("primary_damping_Ns_per_m", ge=0, doc="c_pz per axle box (linear)")
    secondary_stiffness: float = spec("secondary_stiffness_N_per_m", gt=0, doc="k_sz per bogie side")
    secondary_damping: float = spec("secondary_damping_Ns_per_m", ge=0, doc="c_sz per bogie side")
    half_bogie_spacing: float = spec("half_bogie_spacing_m", gt=0, doc="l_c")
    half_wheelbase: float = spec("half_wheelbase_m", gt=0, doc="l_t")
    overhang_front: float = spec("overhang_front_m", ge=0, doc="front bogie centre to car front end")
    overhang_rear: float = spec("overhang_rear_m", ge=0, doc="rear bogie centre to car rear end")
    wheel_radius: float = spec("wheel_radius_m", gt=0, doc="nominal rolling radius R0")
    damping_linearisation: str = spec(
        "damping_linearisation", default="linear in source", doc="how nonlinear dampers were linearised"
    )

    def _check(self, file, path):
        if self.half_wheelbase >= self.half_bogie_spacing:
            raise InputError(
                file,
                f"{path}.half_wheelbase_m",
                f"value {self.half_wheelbase:g} must be smaller than half_bogie_spacing_m "
                f"({self.half_bogie_spacing:g})",
            )

    @property
    def static_wheel_load(self) -> float:
        """P0 = g (Mc/8 + Mt/4 + Mw/2) [N] per wheel of the 10-DOF car (docs/theory.md, "Vehicle model"; Zhai,
        Vehicle-Track Coupled Dynamics, Springer 2020, DOI 10.1007/978-981-32-9283-3)."""
        return G_ACCEL * (self.car_body_mass / 8 + self.bogie_mass / 4 + self.wheelset_mass / 2)

    @property
    def length(self) -> float:
        """Car length over the body ends [m]."""
        return self.overhang_front + 2 * self.half_bogie_spacing + self.overhang_rear


@dataclass(frozen=True, kw_only=True)
class VehicleData:
    """A train type: car data sets and the formation (order of cars from the front)."""

    id: str = spec("id")
    name: str = spec("name")
    provenance: Provenance = spec("provenance")
    convention_in_source: str = spec("convention_in_source", doc="per axle box / per side, as in source")
    cars: dict[str, CarData] = spec("cars", doc="car data sets by car id")
    formation: tuple[str, ...] = spec("formation", min_items=1, doc="car ids from the front")
    reference_static_wheel_load: float = spec(
        "reference_static_wheel_load_kN", unit=1e3, gt=0, doc="P0 of the first car from the data sheet (checked)"
    )

    def _check(self, file, path):
        for i, car in enumerate(self.formation):
            if car not in self.cars:
                raise InputError(
                    file,
                    f"{path}.formation[{i}]".lstrip("."),
                    f"car id {car!r} not defined; defined: {', '.join(self.cars)}",
                )
        p0 = self.cars[self.formation[0]].static_wheel_load
        ref = self.reference_static_wheel_load
        if abs(p0 / ref - 1) > DATA_CHECK_TOLERANCE:
            raise InputError(
                file,
                f"{path}.reference_static_wheel_load_kN".lstrip("."),
                f"value {to_kn(ref):g} kN differs by {100 * (ref / p0 - 1):+.1f} % from P0 = g (Mc/8 + Mt/4 + Mw/2) = "
                f"{to_kn(p0):.3f} kN of car {self.formation[0]!r} (the first of the formation); allowed: within "
                f"{100 * DATA_CHECK_TOLERANCE:g} %. Check the masses (kg, whole car body, one bogie, one wheelset) "
                "or the data sheet's value",
            )

    def car_sequence(self, n_cars: int) -> tuple[CarData, ...]:
        """Cars of an ``n_cars`` train: the formation, repeated cyclically when longer."""
        return tuple(self.cars[self.formation[i % len(self.formation)]] for i in range(n_cars))


@dataclass(frozen=True, kw_only=True)
class RailData:
    """Rail section (one rail)."""

    id: str = spec("id")
    name: str = spec("name")
    provenance: Provenance = spec("provenance")
    youngs_modulus: float = spec("E_Pa", gt=0)
    second_moment: float = spec("I_m4", gt=0, doc="vertical bending I_y")
    mass_per_length: float = spec("mass_kg_per_m", gt=0)

    @property
    def bending_stiffness(self) -> float:
        """E I [N m^2]."""
        return self.youngs_modulus * self.second_moment


@dataclass(frozen=True, kw_only=True)
class FastenerData:
    """Vertical fastener (rail pad) per rail seat."""

    id: str = spec("id")
    name: str = spec("name")
    provenance: Provenance = spec("provenance")
    context: str = spec("context", doc="track type the values were given for")
    stiffness: float = spec("stiffness_MN_per_m", unit=1e6, gt=0, doc="k_p per rail seat")
    damping: float = spec("damping_kNs_per_m", unit=1e3, ge=0, doc="c_p per rail seat")
    spacing: float = spec("spacing_m", gt=0, doc="l_f")


MAX_STACK_LAYERS = 3
"""Largest number of spring-damper layers of a support stack [-]."""


@dataclass(frozen=True, kw_only=True)
class StackLayer:
    """One spring-damper layer of a support stack, per rail seat, with the lumped mass below it."""

    name: str = spec("name", doc="what the layer is, e.g. 'rail pad', 'ballast', 'subgrade'")
    stiffness: float = spec("stiffness_MN_per_m", unit=1e6, gt=0, doc="vertical stiffness k_i per rail seat")
    damping: float = spec("damping_kNs_per_m", unit=1e3, ge=0, doc="vertical viscous damping c_i per rail seat")
    mass_below: float | None = spec(
        "mass_below_kg", gt=0, default=None, doc="lumped mass under this layer per rail seat (none for the lowest)"
    )
    mass_below_name: str = spec("mass_below_name", default="", doc="what the mass is, e.g. 'half sleeper'")


@dataclass(frozen=True, kw_only=True)
class StackData:
    """Support stack per rail seat: up to three spring-damper layers from the rail down, masses between them.

    Layer 0 is under the rail (the rail pad); the lowest layer rests on the girder (supports on a girder) or on
    rigid ground (supports off the bridge). A one-layer stack is the single fastener spring.
    """

    id: str = spec("id")
    name: str = spec("name")
    provenance: Provenance = spec("provenance")
    context: str = spec("context", doc="track type the values were given for")
    spacing: float = spec("spacing_m", gt=0, doc="rail-seat spacing the per-seat values were given for")
    per_rail_conversion: str = spec(
        "per_rail_conversion", default="", doc="how values given for both rails were converted to one rail seat"
    )
    layers: tuple[StackLayer, ...] = spec("layer", min_items=1, doc="layers from the rail down")

    def _check(self, file, path):
        n = len(self.layers)
        if n > MAX_STACK_LAYERS:
            raise InputError(file, f"{path}.layer".lstrip("."), f"{n} layers; allowed: 1 to {MAX_STACK_LAYERS}")
        for i, layer in enumerate(self.layers):
            last = i == n - 1
            if last and layer.mass_below is not None:
                raise InputError(
                    file,
                    f"{path}.layer[{i}].mass_below_kg".lstrip("."),
                    f"value {layer.mass_below:g} given for the lowest layer, which rests on the girder or the "
                    "ground; allowed: no mass below the lowest layer",
                )
            if not last and layer.mass_below is None:
                raise InputError(
                    file,
                    f"{path}.layer[{i}].mass_below_kg".lstrip("."),
                    "missing: every layer above the lowest needs the mass between it and the next layer (> 0 kg)",
                )

    @property
    def n_layers(self) -> int:
        """Number of spring-damper layers [-]."""
        return len(self.layers)

    @property
    def stiffnesses(self) -> tuple[float, ...]:
        """k_i of the layers from the rail down [N/m]."""
        return tuple(layer.stiffness for layer in self.layers)

    @property
    def dampings(self) -> tuple[float, ...]:
        """c_i of the layers from the rail down [N s/m]."""
        return tuple(layer.damping for layer in self.layers)

    @property
    def masses(self) -> tuple[float, ...]:
        """Lumped masses between the layers, from the rail down, n_layers - 1 of them [kg]."""
        return tuple(layer.mass_below for layer in self.layers[:-1])

    @property
    def series_stiffness(self) -> float:
        """Static stiffness of the stack, springs in series: 1/k = sum 1/k_i [N/m] (a rigid layer, k_i = inf,
        adds nothing)."""
        return 1.0 / sum(1.0 / k for k in self.stiffnesses)


def stack_from_fastener(fastener: FastenerData) -> StackData:
    """The one-layer stack of a fastener: the single spring k_p, c_p per rail seat on the girder or ground."""
    return StackData(
        id=fastener.id,
        name=fastener.name,
        provenance=fastener.provenance,
        context=fastener.context,
        spacing=fastener.spacing,
        layers=(StackLayer(name="rail pad", stiffness=fastener.stiffness, damping=fastener.damping),),
    )


@dataclass(frozen=True, kw_only=True)
class GirderData:
    """Simply supported girder type (the whole girder, all tracks it carries)."""

    id: str = spec("id")
    name: str = spec("name")
    provenance: Provenance = spec("provenance")
    length: float = spec("length_m", gt=0, doc="girder length end to end")
    span: float = spec("span_m", gt=0, doc="calculation span = bearing spacing l_b0")
    bearing_offset: float = spec("bearing_offset_m", ge=0, doc="bearing to girder end l_b1")
    bending_stiffness: float = spec("EI_Nm2", gt=0, doc="vertical EI of the whole girder")
    mass_girder: float = spec("mass_girder_kg_per_m", gt=0, doc="structural self-weight")
    mass_secondary: float = spec("mass_secondary_kg_per_m", ge=0, doc="secondary dead load")
    mass_track_explicit: float = spec(
        "mass_track_explicit_kg_per_m", ge=0, doc="part of the secondary load modelled separately (rails)"
    )
    damping_ratio: float = spec("damping_ratio", ge=0, lt=1, doc="modal damping ratio, all modes")
    rayleigh_alpha: float | None = spec(
        "rayleigh_alpha_per_s", ge=0, default=None, doc="Rayleigh C = alpha M + beta K instead of damping_ratio"
    )
    rayleigh_beta: float | None = spec("rayleigh_beta_s", ge=0, default=None, doc="Rayleigh beta (with alpha)")
    modes: int = spec("modes", ge=1, le=20, doc="number of vertical modes")
    first_frequency_hz: float = spec("first_frequency_hz", gt=0, doc="stored f1, checked against EI, m")
    estimated: bool = spec("estimated", default=False, doc="true when values are derived or estimated")

    def _check(self, file, path):
        if abs(self.length - self.span - 2 * self.bearing_offset) > 1e-3:
            raise InputError(
                file,
                f"{path}.bearing_offset_m".lstrip("."),
                f"length {self.length:g} m != span {self.span:g} m + 2 x offset {self.bearing_offset:g} m",
            )
        if (self.rayleigh_alpha is None) != (self.rayleigh_beta is None):
            raise InputError(
                file,
                f"{path}.rayleigh_{'beta_s' if self.rayleigh_beta is None else 'alpha_per_s'}".lstrip("."),
                "missing: Rayleigh damping needs both rayleigh_alpha_per_s and rayleigh_beta_s",
            )
        if self.mass_track_explicit > self.mass_secondary:
            raise InputError(
                file, f"{path}.mass_track_explicit_kg_per_m".lstrip("."), "cannot exceed mass_secondary_kg_per_m"
            )
        f1 = self.computed_first_frequency
        if abs(self.first_frequency_hz / f1 - 1) > DATA_CHECK_TOLERANCE:
            raise InputError(
                file,
                f"{path}.first_frequency_hz".lstrip("."),
                f"value {self.first_frequency_hz:g} Hz differs by {100 * (self.first_frequency_hz / f1 - 1):+.1f} % "
                f"from f1 = pi / (2 span^2) sqrt(EI / m) = {f1:.4g} Hz of EI_Nm2 = {self.bending_stiffness:.6g}, "
                f"m = {self.mass_per_length:.6g} kg/m and span_m = {self.span:g}; allowed: within "
                f"{100 * DATA_CHECK_TOLERANCE:g} %. Check EI (N m^2 of the whole girder), the masses (kg/m) and f1",
            )

    @property
    def mass_per_length(self) -> float:
        """m_beam = m_girder + m_secondary - m_track_explicit [kg/m] (docs/theory.md, "Girders")."""
        return self.mass_girder + self.mass_secondary - self.mass_track_explicit

    @property
    def computed_first_frequency(self) -> float:
        """f1 = pi / (2 l_b0^2) sqrt(EI / m_beam) [Hz] of the simply supported beam on the span (overhangs
        neglected, as in the modal model)."""
        return math.pi / (2 * self.span**2) * math.sqrt(self.bending_stiffness / self.mass_per_length)

    @property
    def rayleigh(self) -> bool:
        """True if the girder is damped by Rayleigh damping instead of one modal ratio."""
        return self.rayleigh_alpha is not None


@dataclass(frozen=True, kw_only=True)
class SpectrumData:
    """One-sided track irregularity PSD of one component."""

    id: str = spec("id")
    name: str = spec("name")
    provenance: Provenance = spec("provenance")
    standard: str = spec("standard")
    component: str = spec("component", choices=("vertical", "alignment", "cross_level", "gauge"))
    form: str = spec("form", choices=("power_law_segments", "german", "fra"))
    frequency_variable: str = spec("frequency_variable", choices=("f_cycles_per_m", "omega_rad_per_m"))
    psd_unit: str = spec(
        "psd_unit", choices=("mm2_per_cycle_per_m", "m2_per_rad_per_m", "rad2_per_rad_per_m", "cm2_per_rad_per_m")
    )
    sidedness: str = spec("sidedness", choices=("one-sided",))
    segment_rule: str = spec("segment_rule", default="left-closed", choices=("left-closed",))
    breaks: tuple[float, ...] = spec("breaks", default=(), doc="segment breaks (power_law_segments)")
    coefficients: tuple[float, ...] = spec("coefficients", default=(), doc="A_i per segment")
    exponents: tuple[float, ...] = spec("exponents", default=(), doc="n_i per segment")
    params: dict[str, float] = spec("params", default=None, doc="named parameters (german, fra)")
    validity_band_m: tuple[float, ...] = spec("validity_band_m", doc="wavelength band [min, max]")
    default_band_m: tuple[float, ...] = spec("default_band_m", doc="default wavelength band")
    verified: bool = spec("verified", doc="false prints a warning in the report")


_CLASSES = {
    "vehicles": VehicleData,
    "rails": RailData,
    "fasteners": FastenerData,
    "girders": GirderData,
    "spectra": SpectrumData,
    "stacks": StackData,
}


def _spatial_kinds():
    from settlecheck.config.spatial_data import ProfileData, SpatialVehicleData

    return {"profiles": ProfileData, "spatial_vehicles": SpatialVehicleData}


def _data_dir(kind: str):
    return resources.files("settlecheck") / "data" / kind


def list_ids(kind: str) -> list[str]:
    """Ids of the shipped data sets of one kind, sorted."""
    return sorted(p.name[:-5] for p in _data_dir(kind).iterdir() if p.name.endswith(".toml"))


def load_file(kind: str, path: str | Path):
    """Load a data file of ``kind`` from a path (strict)."""
    path = Path(path)
    data = read_user_toml(path, f"{kind[:-1].replace('_', ' ')} data file")
    classes = _CLASSES if kind in _CLASSES else _spatial_kinds()
    return from_dict(classes[kind], data, str(path))


def locate(kind: str, name: str, *, base_dir: Path | None = None, file: str = "<inline>", key: str = "") -> Path:
    """The file of a data set given by library id, or by path (a name ending in ``.toml``, relative to ``base_dir``).

    Raises
    ------
    InputError
        Naming ``file`` and ``key`` when there is no such file or library id.
    """
    if name.endswith(".toml"):
        p = Path(name)
        if not p.is_absolute() and base_dir is not None:
            p = base_dir / p
        if not p.exists():
            raise InputError(file, key, f"data file {str(p)!r} not found")
        if p.is_dir():
            raise InputError(file, key, f"{str(p)!r} is a directory; give the path of a {kind[:-1]} data file")
        return p
    ids = list_ids(kind)
    if name not in ids:
        import difflib

        close = difflib.get_close_matches(name, ids, n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise InputError(file, key, f"unknown {kind[:-1]} {name!r}; {hint}available: {', '.join(ids)}")
    with resources.as_file(_data_dir(kind) / f"{name}.toml") as p:
        return Path(p)


def load(kind: str, name: str, *, base_dir: Path | None = None, file: str = "<inline>", key: str = ""):
    """Load a data set by library id, or by path (a name ending in ``.toml``).

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    name : str
        Library id (e.g. ``"crh380a_v6"``) or a path to a data file, relative to ``base_dir``.
    file, key : str
        Where the name was given, for the error message.
    """
    return load_file(kind, locate(kind, name, base_dir=base_dir, file=file, key=key))
