"""The contact inside a step (session 22): a step's stages see the anchor a sliding point has
dragged and the place a landing point crossed the ground, and a step in which a point lands is
split at the landing. Exact numbers for the force law, and the angular momentum's step error
on the shipped standard optima against fine-step runs."""

import math
from pathlib import Path

import numpy as np
import pytest

from highjump.generated import full as eom
from highjump.physics import forces
from highjump.physics.activation import load_activations
from highjump.runtime.dynamics import N_AUX, N_STATE, NQ, new_work_arrays
from highjump.runtime.integrator import Stages, StepScheme, rk4_step
from highjump.runtime.landing import landing_point, landing_step
from highjump.runtime.simulation import Simulator
from highjump.studies.objectives import MatchedModel

QUICK = Path(__file__).resolve().parents[1] / "docs" / "results" / "quick"

# kv, cv, kh, ch, mu, d_stiff: round numbers so the forces are exact by hand
KV, CV, KH, CH, MU, D_STIFF = 1e5, 0.0, 1e5, 100.0, 0.8, 0.02


def _contact(y, x, vx, vy, anchor):
    return forces.point_contact(y, x, vx, vy, anchor, KV, CV, KH, CH, MU, D_STIFF)


def test_the_spring_is_held_within_its_reach_and_the_damper_still_acts():
    # depth 1 cm: Fy = kv d (1 + (d / d_s)^2) = 1e5 * 0.01 * 1.25 = 1250 N; limit mu Fy = 1000 N,
    # reach 1000 / kh = 1 cm
    fx, fy = _contact(-0.01, 0.05, -2.0, 0.0, 0.0)
    assert fy == pytest.approx(1250.0)
    # stretch 5 cm held at the reach: spring -1000 N, damper -ch vx = +200 N (the old law, with
    # the step's stale anchor, clipped -5000 + 200 to the limit: -1000)
    assert fx == pytest.approx(-800.0)
    fx, _ = _contact(-0.01, 0.004, -2.0, 0.0, 0.0)  # inside the reach: -400 + 200
    assert fx == pytest.approx(-200.0)
    fx, _ = _contact(-0.01, 0.05, 20.0, 0.0, 0.0)  # -1000 - 2000 clipped at the limit
    assert fx == pytest.approx(-1000.0)


def test_a_landing_point_is_anchored_where_it_crossed_the_ground():
    # 2 mm deep, falling at 2 m/s: it crossed 1 ms ago, 3 mm behind at 3 m/s forward
    assert forces.landing_x(0.1, -0.002, 3.0, -2.0) == pytest.approx(0.097)
    # not moving down (landed and rising within a step): as far back as the grazing limit
    assert forces.landing_x(0.1, -0.002, 3.0, 0.5) == pytest.approx(
        0.1 - 3.0 * forces.LANDING_LOOKBACK_S)
    # grazing (crossed more than LANDING_LOOKBACK_S ago by its velocity): looks back that far
    assert forces.landing_x(0.1, -0.002, 3.0, -0.2) == pytest.approx(
        0.1 - 3.0 * forces.LANDING_LOOKBACK_S)
    assert _contact(-0.002, 0.1, 3.0, -2.0, math.nan) == _contact(-0.002, 0.1, 3.0, -2.0,
                                                                  0.097)
    # the update between steps anchors it at the same place
    kin = np.array([0.1, -0.002, 3.0, -2.0, 0.5, 0.1, 0.0, 0.0])  # toe in, heel out
    anchors = np.array([np.nan, np.nan])
    law = np.array([KV, KV, CV, KH, CH, MU, D_STIFF])
    forces.update_anchors(kin, anchors, law, np.zeros(4))
    # Fy = 1e5 * 0.002 * 1.01 = 202 N, reach 1.616 mm: the 3 mm stretch drags the anchor on
    assert anchors[0] == pytest.approx(0.1 - MU * 202.0 / KH)
    assert math.isnan(anchors[1])


