"""A simulated takeoff as a recording: the landmarks at the recording's frame times, processed
by the same smoothing and angle computation as the recording ("like with like"), so that a
residual is a difference of the motion, not of the processing."""

from __future__ import annotations

import numpy as np

from highjump.body.landmarks import LANDMARK_NAMES, landmark_array
from highjump.recording.processing import process
from highjump.recording.synthesize import _ballistic_before_touchdown, flight_after_takeoff
from highjump.recording.trial import Recording
from highjump.runtime.dynamics import NQ


def _interpolate(times, states, t):
    """Rows of `states` interpolated linearly at the times t (clamped to the ends' pieces)."""
    k = np.clip(np.searchsorted(times, t) - 1, 0, len(times) - 2)
    w = ((t - times[k]) / (times[k + 1] - times[k]))[:, None]
    return (1.0 - w) * states[k] + w * states[k + 1]


def simulated_landmarks(sim, result, controls, tau: np.ndarray) -> np.ndarray:
    """(len(tau), L, 2) landmark positions at times tau (s from touchdown): before touchdown
    on the free-fall parabola, in contact from the histories, after takeoff by integrating
    on (states interpolated linearly between integration steps)."""
    hist = result.histories
    t_end = float(tau.max())
    t_fly, fly = flight_after_takeoff(sim, result, controls,
                                      max(t_end - result.contact_time_s, 0.0) + 2 * sim.step_s)
    t_all = np.concatenate([hist["time_s"], t_fly[1:]])
    s_all = np.concatenate([hist["state"], fly[1:]])
    y0 = hist["state"][0]
    q, u = np.zeros((len(tau), NQ)), np.zeros((len(tau), NQ))
    r = np.zeros((len(tau), len(sim.model.prescribed.at(0.0))))
    before = tau < 0.0
    for i in np.flatnonzero(before):
        q[i], u[i], r[i] = _ballistic_before_touchdown(sim, y0, tau[i])
    after = np.flatnonzero(~before)
    y = _interpolate(t_all, s_all, tau[after])
    q[after], u[after] = y[:, :NQ], y[:, NQ:2 * NQ]
    for i in after:
        r[i] = sim.model.prescribed.at(tau[i])
    return landmark_array(sim.athlete, q, u, r, sim.model.p)


def simulated_frames(sim, result, controls, recorded: Recording, processed,
                     noise_sigma_m: float = 0.0, rng=None) -> tuple[np.ndarray, int, int]:
    """(xy, touchdown frame, takeoff frame) of the simulation sampled at the recording's
    frames (touchdown of both at the recorded touchdown time), optionally with digitising
    noise: what simulated_recording wraps as a Recording."""
    tau = recorded.time_s - processed.touchdown_time_s
    xy = simulated_landmarks(sim, result, controls, tau)
    if noise_sigma_m > 0.0:
        xy = xy + rng.normal(0.0, noise_sigma_m, xy.shape)
    td = int(np.searchsorted(tau, 0.0 - 1e-12))
    to = int(np.searchsorted(tau, result.contact_time_s - 1e-12))
    return xy, td, min(to, len(tau) - 1)


def simulated_recording(sim, result, controls, recorded: Recording, processed,
                        noise_sigma_m: float = 0.0, rng=None, frames=None) -> Recording:
    """The simulation sampled at the recording's frames (touchdown of both at the recorded
    touchdown time), optionally with digitising noise; its own touchdown and takeoff frames.
    `frames`: simulated_frames' result, if already made."""
    xy, td, to = frames or simulated_frames(sim, result, controls, recorded, processed,
                                            noise_sigma_m, rng)
    return Recording(
        name=f"{recorded.name}_simulated", landmark_names=LANDMARK_NAMES,
        time_s=recorded.time_s.copy(), xy_m=xy, rate_hz=recorded.rate_hz,
        touchdown_frame=td, takeoff_frame=to, synthetic=True,
        digitising_noise_sigma_m=recorded.digitising_noise_sigma_m,
        description="SYNTHETIC: the matched simulation sampled at the recording's frames")


def process_like(recording: Recording, athlete, smoother=None):
    """Process as the recording's own processing does (its sigma, pooled GCV otherwise);
    `smoother` (a FixedSitesSmoother on the frame times) solves the known-sigma fits fast."""
    return process(recording, athlete, smoother=smoother)
