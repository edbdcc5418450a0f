"""Rail on discrete fasteners against the continuous Winkler beam (static).

Source: M. Hetenyi, *Beams on Elastic Foundation*, University of Michigan Press, Ann Arbor, 1946: for an infinite
Euler-Bernoulli beam on a foundation of modulus k [N/m^2] under a point load P,
w(x) = (P beta / 2k) exp(-beta |x|) (cos beta|x| + sin beta|x|), beta = (k / 4 EI)^(1/4); a rail on fasteners of
stiffness k_p at spacing l_f has k = k_p / l_f.

Problem: CHN60 rail (EI = 6.624e6 N m^2) on 60 MN/m fasteners at 0.6 m (beta l_f = 0.836), rigid support, P = 70 kN.
Winkler w_0 = 0.4878 mm; the exact static solution of the discretely supported beam (201 supports) gives
0.4855 mm with the load over a fastener and 0.4920 mm with the load mid-bay.

Asserted: the production rail window (Hermite elements, 2 per bay, free ends on fasteners) gives the discrete
values within 0.2 % and the Winkler value within 1.5 %. See docs/theory.md, "Rail and fasteners" and "Validation".
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from settlecheck.model import rail as railmod
from tests.conftest import chn60_track


@pytest.mark.parametrize("over_support,ref", [(True, 0.4855), (False, 0.4920)])
def test_hetenyi_winkler_and_discrete_support_rail_deflection(over_support, ref):
    """CHN60 on 60 MN/m fasteners at 0.6 m, P = 70 kN: the discrete-support and Winkler (Hetenyi) deflections."""
    tr = chn60_track()
    win = railmod.rail_window(tr.ei, tr.mass_per_length, tr.k_p, 0.0, tr.spacing, 2, 200)
    node = 2 * 100 + (0 if over_support else 1)
    f = np.zeros(win.n_dof)
    f[2 * node] = 70e3
    u = scipy.linalg.solveh_banded(railmod.to_scipy_upper(win.stiffness), f)
    w0 = u[2 * node] * 1e3
    assert w0 == pytest.approx(ref, rel=0.002)
    k = tr.k_p / tr.spacing
    beta = (k / (4 * tr.ei)) ** 0.25
    assert w0 == pytest.approx(70e3 * beta / (2 * k) * 1e3, rel=0.015)  # Winkler 0.4878 mm
