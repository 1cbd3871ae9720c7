"""The angle-driven model (highjump.runtime.angle_driven) and the split (highjump.diagnosis.split).

(a) Joint angles prescribed exactly from a torque-driven simulation's own histories (angle,
rate and the acceleration its right-hand side computed, quintic Hermite between steps): the
angle-driven model must retrace that simulation, up to the difference of two RK4
discretisations, which shrinks with the step. That is the independent check that the two
derived variants' equations agree. (Driven from the processed recording it can agree only to
what the smoothing leaves: the split measures that as its floor.)
(b) In flight, with any prescribed joint motion: linear momentum changes at m g, angular
momentum about the mass centre is conserved.
(c) The split's verdict logic on synthetic rows.
"""

import math
import tomllib

import numpy as np
import pytest
from scipy.interpolate import PPoly

from highjump.diagnosis import split
from highjump.generated import angle_driven as adm
from highjump.generated import full
from highjump.physics.activation import STARTING_GUESS_PATH, load_activations
from highjump.physics.prescribed import PrescribedMotion
from highjump.recording.synthesize import DATA, PROVENANCE, reference_simulator
from highjump.runtime.angle_driven import JOINTS, NO_CONTACT, AngleDriven, motion_from_samples
from highjump.runtime.dynamics import N_STATE, NQ, rhs
from highjump.runtime.scenario import Scenario

NA = len(adm.COORDINATES)


def _torque_driven_samples(sim, controls):
    """(result, t, states, accelerations) of a torque-driven takeoff: its stored states and
    the right-hand side's udot at each, with the contact anchors in force there."""
    result = sim.run(controls)
    assert result.ok, result.status
    hist = result.histories
    n_to = len(hist["time_s"]) - 1  # the takeoff step
    m, h = sim.model, sim.step_s
    packed, work = m.packed(), sim.work.arrays()
    states = hist["state"][:n_to + 1]
    accel = []
    dy = np.zeros(N_STATE)
    for n in range(n_to + 1):
        m.anchors[:] = hist["anchor"][n]
        rhs(n * h, states[n], dy, packed, controls, work)
        accel.append(dy[NQ:2 * NQ].copy())
    return result, np.arange(n_to + 1) * h, states, np.array(accel)


def _retrace(sim, controls):
    """The torque-driven result, the angle-driven result driven by its joint motion, and the
    torque-driven body outputs at every step."""
    result, t, states, accel = _torque_driven_samples(sim, controls)
    m = sim.model
    pres = np.array([m.prescribed.at(tt) for tt in t])
    cols = {"theta": [], "omega": [], "alpha": []}
    for j in JOINTS:
        if j in full.FREE_JOINTS:
            i = full.COORDINATES.index(f"theta_{j}")
            sample = (states[:, i], states[:, NQ + i], accel[:, i])
        else:
            i = 3 * full.PRESCRIBED_JOINTS.index(j)
            sample = (pres[:, i], pres[:, i + 1], pres[:, i + 2])
        for key, col in zip(cols, sample, strict=True):
            cols[key].append(col)
    motion = motion_from_samples(t, *(np.array(c).T for c in cols.values()))
    model = AngleDriven(m.p, m.contact, m.wobble, motion, sim.touchdown, sim.step_s)
    y0 = np.zeros(2 * NA)
    for k, name in enumerate(adm.COORDINATES):
        i = full.COORDINATES.index(name)
        y0[k], y0[NA + k] = states[0, i], states[0, NQ + i]
    body = np.zeros((len(t), len(full.BODY_OUTPUTS)))
    for n in range(len(t)):
        full.body_outputs(states[n, :NQ], states[n, NQ:2 * NQ], pres[n], m.p, body[n])
    return result, model, model.run(y0=y0), body


