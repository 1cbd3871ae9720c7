"""A simulated takeoff: initial state, physics of the run, step convergence, failure flags."""

import json
import math

import numpy as np
import pytest

from highjump.api import history_columns, load_simulator
from highjump.cli import main
from highjump.physics.activation import (
    LOWER_BOUNDS,
    STARTING_GUESS_PATH,
    UPPER_BOUNDS,
    load_activations,
)
from highjump.runtime.simulation import DEFAULT_STEP_S, flight_extrapolated_max

TABLE1_DEG = {"ankle": 85, "knee": 157, "hip": 141, "shoulder": -59, "elbow": 92,
              "free_hip": 209, "free_knee": 68, "trunk": 80}


@pytest.fixture(scope="module")
def sim():
    return load_simulator()


@pytest.fixture(scope="module")
def controls():
    return load_activations(STARTING_GUESS_PATH)


@pytest.fixture(scope="module")
def run(sim, controls):
    result = sim.run(controls)
    return result, history_columns(sim, result)


def test_initial_state_reproduces_table1(run):
    result, cols = run
    for name, value in TABLE1_DEG.items():
        assert cols[f"{name}_deg"][0] == pytest.approx(value, abs=1e-9)
    assert cols["com_vx_m_s"][0] == pytest.approx(7.4, abs=1e-12)
    assert cols["com_vy_m_s"][0] == pytest.approx(-0.58, abs=1e-12)


def test_takeoff_is_toe_off_with_both_points_unloaded(run):
    result, cols = run
    assert result.ok, result.status
    assert 0.1 < result.contact_time_s < 0.3
    assert cols["toe_fy_n"][-1] == 0.0 and cols["heel_fy_n"][-1] == 0.0
    assert cols["toe_fy_n"].max() > 0.0


def test_peak_height_from_takeoff_state(run):
    """The result is taken at the liftoff, inside the last step; the histories' last row,
    up to a step later, is in flight: the same parabola and, about the mass centre, the same
    angular momentum (gravity has no moment there), to the error of the full step across the
    contact force's end (measured 3e-5 of the angular momentum; the sub-step to the liftoff
    ends there)."""
    result, cols = run
    vy = cols["com_vy_m_s"][-1]
    assert result.peak_height_m == pytest.approx(cols["com_y_m"][-1] + vy**2 / (2 * 9.81),
                                                 abs=1e-6)
    assert result.angular_momentum_kg_m2_s == pytest.approx(
        cols["angular_momentum_kg_m2_s"][-1], rel=2e-4)
    assert cols["time_s"][-2] < result.contact_time_s <= cols["time_s"][-1]


def test_impulse_equals_change_of_momentum(sim, run):
    """Newton's second law for the whole body: the ground impulse minus weight x time."""
    result, cols = run
    mass = sim.athlete.total_mass_kg
    t = cols["time_s"]
    fx = cols["toe_fx_n"] + cols["heel_fx_n"]
    fy = cols["toe_fy_n"] + cols["heel_fy_n"]
    dvx = cols["com_vx_m_s"][-1] - cols["com_vx_m_s"][0]
    dvy = cols["com_vy_m_s"][-1] - cols["com_vy_m_s"][0]
    impulse_x = np.trapezoid(fx, t)
    impulse_y = np.trapezoid(fy, t) - mass * 9.81 * t[-1]
    scale = np.trapezoid(np.abs(fy), t)
    assert abs(impulse_x - mass * dvx) < 5e-3 * scale
    assert abs(impulse_y - mass * dvy) < 5e-3 * scale


def test_step_convergence_below_one_millimetre(controls):
    """The README's convergence study: default step against half of it."""
    rng = np.random.default_rng(3)
    span = UPPER_BOUNDS - LOWER_BOUNDS
    sets = [controls] + [np.clip(controls + rng.normal(0, 0.03, 55) * span, LOWER_BOUNDS,
                                 UPPER_BOUNDS) for _ in range(3)]
    coarse = load_simulator(step_s=DEFAULT_STEP_S)
    fine = load_simulator(step_s=DEFAULT_STEP_S / 2)
    for c in sets:
        a = coarse.run(c, keep_histories=False)
        b = fine.run(c, keep_histories=False)
        assert a.ok and b.ok
        assert abs(a.peak_height_m - b.peak_height_m) < 1e-3


