"""Irregularity components on the two rails: the one left/right convention of the spatial model.

Frame of the spatial model (docs/spatial.md, 'Excitation'): x forward, y positive to the **left**, z
positive **downwards** (a positive vertical profile lowers the rail, as in the vertical model). With the four
TB/T 3352 components per position x -- vertical profile v, alignment a, cross level c, gauge g -- the rails are
displaced by

    z_left = v + c / 2,   z_right = v - c / 2   (z down: positive c lowers the left rail, the right rail is higher)
    y_left = a + g / 2,   y_right = a - g / 2   (y left: positive g moves the rails apart, the gauge is wider)

so that v = (z_L + z_R) / 2, c = z_L - z_R, a = (y_L + y_R) / 2 and g = y_L - y_R. The components are generated
as independent processes (TB/T 3352-2014 gives no coherence between them).
"""

from __future__ import annotations

import numpy as np

COMPONENTS = ("vertical", "alignment", "cross_level", "gauge")
"""The irregularity components, in the order of their seed offsets (docs/spatial.md, 'Excitation')."""


def rail_excitation(vertical, alignment, cross_level, gauge) -> np.ndarray:
    """Per-rail excitation (n, 4): z_left, z_right (positive down), y_left, y_right (positive left) [m].

    Parameters
    ----------
    vertical, alignment, cross_level, gauge : array_like (n,)
        The four components on a common grid [m] (cross level: z_left - z_right; gauge: y_left - y_right,
        positive = wider).
    """
    v, a, c, g = (np.asarray(x, dtype=float) for x in (vertical, alignment, cross_level, gauge))
    return np.ascontiguousarray(np.stack([v + 0.5 * c, v - 0.5 * c, a + 0.5 * g, a - 0.5 * g], axis=1))


def components_of(excitation: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`rail_excitation`: (vertical, alignment, cross level, gauge) [m]."""
    e = np.asarray(excitation)
    return 0.5 * (e[:, 0] + e[:, 1]), 0.5 * (e[:, 2] + e[:, 3]), e[:, 0] - e[:, 1], e[:, 2] - e[:, 3]


def component_seed(seed: int, component: str) -> int:
    """Base seed of an irregularity component [-]: the vertical profile keeps the project's seed (so the
    spatial model's vertical profile is the vertical model's), component k of :data:`COMPONENTS` uses
    seed + k * 1_000_003; realization i then draws from the seed sequence [that seed, i]."""
    return int(seed) + COMPONENTS.index(component) * 1_000_003
