"""Track sections along a line: which support stack carries the rail at each rail seat.

``[[track.section]]`` entries name a region (``approach`` x < 0, ``bridge`` 0 <= x < end of the last girder,
``exit`` x >= end) or a chainage range ``[from_m, to_m)`` [m] (an open end where ``from_m`` or ``to_m`` is not
given; x from the left end of the first girder, as in :mod:`settlecheck.excitation.geometry`) and a support stack
(:class:`settlecheck.config.library.StackData`). The sections must tile the whole line, -inf < x < inf, without
gaps or overlaps, on every line of the project. Without sections the track fastener is the one-layer stack
everywhere.
"""

from __future__ import annotations

import math

import numpy as np

from settlecheck.config import library
from settlecheck.errors import InputError
from settlecheck.units import to_kns_per_m, to_mn_per_m

_TOL = 1e-9
"""Tolerance of matching section boundaries [m]."""


def line_end(girders, gap: float) -> float:
    """x of the right end of the last girder of a line [m]: sum of girder lengths + gaps [m]."""
    return float(sum(g.length for g in girders) + gap * (len(girders) - 1))


def section_interval(section, end: float) -> tuple[float, float]:
    """Half-open x range [a, b) [m] of one section on a line whose last girder ends at ``end`` [m]."""
    if section.region == "approach":
        return -math.inf, 0.0
    if section.region == "bridge":
        return 0.0, end
    if section.region == "exit":
        return end, math.inf
    a = -math.inf if section.from_x is None else section.from_x
    b = math.inf if section.to_x is None else section.to_x
    return a, b


def _fmt(v: float) -> str:
    return f"{v:g}" if math.isfinite(v) else ("-inf" if v < 0 else "inf")


def check_tiling(sections, end: float, file: str, line_name: str) -> None:
    """Sections must cover -inf < x < inf on the line once: no gap, no overlap.

    Raises
    ------
    InputError
        Naming the section, its range [m] and the gap or overlap.
    """
    ivs = sorted(((*section_interval(s, end), i) for i, s in enumerate(sections)), key=lambda t: (t[0], t[1]))
    where = f"on line {line_name!r} (bridge 0..{end:g} m)"
    a0, _b0, i0 = ivs[0]
    if a0 > -math.inf:
        raise InputError(
            file,
            f"track.section[{i0}]",
            f"gap {where}: no section covers x < {_fmt(a0)} m; the sections must cover the whole line "
            "(use region = 'approach' or a range from the approach)",
        )
    for (a, b, i), (c, d, j) in zip(ivs, ivs[1:]):
        if c < b - _TOL:
            raise InputError(
                file,
                f"track.section[{j}]",
                f"range [{_fmt(c)}, {_fmt(d)}) m overlaps track.section[{i}] [{_fmt(a)}, {_fmt(b)}) m {where}",
            )
        if c > b + _TOL:
            raise InputError(
                file,
                f"track.section[{j}]",
                f"gap {where}: no section covers [{_fmt(b)}, {_fmt(c)}) m between track.section[{i}] and "
                f"track.section[{j}]",
            )
    a, b, i = ivs[-1]
    if b < math.inf:
        raise InputError(
            file,
            f"track.section[{i}]",
            f"gap {where}: no section covers x >= {_fmt(b)} m; the sections must cover the whole line "
            "(use region = 'exit' or a range to the exit)",
        )


def resolve_stacks(sections, fastener, lines, base_dir, file: str) -> tuple[library.StackData, ...]:
    """Load the stack of every section (in order) and check the tiling on every line.

    Parameters
    ----------
    sections : tuple of TrackSectionSpec
        ``project.track.sections``.
    fastener : FastenerData
        The track fastener (its spacing is the rail-seat spacing of the model [m]).
    lines : sequence of ResolvedLine
        Lines of the project (girders resolved).

    Returns
    -------
    tuple of StackData
        One stack per section; empty without sections (:func:`stacks_of` then gives the fastener's stack).
    """
    if not sections:
        return ()
    stacks = []
    for i, s in enumerate(sections):
        key = f"track.section[{i}].stack"
        name = s.stack if s.stack.endswith(".toml") else s.stack.lower()
        st = library.load("stacks", name, base_dir=base_dir, file=file, key=key)
        if abs(st.spacing - fastener.spacing) > 1e-9:
            raise InputError(
                file,
                key,
                f"stack {st.id!r} is given per rail seat at {st.spacing:g} m spacing, the track's rail-seat "
                f"spacing is {fastener.spacing:g} m; allowed: equal spacings (set track.fastener_spacing_m)",
            )
        stacks.append(st)
    for ln in lines:
        check_tiling(sections, line_end(ln.girders, ln.spec.gap), file, ln.spec.name)
    return tuple(stacks)


