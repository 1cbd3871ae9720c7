"""The diagnosis's fast path for simulated recordings against the processing it replaces:
FixedSitesProcessing against `process(...).at(t)` (design matrices against de Boor's
algorithm), the compiled smoothing-level search against numpy's, and the batched landmarks
against one state at a time."""

import dataclasses

import numpy as np
import pytest

from highjump.body.landmarks import LANDMARK_NAMES, landmark_array, landmark_positions
from highjump.diagnosis.channels import CHANNELS, channels
from highjump.diagnosis.comparison import Comparison
from highjump.diagnosis.like_with_like import process_like, simulated_recording
from highjump.match.objective import read_recording
from highjump.recording.fast_processing import FixedSitesProcessing
from highjump.recording.fixed_sites import _BISECTIONS, _LOG_LAM, FixedSitesSmoother
from highjump.recording.processing import process
from highjump.runtime.dynamics import NQ
from highjump.studies.objectives import MatchedModel

MATCH = "docs/results/quick/match_summary.json"


@pytest.fixture(scope="module")
def matched():
    return MatchedModel(MATCH)


@pytest.fixture(scope="module")
def recorded(matched):
    return read_recording(matched.recording)


def test_fast_kinematics_equal_process_at_the_compared_times(matched, recorded):
    """The shipped recording and a noisy copy of it: every processed quantity at 20 times in
    contact, fast against `process`, to rounding (1e-9 rad, m/s, kg m^2/s)."""
    athlete = matched.simulator.athlete
    smoother = FixedSitesSmoother(recorded.time_s)
    ref = process(recorded, athlete, smoother=smoother)
    t = np.linspace(ref.touchdown_time_s, ref.takeoff_time_s, 20)
    fast = FixedSitesProcessing(smoother, athlete, recorded.landmark_names, t)
    sigma = recorded.digitising_noise_sigma_m
    rng = np.random.default_rng(3)
    for xy in (recorded.xy_m, recorded.xy_m + rng.normal(0.0, sigma, recorded.xy_m.shape)):
        rec = simulated_like(recorded, xy)
        want = process(rec, athlete, smoother=smoother).at(t)
        got = fast.kinematics(xy, sigma)
        for j, v in want.joint_angle_rad.items():
            assert np.max(np.abs(got.joint_angle_rad[j] - v)) < 1e-9, j
            assert np.max(np.abs(got.joint_rate_rad_s[j] - want.joint_rate_rad_s[j])) < 1e-7
        assert np.max(np.abs(got.com_velocity_m_s - want.com_velocity_m_s)) < 1e-9
        assert np.max(np.abs(got.angular_momentum_kg_m2_s
                             - want.angular_momentum_kg_m2_s)) < 1e-9


def simulated_like(recorded, xy):
    return dataclasses.replace(recorded, xy_m=np.asarray(xy))


def test_comparison_vectors_equal_the_processed_path(matched, recorded):
    """Comparison.vector's channels (fast path) against the simulated recording processed
    by `process`, for the match and two changed controls, clean and noisy: within 1e-9
    noise floors; and the recording's vector is computed once."""
    sim = matched.simulator
    x0 = sim.feasible_controls(matched.match_parameters)
    comp = Comparison.build(sim, x0, recorded, matched.processed, draws=4, seed=0)
    assert comp.smoother is not None  # the shipped recording has a known sigma
    sigma = recorded.digitising_noise_sigma_m
    for k, (slot, step) in enumerate(((None, 0.0), (7, 0.05), (30, -0.05))):
        x = x0.copy()
        if slot is not None:
            x[slot] = np.clip(x[slot] + step, 0.0, 1.0)
        x = sim.feasible_controls(x)
        result = sim.run(x)
        assert result.ok
        for noise in (0.0, sigma):
            got = comp.whiten(comp.simulated_channels(sim, result, x, noise,
                                                      np.random.default_rng(k)))
            rec = simulated_recording(sim, result, x, recorded, comp.processed, noise,
                                      np.random.default_rng(k))
            want = comp.whiten(channels(process_like(rec, sim.athlete, comp.smoother)
                                        .at(comp.t)))
            assert got.shape == (len(CHANNELS) * len(comp.t),)
            assert np.max(np.abs(got - want)) < 1e-9
    assert comp._fast  # the fast path was taken, not the process path compared with itself
    assert comp.recorded_vector() is comp.recorded_vector()
    assert not comp.recorded_vector().flags.writeable


