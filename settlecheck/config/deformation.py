"""Pier deformation beyond a vertical settlement: project keys, checks and the deformation mode of a study.

docs/pier-deformation.md. Per support of a ``[[line]]``: the vertical settlement (``settled_pier`` /
``settlement_profile_mm``, as before), the lateral displacement of the bearings (``lateral_profile_mm``, positive
to the left), and the transverse tilt, either as a rotation about the track axis (``tilt_profile_mrad``, positive
left side up) or as the difference of the settlements under the two rails (``cross_settlement_profile_mm``, left
minus right, positive: the left rail lower). The ``[deformation]`` table asks for the thresholds of the components.
"""

from __future__ import annotations

from dataclasses import dataclass

from settlecheck.config._schema import spec
from settlecheck.errors import InputError
from settlecheck.units import MM, MRAD

MAX_LATERAL_MM = 200.0
"""Largest |value| of ``lateral_profile_mm`` [mm] (the settlement profile's bound; larger is taken for a unit
mistake)."""
MAX_TILT_MRAD = 20.0
"""Largest |value| of ``tilt_profile_mrad`` [mrad]: 30 mm of cross level over the rail spacing, twenty times the
twist limits of the codes."""
COMPONENTS = ("lateral", "tilt", "interaction")
"""Threshold searches of ``[deformation] components``."""


@dataclass(frozen=True, kw_only=True)
class DeformationSpec:
    """``[deformation]``: thresholds per deformation component of the settled pier (spatial model)."""

    components: tuple[str, ...] = spec(
        "components",
        min_items=1,
        doc="threshold searches: 'lateral' (critical lateral bearing displacement), 'tilt' (critical rotation about "
        "the track axis), 'interaction' (critical (d_y, d_z) along fixed ratios)",
    )
    lateral_range: tuple[float, ...] = spec(
        "lateral_range_mm", unit=MM, ge=0, le=MAX_LATERAL_MM, default=(0.0, 0.020), doc="[min, max] of the search"
    )
    tilt_range: tuple[float, ...] = spec(
        "tilt_range_mrad", unit=MRAD, ge=0, le=MAX_TILT_MRAD, default=(0.0, 0.005), doc="[min, max] of the search"
    )
    directions: int = spec(
        "interaction_directions",
        ge=3,
        le=13,
        default=5,
        doc="rays of the interaction from pure settlement (0 deg) to pure lateral displacement (90 deg)",
    )

    def _check(self, file, path):
        for c in self.components:
            if c not in COMPONENTS:
                raise InputError(
                    file, f"{path}.components", f"value {c!r} is unknown; allowed: {', '.join(COMPONENTS)}"
                )
        if len(set(self.components)) != len(self.components):
            raise InputError(file, f"{path}.components", f"value {list(self.components)} repeats a component")
        for key, r, unit, name in (
            ("lateral_range_mm", self.lateral_range, MM, "mm"),
            ("tilt_range_mrad", self.tilt_range, MRAD, "mrad"),
        ):
            if len(r) != 2 or not r[1] > r[0]:
                raise InputError(
                    file, f"{path}.{key}", f"value {[v / unit for v in r]} {name} must be [min, max] with max > min"
                )


def check_line_profiles(line, file: str, path: str, n_supports: int) -> None:
    """The per-support deformation profiles of a ``[[line]]``: one value per support; tilt given one way."""
    for key, values in (
        ("lateral_profile_mm", line.lateral_profile),
        ("tilt_profile_mrad", line.tilt_profile),
        ("cross_settlement_profile_mm", line.cross_settlement_profile),
    ):
        if values is not None and len(values) != n_supports:
            raise InputError(
                file, f"{path}.{key}", f"has {len(values)} values; allowed: {n_supports} (one per support)"
            )
    if line.tilt_profile is not None and line.cross_settlement_profile is not None:
        raise InputError(
            file,
            f"{path}.cross_settlement_profile_mm",
            "give the tilt one way: 'tilt_profile_mrad' (rotation about the track axis) or "
            "'cross_settlement_profile_mm' (left minus right rail settlement), not both",
        )


@dataclass(frozen=True)
class DeformationMode:
    """The deformation a derived study scales by its "settlement" variable (the component searches).

    Per support, per unit of the scale variable [m/unit]: ``vertical`` the settlement under both rails,
    ``lateral`` the lateral bearing displacement (positive left), ``cross`` the left-rail minus right-rail
    settlement. ``name`` names the search (``lateral``, ``tilt``, ``ray 45 deg``); ``unit`` the scale's unit
    (``mm`` for a displacement, ``mrad`` for a tilt).
    """

    name: str
    unit: str
    vertical: tuple[float, ...]
    lateral: tuple[float, ...]
    cross: tuple[float, ...]


def has_deformation(line) -> bool:
    """Whether a ``[[line]]`` gives a lateral displacement or a tilt beside its settlement."""
    return any(v is not None for v in (line.lateral_profile, line.tilt_profile, line.cross_settlement_profile))


def check_project_deformation(proj, file: str) -> None:
    """Lateral displacements, tilts and ``[deformation]`` need the spatial model (two rails, lateral dynamics);
    each requested search needs the shape it scales (the settled pier, or the line's profile of the component)."""
    spatial = proj.analysis.model == "spatial"
    for i, ln in enumerate(proj.line):
        if has_deformation(ln) and not spatial:
            key = next(
                k
                for k, v in (
                    ("lateral_profile_mm", ln.lateral_profile),
                    ("tilt_profile_mrad", ln.tilt_profile),
                    ("cross_settlement_profile_mm", ln.cross_settlement_profile),
                )
                if v is not None
            )
            raise InputError(
                file,
                f"line[{i}].{key}",
                "a lateral displacement or tilt needs two rails with lateral dynamics; allowed with "
                "analysis.model = 'vertical': no such profile (set analysis.model = 'spatial')",
            )
    d = proj.deformation
    if d is None:
        return
    if not spatial:
        raise InputError(
            file, "deformation", "the deformation thresholds need analysis.model = 'spatial'; allowed: remove the table"
        )
    for i, ln in enumerate(proj.line):
        if ln.settled_pier is not None:
            continue
        need = {"lateral": ln.lateral_profile, "interaction": ln.lateral_profile}
        need["tilt"] = ln.tilt_profile if ln.tilt_profile is not None else ln.cross_settlement_profile
        for c in d.components:
            if need[c] is None or not any(need[c]):
                raise InputError(
                    file,
                    f"line[{i}].settled_pier",
                    f"missing: the {c!r} search of [deformation] scales the deformation of the settled pier, or the "
                    f"shape of the line's {'tilt' if c == 'tilt' else 'lateral'} profile (a non-zero one); give one",
                )
