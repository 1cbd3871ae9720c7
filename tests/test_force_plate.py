"""Force plates (highjump.recording.force_plate) and their channels in the gap diagnosis
(highjump.diagnosis.force_channels): the file format, the filter against its analytic
response, the plate against Newton's second law, like-with-like comparison."""

import math

import numpy as np
import pytest

from highjump.diagnosis.comparison import Comparison
from highjump.diagnosis.force_channels import PlateComparison
from highjump.match.objective import read_recording
from highjump.recording import read_csv
from highjump.recording.force_plate import (
    CONTACT_THRESHOLD_N,
    CUTOFF_HZ,
    ForcePlate,
    ForcePlateError,
    contact_window,
    lowpass,
    plate_of_simulation,
    plate_path,
    read_force_plate,
    simulated_force,
    write_force_plate,
)
from highjump.recording.synthesize import DATA
from highjump.studies.objectives import MatchedModel

MATCH = "docs/results/quick/match_summary.json"


@pytest.fixture(scope="module")
def matched():
    m = MatchedModel(MATCH)
    sim = m.simulator
    x = sim.feasible_controls(m.match_parameters)
    return m, sim, x, sim.run(x)


def _plate(n=50, rate=1000.0, **kw):
    t = np.arange(n) / rate
    f = np.column_stack([np.sin(t), 100 * np.cos(t)])
    return ForcePlate(name="p", time_s=t, force_n=f, rate_hz=rate, noise_sigma_n=2.0,
                      synthetic=True, **kw)


def test_csv_round_trip_is_exact(tmp_path):
    plate = _plate(description="a plate, 'quoted'")
    path = write_force_plate(plate, tmp_path / "x_force.csv")
    back = read_force_plate(path)
    np.testing.assert_array_equal(back.time_s, plate.time_s)
    np.testing.assert_array_equal(back.force_n, plate.force_n)
    assert (back.name, back.rate_hz, back.noise_sigma_n, back.synthetic, back.description) == (
        "p", 1000.0, 2.0, True, "a plate, 'quoted'")
    assert path.read_text().startswith("# SYNTHETIC FORCE PLATE")


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace("# noise_sigma_n: 2.0\n", ""), "missing header keys: noise_sigma_n"),
    (lambda s: s.replace("# rate_hz: 1000.0", "# rate_hz: fast"), "header 'rate_hz'"),
    (lambda s: s.replace("SI (N, s)", "SI (kN, s)"), "header 'units'"),
    (lambda s: s.replace("force_y_n", "fy"), "columns"),
    (lambda s: s.replace("\n3,", "\n4,", 1), "sample 4: expected 3"),
    (lambda s: s.replace("\n5,0.005,", "\n5,0.0051,", 1), "sample 5: time_s steps"),
    (lambda s: s.replace("\n7,0.007,", "\n7,0.007,nan_x,", 1), "line"),
])
def test_a_malformed_file_is_refused_with_where_and_what(tmp_path, edit, message):
    path = write_force_plate(_plate(), tmp_path / "bad_force.csv")
    path.write_text(edit(path.read_text()))
    with pytest.raises(ForcePlateError) as err:
        read_force_plate(path)
    assert str(path) in str(err.value) and message in str(err.value), str(err.value)