def test_angle_driven_retraces_the_reference_model_of_the_shipped_trial():
    """The reference model that made trial_main (its effects are joint torques and
    activations: invisible once the joints are prescribed; its track's stiffnesses)."""
    prov = tomllib.loads(PROVENANCE.read_text())
    trial = prov["trials"]["main"]
    sim = reference_simulator(prov, (DATA / trial["touchdown"]).resolve())
    controls = sim.feasible_controls(load_activations(DATA / "reference_activations_main.toml"))
    torque, model, angle, body = _retrace(sim, controls)
    assert angle.ok, angle.status
    # the same takeoff step, the liftoff inside it within 1/40 of a step (measured 0.8 us)
    assert angle.takeoff_step == len(torque.histories["time_s"]) - 1
    assert angle.contact_time_s == pytest.approx(torque.contact_time_s, abs=1e-5)
    np.testing.assert_allclose(angle.takeoff_com_velocity_m_s,
                               torque.takeoff_com_velocity_m_s, atol=5e-4)  # m/s
    assert angle.angular_momentum_kg_m2_s == pytest.approx(torque.angular_momentum_kg_m2_s,
                                                           abs=0.01)  # kg m^2/s, of 22
    assert angle.peak_height_m == pytest.approx(torque.peak_height_m, abs=2e-4)  # m
    hist = angle.histories
    np.testing.assert_allclose(hist["com_velocity_m_s"], body[:, 2:4], atol=4e-3)
    np.testing.assert_allclose(hist["angular_momentum_kg_m2_s"], -body[:, 4], atol=0.05)


def test_the_difference_is_integration_error():
    """Halving the step shrinks the two discretisations' difference about eightfold (RK4 with
    contact kinks: at least fourfold), so it is not a difference of the equations."""
    miss = []
    for h in (0.0004, 0.0002):
        sim = Scenario(step_s=h).simulator()
        controls = sim.feasible_controls(load_activations(STARTING_GUESS_PATH))
        torque, _, angle, body = _retrace(sim, controls)
        assert angle.takeoff_step == len(torque.histories["time_s"]) - 1
        assert angle.contact_time_s == pytest.approx(torque.contact_time_s, abs=1e-5)
        miss.append(np.abs(angle.histories["angular_momentum_kg_m2_s"] + body[:, 4]).max())
    assert miss[0] < 0.1 and miss[1] < miss[0] / 4, miss


def test_full_state_maps_onto_the_full_model():
    """The same configuration through both generated modules: identical body outputs."""
    sim = Scenario().simulator()
    rng = np.random.default_rng(3)
    motion = _wavy_motion(rng)
    model = AngleDriven(sim.model.p, sim.model.contact, sim.model.wobble, motion,
                        sim.touchdown)
    y = np.concatenate([rng.normal(0, 0.3, NA), rng.normal(0, 2.0, NA)])
    for t in (0.0, 0.07):
        q, u, r = model.full_state(y, t)
        a, b = np.zeros(len(adm.BODY_OUTPUTS)), np.zeros(len(full.BODY_OUTPUTS))
        adm.body_outputs(y[:NA], y[NA:], motion.at(t), model.p, a)
        full.body_outputs(q, u, r, sim.model.p, b)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def _wavy_motion(rng, t_end=0.4):
    """Every joint on its own sinusoid about a takeoff-like posture (exact rates and
    accelerations, quintic Hermite on 2 ms pieces)."""
    base = np.array([1.6, 2.6, 2.6, 0.0, 2.0, 3.4, 1.5])
    amp, freq = rng.uniform(0.2, 0.6, 7), rng.uniform(3.0, 8.0, 7)
    t = np.arange(0.0, t_end, 0.002)
    w = 2 * math.pi * freq
    s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))
    return motion_from_samples(t, base + amp * s, amp * w * c, -amp * w * w * s)


def test_flight_gravity_only_and_angular_momentum_conserved():
    sim = Scenario().simulator()
    motion = _wavy_motion(np.random.default_rng(11))
    model = AngleDriven(sim.model.p, sim.model.contact, sim.model.wobble, motion,
                        sim.touchdown)
    y0 = model.initial_state()
    y0[1] += 10.0  # far off the ground
    y0[NA + 3:] = np.random.default_rng(2).normal(0.0, 0.3, NA - 3)  # wobbling masses move
    _, _, hist = model.integrate(y0, 0.0, model.step_s, 900, contact=NO_CONTACT,
                                 stop_at_takeoff=False)
    t, v = hist["time_s"], hist["com_velocity_m_s"]
    g = model.gravity
    assert np.ptp(hist["ground_force_n"]) == 0.0
    np.testing.assert_allclose(v[:, 0], v[0, 0], atol=1e-9)           # m/s
    np.testing.assert_allclose(v[:, 1], v[0, 1] - g * t, atol=1e-9)   # m/s
    am = hist["angular_momentum_kg_m2_s"]
    np.testing.assert_allclose(am, am[0], atol=1e-8)                  # kg m^2/s
    # the prescribed motion does move the segments about the mass centre
    assert np.ptp(hist["state"][:, 0] - hist["com_m"][:, 0]) > 0.05  # m, ankle