def test_a_recording_the_fast_path_cannot_take_goes_through_process(matched, recorded,
                                                                     monkeypatch):
    """A simulated recording with a missing sample (NaN) is processed by `process`, which
    drops it, as before the fast path."""
    from highjump.diagnosis import comparison as cmp

    sim = matched.simulator
    x = sim.feasible_controls(matched.match_parameters)
    comp = Comparison.build(sim, x, recorded, matched.processed, draws=2, seed=0)
    result = sim.run(x)
    frames = cmp.simulated_frames(sim, result, x, recorded, comp.processed)
    gappy = frames[0].copy()
    gappy[10, 4, 0] = np.nan  # the hip's x in one frame
    monkeypatch.setattr(cmp, "simulated_frames", lambda *a, **k: (gappy, *frames[1:]))
    comp._fast.clear()
    got = comp.simulated_channels(sim, result, x)
    assert not comp._fast
    rec = simulated_recording(sim, result, x, recorded, comp.processed, frames=(gappy,
                                                                               *frames[1:]))
    want = channels(process_like(rec, sim.athlete, comp.smoother).at(comp.t))
    for c in CHANNELS:
        assert np.array_equal(got[c], want[c])


def test_compiled_smoothing_level_search_is_numpys_to_the_bit():
    """The bisection on log10(lam), compiled, against the numpy version it replaced."""
    t = np.arange(56) / 200.0
    smoother = FixedSitesSmoother(t)
    rng = np.random.default_rng(0)
    y = np.cumsum(rng.normal(size=(56, 12)), axis=0) * 0.01
    z = smoother._project @ y
    s = np.full(12, 56 * 0.003**2)
    s[3] = 0.0  # interpolate
    s[5] = 1e3  # above the quintic's residual
    eig = smoother.eigenvalues[:, None]

    def rss(lam):
        f = lam * eig
        return np.sum((z * f / (1.0 + f)) ** 2, axis=0)

    lo, hi = np.full(12, _LOG_LAM[0]), np.full(12, _LOG_LAM[1])
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        below = rss(10.0 ** mid) < s
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    want = 10.0 ** (0.5 * (lo + hi))
    want[s <= 0.0] = 0.0
    want[s >= np.sum(z[smoother.eigenvalues > 0] ** 2, axis=0)] = np.inf
    assert np.array_equal(smoother.lam(z, s), want)
    assert want[3] == 0.0 and np.isinf(want[5])


def test_landmarks_of_many_states_keep_the_segments_and_the_contact_points(matched):
    """Batched landmarks over a contact: each row's shank and thigh as long as the athlete's
    and its toe the generated contact point of that state (the batch's rows in the right
    order; bit-identity with the per-frame code it replaced was checked once, session 16)."""
    from highjump.generated import full as eom

    sim = matched.simulator
    result = sim.run(sim.feasible_controls(matched.match_parameters))
    states, times = result.histories["state"][::40], result.histories["time_s"][::40]
    q, u = states[:, :NQ], states[:, NQ:2 * NQ]
    r = np.array([sim.model.prescribed.at(t) for t in times])
    many = landmark_array(sim.athlete, q, u, r, sim.model.p)
    names = list(LANDMARK_NAMES)
    segs = sim.athlete.segments
    for k in range(len(states)):
        xy = dict(zip(names, many[k], strict=True))
        assert np.linalg.norm(xy["knee"] - xy["ankle"]) == pytest.approx(
            segs["shank"].length_m, abs=1e-12)
        assert np.linalg.norm(xy["hip"] - xy["knee"]) == pytest.approx(
            segs["thigh"].length_m, abs=1e-12)
        kin = np.zeros(8)
        eom.contact_kinematics(q[k], u[k], r[k], sim.model.p, kin)
        assert np.allclose(xy["toe"], kin[:2], atol=1e-12)
    assert np.array_equal(many[-1], landmark_positions(sim.athlete, q[-1], u[-1], r[-1],
                                                       sim.model.p))