def boundaries(sections, end: float) -> list[float]:
    """Finite x of the section boundaries (where the stack may change) on a line ending at ``end``, sorted [m]."""
    xs = {v for s in sections for v in section_interval(s, end) if math.isfinite(v)}
    return sorted(xs)


def evaluation_extent(rp, end: float) -> tuple[float, float]:
    """x range [m] the evaluation zone must cover, before the margin: the girders [0, end], with
    ``evaluation_zone = "transitions"`` extended to every track-section boundary."""
    a = rp.project.analysis
    if a.evaluation_zone != "transitions" or not rp.project.track.sections:
        return 0.0, end
    b = boundaries(rp.project.track.sections, end)
    return min([0.0, *b]), max([end, *b])


def stack_index(sections, geom, x: np.ndarray) -> np.ndarray:
    """Index into ``ResolvedProject.stacks`` of the support stack at every rail seat.

    Parameters
    ----------
    sections : tuple of TrackSectionSpec
        ``project.track.sections`` (validated: they tile the line).
    geom : LineGeometry
        Line geometry (its ``end`` [m] is the right end of the last girder).
    x : ndarray, shape (n,)
        Rail-seat (fastener) positions [m].

    Returns
    -------
    ndarray of int64, shape (n,)
        Stack index per rail seat (all 0 without sections).
    """
    x = np.asarray(x, dtype=float)
    out = np.zeros(x.shape, dtype=np.int64)
    if not sections:
        return out
    hit = np.zeros(x.shape, dtype=bool)
    for i, s in enumerate(sections):
        a, b = section_interval(s, geom.end)
        m = (x >= a) & (x < b)
        out[m] = i
        hit |= m
    if not hit.all():
        raise ValueError(f"sections do not cover x = {x[~hit][0]:g} m (tiling not checked?)")
    return out


def stacks_of(rp) -> tuple[library.StackData, ...]:
    """The support stacks that :func:`stack_index` indexes: the sections' stacks, or without sections the
    one-layer stack of the current ``rp.fastener`` (so a data variant that replaces the fastener is honoured)."""
    return rp.stacks if rp.project.track.sections else (library.stack_from_fastener(rp.fastener),)


def series_stiffness_at(rp, geom, x: np.ndarray):
    """Static stiffness of the support at every rail seat ``x`` [m] for the settlement mapping [N/m].

    Without sections: the fastener stiffness (a float); with sections: the series stiffness 1/k = sum 1/k_i of
    each seat's stack (an array like ``x``).
    """
    if not rp.project.track.sections:
        return rp.fastener.stiffness
    k = np.array([st.series_stiffness for st in rp.stacks])
    return k[stack_index(rp.project.track.sections, geom, x)]


def rail_pad(rp) -> tuple[float, float]:
    """Rail-pad stiffness [N/m] and damping [N s/m] the rail's Newmark matrix is built with: the top layer of
    the stacks with sections, else the track fastener (:func:`require_uniform_pad` checks the stacks agree)."""
    if not rp.project.track.sections:
        return rp.fastener.stiffness, rp.fastener.damping
    la = rp.stacks[0].layers[0]
    return la.stiffness, la.damping


def require_uniform_pad(rp) -> None:
    """Refuse sections whose stacks have different rail pads (top layers).

    The rail's effective Newmark matrix is factorised once for a uniform window and carries the pad spring
    k_p and damper c_p at every rail seat (docs/theory.md, 'Support stacks'); the layers below the pad and the
    lumped masses may differ from section to section (the stiffness step at an abutment), the pad may not.

    Raises
    ------
    InputError
        Naming the section, its stack and both pads, and the allowed value.
    """
    if not rp.project.track.sections:
        return
    k0, c0 = rail_pad(rp)
    ref = rp.stacks[0]
    for i, st in enumerate(rp.stacks):
        la = st.layers[0]
        if abs(la.stiffness - k0) > 1e-9 * k0 or abs(la.damping - c0) > 1e-9 * max(c0, 1.0):
            raise InputError(
                rp.file,
                f"track.section[{i}].stack",
                f"stack {st.id!r} has the rail pad k = {to_mn_per_m(la.stiffness):g} MN/m, "
                f"c = {to_kns_per_m(la.damping):g} kN s/m; track.section[0] ({ref.id!r}) has "
                f"k = {to_mn_per_m(k0):g} MN/m, c = {to_kns_per_m(c0):g} kN s/m. The time "
                "integration needs one rail pad along the line (the layers below it may differ); allowed: the "
                "same top layer in every stack",
            )
