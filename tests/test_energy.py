"""The energy budget of a takeoff (highjump.checks.energy) closes, and the prescribed joints'
driving torque equals an independent finite-difference inverse dynamics."""

import json
from pathlib import Path

import numpy as np
import pytest

from derive.model import SEGMENTS
from highjump.api import load_simulator
from highjump.checks.energy import energy_budget
from highjump.effects import EffectSet
from highjump.generated import full as eom
from highjump.physics import forces
from highjump.physics.activation import STARTING_GUESS_PATH, load_activations
from highjump.physics.torque_generators import SEC_STIFFNESS
from highjump.runtime.dynamics import N_AUX, N_STATE, NQ, new_work_arrays, rhs
from highjump.runtime.integrator import Stages, rk4_step
from highjump.runtime.scenario import Scenario

MATCH = "docs/results/quick/match_summary.json"


def _free_run(sim, controls, y, duration_s=0.15):
    """RK4 histories from state y without the takeoff rule (the feet may pass through a
    switched-off ground), in the layout of Simulator.run's histories."""
    model, h = sim.model, sim.step_s
    y = y.copy()
    model.anchors[:] = 0.0  # (no force from a switched-off ground; no landing to locate)
    packed, work, stages = model.packed(), new_work_arrays(), Stages(N_STATE).arrays()
    n = int(round(duration_s / h))
    hist_y, hist_aux = np.zeros((n + 1, N_STATE)), np.zeros((n + 1, N_AUX))
    for k in range(n):
        hist_y[k] = y
        assert rk4_step(k * h, y, h, packed, controls, work, stages, hist_aux[k])
    hist_y[n] = y
    rhs(n * h, y, np.zeros(N_STATE), packed, controls, work)
    hist_aux[n] = work[-1]
    return {"time_s": np.arange(n + 1) * h, "state": hist_y, "aux": hist_aux,
            "anchor": np.zeros((n + 1, 2))}


@pytest.mark.parametrize("passive", [False, True], ids=["no passive", "passive limits"])
def test_budget_closes_with_only_gravity_and_conservative_forces(passive):
    """Gravity, the wobbling springs and the prescribed elbow and free knee only: no
    generator torque (SEC stiffness and damper 0), no contact force, no damping of the
    wobbling masses; with passive joint limits (conservative too) in the second case."""
    # limits around the touchdown angles, so the passive torques work
    limits = {"scale_n_m": 20.0, "knee_lower_deg": 150.0, "knee_upper_deg": 160.0,
              "knee_width_deg": 5.0, "ankle_lower_deg": 80.0, "ankle_upper_deg": 90.0,
              "ankle_width_deg": 5.0}
    sim = Scenario(effects=EffectSet({"passive_limits": limits} if passive else {})).simulator()
    controls = sim.feasible_controls(load_activations(STARTING_GUESS_PATH))
    y0 = sim.initial_state(controls)  # before the generators are switched off
    sim.model.gen[:, SEC_STIFFNESS] = 0.0
    sim.model.cc_damping[:] = 0.0  # the damper across the SEC too
    sim.feasible_controls = lambda c: c  # nothing to make feasible without generators
    sim.model.contact[[forces.HEEL_KV, forces.TOE_KV, forces.CV]] = 0.0
    sim.model.wobble[:, forces.WOB_C] = 0.0
    hist = _free_run(sim, controls, y0)
    b = energy_budget(sim, controls, hist)
    assert sum(map(abs, b.generator_work_j.values())) == 0.0
    assert b.contact_work_j == {"toe": 0.0, "heel": 0.0} and b.wobbling_damper_work_j == 0.0
    prescribed = sum(b.prescribed_work_j.values())
    assert abs(prescribed) > 1.0  # the check has something to balance
    assert abs(b.effect_torque_work_j) > 1.0 if passive else b.effect_torque_work_j == 0.0
    assert abs(b.kinetic_energy_change_j) > 1.0 and abs(b.wobbling_spring_energy_change_j) > 0
    assert abs(b.residual_j) < 1e-6 * max(abs(prescribed), abs(b.energy_change_j))
    # leaving the prescribed work out would be caught: it is far above the residual
    assert abs(prescribed) > 1e5 * abs(b.residual_j)


def _budget_of(sim, controls):
    result = sim.run(controls)
    assert result.histories
    return result, energy_budget(sim, controls, result.histories)


def _magnitude(b):
    return (sum(map(abs, b.generator_work_j.values()))
            + sum(map(abs, b.prescribed_work_j.values()))
            + sum(map(abs, b.contact_work_j.values())) + abs(b.wobbling_damper_work_j))


def test_budget_of_the_starting_guess_closes():
    sim = load_simulator()
    _, b = _budget_of(sim, load_activations(STARTING_GUESS_PATH))
    assert _magnitude(b) > 10.0
    assert b.relative_residual <= 0.005
    assert sum(b.contact_work_j.values()) < 0.0  # the ground only takes energy out
    assert all(v >= 0.0 for v in b.cc_damping_dissipation_j.values())