def test_the_filter_has_the_zero_lag_butterworth_response():
    """Second order run both ways, digital (bilinear, prewarped at the cutoff):
    |H|^2 = 1 / (1 + (tan(pi f / fs) / tan(pi fc / fs))^4), so a sine at the cutoff keeps
    exactly half its amplitude, one at a tenth of it 0.999903, one at six times 1/5704
    (1/1297 without the warping); no lag, a constant unchanged."""
    rate = 1000.0
    t = np.arange(4000) / rate
    mid = slice(1500, 2500)
    for f in (CUTOFF_HZ, 0.1 * CUTOFF_HZ, 6 * CUTOFF_HZ):
        r = math.tan(math.pi * f / rate) / math.tan(math.pi * CUTOFF_HZ / rate)
        gain = 1.0 / (1.0 + r ** 4)
        y = np.sin(2 * np.pi * f * t)
        out = lowpass(y[:, None], rate)[:, 0]
        np.testing.assert_allclose(out[mid], gain * y[mid], atol=1e-4 * gain + 1e-9)
    assert 1.0 / (1.0 + (math.tan(0.3 * math.pi) / math.tan(0.05 * math.pi)) ** 4) == (
        pytest.approx(1 / 5704, rel=1e-3))
    np.testing.assert_allclose(lowpass(np.full((100, 2), 3.0), rate), 3.0)


def test_the_contact_window_is_where_the_threshold_is_crossed():
    t = np.arange(11) * 0.001
    fy = np.array([0, 0, 10, 30, 500, 800, 400, 50, 10, 0, 0], dtype=float)
    on, off = contact_window(t, fy)
    assert on == pytest.approx(0.002 + 0.001 * (CONTACT_THRESHOLD_N - 10) / 20)
    assert off == pytest.approx(0.007 + 0.001 * (50 - CONTACT_THRESHOLD_N) / 40)
    assert contact_window(t, np.zeros(11)) is None


def test_the_plate_obeys_newtons_second_law(matched):
    """Over the contact the plate's impulse is the change of the body's momentum: the
    horizontal impulse m dvx, the vertical m dvy + m g T (trapezoid at 5 kHz against the
    simulation's mass-centre velocity)."""
    from highjump.api import history_columns
    from highjump.checks.audit import body_weight_n
    from highjump.runtime.model import GRAVITY_M_S2

    m, sim, x, result = matched
    w = body_weight_n(sim)
    mass = w / GRAVITY_M_S2
    plate = plate_of_simulation(result, 5000.0, 0.4, 0.1, noise_sigma_n=0.0)
    f = plate.force_n
    impulse = np.trapezoid(f, plate.time_s, axis=0)
    cols = history_columns(sim, result)
    vx, vy, T = cols["com_vx_m_s"], cols["com_vy_m_s"], cols["time_s"][-1]
    assert impulse[0] == pytest.approx(mass * (vx[-1] - vx[0]), rel=5e-3)
    assert impulse[1] - w * T == pytest.approx(mass * (vy[-1] - vy[0]), rel=5e-3)
    # zero before touchdown (0.1 s) and after takeoff
    assert not f[plate.time_s < 0.1 - 1e-9].any()
    assert not f[plate.time_s > 0.1 + T + 1e-3].any()


def test_simulated_force_is_the_two_points_summed(matched):
    _, _, _, result = matched
    h = result.histories
    tau = h["time_s"][::25]
    f = simulated_force(result, tau)
    aux = h["aux"][::25]
    np.testing.assert_allclose(f[:, 0], aux[:, 0] + aux[:, 2])
    np.testing.assert_allclose(f[:, 1], aux[:, 1] + aux[:, 3])
    assert not simulated_force(result, np.array([-0.01, h["time_s"][-1] + 0.01])).any()


def test_shipped_plates_are_synthetic_and_beside_their_recordings():
    for name in ("main", "fast", "slow"):
        path = plate_path(DATA / f"trial_{name}.csv")
        plate = read_force_plate(path)
        assert plate.synthetic and "SYNTHETIC" in plate.description
        rec = read_csv(DATA / f"trial_{name}.csv")
        assert plate.time_s[-1] == pytest.approx(rec.time_s[-1], abs=1e-3)