def test_a_foot_on_the_ground_changes_angular_momentum():
    """The negative control of the flight test: contact is an external moment."""
    sim = Scenario().simulator()
    motion = _wavy_motion(np.random.default_rng(11))
    model = AngleDriven(sim.model.p, sim.model.contact, sim.model.wobble, motion,
                        sim.touchdown)
    _, _, hist = model.integrate(model.initial_state(), 0.0, model.step_s, 100)
    assert np.abs(hist["ground_force_n"]).max() > 100.0
    assert np.ptp(hist["angular_momentum_kg_m2_s"]) > 1.0


def test_motion_from_samples_interpolates_angle_rate_and_acceleration():
    t = np.linspace(0.0, 0.1, 11)
    f = [np.exp(t), np.exp(t), np.exp(t)]
    m = motion_from_samples(t, *(np.column_stack([x] * 7) for x in f))
    for tt in (0.0, 0.033, 0.1):
        np.testing.assert_allclose(m.at(tt), np.exp(tt), rtol=1e-9)
    with pytest.raises(ValueError, match="joints"):
        AngleDriven(np.zeros(len(full.PARAMETERS)), np.zeros(7), np.zeros((3, 3)),
                    PrescribedMotion([PPoly(np.zeros((1, 1)), [0.0, 1.0])], ("elbow",), "x"),
                    {})


# ---- (c) the split's verdict -----------------------------------------------------------

def _rows(units: float, worst: float | None = None) -> dict:
    rows = {name: {"residual": units, "floor": 1.0, "floor_units": units} for name in split.ROWS}
    if worst is not None:
        rows["peak_height_m"]["floor_units"] = worst
    return rows


@pytest.mark.parametrize("torque, angle, words", [
    (_rows(0.5, 5.0), _rows(0.8), "lies in the generators or activations"),
    (_rows(0.5, 5.0), _rows(0.8, 4.0), "lies in the passive mechanics (contact, wobbling"),
    (_rows(1.0), _rows(2.9), "No gap"),
    (_rows(1.0), _rows(0.5, 3.0), "match reaches them with joint motion of its own"),
])
def test_split_verdict(torque, angle, words):
    assert words in split.split_verdict(torque, angle)


def test_rows_of_measures_each_residual_in_its_floor():
    t = np.linspace(0.0, 1.0, 5)
    recorded = {"com_vx_m_s": t, "com_vy_m_s": t, "angular_momentum_kg_m2_s": t,
                "com_vx_takeoff_m_s": 5.0, "com_vy_takeoff_m_s": 3.0, "peak_height_m": 1.6,
                "angular_momentum_takeoff_kg_m2_s": 20.0}
    model = {**recorded, "com_vy_m_s": t + 0.2, "angular_momentum_takeoff_kg_m2_s": 18.0}
    floor = {**{c: np.full(5, 0.1) for c in split.SERIES},
             **{c: 0.5 for c in split.TAKEOFF}}
    rows = split.rows_of(recorded, model, floor)
    assert rows["com_vy_rms_contact_m_s"]["floor_units"] == pytest.approx(2.0)
    assert rows["angular_momentum_takeoff_kg_m2_s"]["floor_units"] == pytest.approx(4.0)
    assert rows["com_vx_takeoff_m_s"]["floor_units"] == 0.0
    assert not split.reproduces(rows) and split.reproduces(rows, threshold=4.5)
    floors = split.floors_from([{c: (np.ones(5) if c in split.SERIES else 3.0)
                                 for c in split.SERIES + split.TAKEOFF},
                                {c: (-np.ones(5) if c in split.SERIES else 4.0)
                                 for c in split.SERIES + split.TAKEOFF}])
    np.testing.assert_allclose(floors["com_vx_m_s"], 1.0)
    assert floors["peak_height_m"] == pytest.approx(math.sqrt(12.5))