def _matched_model(tmp_path):
    """The shipped standard match; when the shipped recording has changed since it was made
    (its sha256 no longer found), the same parameters on today's recording."""
    from highjump.match.run import DEFAULT_RECORDING
    from highjump.studies.objectives import MatchedModel

    try:
        return MatchedModel(MATCH)
    except ValueError:
        doc = json.loads(Path(MATCH).read_text())
        doc["recording"] = str(DEFAULT_RECORDING)
        doc.pop("recording_sha256", None)
        path = tmp_path / "match_summary.json"
        path.write_text(json.dumps(doc))
        return MatchedModel(path)


def test_budget_of_the_matched_model_closes(tmp_path):
    matched = _matched_model(tmp_path)
    sim = matched.simulator
    _, b = _budget_of(sim, matched.match_parameters)
    assert _magnitude(b) > 1.0  # low when the match is stale against today's physics
    assert b.relative_residual <= 0.005
    trapezoid = energy_budget(sim, matched.match_parameters, _budget_of(
        sim, matched.match_parameters)[0].histories, quadrature="trapezoid")
    assert abs(trapezoid.total_work_j - b.total_work_j) < 0.05 * _magnitude(b)


def test_budget_refuses_histories_it_cannot_replay():
    sim = load_simulator()
    x = load_activations(STARTING_GUESS_PATH)
    hist = sim.run(x).histories
    hist["aux"][3, 0] += 1.0  # not what the model gives at that state
    with pytest.raises(ValueError, match="step 3"):
        energy_budget(sim, x, hist)


_SIGN = {r.joint: r.joint_sign for r in SEGMENTS if r.joint}
_CHILD = {r.joint: r.name for r in SEGMENTS if r.joint}
_ORIGIN = {"elbow": "elbow", "free_knee": "free_knee"}  # landmarks at each child's origin


def _child_com(q, r, p, joint):
    """(joint point, child mass centre, child angle) from the generated positions only."""
    lm = np.zeros(len(eom.LANDMARKS))
    eom.landmarks(q, np.zeros(NQ), r, p, lm)
    ang = np.zeros(len(eom.SEGMENT_ANGLES))
    eom.segment_angles(q, np.zeros(NQ), r, p, ang)
    seg = _CHILD[joint]
    phi = ang[eom.SEGMENT_ANGLES.index(f"phi_{seg}")]
    o = np.array([lm[eom.LANDMARKS.index(f"{_ORIGIN[joint]}_{a}")] for a in "xy"])
    par = dict(zip(eom.PARAMETERS, p, strict=True))
    cx, cy = par[f"com_x_{seg}"], par[f"com_y_{seg}"]
    com = o + cx * np.array([np.cos(phi), np.sin(phi)]) + cy * np.array([-np.sin(phi),
                                                                          np.cos(phi)])
    return o, com, phi


def test_prescribed_torques_equal_finite_difference_inverse_dynamics():
    sim = load_simulator()
    x = load_activations(STARTING_GUESS_PATH)
    controls = sim.feasible_controls(x)
    hist = sim.run(x).histories
    anchors = hist["anchor"]
    model, packed, work = sim.model, sim.model.packed(), new_work_arrays()
    p = model.p
    par = dict(zip(eom.PARAMETERS, p, strict=True))
    g = par["g"]
    dt = 1e-5  # truncation ~dt^2, round-off ~1e-16 / dt^2: both far below the tolerance
    n_states = len(hist["time_s"])
    for n in np.linspace(1, n_states - 2, 6).astype(int):
        t, y = hist["time_s"][n], hist["state"][n]
        model.anchors[:] = anchors[n]
        dy = np.zeros(N_STATE)
        rhs(t, y, dy, packed, controls, work)
        q, u, udot = y[:NQ], y[NQ:2 * NQ], dy[NQ:2 * NQ]
        tau = np.zeros(len(eom.PRESCRIBED_TORQUES))
        eom.prescribed_torques(q, u, udot, model.prescribed.at(t), p, tau)
        for j, joint in enumerate(eom.PRESCRIBED_JOINTS):
            # the motion through t at these accelerations, differenced twice
            pts = [_child_com(q + s * u + 0.5 * s * s * udot, model.prescribed.at(t + s), p,
                              joint) for s in (-dt, 0.0, dt)]
            o, com, _ = pts[1]
            acc = (pts[0][1] - 2 * com + pts[2][1]) / dt**2
            alpha = (pts[0][2] - 2 * pts[1][2] + pts[2][2]) / dt**2
            seg = _CHILD[joint]
            arm = com - o
            f = acc + np.array([0.0, g])
            moment = par[f"inertia_{seg}"] * alpha + par[f"mass_{seg}"] * (
                arm[0] * f[1] - arm[1] * f[0])
            assert tau[j] == pytest.approx(_SIGN[joint] * moment, rel=2e-6, abs=1e-6), joint
