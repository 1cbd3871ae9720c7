"""One recording against one simulator, as vectors in units of the noise floor.

A `Comparison` fixes the recording, its processing, the time grid (the recorded contact) and
the noise of every channel and time; `vector(sim, controls)` is a simulation's channels through
the same sampling and processing, divided by the floor, so that differences are in noise
units. `bias` is what the processing does to noise on average (the mean of the noisy copies
minus the clean simulation, both processed): a noisy recording of the simulation is expected at
`vector + bias`, not at `vector` (like with like). Decorrelating with the noise covariance
as well (`decorrelate=True`, Ledoit-Wolf) is available but off: with tens of draws for 180
dimensions the estimate amplifies directions it sampled poorly, and on independent noise it
gave 2 false alarms in 3 no-effect cases (0 in 3 without).

With a force plate (`plate=`, highjump.diagnosis.force_channels) the vector goes on with the
ground force over the plate's contact, in units of the plate's own floor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from highjump.body.landmarks import LANDMARK_NAMES
from highjump.diagnosis import input_nuisance
from highjump.diagnosis.channels import CHANNELS, channels
from highjump.diagnosis.like_with_like import (
    process_like,
    simulated_frames,
    simulated_recording,
)
from highjump.recording.fast_processing import FixedSitesProcessing
from highjump.recording.fixed_sites import FixedSitesSmoother
from highjump.runtime.model import CONTACT_FACTOR_SLOTS
from highjump.runtime.scenario import Scenario
from highjump.runtime.simulation import Simulator


@dataclass
class Comparison:
    recorded: object        # Recording
    processed: object       # its ProcessedTrial
    t: np.ndarray           # recording clock, over the recorded contact
    floor: dict             # channel -> (len(t),) noise floor
    clean: dict             # channel -> (len(t),) the simulation itself, processed alike
    sigma_m: float          # digitising noise of the draws (m)
    contact_time_s: float   # the simulation's contact time
    decorrelate: np.ndarray | None = None  # Sigma^(-1/2) of the floor-scaled noise
    bias: np.ndarray | None = None  # whitened mean of (noisy processed - clean processed)
    plate: object | None = None     # force_channels.PlateComparison (None: video only)
    smoother: object | None = None  # FixedSitesSmoother on the frames (None: FITPACK)
    input_sigma: np.ndarray | None = None  # the input_nuisance numbers' spread (SI)
    step_error: np.ndarray | None = None  # |v(h) - v(h/2)|, smoothed, in noise floors
    # FixedSitesProcessing per athlete (id -> (athlete, processing)); recorded_vector()
    _fast: dict = field(default_factory=dict, init=False, repr=False, compare=False)
    _recorded: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)

    @classmethod
    def build(cls, sim, controls, recorded, processed, draws: int = 40, seed: int = 0,
              n_points: int = 20, decorrelate: bool = False, plate=None,
              plate_points: int = 40, fast: bool = True,
              step_floor: bool = False, inputs: bool = False) -> Comparison:
        """The floor and the noise covariance from `draws` noisy copies of the simulation
        (Ledoit-Wolf shrinkage towards the identity: far fewer draws than dimensions);
        `plate`: the trial's ForcePlate, whose channels follow the video's. `fast`: with a
        known digitising sigma, the recording and every simulation are smoothed by one
        FixedSitesSmoother (FITPACK's criterion solved exactly; the recording re-processed
        with it too, so both sides share one smoother). `step_floor`: the simulation's own
        discretisation error joins the floor (add_step_floor). `inputs`: measure the spread
        of the measured inputs over the draws too (input_sigma, for --refit-inputs)."""
        smoother = None
        if fast and processed.smoothing.method == "known_sigma" and \
                processed.smoothing.knots == "data":
            smoother = FixedSitesSmoother(recorded.time_s)
            processed = process_like(recorded, sim.athlete, smoother)
        t = np.linspace(processed.touchdown_time_s, processed.takeoff_time_s, n_points)
        result = sim.run(controls)
        if not result.ok:
            raise ValueError(f"the simulation to compare failed ({result.status}): nothing "
                             "to compare")
        clean_processed = process_like(
            simulated_recording(sim, result, controls, recorded, processed), sim.athlete,
            smoother)
        clean = channels(clean_processed.at(t))
        clean_angles = input_nuisance.contact_angles(clean_processed) if inputs else None
        sigma = recorded.digitising_noise_sigma_m or processed.smoothing.sigma_m
        rng = np.random.default_rng(seed)
        dev = {c: [] for c in CHANNELS}
        input_draws = []
        # the floor's draws share the compared channels' processing (the inputs need the
        # whole processed trial)
        out = cls(recorded, processed, t, {}, clean, float(sigma), result.contact_time_s,
                  smoother=smoother)
        for _ in range(draws):
            if inputs:
                noisy = simulated_recording(sim, result, controls, recorded, processed, sigma,
                                            rng)
                proc = process_like(noisy, sim.athlete, smoother)
                ch = channels(proc.at(t))
                input_draws.append(input_nuisance.draw(proc, clean_angles))
            else:
                ch = out.simulated_channels(sim, result, controls, sigma, rng)
            for c in CHANNELS:
                dev[c].append(ch[c] - clean[c])
        out.floor = {c: np.sqrt(np.mean(np.square(dev[c]), axis=0)) for c in CHANNELS}
        out.input_sigma = input_nuisance.sigma(input_draws) if inputs else None
        out.bias = out.whiten({c: np.mean(dev[c], axis=0) for c in CHANNELS})
        if plate is not None:
            from highjump.checks.audit import body_weight_n
            from highjump.diagnosis.force_channels import PlateComparison

            out.plate = PlateComparison.build(plate, result, body_weight_n(sim), draws,
                                              np.random.default_rng([seed, 1]), plate_points)
            out.bias = np.concatenate([out.bias, out.plate.bias])
        if step_floor:
            out.add_step_floor(sim, controls)
        if decorrelate:
            x = np.array([out.whiten({c: dev[c][k] for c in CHANNELS}) for k in range(draws)])
            out.decorrelate = _inverse_sqrt(_ledoit_wolf(x))
            out._recorded = None
        return out

    def add_step_floor(self, sim, controls, window: int = 5) -> None:
        """Add the simulation's step error to the floor in quadrature: the difference of the
        channels at the step and at half of it (RK4: the step's error is 16/15 of it), as a
        moving rms over `window` points of each channel, in noise floors. The force plate's
        impact is step-sensitive: on a no-effect case at the true inputs the plate is 7 floors
        rms off at 0.4 ms and 1.9 at the recording's own 0.25 ms."""
        half = Simulator(sim.model, sim.touchdown, step_s=0.5 * sim.step_s, athlete=sim.athlete)
        v, v_half = self.vector(sim, controls), self.vector(half, controls)
        if v is None or v_half is None:
            raise ValueError("the simulation at its step or half of it failed: no step floor")
        d = (16.0 / 15.0) * (v - v_half)
        n = len(self.t)
        blocks = [(i * n, (i + 1) * n) for i in range(len(CHANNELS))]
        if self.plate is not None:
            m = len(self.plate.t)
            blocks += [(self.n_video + k * m, self.n_video + (k + 1) * m) for k in range(2)]
        smooth = np.zeros_like(d)
        for a, b in blocks:
            sq = np.convolve(d[a:b] ** 2, np.ones(window) / window, mode="same")
            smooth[a:b] = np.sqrt(sq)
        factor = np.sqrt(1.0 + smooth**2)
        for i, c in enumerate(CHANNELS):
            self.floor[c] = self.floor[c] * factor[i * n:(i + 1) * n]
        if self.plate is not None:
            self.plate.floor = self.plate.floor * factor[self.n_video:]
            self.plate.bias = self.plate.bias / factor[self.n_video:]
        self.bias = self.bias / factor
        self.step_error = smooth
        self._recorded = None  # whitened with the old floor

    def whiten(self, ch: dict) -> np.ndarray:
        v = np.concatenate([ch[c] / self.floor[c] for c in CHANNELS])
        return v if self.decorrelate is None else self.decorrelate @ v

    def unwhiten(self, v: np.ndarray) -> dict:
        n = len(self.t)
        return {c: v[i * n:(i + 1) * n] * self.floor[c] for i, c in enumerate(CHANNELS)}

    def recorded_vector(self) -> np.ndarray:
        """The recording's whitened channels (computed once: the floor is fixed by then)."""
        if self._recorded is None:
            v = self.whiten(channels(self.processed.at(self.t)))
            v = v if self.plate is None else np.concatenate([v, self.plate.recorded_vector()])
            v.setflags(write=False)  # shared by every residual
            self._recorded = v
        return self._recorded

    def simulated_channels(self, sim, result, controls, noise_sigma_m: float = 0.0,
                           rng=None) -> dict:
        """The channels at self.t of a simulation sampled as the recording (with digitising
        noise if asked) and processed as it was: a complete recording with the recording's
        known sigma on the shared smoother through FixedSitesProcessing (equal to rounding,
        several times faster), anything else through `process`."""
        xy, td, to = simulated_frames(sim, result, controls, self.recorded, self.processed,
                                      noise_sigma_m, rng)
        sigma = self.recorded.digitising_noise_sigma_m
        if (self.smoother is not None and sigma is not None and 0 <= td < to < len(xy)
                and np.all(np.isfinite(xy))):
            kept = self._fast.get(id(sim.athlete))
            if kept is None or kept[0] is not sim.athlete:  # (an id is only unique while
                # its object lives; a copy sent to another process has another)
                kept = (sim.athlete, FixedSitesProcessing(self.smoother, sim.athlete,
                                                          LANDMARK_NAMES, self.t))
                self._fast[id(sim.athlete)] = kept
            return channels(kept[1].kinematics(xy, sigma))
        rec = simulated_recording(sim, result, controls, self.recorded, self.processed,
                                  noise_sigma_m, rng, frames=(xy, td, to))
        return channels(process_like(rec, sim.athlete, self.smoother).at(self.t))

    def vector(self, sim, controls) -> np.ndarray | None:
        """A simulation's whitened channels (None if it fails)."""
        result = sim.run(controls)
        if not result.ok:
            return None
        v = self.whiten(self.simulated_channels(sim, result, controls))
        return self._with_plate(v, result, None)

    def residual(self, sim, controls) -> np.ndarray | None:
        """The recording minus the simulation of `controls` (feasible for `sim`'s touchdown)
        and the processing's bias, whitened; None when the run fails."""
        v = self.vector(sim, sim.feasible_controls(controls))
        if v is None:
            return None
        return self.recorded_vector() - (v + (self.bias if self.bias is not None else 0.0))

    def noisy_vector(self, sim, controls, rng) -> np.ndarray:
        """The simulation as a recording with the recording's digitising noise (and the
        plate's, with a plate)."""
        result = sim.run(controls)
        sigma = self.recorded.digitising_noise_sigma_m or self.processed.smoothing.sigma_m
        v = self.whiten(self.simulated_channels(sim, result, controls, sigma, rng))
        return self._with_plate(v, result, rng)

    def _with_plate(self, v, result, rng):
        if self.plate is None:
            return v
        f = self.plate.vector(result, rng)
        return None if f is None else np.concatenate([v, f])

    @property
    def n_video(self) -> int:
        """How many of the vector's entries are the video's (the plate's follow)."""
        return len(CHANNELS) * len(self.t)


def _ledoit_wolf(x: np.ndarray) -> np.ndarray:
    """Shrunk covariance of zero-mean rows x (Ledoit & Wolf 2004, target mu I)."""
    m, n = x.shape
    s = x.T @ x / m
    mu = np.trace(s) / n
    d2 = np.sum((s - mu * np.eye(n)) ** 2) / n
    b2 = sum(np.sum((np.outer(r, r) - s) ** 2) for r in x) / (m * m * n)
    shrink = min(b2, d2) / d2 if d2 > 0 else 1.0
    return shrink * mu * np.eye(n) + (1.0 - shrink) * s


def _inverse_sqrt(sigma: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh(sigma)
    return (v / np.sqrt(np.maximum(w, w.max() * 1e-12))) @ v.T


def variant(sim, factors, effects, input_offsets=None):
    """The same scenario as `sim` (athlete, touchdown, prescribed motion, step) with the given
    stiffness factors and effects (and its inputs moved by input_nuisance offsets)."""
    td, prescribed = sim.touchdown, sim.model.prescribed
    if input_offsets is not None:
        td, prescribed = input_nuisance.apply(td, prescribed, input_offsets)
    return Scenario(sim.athlete, td, prescribed,
                    dict(zip(CONTACT_FACTOR_SLOTS, factors, strict=True)), effects,
                    sim.step_s).simulator()