def test_a_plate_of_the_simulation_itself_leaves_no_residual(matched):
    """Like with like: the recording's plate made by the same simulation without noise sits
    where the comparison puts the simulation (to a tenth of a floor); with noise, the
    whitened residual is noise of unit rms."""
    m, sim, x, result = matched
    rec = read_recording(m.recording)
    td = float(rec.time_s[rec.touchdown_frame])
    clean = plate_of_simulation(result, 1000.0, float(rec.time_s[-1]), td, 5.0)
    comp = Comparison.build(sim, x, rec, m.processed, draws=8, plate=clean)
    assert isinstance(comp.plate, PlateComparison)
    n = comp.n_video
    v = comp.vector(sim, x)
    # up to where the threshold crossing falls between samples (1 kHz plate, 0.4 ms steps):
    # 0.08 floors at most on flat parts; on the slap's edge (6,000 floors, some 3e6 floors/s)
    # 0.16 floors, a relative 2.7e-5: the crossings agree to about 0.05 us
    np.testing.assert_allclose(comp.recorded_vector()[n:], v[n:], atol=0.15, rtol=5e-5)
    rng = np.random.default_rng(3)
    noisy = plate_of_simulation(result, 1000.0, float(rec.time_s[-1]), td, 5.0, rng)
    comp2 = Comparison.build(sim, x, rec, m.processed, draws=30, plate=noisy)
    r = comp2.recorded_vector()[n:] - comp2.vector(sim, x)[n:]
    rms = math.sqrt(np.mean(r ** 2))
    assert 0.5 < rms < 1.6, rms
    # the plate's floor is the plate's noise through the filter, in body weights: well
    # below 5 N / body weight, far above zero
    floor_n = comp2.plate.floor * comp2.plate.body_weight_n
    assert 0.3 < np.median(floor_n) < 5.0


def test_a_recording_without_a_plate_is_refused_by_name(tmp_path, matched):
    from highjump.diagnosis.run import trial_plate

    m, *_ = matched

    class Copy:
        summary_path = "summary.json"
        recording = str(tmp_path / "trial_x.csv")

    with pytest.raises(ValueError, match="trial_x_force.csv"):
        trial_plate(Copy())
    assert trial_plate(m).synthetic


def test_the_score_has_a_ground_force_component_only_with_a_plate():
    from highjump.match.score import Difference

    d = Difference(1.0, 2.0, 3.0, 4.0, 5.0)
    assert d.score_pct == pytest.approx(math.sqrt(55 / 5))
    assert "ground_force_pct" not in d.as_dict()
    g = Difference(1.0, 2.0, 3.0, 4.0, 5.0, ground_force_pct=6.0)
    assert g.score_pct == pytest.approx(math.sqrt(91 / 6))
    assert g.as_dict()["ground_force_pct"] == 6.0


def test_the_match_scores_the_plate(matched, tmp_path):
    """The matched simulation's own plate scores ~0 on the ground-force component; the
    shipped plate (the reference model's: another track, two effects) is far off at the
    kinematic match, which the video-only score never saw (measured 43 % of body weight rms;
    24 % on the session-8 recordings)."""
    from highjump.match.objective import MatchObjective

    m, sim, x, result = matched
    rec = read_recording(m.recording)
    own = plate_of_simulation(result, 1000.0, float(rec.time_s[-1]),
                              float(rec.time_s[rec.touchdown_frame]), 5.0)
    path = write_force_plate(own, tmp_path / "own_force.csv")
    theta = np.concatenate([m.match_parameters, m.factors])
    g_own = MatchObjective(m.recording, force_plate=path).evaluate(theta)["difference"]
    assert g_own.ground_force_pct < 0.3
    shipped = plate_path(DATA / "trial_main.csv")
    g = MatchObjective(m.recording, force_plate=shipped).evaluate(theta)["difference"]
    assert g.ground_force_pct > 15.0
    plain = MatchObjective(m.recording).evaluate(theta)["difference"]
    assert plain.ground_force_pct is None
    assert g.score_pct == pytest.approx(math.sqrt((5 * plain.score_pct ** 2
                                                   + g.ground_force_pct ** 2) / 6))
