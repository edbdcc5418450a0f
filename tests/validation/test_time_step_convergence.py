"""Time step of the coupled model: convergence of every index and the stability limits of the rail integrator.

Reference: the same model at dt = 2.5e-5 s. Cases: the kernel benchmark (8-car CRH380A on ten 32 m girders,
settled middle pier + TB/T 3352 irregularity, 5 s) on both rail meshes. The default step (2.5e-4 s with the
slightly dissipative rail Newmark gamma = 0.505, beta = (gamma + 1/2)^2 / 4: N. M. Newmark, A method of
computation for structural dynamics, J. Eng. Mech. Div. ASCE 85 (1959) 67-94, doi:10.1061/JMCEA3.0000098) must give
every index within 0.5 % of the reference. The non-dissipative trapezoidal rule (gamma = 1/2) lets the
front end of the moving window grow unstable at the steps below, so the stability check must refuse them.
"""

from __future__ import annotations

import functools

import pytest

from settlecheck.analysis import indices as ix
from settlecheck.analysis import simulate as sim
from settlecheck.bench import _case
from settlecheck.errors import NumericalError

REFERENCE_DT = 2.5e-5
TOLERANCE = 0.005
ZONE = (-30.0, 10 * 32.7 + 30.0)  # bridge (ten 32.7 m girders) +- the default evaluation margin [m]


@functools.lru_cache(maxsize=1)
def case():
    return _case()


def _indices(kmh, dt, epb, gamma=0.505):
    veh, track, st, px0, prof = case()
    num = sim.Numerics(dt=dt, elements_per_bay=epb, rail_gamma=gamma, rail_beta=(gamma + 0.5) ** 2 / 4)
    res = sim.run(veh, track, st, px0, 0.025, prof, kmh / 3.6, -100.0, 5.0, num, "convergence")
    return ix.summary(res, ZONE) | {"sperling": ix.sperling_index(res, ZONE)}


@pytest.mark.parametrize("epb,kmh", [(2, 350), (1, 350), (2, 300), (2, 250), (1, 250)])
def test_default_time_step_converged(epb, kmh):
    default = sim.Numerics()
    assert (default.dt, default.rail_gamma) == (2.5e-4, 0.505)
    ref = _indices(kmh, REFERENCE_DT, epb)
    got = _indices(kmh, default.dt, epb, default.rail_gamma)
    for name, value in ref.items():
        assert got[name] == pytest.approx(value, rel=TOLERANCE), name


@pytest.mark.parametrize("epb,kmh,dt", [(2, 350, 2.5e-4), (1, 350, 5e-4)])
def test_trapezoidal_steps_that_diverge_are_refused(epb, kmh, dt, monkeypatch):
    veh, track, _st, _px0, _prof = case()
    trapezoidal = sim.Numerics(dt=dt, elements_per_bay=epb, rail_gamma=0.5, rail_beta=0.25)
    with pytest.raises(NumericalError, match="dt_s <="):
        sim.check_stability(trapezoidal, track, veh)
    # the refused step really diverges (check bypassed) ...
    monkeypatch.setattr(sim, "check_stability", lambda *a: None)
    with pytest.raises(NumericalError, match="diverged"):
        _indices(kmh, dt, epb, gamma=0.5)
    # ... and the dissipative rail integrator is stable there
    monkeypatch.undo()
    sim.check_stability(sim.Numerics(dt=dt, elements_per_bay=epb), track, veh)
    assert _indices(kmh, dt, epb)["wheel_force_max_kN"] < 100.0
