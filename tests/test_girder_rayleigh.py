"""Rayleigh damping of the girders, C = alpha M + beta K, as an alternative to one modal damping ratio
(docs/theory.md, 'Girders'). Modal form: zeta_n = alpha / (2 omega_n) + beta omega_n / 2 (R.W. Clough, J. Penzien,
Dynamics of Structures, 2nd ed., 1993, section 12-5)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from settlecheck.config import project
from settlecheck.errors import InputError
from settlecheck.model.girder import girder_modes
from tests.conftest import SAMPLES, girder


def _alpha_beta(zeta, w1, w2):
    """Rayleigh coefficients that give ``zeta`` at w1 and w2 [rad/s]."""
    return 2 * zeta * w1 * w2 / (w1 + w2), 2 * zeta / (w1 + w2)


def test_rayleigh_modal_damping_matches_the_ratio_at_the_two_anchor_modes():
    g = girder()
    modal = girder_modes((g,))
    w = 2 * np.pi * modal.frequencies[0]
    a, b = _alpha_beta(g.damping_ratio, w[0], w[2])
    ray = girder_modes((dataclasses.replace(g, rayleigh_alpha=a, rayleigh_beta=b),))
    assert ray.modal_damping[0, [0, 2]] == pytest.approx(modal.modal_damping[0, [0, 2]], rel=1e-12)
    zeta = ray.modal_damping[0] / (2 * w * ray.modal_mass[0])
    assert zeta == pytest.approx(a / (2 * w) + b * w / 2, rel=1e-12)
    assert zeta[1] < g.damping_ratio < zeta[4]  # below between the anchors, above beyond them
    assert np.array_equal(ray.modal_stiffness, modal.modal_stiffness)


def _text(extra):
    text = (SAMPLES / "transition.toml").read_text()
    return text.replace("settlement_range_mm = [0.0, 30.0]", "settlement_range_mm = [0.0, 30.0]\n" + extra)


def test_line_rayleigh_damping_replaces_the_girders_damping():
    rp = project.resolve(
        project.parse_project(_text("girder_rayleigh_alpha_per_s = 0.5\ngirder_rayleigh_beta_s = 0.002"), "t.toml"),
        "t.toml",
        SAMPLES,
        "0",
    )
    assert all(g.rayleigh and (g.rayleigh_alpha, g.rayleigh_beta) == (0.5, 0.002) for g in rp.lines[0].girders)
    with pytest.raises(InputError, match="needs both") as e:
        project.parse_project(_text("girder_rayleigh_alpha_per_s = 0.5"), "t.toml")
    assert e.value.key == "line[0].girder_rayleigh_beta_s"
