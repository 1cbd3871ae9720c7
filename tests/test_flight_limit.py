"""The flight-limit extrapolation (Opt 3 and 4): the paper's constant-acceleration rule from
the instant the foot leaves the ground, found inside the takeoff step, so that it converges in
the step.

Fixture: the standard Opt 4 of sessions 11-18 (tests/fixtures/flight_limit). Extrapolated
from the takeoff step's end (up to one step after liftoff, where the free foot's angular
acceleration changes by about 1e6 rad/s^3) one of its four perturbed runs kept the ankle at
158.8 deg at the 0.4 ms step, 1.2 deg inside the 160 deg limit, and at 189 / 205 deg at 0.1 /
0.025 ms; from the liftoff instant it is 212 / 207 / 208 deg: the optimiser had placed its
robust optimum on the step error (session 19)."""

from pathlib import Path

import numpy as np
import pytest

from highjump.generated import full as eom
from highjump.physics.activation import load_activations
from highjump.runtime.dynamics import NQ
from highjump.runtime.simulation import Simulator
from highjump.studies.objectives import (
    LIMITS_DEG,
    NO_FLIGHT_EXCESS_DEG,
    MatchedModel,
    penalties_m,
    perturbed,
)

FIXTURE = Path(__file__).parent / "fixtures" / "flight_limit"


@pytest.fixture(scope="module")
def opt4():
    model = MatchedModel(FIXTURE / "match_summary.json")
    return model, load_activations(FIXTURE / "opt4_activations.toml")


def _simulator(model, step_s):
    sim = model.simulator
    return Simulator(sim.model, sim.touchdown, step_s=step_s, athlete=sim.athlete, reuse=False)


def test_the_flight_extrapolation_converges_in_the_step(opt4):
    """Knee and ankle flight maxima of the optimum and its four perturbations at RK4 0.4 and
    0.1 ms agree within 8 deg (measured: <= 0.2 deg, 5.1 for the violating run; from the
    step's end 30 deg), and the same run violates the ankle's limit at both."""
    model, x = opt4
    coarse, fine = _simulator(model, 4e-4), _simulator(model, 1e-4)
    violating = []
    for xx in [x] + perturbed(x):
        a, b = coarse.run(xx, keep_histories=False), fine.run(xx, keep_histories=False)
        assert a.ok and b.ok
        assert abs(a.knee_flight_max_deg - b.knee_flight_max_deg) < 8.0
        assert abs(a.ankle_flight_max_deg - b.ankle_flight_max_deg) < 8.0
        violating.append((a.ankle_flight_max_deg > LIMITS_DEG["ankle"],
                          b.ankle_flight_max_deg > LIMITS_DEG["ankle"]))
    assert violating == [(False, False), (False, False), (True, True), (False, False),
                         (False, False)]


def _lower_point_height(model_arrays, t, y) -> float:
    kin = np.empty(8)
    eom.contact_kinematics(y[:NQ], y[NQ:2 * NQ], model_arrays.prescribed.at(t), model_arrays.p,
                           kin)
    return min(kin[1], kin[5])  # toe and heel heights (m)


def test_liftoff_is_where_the_foot_leaves_the_ground(opt4):
    """The contact ends at the liftoff instant: inside the last step of the histories and,
    at RK4 0.4 ms, within 0.05 ms (an eighth of the step) of where a run at 0.025 ms has its
    lower foot point rise through the ground (read off its rows)."""
    model, x = opt4
    coarse = _simulator(model, 4e-4).run(x)
    fine = _simulator(model, 2.5e-5).run(x)
    end = coarse.histories["time_s"][-1]
    assert end - 4e-4 < coarse.contact_time_s <= end
    arrays = model.simulator.model
    t, states = fine.histories["time_s"], fine.histories["state"]
    heights = np.array([_lower_point_height(arrays, tk, yk)
                        for tk, yk in zip(t, states, strict=True)])
    last_in = np.flatnonzero(heights < 0.0)[-1]
    h0, h1 = heights[last_in], heights[last_in + 1]
    crossing = t[last_in] + (t[last_in + 1] - t[last_in]) * h0 / (h0 - h1)
    assert abs(coarse.contact_time_s - crossing) < 5e-5
    assert abs(fine.contact_time_s - crossing) < 1e-6


def test_a_toe_that_touches_again_stays_on_the_ground():
    """The standard Opt 3 of session 19 ends with its toe rising at 5 cm/s, 10 um above the
    ground, and touching again for 2 ms. Until session 20 the contact ended at the first rise
    a step's end caught: 179.2 ms at 0.4 ms, 176.5 at 0.1 ms, and the ankle's extrapolation
    from there was 134 against 698 deg. The foot leaves for good at 178.8 ms: the contact
    time agrees within 0.1 ms at both steps (measured 178.81 / 178.86 / 178.85 ms at 0.4 /
    0.1 / 0.05 ms) and so does the ankle's extrapolation (within 1 deg)."""
    folder = FIXTURE / "hover"
    model = MatchedModel(folder / "match_summary.json")
    x = load_activations(folder / "opt3_activations.toml")
    coarse = _simulator(model, 4e-4).run(x, keep_histories=False)
    fine = _simulator(model, 1e-4).run(x, keep_histories=False)
    assert 0.1786 < coarse.contact_time_s < 0.1790
    assert abs(coarse.contact_time_s - fine.contact_time_s) < 1e-4
    assert abs(coarse.ankle_flight_max_deg - fine.ankle_flight_max_deg) < 1.0
    assert fine.ankle_flight_max_deg < LIMITS_DEG["ankle"]


def test_a_flight_that_cannot_be_extrapolated_is_penalised():
    """NaN flight angles count NO_FLIGHT_EXCESS_DEG beyond each limit, not zero
    (max(0, NaN - limit) would be 0 in Python)."""
    nan = float("nan")
    _, lim = penalties_m(3, 20.0, 20.0, nan, 100.0)
    assert lim == pytest.approx(0.01 * NO_FLIGHT_EXCESS_DEG)
    _, lim = penalties_m(3, 20.0, 20.0, 181.0, nan)
    assert lim == pytest.approx(0.01 * (1.0 + NO_FLIGHT_EXCESS_DEG))
