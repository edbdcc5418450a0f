"""Refusals and plumbing of the model that are not validation against a source (moved out of tests/validation/):
rigid contact refused with wheel-force rules, bad receptance arguments, Newmark parameters and steps outside the
stability limits, support stacks with different pads or support masses beyond the explicit-coupling limit, lanes of
one kernel call with stacks equal to single runs, and the sweep's cache key holding the stack data."""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest

from settlecheck.analysis import simulate as sim
from settlecheck.analysis.simulate import Numerics, run_lanes
from settlecheck.bench import _case as bench_case
from settlecheck.config import project
from settlecheck.errors import InputError, NumericalError
from settlecheck.model import coupled as C
from settlecheck.model import receptance as R
from settlecheck.rules.evaluate import active_rules
from settlecheck.rules.registry import RuleRegistry
from tests.conftest import SAMPLES, chn60_track
from tests.validation.test_layered_track_receptance import EI, LF, MU
from tests.validation.test_support_stack_dynamics import DECK, EMB, PAD_C, PAD_K, _case, _close, _run, _with_lower


@functools.lru_cache(maxsize=1)
def case():
    return bench_case()


def test_rigid_contact_is_refused_with_wheel_force_rules():
    text = (SAMPLES / "transition.toml").read_text().replace("[analysis]", '[analysis]\ncontact = "rigid"')
    rp = project.resolve(project.parse_project(text, "t.toml"), "t.toml", SAMPLES, "0")
    with pytest.raises(InputError, match="wheel-force rules") as e:
        active_rules(RuleRegistry.discover(), rp)
    assert e.value.key == "analysis.contact" and e.value.exit_code == 2


def test_receptance_refuses_bad_arguments():
    with pytest.raises(ValueError):
        R.discrete_receptance(EI, MU, EMB, LF, 1.0, position="sleeper")
    with pytest.raises(ValueError):
        R.discrete_receptance(EI, MU, EMB, LF, 1.0, n_bays=7)


def test_unstable_newmark_parameters_and_steps_are_refused():
    veh, track, *_ = case()
    with pytest.raises(NumericalError, match="not unconditionally stable"):
        sim.check_stability(sim.Numerics(rail_gamma=0.52, rail_beta=0.25), track, veh)
    with pytest.raises(NumericalError, match="dt_s <="):
        sim.check_stability(sim.Numerics(dt=6e-4), track, veh)
    sim.check_stability(sim.Numerics(dt=sim.TRAPEZOIDAL_DT_LIMIT, rail_gamma=0.5, rail_beta=0.25), track, veh)


def test_pad_must_be_uniform_and_support_masses_within_the_coupling_limit():
    veh, st, _, x, prof = _case()
    soft_pad = dataclasses.replace(
        DECK, layers=(dataclasses.replace(DECK.layers[0], stiffness=40e6),) + DECK.layers[1:]
    )
    sup = C.support_stacks((EMB, soft_pad), np.where(st.fast_x > 0, 1, 0))
    with pytest.raises(NumericalError, match="same pad"):
        _run(veh, st, x, prof, sup)
    light = dataclasses.replace(EMB, layers=(dataclasses.replace(EMB.layers[0], mass_below=1.0),) + EMB.layers[1:])
    sup = C.support_stacks((light,), np.zeros(len(st.fast_x), dtype=np.int64))
    ratio = Numerics().dt * math.sqrt(EMB.layers[0].stiffness / 1.0)  # 2.02 at the default step
    with pytest.raises(NumericalError, match=rf"dt\*sqrt\(k/m\) = {ratio:.2f} > 1"):
        _run(veh, st, x, prof, sup)


def test_lanes_with_stacks_equal_single_runs():
    veh, st, geom, x, prof = _case()
    sup = C.support_stacks((EMB, DECK), np.where((st.fast_x >= 0) & (st.fast_x < geom.end), 1, 0))
    trk = chn60_track(k_p=PAD_K, c_p=PAD_C)
    profiles = [prof, 0.5 * prof, -prof]
    lanes = run_lanes(veh, trk, st, x[0], 0.025, profiles, 300 / 3.6, -60.0, 1.2, Numerics(), None, sup)
    for k in (0, 2):
        _close(lanes[k], _run(veh, st, x, profiles[k], sup), 1e-12)
    assert np.max(np.abs(lanes[0].wheel_force - lanes[2].wheel_force)) > 1e3


def test_sweep_cache_key_holds_the_stack_data():
    from settlecheck.analysis import sweep
    from settlecheck.config import project
    from tests.conftest import SAMPLES

    rp = project.load_project(SAMPLES / "transition.toml")
    g = sweep.plan(rp)[0]
    key = sweep.group_inputs(rp, g, [], "superposition")
    soft = dataclasses.replace(rp, stacks=(_with_lower(rp.stacks[0], 50e6), *rp.stacks[1:]))
    assert sweep.group_inputs(soft, g, [], "superposition") != key