def test_the_landing_point_is_the_first_to_cross():
    anchors = np.array([np.nan, np.nan])
    start = np.array([0.3, 0.01, 0, 0, 0.1, 0.03, 0, 0])
    assert landing_point(anchors, start, np.array([0.3, 0.005, 0, 0, 0.1, 0.01, 0, 0])) == -1
    assert landing_point(anchors, start, np.array([0.3, -0.01, 0, 0, 0.1, 0.01, 0, 0])) == 0
    # both cross: the toe halfway through the step, the heel at 3/4
    assert landing_point(anchors, start, np.array([0.3, -0.01, 0, 0, 0.1, -0.01, 0, 0])) == 0
    # the heel at 1/4 of the step, the toe at 10/11
    assert landing_point(anchors, start, np.array([0.3, -0.001, 0, 0, 0.1, -0.09, 0, 0])) == 1
    # a point already anchored does not land again
    assert landing_point(np.array([0.3, np.nan]), start,
                          np.array([0.3, -0.01, 0, 0, 0.1, 0.01, 0, 0])) == -1


STANDARD = QUICK.parent / "standard"


@pytest.fixture(scope="module")
def standard():
    return MatchedModel(STANDARD / "match_summary.json", reuse=False)


def _run(model, name, step_s, locate_landings=True):
    sim = model.simulator
    return Simulator(sim.model, sim.touchdown, step_s=step_s, reuse=False,
                     integrator=StepScheme("rk4", locate_landings=locate_landings)).run(
        load_activations(STANDARD / f"{name}_activations.toml"))


@pytest.mark.parametrize("name", ["match", "opt1", "opt2", "opt3", "opt4"])
def test_the_angular_momentum_converges_at_the_default_step(standard, name):
    """Measured (session 22) at 0.4 ms against 0.0125 ms, x1e-3 kg m^2/s: match and Opt 1-4
    3.5 / -1.1 / -4.0 / -5.2 / -4.0 (session 21's contact law: 34 / 3.4 / 35 / 36 / 1.8), the
    heights within 0.13 mm. Opt 2-4 lose 5 cm per % of the recording's 22.68 outside their
    band: 6e-3 is 1.3 mm of objective, where 36e-3 was the 8 mm Opt 2 and 3 rode."""
    fine = _run(standard, name, 1.25e-5)
    run = _run(standard, name, 4e-4)
    assert abs(run.angular_momentum_kg_m2_s - fine.angular_momentum_kg_m2_s) < 6e-3
    assert run.peak_height_m == pytest.approx(fine.peak_height_m, abs=2e-4)
    assert run.contact_time_s == pytest.approx(fine.contact_time_s, abs=3e-5)


def test_the_landing_step_is_split_at_the_landing(standard):
    """The step in which the standard Opt 1's toe lands, from the fine run's state at its
    start: split at the landing it ends within 1e-3 kg m^2/s of the fine run's angular
    momentum (measured 0.23e-3), where one RK4 step across the landing misses by 0.215."""
    h, sub = 4e-4, 32
    sim = Simulator(standard.simulator.model, standard.simulator.touchdown, step_s=h / sub,
                    reuse=False)
    x = load_activations(STANDARD / "opt1_activations.toml")
    hist = sim.run(x).histories
    anchors, states = hist["anchor"], hist["state"]
    k = next(k for k in range(len(states) // sub - 1)
             if np.isnan(anchors[sub * k, 0]) and not np.isnan(anchors[sub * (k + 1), 0]))
    i0, i1 = sub * k, sub * (k + 1)
    t = i0 * h / sub
    controls = sim.feasible_controls(x)
    model = sim.model
    packed, work, stages = model.packed(), new_work_arrays(), Stages(N_STATE).arrays()
    body = np.zeros(len(eom.BODY_OUTPUTS))

    def angular_momentum(y):
        eom.body_outputs(y[:NQ], y[NQ:2 * NQ], model.prescribed.at(t + h), model.p, body)
        return -body[4]

    model.anchors[:] = anchors[i0]
    plain = states[i0].copy()
    rk4_step(t, plain, h, packed, controls, work, stages, np.zeros(N_AUX))
    split = plain.copy()
    ok, tau = landing_step(t, states[i0].copy(), split, h, 0, packed, controls, work, stages,
                            np.zeros(N_AUX), np.zeros(len(eom.PRESCRIBED)), np.zeros(8))
    assert ok and 0.0 < tau < h
    target = angular_momentum(states[i1])
    assert abs(angular_momentum(split) - target) < 1e-3 < abs(angular_momentum(plain) - target) / 50