def test_failures_are_flagged_not_raised(controls):
    sim = load_simulator()
    bad = controls.copy()
    bad[0] = np.nan
    result = sim.run(bad)
    assert not result.ok and "non-finite" in result.status
    soft = load_simulator()
    soft.model.contact[:3] = 1.0  # no stiffness, no damping: the foot sinks through
    result = soft.run(controls)
    assert not result.ok and "depth" in result.status
    short = load_simulator()
    short.hist_y = short.hist_y[:20]  # 20 steps: no takeoff in time
    short.hist_aux = short.hist_aux[:20]
    result = short.run(controls)
    assert not result.ok and "time limit" in result.status


def test_flight_extrapolation_constant_acceleration():
    # theta = 3 + 2 t - 50 t^2 peaks at t = 0.02 s with 3.02
    assert flight_extrapolated_max(3.0, 2.0, -100.0) == pytest.approx(3.02, rel=1e-12)
    assert flight_extrapolated_max(3.0, 1.0, 10.0) == pytest.approx(3.0 + 0.1 + 0.05)
    assert flight_extrapolated_max(3.0, -1.0, 0.0) == 3.0


def test_cli_simulate_writes_json(tmp_path, capsys):
    out = tmp_path / "takeoff.json"
    assert main(["simulate", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "peak height" in printed and "synthetic" in printed
    doc = json.loads(out.read_text())
    assert doc["synthetic_athlete"] is True
    hist = doc["histories"]
    assert {"time_s", "knee_deg", "com_y_m", "toe_fy_n"} <= set(hist)
    assert len(hist["time_s"]) == len(hist["knee_deg"])
    assert math.isclose(doc["summary"]["peak_height_m"], doc["summary"]["peak_height_m"])


@pytest.mark.parametrize("argv", [[], ["simulate"], ["figure1"], ["plot-activations"],
                                  ["match"], ["optimise"], ["report"], ["recording"]])
def test_every_command_has_help(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--help"])
    assert exc.value.code == 0
    assert "usage:" in capsys.readouterr().out


def test_bad_athlete_file_is_a_clear_cli_error(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[athlete]\nname = 'x'\n")
    assert main(["simulate", "--athlete", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err


def test_takeoff_is_the_first_step_with_the_foot_out_of_the_ground(run):
    # no exception windows: the foot is loaded at every step but the last, and the contact
    # ends inside the last step
    result, cols = run
    total = np.asarray(cols["toe_fy_n"]) + np.asarray(cols["heel_fy_n"])
    assert result.ok and np.all(total[1:-1] > 0.0)
    assert total[-1] == 0.0
    assert cols["time_s"][-2] < result.contact_time_s <= cols["time_s"][-1]


def test_interrupted_optimisation_exits_cleanly_with_a_resume_hint(monkeypatch, capsys):
    import highjump.studies.run as study_run
    from highjump.optimise import OptimisationInterrupted

    def interrupted(*args, **kwargs):
        raise OptimisationInterrupted("annealing interrupted after 12 evaluations; state saved "
                                      "to x.checkpoint.json", None, "x.checkpoint.json")

    monkeypatch.setattr(study_run, "run_study", interrupted)
    assert main(["optimise", "1", "--no-progress"]) == 130
    err = capsys.readouterr().err
    assert "state saved to x.checkpoint.json" in err and "--resume" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("step", [0.0, -0.0004, 1e-9, 0.05])
def test_a_step_outside_the_accepted_range_is_a_clear_error(step, capsys):
    assert main(["simulate", "--step", str(step)]) == 2
    err = capsys.readouterr().err
    assert "integration step" in err and "Traceback" not in err


def test_missing_files_are_one_line_errors(tmp_path, capsys):
    missing = tmp_path / "nope.toml"
    for argv in (["simulate", "--activations", str(missing)],
                 ["plot-activations", str(missing), "--out", str(tmp_path / "a.png")],
                 ["match", "--recording", str(tmp_path / "nope.csv"), "--no-progress"],
                 ["match", "--resume", "--out", str(tmp_path / "nope"), "--no-progress"],
                 ["audit", str(tmp_path / "nope.json")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "nope" in err and "Traceback" not in err, err
